//! The API over loopback: lists, validation errors with their field, runs
//! whose results equal the engine's, bounded bodies and queues,
//! cancellation, and a load test (200 runs from 20 clients).

mod common;

use std::path::Path;
use std::time::{Duration, Instant};

use common::*;
use tractive_web::Limits;

#[test]
fn lists_validation_and_a_run_equal_to_the_engines() {
    let addr = start(Limits::default());
    let (s, body) = http(addr, "GET", "/api/vehicles", "");
    assert_eq!(s, 200);
    assert!(json(&body)
        .as_array()
        .unwrap()
        .iter()
        .any(|v| v["name"] == "bradley_muev"));
    let (s, body) = http(addr, "GET", "/api/cycles", "");
    assert_eq!(s, 200);
    let udds = json(&body)
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "udds")
        .cloned()
        .unwrap();
    assert!(
        (udds["stats"]["duration_s"].as_f64().unwrap() - 1369.0).abs() < 1.0,
        "{udds}"
    );

    // A bad value: 400 with the field, line and the CLI's message.
    let (s, body) = http(
        addr,
        "POST",
        "/api/validate",
        "cycle = \"ece15\"\n[vehicle]\npreset = \"bench_light_ev\"\nmass_kg = -5\n",
    );
    assert_eq!(s, 400);
    let e = json(&body);
    assert_eq!(e["error"]["field"], "vehicle.mass_kg");
    assert_eq!(e["error"]["line"], 4);
    assert!(e["error"]["message"]
        .as_str()
        .unwrap()
        .contains("allowed 1 to 100000"));
    let (s, body) = http(addr, "POST", "/api/validate", BENCH);
    assert_eq!((s, json(&body)["cycle"].as_str()), (200, Some("ece15")));

    // A run: its summary is the engine's, byte for byte; its time series a CSV.
    let done = run(addr, BENCH);
    assert_eq!(done["state"], "done", "{done}");
    let id = done["id"].as_u64().unwrap();
    let (s, summary) = http(addr, "GET", &format!("/api/runs/{id}/summary.json"), "");
    assert_eq!(s, 200);
    let direct = tractive_io::load_str("<request>", BENCH, Path::new("."), &Default::default())
        .unwrap()
        .run()
        .unwrap();
    assert_eq!(summary, tractive_io::output::summary_json(&direct.summary));
    let (s, csv) = http(addr, "GET", &format!("/api/runs/{id}/timeseries.csv"), "");
    assert_eq!(s, 200);
    assert!(
        csv.starts_with("time_s,target_speed_kmh,speed_kmh"),
        "{}",
        &csv[..80]
    );

    // A run whose engine refuses it fails with the reason; the server goes on.
    let failed = run(
        addr,
        "cycle = \"ece15\"\nvehicle = \"tesla_model3_rwd\"\n[options]\nmode = \"dynamic\"\n",
    );
    assert_eq!(failed["state"], "failed");
    assert!(failed["error"]["message"]
        .as_str()
        .unwrap()
        .contains("vehicle.machine"));
    assert_eq!(http(addr, "GET", "/api/vehicles", "").0, 200);
}

#[test]
fn bodies_and_queues_are_bounded_and_runs_can_be_cancelled() {
    let addr = start(Limits {
        max_body_bytes: 4096,
        max_concurrent: 1,
        max_pending: 2,
        max_duration_s: 1500.0,
        ..Default::default()
    });
    let (s, _) = http(addr, "POST", "/api/validate", &"#".repeat(10_000));
    assert_eq!(s, 413);
    let (s, body) = http(addr, "GET", "/api/runs/999", "");
    assert_eq!(s, 404, "{body}");
    let (s, body) = http(addr, "GET", "/api/runs/abc/events", "");
    assert!(
        s == 400
            && json(&body)["error"]["message"]
                .as_str()
                .unwrap()
                .contains("`abc`"),
        "{body}"
    );
    let (s, body) = http(addr, "GET", "/nowhere", "");
    assert!(s == 404 && json(&body)["error"]["message"].is_string());
    let (s, body) = http(
        addr,
        "POST",
        "/api/runs",
        "cycle = \"udds\"\ncycle = \"x\"\n",
    );
    assert_eq!(s, 400, "{body}");
    // Too long for this server (the FTP-75's 1874 s against 1500): the
    // message says how long it runs.
    let (s, body) = http(
        addr,
        "POST",
        "/api/runs",
        "vehicle = \"bench_light_ev\"\ncycle = \"ftp75\"\n",
    );
    assert!(s == 400 && body.contains("up to 1500 s"), "{s} {body}");

    // One runs at a time: a slow dynamic run (13.7 M inner steps: about a
    // second in a release build, several in a debug one; an ECE-15 was
    // short enough to finish before the third request in CI), a second
    // queued behind it, a third refused (two pending at most); the queued
    // one cancelled.
    let slow = "vehicle = \"vw_ecrafter_leaf\"\ncycle = \"udds\"\n[options]\nmode = \"dynamic\"\n";
    let (s, body) = http(addr, "POST", "/api/runs", slow);
    assert_eq!(s, 202, "{body}");
    let first = json(&body)["id"].as_u64().unwrap();
    // Only once the slow run holds the one slot is the next one sure to
    // queue behind it (the server's tasks may take the slot in either order).
    let state = json(&wait_while(addr, first, &["queued"]))["state"].clone();
    assert_eq!(state, "running");
    let (s, body) = http(addr, "POST", "/api/runs", BENCH);
    assert_eq!(s, 202, "{body}");
    let second = json(&body)["id"].as_u64().unwrap();
    let (s, body) = http(addr, "POST", "/api/runs", BENCH);
    assert_eq!(s, 503, "{body}");
    let (s, body) = http(addr, "DELETE", &format!("/api/runs/{second}"), "");
    assert_eq!((s, json(&body)["state"].as_str()), (200, Some("cancelled")));
    assert_eq!(wait(addr, first)["state"], "done");
    assert_eq!(wait(addr, second)["state"], "cancelled");
    let (s, _) = http(addr, "GET", &format!("/api/runs/{second}/summary.json"), "");
    assert_eq!(s, 409);
}

