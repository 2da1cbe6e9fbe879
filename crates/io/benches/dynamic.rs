//! The dynamic mode's real-time factor on a full UDDS (1369 s of driving):
//! the Bradley car's DC machine at a 1 ms inner step and the e-Crafter's
//! PMSM at 0.1 ms (the target: at least 1000 x faster than real time for
//! the PMSM, see docs/performance.md). `cargo bench -p tractive-io --bench dynamic`
//!
//! Real-time factor = 1369 s / the run's median. Each dynamic run is
//! beside the quasi-static run of the same vehicle, a same-run baseline:
//! on a shared, noisy machine report medians and the ratio between them.

use tractive_core::engine::options::Mode;
use tractive_core::{simulate, SimOptions};
use tractive_io::{cycles, preset};

fn main() {
    divan::main();
}

fn run(bencher: divan::Bencher, vehicle: &str, mode: Mode) {
    let v = preset(vehicle).unwrap();
    let c = cycles::bundled("udds").unwrap();
    let env = Default::default();
    let opts = SimOptions {
        mode,
        ..Default::default()
    };
    bencher.bench(|| simulate(divan::black_box(&v), &env, &c, &opts).unwrap());
}

#[divan::bench(args = ["bradley_muev", "vw_ecrafter_leaf"], sample_count = 7, sample_size = 1)]
fn udds_dynamic(bencher: divan::Bencher, vehicle: &str) {
    run(bencher, vehicle, Mode::Dynamic);
}

#[divan::bench(args = ["bradley_muev", "vw_ecrafter_leaf"])]
fn udds_quasi_static(bencher: divan::Bencher, vehicle: &str) {
    run(bencher, vehicle, Mode::QuasiStatic);
}
