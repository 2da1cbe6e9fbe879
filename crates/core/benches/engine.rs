//! The quasi-static engine on core's reference car over the synthetic
//! urban trace (no file, no preset): `cargo bench -p tractive-core --bench engine`.
//!
//! `urban_trace_stats` is a same-run baseline (one pass of arithmetic over
//! the same trace): on a shared, noisy machine report the run's median and
//! its ratio to this baseline.

use tractive_core::reference::{reference_car, urban_trace};
use tractive_core::{simulate, SimOptions};

fn main() {
    divan::main();
}

#[divan::bench(args = [true, false])]
fn reference_car_urban(bencher: divan::Bencher, timeseries: bool) {
    let v = reference_car();
    let c = urban_trace(25);
    let env = Default::default();
    let opts = SimOptions {
        record_timeseries: timeseries,
        ..Default::default()
    };
    bencher.bench(|| simulate(divan::black_box(&v), &env, &c, &opts).unwrap());
}

#[divan::bench]
fn urban_trace_stats(bencher: divan::Bencher) {
    let c = urban_trace(25);
    bencher.bench(|| divan::black_box(&c).stats());
}