#[test]
fn two_hundred_runs_from_twenty_clients_all_come_back_right() {
    // UDDS runs: about 0.65 MB of results each, 130 MB for all 200 if none
    // were dropped. The budget keeps about 26, more than the 20 clients
    // polling, so each finds its result before it is dropped.
    let budget = 16 << 20;
    let addr = start(Limits {
        max_kept_bytes: budget,
        ..Default::default()
    });
    let rss_before = rss_kib();
    // A watcher asks for the vehicle list every 20 ms throughout: every
    // answer must come (their latency is reported, not asserted).
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let watcher = {
        let stop = stop.clone();
        std::thread::spawn(move || {
            let mut latencies = Vec::new();
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                let t = Instant::now();
                assert_eq!(http(addr, "GET", "/api/vehicles", "").0, 200);
                latencies.push(t.elapsed());
                std::thread::sleep(Duration::from_millis(20));
            }
            latencies.sort();
            latencies
        })
    };
    // Each client runs the bench car with its own payload; every answer must
    // be the engine's for that payload.
    let expected = |payload: u32| {
        let text =
            format!("{BENCH}[vehicle]\npreset = \"bench_light_ev\"\npayload_kg = {payload}\n")
                .replace("vehicle = \"bench_light_ev\"\n", "")
                .replace("ece15", "udds");
        let r = tractive_io::load_str("<request>", &text, Path::new("."), &Default::default())
            .unwrap()
            .run()
            .unwrap();
        (text, r.summary.battery_net_energy_kwh)
    };
    let t0 = Instant::now();
    let clients: Vec<_> = (0..20u32)
        .map(|c| {
            std::thread::spawn(move || {
                for k in 0..10u32 {
                    let (text, want) = expected(c * 10 + k);
                    let (status, body) = http(addr, "POST", "/api/runs", &text);
                    assert_eq!(status, 202, "{body}");
                    let done = wait_raw(addr, json(&body)["id"].as_u64().unwrap());
                    assert_eq!(json(&done)["state"], "done", "{done}");
                    let got = summary_number(&done, "battery_net_energy_kwh");
                    assert_eq!(got, want, "client {c} run {k}");
                }
            })
        })
        .collect();
    for c in clients {
        c.join().unwrap();
    }
    let elapsed = t0.elapsed();
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let latencies = watcher.join().unwrap();
    // The kept results stay within their byte budget and count; the
    // process's resident memory is reported (the test process holds the
    // server and the clients).
    let status = json(&http(addr, "GET", "/api/status", "").1);
    let rss_after = rss_kib();
    let growth_mib = rss_after.saturating_sub(rss_before) as f64 / 1024.0;
    eprintln!(
        "200 runs from 20 clients in {:.2} s; list requests meanwhile: {} answered, median {:.1} ms, max {:.1} ms; kept {} runs, {} bytes; resident memory {rss_before} -> {rss_after} KiB",
        elapsed.as_secs_f64(),
        latencies.len(),
        latencies[latencies.len() / 2].as_secs_f64() * 1e3,
        latencies.last().unwrap().as_secs_f64() * 1e3,
        status["kept"],
        status["kept_bytes"],
    );
    assert!(
        status["kept_bytes"].as_u64().unwrap() <= budget as u64,
        "{status}"
    );
    assert!(status["kept"].as_u64().unwrap() < 200, "{status}");
    // Bounded: well below the 130 MB the results would hold unbounded (the
    // allocator may keep freed pages, hence the margin over the budget).
    assert!(
        growth_mib < 64.0,
        "resident memory grew {growth_mib:.0} MiB"
    );
    // The server kept answering throughout and keeps at most max_kept results.
    assert!(elapsed < Duration::from_secs(120));
    assert_eq!(
        http(addr, "GET", "/api/runs/1", "").0,
        404,
        "the oldest results were dropped"
    );
    assert_eq!(http(addr, "GET", "/api/runs/200", "").0, 200);
}

