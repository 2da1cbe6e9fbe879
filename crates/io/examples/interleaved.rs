//! Interleaved timing of UDDS runs for a shared, noisy machine: variants take
//! turns (A B C A B C ...), and the minimum and median of each are printed.
//! `cargo run --release -p tractive-io --example interleaved -- 2000`
use std::time::Instant;

use tractive_core::components::battery::BatteryParams;
use tractive_core::{simulate, SimOptions, VehicleParams};

fn main() {
    let rounds: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1000);
    let leaf = tractive_io::preset("nissan_leaf_2013").unwrap();
    let pack = tractive_io::battery_profile::battery_preset("nissan_leaf_2011_24kwh").unwrap();
    let thevenin = VehicleParams {
        battery: BatteryParams {
            thermal: None,
            ..pack
        },
        ..leaf.clone()
    };
    let variants: Vec<(&str, VehicleParams)> = vec![
        (
            "tesla_model3_rwd",
            tractive_io::preset("tesla_model3_rwd").unwrap(),
        ),
        ("leaf_rint", leaf),
        ("leaf_thevenin_2rc", thevenin),
    ];
    let c = tractive_io::cycles::bundled("udds").unwrap();
    let env = Default::default();
    let opts = SimOptions::default();
    let mut times: Vec<Vec<f64>> = vec![Vec::with_capacity(rounds); variants.len()];
    for _ in 0..rounds {
        for (k, (_, v)) in variants.iter().enumerate() {
            let t0 = Instant::now();
            let r = simulate(std::hint::black_box(v), &env, &c, &opts).unwrap();
            std::hint::black_box(&r);
            times[k].push(t0.elapsed().as_secs_f64() * 1e6);
        }
    }
    for ((name, _), t) in variants.iter().zip(&mut times) {
        t.sort_by(f64::total_cmp);
        println!(
            "{name:20} min {:7.2} us  median {:7.2} us",
            t[0],
            t[t.len() / 2]
        );
    }
}
