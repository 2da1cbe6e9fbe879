//! One UDDS run of a production-BEV preset with the full time series recorded.
//! `cargo bench -p tractive-io --bench udds`
//!
//! `udds_cycle_stats` is a same-run baseline (one pass of arithmetic over the
//! same trace): on a shared, noisy machine report the run's median and its
//! ratio to this baseline.

use tractive_core::{simulate, SimOptions};
use tractive_io::{cycles, preset};

fn main() {
    divan::main();
}

#[divan::bench(args = ["tesla_model3_rwd", "nissan_leaf_2013", "bradley_muev"])]
fn udds_full_timeseries(bencher: divan::Bencher, vehicle: &str) {
    let v = preset(vehicle).unwrap();
    let c = cycles::bundled("udds").unwrap();
    let env = Default::default();
    let opts = SimOptions::default();
    bencher.bench(|| simulate(divan::black_box(&v), &env, &c, &opts).unwrap());
}

#[divan::bench]
fn udds_summary_only(bencher: divan::Bencher) {
    let v = preset("tesla_model3_rwd").unwrap();
    let c = cycles::bundled("udds").unwrap();
    let env = Default::default();
    let opts = SimOptions {
        record_timeseries: false,
        ..Default::default()
    };
    bencher.bench(|| simulate(divan::black_box(&v), &env, &c, &opts).unwrap());
}

#[divan::bench]
fn udds_cycle_stats(bencher: divan::Bencher) {
    let c = cycles::bundled("udds").unwrap();
    bencher.bench(|| divan::black_box(&c).stats());
}

/// The same vehicle (Nissan Leaf 2013) with each battery model: the budget
/// is 2-RC <= 1.5 x Rint.
#[divan::bench(args = ["rint", "thevenin_2rc", "thevenin_2rc_thermal", "shepherd"])]
fn udds_battery_model(bencher: divan::Bencher, model: &str) {
    let mut v = preset("nissan_leaf_2013").unwrap();
    let leaf_pack = tractive_io::battery_profile::battery_preset("nissan_leaf_2011_24kwh").unwrap();
    match model {
        "rint" => {}
        "thevenin_2rc" => {
            v.battery = tractive_core::components::battery::BatteryParams {
                thermal: None,
                ..leaf_pack
            }
        }
        "thevenin_2rc_thermal" => v.battery = leaf_pack,
        _ => {
            let cell = tractive_core::components::battery::ShepherdCell::from_preset(
                tractive_core::components::battery::ShepherdPreset::LiIonNmc,
            );
            v.battery.cell = tractive_core::components::battery::CellModel::Shepherd(cell);
        }
    }
    v.validate().unwrap();
    let c = cycles::bundled("udds").unwrap();
    let env = Default::default();
    let opts = SimOptions::default();
    bencher.bench(|| simulate(divan::black_box(&v), &env, &c, &opts).unwrap());
}

/// The seed-002 car with and without its motor / inverter / coolant thermal
/// model (its cost is reported in docs/performance.md).
#[divan::bench(args = ["without", "with"])]
fn udds_thermal(bencher: divan::Bencher, thermal: &str) {
    let mut v = preset("seed002_pmsm_car").unwrap();
    if thermal == "without" {
        v.thermal = None;
    }
    let c = cycles::bundled("udds").unwrap();
    let env = Default::default();
    let opts = SimOptions::default();
    bencher.bench(|| simulate(divan::black_box(&v), &env, &c, &opts).unwrap());
}
