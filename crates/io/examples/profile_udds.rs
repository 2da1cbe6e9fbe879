//! Runs the UDDS benchmark case in a loop, for profilers:
//! `cargo run --release -p tractive-io --example profile_udds -- 20000`
//! (another preset with `TRACTIVE_PROFILE_VEHICLE=seed002_pmsm_car`, and
//! without its thermal model with `TRACTIVE_PROFILE_NO_THERMAL=1`; another
//! bundled cycle with `TRACTIVE_PROFILE_CYCLE=hwfet`; with
//! `TRACTIVE_PROFILE_READ=1` every run's time series is also read back, row
//! by row, as a caller would; `summary` as the second argument records none;
//! a scenario file's vehicle, cycle and environment with
//! `TRACTIVE_PROFILE_SCENARIO=FILE`).
//! Prints the mean wall time per run on stderr.
fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(10_000);
    let (mut v, c, env) = match std::env::var_os("TRACTIVE_PROFILE_SCENARIO") {
        Some(path) => {
            let s = tractive_io::load_file(path.as_ref(), &Default::default())
                .unwrap_or_else(|e| panic!("{e}"));
            (s.vehicle, s.cycle, s.environment)
        }
        None => {
            let vehicle = std::env::var("TRACTIVE_PROFILE_VEHICLE")
                .unwrap_or_else(|_| "tesla_model3_rwd".into());
            let cycle = std::env::var("TRACTIVE_PROFILE_CYCLE").unwrap_or_else(|_| "udds".into());
            (
                tractive_io::preset(&vehicle).unwrap(),
                tractive_io::cycles::bundled(&cycle).unwrap(),
                Default::default(),
            )
        }
    };
    if std::env::var_os("TRACTIVE_PROFILE_NO_THERMAL").is_some() {
        v.thermal = None;
    }
    let read = std::env::var_os("TRACTIVE_PROFILE_READ").is_some();
    let opts = tractive_core::SimOptions {
        record_timeseries: std::env::args().nth(2).as_deref() != Some("summary"),
        ..Default::default()
    };
    let mut check = 0.0;
    let t0 = std::time::Instant::now();
    for _ in 0..n {
        let r = tractive_core::simulate(&v, &env, &c, &opts).unwrap();
        check += r.summary.final_soc;
        if let (true, Some(ts)) = (read, &r.timeseries) {
            check += ts.rows().map(|row| row.iter().sum::<f64>()).sum::<f64>() * 1e-30;
        }
    }
    let per_run = t0.elapsed().as_secs_f64() / n.max(1) as f64;
    println!("{check}");
    eprintln!("{:.3} us per run", per_run * 1e6);
}