#[test]
fn a_dynamic_run_streams_its_series_and_ends_with_its_summary() {
    let addr = start(Limits::default());
    let dynamic =
        "vehicle = \"bench_light_ev\"\ncycle = \"ece15\"\n[options]\nmode = \"dynamic\"\n";
    let (s, body) = http(addr, "POST", "/api/runs", dynamic);
    assert_eq!(s, 202, "{body}");
    let id = json(&body)["id"].as_u64().unwrap();
    let all = events(addr, id);
    let names: Vec<&str> = all.iter().map(|(e, _)| e.as_str()).collect();
    assert_eq!(names.last(), Some(&"done"), "{names:?}");
    let series: Vec<serde_json::Value> = all
        .iter()
        .filter(|(e, _)| e == "series")
        .map(|(_, d)| json(d))
        .collect();
    assert!(series.len() > 1, "{names:?}");
    // Progress only grows; the rows arrive in time order, each once.
    let mut last_fraction = 0.0;
    let mut times = Vec::new();
    for m in &series {
        let f = m["fraction"].as_f64().unwrap();
        assert!(f >= last_fraction);
        last_fraction = f;
        for row in m["rows"].as_array().unwrap() {
            times.push(row[0].as_f64().unwrap());
        }
    }
    assert!(times.windows(2).all(|w| w[0] < w[1]));
    assert_eq!((times[0], *times.last().unwrap()), (0.0, 195.0));
    // The final state carries the summary; the cumulative energies of the
    // last row are the summary's.
    let done = &all.last().unwrap().1;
    let direct = tractive_io::load_str("<request>", dynamic, Path::new("."), &Default::default())
        .unwrap()
        .run()
        .unwrap();
    let summary = tractive_io::output::summary_json(&direct.summary);
    assert!(
        done.contains(&summary),
        "the streamed summary is the engine's"
    );
    let last = series.last().unwrap()["rows"]
        .as_array()
        .unwrap()
        .last()
        .unwrap()
        .clone();
    let columns = tractive_web::LIVE_COLUMNS;
    let at = |name: &str| {
        last[columns.iter().position(|c| *c == name).unwrap()]
            .as_f64()
            .unwrap()
    };
    assert!((at("energy_drawn_wh") - 1e3 * direct.summary.battery_energy_out_kwh).abs() < 1e-9);
    assert!((at("energy_recovered_wh") - 1e3 * direct.summary.battery_energy_in_kwh).abs() < 1e-9);
    // A finished run's stream replays it.
    assert_eq!(events(addr, id).last().unwrap().0, "done");
}

