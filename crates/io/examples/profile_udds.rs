//! Runs the UDDS benchmark case in a loop, for profilers:
//! `cargo run --release -p tractive-io --example profile_udds -- 20000`.
fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(10_000);
    let v = tractive_io::preset("tesla_model3_rwd").unwrap();
    let c = tractive_io::cycles::bundled("udds").unwrap();
    let env = Default::default();
    let opts = tractive_core::SimOptions {
        record_timeseries: std::env::args().nth(2).as_deref() != Some("summary"),
        ..Default::default()
    };
    let mut soc = 0.0;
    for _ in 0..n {
        soc += tractive_core::simulate(&v, &env, &c, &opts)
            .unwrap()
            .summary
            .final_soc;
    }
    println!("{soc}");
}
