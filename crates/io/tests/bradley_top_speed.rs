//! Seed 000's top speed: the Bradley car's separately-excited machine runs
//! above its full-field speed by weakening its field, in both modes, up to
//! the 3000 rpm its datasheet gives as its maximum (seed 000 section V).

use std::path::Path;

use tractive_core::limit::Limit;
use tractive_core::procedures::perf::performance;

/// The car at the motor's 3000 rpm through the 4:1 chain on the 16-inch
/// tyre (0.2032 m): 3000 rpm / 4 x 2 pi / 60 x 0.2032 m = 15.96 m/s.
const CAP_KMH: f64 = 3000.0 / 4.0 * std::f64::consts::TAU / 60.0 * 0.2032 * 3.6;

fn bradley(extra: &str, cycle: &str) -> tractive_io::Scenario {
    let text = format!("cycle = \"{cycle}\"\n[vehicle]\npreset = \"bradley_muev\"\n{extra}");
    tractive_io::load_str("bradley.toml", &text, Path::new("."), &Default::default()).unwrap()
}

#[test]
fn the_quasi_static_top_speed_is_the_machines_speed_limit() {
    let sc = bradley("", "ece15");
    let p = performance(&sc.vehicle, &sc.environment, 6.0, 50.0).unwrap();
    // Within the half-second step's overshoot of the cap (0.5 %).
    assert!(
        (p.top_speed_kmh - CAP_KMH).abs() < 0.005 * CAP_KMH,
        "{} against {CAP_KMH}",
        p.top_speed_kmh
    );
    assert_eq!(p.top_speed_limit, Limit::MotorSpeed);
    // The envelope itself is field-weakened: at 36 V the full 30 A field
    // (flux 0.93 V s/rad) would stop the machine near 370 rpm; with the cap
    // lifted the car goes on past the seed's 40 mph until the pack's power
    // runs out.
    let free = bradley("[vehicle.machine.dc]\nmax_speed_rpm = 6000.0\n", "ece15");
    let p = performance(&free.vehicle, &free.environment, 6.0, 50.0).unwrap();
    assert!(p.top_speed_kmh > 40.0 * 1.609344, "{}", p.top_speed_kmh);
    assert_eq!(p.top_speed_limit, Limit::BatteryDischarge);
}

#[test]
fn the_dynamic_mode_weakens_the_field_to_reach_the_same_top_speed() {
    // 0 to 70 km/h at 2 km/h per second, held: more than the car can do.
    let t: Vec<f64> = (0..=150).map(f64::from).collect();
    let v: Vec<f64> = t.iter().map(|&s| (2.0 * s).min(70.0) / 3.6).collect();
    let mut sc = bradley("[options]\nmode = \"dynamic\"\n", "ece15");
    sc.cycle = tractive_core::Cycle::new("flat out", t, v).unwrap();
    sc.options.record_timeseries = true;
    let r = sc.run().unwrap();
    let ts = r.timeseries.unwrap();
    let speed = ts.column("speed_kmh").unwrap();
    let field = ts.column("field_current_a").unwrap();
    let last = speed.len() - 1;
    assert!(
        (speed[last] - CAP_KMH).abs() < 0.01 * CAP_KMH,
        "{} against {CAP_KMH}",
        speed[last]
    );
    // The field is held far below its 30 A limit (about 3 A here).
    assert!(field[last] > 0.5 && field[last] < 6.0, "{}", field[last]);
}
