//! A watched run: the watcher sees every cycle step of a dynamic run with
//! the rows so far, the result is the unwatched one, and it can stop the run.

use std::path::Path;

use tractive_core::SimError;
use tractive_io::{load_str, Overrides, Scenario};

fn bench(mode: &str) -> Scenario {
    let text = format!(
        "cycle = \"ece15\"\nvehicle = {{ preset = \"bench_light_ev\" }}\n[options]\nmode = \"{mode}\"\n"
    );
    load_str("<test>", &text, Path::new("."), &Overrides::default()).unwrap()
}

#[test]
fn a_dynamic_run_reports_each_cycle_step_with_its_rows() {
    let sc = bench("dynamic");
    let mut seen = Vec::new();
    let watched = sc
        .run_watched(&mut |t, ts| {
            seen.push((t, ts.map_or(0, |ts| ts.len())));
            true
        })
        .unwrap();
    let plain = sc.run().unwrap();
    assert_eq!(watched.summary, plain.summary);
    let time = sc.cycle.time_s();
    assert_eq!(seen.len(), time.len() - 1);
    for (k, &(t, rows)) in seen.iter().enumerate() {
        assert_eq!(t, time[k + 1]);
        // The initial row and one per step (each cycle step is one record step).
        assert_eq!(rows, k + 2);
    }
}

#[test]
fn the_watcher_stops_a_run() {
    let sc = bench("dynamic");
    let err = sc.run_watched(&mut |t, _| t < 50.0).unwrap_err();
    assert_eq!(err, SimError::Stopped { at_s: 50.0 });
}

#[test]
fn a_quasi_static_run_is_reported_once_at_its_end() {
    let sc = bench("quasi-static");
    let mut calls = Vec::new();
    sc.run_watched(&mut |t, ts| {
        calls.push((t, ts.map(|ts| ts.len())));
        true
    })
    .unwrap();
    let n = sc.cycle.time_s().len();
    assert_eq!(calls, vec![(sc.cycle.time_s()[n - 1], Some(n))]);
    assert!(sc.run_watched(&mut |_, _| false).is_err());
}