#[test]
fn a_cancelled_run_stops_where_it_is() {
    let addr = start(Limits::default());
    let slow = "vehicle = \"vw_ecrafter_leaf\"\ncycle = \"udds\"\n[options]\nmode = \"dynamic\"\n";
    let (_, body) = http(addr, "POST", "/api/runs", slow);
    let id = json(&body)["id"].as_u64().unwrap();
    // Wait until it runs, then cancel it: the worker stops at its next cycle
    // step, long before the run would have ended.
    while json(&http(addr, "GET", &format!("/api/runs/{id}"), "").1)["state"] == "queued" {
        std::thread::sleep(Duration::from_millis(5));
    }
    let (s, _) = http(addr, "DELETE", &format!("/api/runs/{id}"), "");
    assert_eq!(s, 200);
    let t0 = Instant::now();
    loop {
        let status = json(&http(addr, "GET", "/api/status", "").1);
        if status["pending"] == 0 {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "the cancelled run went on"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    assert_eq!(events(addr, id).last().unwrap().0, "cancelled");
}

#[test]
fn json_scenarios_round_trip_and_cases_and_dyno_equal_the_engines() {
    let addr = start(Limits::default());
    // TOML to the page's JSON and back: the same run, byte for byte.
    let (s, body) = http(addr, "POST", "/api/scenario", BENCH);
    assert_eq!(s, 200, "{body}");
    let page = json(&body);
    assert_eq!(page["vehicle"]["mass_kg"], 200.0);
    assert_eq!(page["cycle"], "ece15");
    let a = run(addr, BENCH);
    let b = run(addr, &body);
    assert_eq!(a["summary"], b["summary"]);
    let (s, toml) = http(addr, "POST", "/api/scenario.toml", &body);
    assert_eq!(s, 200, "{toml}");
    assert!(toml.contains("mass_kg = 200.0"), "{toml}");
    // A JSON scenario's bad value names its field.
    let mut bad = page.clone();
    bad["vehicle"]["mass_kg"] = serde_json::json!("heavy");
    let (s, e) = http(addr, "POST", "/api/validate", &bad.to_string());
    assert_eq!(s, 400);
    assert_eq!(json(&e)["error"]["field"], "vehicle.mass_kg", "{e}");
    let (s, e) = http(addr, "POST", "/api/validate", "{\"cycle\": ");
    assert!(s == 400 && e.contains("not valid JSON"), "{e}");

    // The bundled case study (an empty body) as the library runs it.
    let (s, body) = http(addr, "POST", "/api/cases", "");
    assert_eq!(s, 200, "{body}");
    let rows = json(&body)["rows"].as_array().unwrap().clone();
    let study = tractive_studies::cases::load_str(
        "<example bench>",
        tractive_studies::cases::BENCH_EXAMPLE,
        Path::new("."),
    )
    .unwrap();
    let direct = tractive_studies::cases::run(&study).unwrap();
    assert_eq!(rows.len(), direct.len());
    for (got, want) in rows.iter().zip(&direct) {
        assert_eq!(got["case"], want.case.as_str());
        // serde_json's default float parsing may miss the last place.
        let got = got["net_energy_j"].as_f64().unwrap();
        assert!((got - want.net_energy_j).abs() <= 1e-15 * want.net_energy_j.abs());
    }
    let (s, e) = http(addr, "POST", "/api/cases", "[base]\ncycle = \"ece15\"\n");
    assert_eq!(s, 400, "{e}");
    // Seed 002's four roads by name, each run overlaid in at most 600 points.
    let (s, body) = http(addr, "POST", "/api/cases?example=roads", "");
    assert_eq!(s, 200, "{body}");
    let v = json(&body);
    let overlays = v["overlays"].as_array().unwrap();
    assert_eq!(overlays.len(), 4);
    for o in overlays {
        let n = o["time_s"].as_array().unwrap().len();
        assert!(n <= 600 && n > 100, "{n}");
        assert_eq!(o["signals"]["soc_pct"].as_array().unwrap().len(), n);
    }
    assert_eq!(v["rows"][3]["published"]["soc_drop_pct"], 7.1);
    // The signals as the page lists them: the figures' own.
    let signals = v["signals"].as_array().unwrap();
    assert_eq!(signals.len(), tractive_studies::cases::SIGNALS.len());
    assert_eq!(signals[0]["label"], "speed (km/h)");
    let (s, e) = http(addr, "POST", "/api/cases?example=nope", "");
    assert!(s == 400 && e.contains("roads"), "{e}");
    let (s, e) = http(addr, "POST", "/api/cases?sample=roads", "");
    assert!(s == 400 && e.contains("example=NAME"), "{e}");

    // The dynamometer's CSV as `tractive dyno` writes it.
    let (s, csv) = http(
        addr,
        "POST",
        "/api/dyno?bench_inertia_kgm2=0.05&format=csv",
        BENCH,
    );
    assert_eq!(s, 200, "{csv}");
    let sc =
        tractive_io::load_str("<request>", BENCH, Path::new("."), &Default::default()).unwrap();
    assert_eq!(
        csv,
        tractive_studies::dyno::csv(&tractive_studies::dyno::profile(&sc, 0.05).unwrap())
    );
    let (s, e) = http(addr, "POST", "/api/dyno?bench_inertia_kgm2=-1", BENCH);
    assert!(s == 400 && e.contains("bench inertia"), "{e}");
    let (s, _) = http(addr, "POST", "/api/dyno?format=xml", BENCH);
    assert_eq!(s, 400);

    // The page and its assets are served from the binary.
    let (s, html) = http(addr, "GET", "/", "");
    assert!(s == 200 && html.contains("/assets/app.js"));
    for asset in ["app.js", "app.css", "uPlot.iife.min.js", "uPlot.min.css"] {
        assert_eq!(
            http(addr, "GET", &format!("/assets/{asset}"), "").0,
            200,
            "{asset}"
        );
    }
    assert_eq!(http(addr, "GET", "/assets/../Cargo.toml", "").0, 404);
    assert_eq!(http(addr, "GET", "/api/vehicles/nope", "").0, 404);
    let (s, b) = http(addr, "GET", "/api/batteries/gel_12v60ah_6s", "");
    assert!(s == 200 && json(&b)["cells_in_series"] == 36, "{b}");
}
