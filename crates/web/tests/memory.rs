//! The server's memory under runs that record long time series, in a test
//! binary of its own: the resident memory it measures is the process's,
//! which no other test shares.

mod common;

use std::path::Path;

use common::*;
use tractive_web::Limits;

#[test]
fn large_record_runs_stay_within_the_memory_budget() {
    // Runs of a 60 000-sample inline cycle: about 37 MB of results each by
    // the server's estimate (rows x (stored values x 8 + columns x 13
    // bytes)), about 15 MB kept as CSV and the plotting series: more than
    // a 24 MiB budget for running and kept results, so they run one at a
    // time and each result kept drops the one before.
    let budget = 24 << 20;
    let addr = start(Limits {
        max_kept_bytes: budget,
        ..Default::default()
    });
    let rows: String = (0..60_000)
        .map(|t| format!("{t},{}\\n", if (t / 60) % 2 == 0 { 30 } else { 0 }))
        .collect();
    let scenario = format!(
        "vehicle = \"bench_light_ev\"\n[cycle]\nname = \"long\"\ncsv = \"time_s,speed_kmh\\n{rows}\"\n"
    );
    let direct = tractive_io::load_str("<request>", &scenario, Path::new("."), &Default::default())
        .unwrap()
        .run()
        .unwrap();
    let want = tractive_io::output::summary_json(&direct.summary);
    let rss_before = rss_kib();
    let ids: Vec<u64> = (0..12)
        .map(|_| {
            let (s, body) = http(addr, "POST", "/api/runs", &scenario);
            assert_eq!(s, 202, "{body}");
            json(&body)["id"].as_u64().unwrap()
        })
        .collect();
    // One client's jobs run in order: the last is the last to finish.
    assert_eq!(json(&wait_raw(addr, ids[11]))["state"], "done");
    assert_eq!(
        http(addr, "GET", &format!("/api/runs/{}", ids[0]), "").0,
        404,
        "dropped"
    );
    let (s, summary) = http(
        addr,
        "GET",
        &format!("/api/runs/{}/summary.json", ids[11]),
        "",
    );
    assert_eq!((s, summary), (200, want));
    let status = json(&http(addr, "GET", "/api/status", "").1);
    assert!(
        status["kept_bytes"].as_u64().unwrap() <= budget as u64,
        "{status}"
    );
    let growth_mib = rss_kib().saturating_sub(rss_before) as f64 / 1024.0;
    eprintln!("12 runs of 60 000 rows: resident memory grew {growth_mib:.0} MiB; {status}");
    // The results of all twelve hold about 180 MB; the budget keeps one.
    // Measured alone in this process: 86 to 106 MiB of growth bounded, 276
    // MiB with the budget lifted (the allocator keeps freed pages, hence
    // the margin).
    assert!(status["kept"].as_u64().unwrap() <= 2, "{status}");
    assert!(
        growth_mib < 160.0,
        "resident memory grew {growth_mib:.0} MiB"
    );
}
