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
