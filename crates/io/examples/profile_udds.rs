//! Runs the UDDS benchmark case in a loop, for profilers:
//! `cargo run --release -p tractive-io --example profile_udds -- 20000`
//! (another preset with `TRACTIVE_PROFILE_VEHICLE=seed002_pmsm_car`, and
//! without its thermal model with `TRACTIVE_PROFILE_NO_THERMAL=1`).
fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(10_000);
    let vehicle =
        std::env::var("TRACTIVE_PROFILE_VEHICLE").unwrap_or_else(|_| "tesla_model3_rwd".into());
    let mut v = tractive_io::preset(&vehicle).unwrap();
    if std::env::var_os("TRACTIVE_PROFILE_NO_THERMAL").is_some() {
        v.thermal = None;
    }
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
