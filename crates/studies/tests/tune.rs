//! Tuning's progress: every trial counted, and a stop honoured.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use tractive_studies::progress::Progress;
use tractive_studies::tune::{most_trials, tune, Index, TuneOptions};

fn bradley_ece15() -> tractive_io::scenario::Scenario {
    let text = "cycle = \"ece15\"\nvehicle = \"bradley_muev\"\n";
    tractive_io::load_str(
        "s.toml",
        text,
        std::path::Path::new("."),
        &Default::default(),
    )
    .unwrap()
}

fn options() -> TuneOptions {
    TuneOptions {
        index: Index::parse("iae").unwrap(),
        grid: 3,
        refinements: 2,
        ..Default::default()
    }
}

#[test]
fn every_trial_counts_once_and_no_more_than_the_most_trials() {
    let progress = Progress::default();
    let r = tune(&bradley_ece15(), &options(), &progress).unwrap();
    // The trials listed and the scenario's own gains.
    assert_eq!(progress.done(), r.trials.len() + 1);
    assert!(progress.done() <= most_trials(&options()));
    assert!(
        r.trials.len() >= 9,
        "the 3 x 3 grid at least: {}",
        r.trials.len()
    );
}

#[test]
fn a_stopped_search_runs_only_the_scenarios_gains_and_returns_them() {
    let progress = Progress::new(Arc::new(AtomicBool::new(true)));
    let r = tune(&bradley_ece15(), &options(), &progress).unwrap();
    assert!(r.trials.is_empty());
    assert_eq!(progress.done(), 1);
    assert!(r.baseline.indices.iae_m.is_some());
}
