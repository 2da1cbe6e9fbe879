//! The page's live bench over the API: a session on the virtual bench in
//! lockstep and in real time, its event stream, Stop, its log and the
//! comparison with the offline run, one session at a time, every setting
//! checked, and a bench named on the command line driven over UDP.

mod common;

use std::net::UdpSocket;
use std::time::{Duration, Instant};

use common::*;
use tractive_bench::link::{serve_udp, Target};
use tractive_bench::virtual_bench::{VirtualBench, VirtualBenchParams};
use tractive_web::Limits;

/// A 20 s trip: up to 36 km/h and back to rest, sampled every second as a
/// standard cycle is (the offline run steps at the cycle's samples).
const TRIP: &str = concat!(
    "vehicle = \"bench_light_ev\"\n[cycle]\nname = \"trip\"\ncsv = \"time_s,speed_kmh\\n",
    "0,0\\n1,3.6\\n2,7.2\\n3,10.8\\n4,14.4\\n5,18\\n6,21.6\\n7,25.2\\n8,28.8\\n9,32.4\\n10,36\\n11,32.4\\n12,28.8\\n13,25.2\\n14,21.6\\n15,18\\n16,14.4\\n17,10.8\\n18,7.2\\n19,3.6\\n20,0\\n\"\n"
);

/// POST `body` to `path`: a 400 whose message says `says`.
fn refused(addr: std::net::SocketAddr, path: &str, body: &str, says: &str) {
    let (status, answer) = http(addr, "POST", path, body);
    assert_eq!(status, 400, "{path}: {answer}");
    assert!(answer.contains(says), "{path}: {answer}");
}

/// The session's state once it is not running.
fn finished(addr: std::net::SocketAddr, id: u64) -> serde_json::Value {
    let t0 = Instant::now();
    loop {
        let (status, body) = http(addr, "GET", "/api/bench", "");
        assert_eq!(status, 200, "{body}");
        let v = json(&body);
        let s = &v["session"];
        assert_eq!(s["id"], id, "{body}");
        if s["state"] != "running" {
            return s.clone();
        }
        assert!(t0.elapsed() < Duration::from_secs(120), "{body}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_lockstep_session_streams_its_log_and_agrees_with_the_offline_run() {
    let addr = start(Limits::default());
    let (status, body) = http(addr, "GET", "/api/bench", "");
    assert_eq!(status, 200);
    assert_eq!(json(&body)["targets"][0]["target"], "virtual");
    assert_eq!(json(&body)["targets"].as_array().unwrap().len(), 1);
    assert!(json(&body)["session"].is_null());

    let (status, body) = http(addr, "POST", "/api/bench?pace=lockstep&rate_hz=200", BENCH);
    assert_eq!(status, 202, "{body}");
    let started = json(&body);
    let id = started["id"].as_u64().unwrap();
    assert_eq!(started["about"]["duration_s"], 195.0);
    assert_eq!(started["about"]["bench"], "virtual bench");

    let events = events_at(addr, &format!("/api/bench/{id}/events"));
    let (last, ticks) = events.split_last().unwrap();
    assert_eq!(last.0, "done", "{}", last.1);
    assert!(ticks.iter().all(|(e, _)| e == "tick"));
    // The thinned log is every 20th row of 39 001 (at most 2000 sent),
    // the last of them the cycle's end.
    let rows: Vec<serde_json::Value> = ticks
        .iter()
        .flat_map(|(_, d)| json(d)["rows"].as_array().unwrap().clone())
        .collect();
    assert_eq!(rows.len(), 39_001_usize.div_ceil(20), "stride 20");
    assert_eq!(rows.last().unwrap()[0], 195.0);
    let tick = json(&ticks.last().unwrap().1);
    assert_eq!(tick["done"], 39_001);
    assert_eq!(tick["of"], 39_001);

    // Seed 004's figures beside the offline run: the 2 % bar.
    let done = json(&last.1);
    assert_eq!(done["summary"]["completed"], true);
    let comparison = done["comparison"].as_array().unwrap();
    assert_eq!(comparison.len(), 7);
    for c in &comparison[..4] {
        let d = c["difference_pct"].as_f64().unwrap();
        assert!(d.abs() < 2.0, "{c}");
    }
    // The offline figure is `tractive run`'s.
    let offline =
        tractive_io::load_str("<t>", BENCH, std::path::Path::new("."), &Default::default())
            .unwrap()
            .run()
            .unwrap()
            .summary;
    assert_eq!(
        comparison[0]["offline"].as_f64().unwrap(),
        offline.battery_energy_out_kwh * 3.6e6
    );

    let (status, csv) = http(addr, "GET", &format!("/api/bench/{id}/log.csv"), "");
    assert_eq!(status, 200);
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], tractive_bench::control::COLUMNS.join(","));
    assert_eq!(lines.len(), 39_001 + 1);
    let (status, summary) = http(addr, "GET", &format!("/api/bench/{id}/summary.json"), "");
    assert_eq!(status, 200);
    assert_eq!(json(&summary)["comparison"], done["comparison"]);
}

#[test]
fn one_session_at_a_time_and_stop_ramps_the_load_down() {
    let addr = start(Limits::default());
    let (status, body) = http(addr, "POST", "/api/bench?rate_hz=100", BENCH);
    assert_eq!(status, 202, "{body}");
    let id = json(&body)["id"].as_u64().unwrap();
    let (status, body) = http(addr, "POST", "/api/bench?pace=lockstep", BENCH);
    assert_eq!(status, 409, "{body}");
    assert!(
        body.contains(&format!("bench session {id} is running")),
        "{body}"
    );
    let (status, body) = http(addr, "GET", &format!("/api/bench/{id}/log.csv"), "");
    assert_eq!(status, 409, "{body}");
    std::thread::sleep(Duration::from_millis(300));
    let (status, body) = http(addr, "DELETE", &format!("/api/bench/{id}"), "");
    assert_eq!(status, 200, "{body}");
    let s = finished(addr, id);
    assert_eq!(s["state"], "done");
    let summary = &s["summary"];
    assert_eq!(summary["fault"]["kind"], "stopped", "{summary}");
    let events: Vec<&str> = summary["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e.as_str().unwrap())
        .collect();
    assert!(events[0].ends_with("stopped by the user"), "{events:?}");
    assert!(
        events[1].ends_with("load ramped to zero over 0.5 s"),
        "{events:?}"
    );
    assert!(events[2].ends_with("stop sent"), "{events:?}");
    // Real time reports its timing.
    assert!(summary["timing"]["period_p50_ms"].as_f64().unwrap() > 9.0);
    let (status, body) = http(addr, "DELETE", &format!("/api/bench/{id}"), "");
    assert_eq!(status, 409, "{body}");
    // The next session takes the next id; the old one is gone.
    let (status, body) = http(addr, "POST", "/api/bench?pace=lockstep", TRIP);
    assert_eq!(status, 202, "{body}");
    assert_eq!(json(&body)["id"], id + 1);
    let (status, body) = http(addr, "GET", &format!("/api/bench/{id}/summary.json"), "");
    assert_eq!(status, 404, "{body}");
}

#[test]
fn every_setting_is_checked_before_the_bench_moves() {
    let addr = start(Limits::default());
    for (query, message) in [
        (
            "target=hardware",
            "target: hardware needs the server started with --bench-target",
        ),
        ("target=lab", "target: `lab`; allowed: virtual, hardware"),
        (
            "rate_hz=5000",
            "rate_hz: 5000 is out of range; allowed 10 to 2000",
        ),
        ("rate_hz=fast", "rate_hz: `fast` is not a number (Hz)"),
        ("rate_hz=100&rate_hz=200", "`rate_hz` is given twice"),
        (
            "inertia=guess",
            "inertia: `guess`; allowed: reference, measured",
        ),
        ("pace=now", "pace: `now`; allowed: real_time, lockstep"),
        (
            "bench_inertia_kgm2=-1",
            "bench_inertia_kgm2: -1 is out of range",
        ),
        (
            "delay_ms=900",
            "delay_ms: 900 is out of range; allowed 0 to 500",
        ),
        (
            "speed_noise_rpm=NaN",
            "speed_noise_rpm: `NaN` is not a number (rpm)",
        ),
        ("seed=1.5", "seed: 1.5; allowed: a whole number"),
        ("file=/etc/passwd", "unknown query key `file`"),
    ] {
        refused(addr, &format!("/api/bench?{query}"), BENCH, message);
    }
    // The log the loop keeps is bounded by the server's budget for a run.
    refused(
        addr,
        "/api/bench?rate_hz=1000",
        "cycle = \"udds\"\nvehicle = \"bench_light_ev\"\n",
        "lower the rate or run `tractive bench run`",
    );
    // A scenario's own errors are the CLI's.
    refused(
        addr,
        "/api/bench",
        "cycle = \"nowhere\"\nvehicle = \"bench_light_ev\"\n",
        "nowhere",
    );
    for path in ["/api/bench/1/events", "/api/bench/x/log.csv"] {
        let (status, body) = http(addr, "GET", path, "");
        assert_eq!(status, 404, "{path}: {body}");
    }
    let (status, _) = http(addr, "GET", "/api/bench", "");
    assert_eq!(status, 200);
}

#[test]
fn a_bench_named_on_the_command_line_is_driven_over_udp_in_real_time() {
    let sc =
        tractive_io::load_str("<t>", TRIP, std::path::Path::new("."), &Default::default()).unwrap();
    let bench = VirtualBench::new(&sc, &VirtualBenchParams::default()).unwrap();
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    let bench_addr = socket.local_addr().unwrap();
    let served = std::thread::spawn(move || serve_udp(&socket, bench, Duration::from_secs(10)));
    let addr = start_with(tractive_web::Config {
        bench_target: Some(Target::Udp(bench_addr)),
        ..Default::default()
    });
    let (_, body) = http(addr, "GET", "/api/bench", "");
    let targets = &json(&body)["targets"];
    assert_eq!(targets[1]["target"], "hardware");
    assert!(targets[1]["label"]
        .as_str()
        .unwrap()
        .contains(&bench_addr.to_string()));
    // A real bench runs on its own clock.
    refused(
        addr,
        "/api/bench?target=hardware&pace=lockstep",
        TRIP,
        "pace: lockstep is for the virtual bench",
    );
    // A loaded machine may pause a thread past a real bench's 100 ms.
    let (status, body) = http(
        addr,
        "POST",
        "/api/bench?target=hardware&rate_hz=100&stale_ms=1000",
        TRIP,
    );
    assert_eq!(status, 202, "{body}");
    let id = json(&body)["id"].as_u64().unwrap();
    let s = finished(addr, id);
    assert_eq!(s["summary"]["completed"], true, "{s}");
    assert!(s["about"]["bench"].as_str().unwrap().starts_with("UDP "));
    for c in &s["comparison"].as_array().unwrap()[..2] {
        let d = c["difference_pct"].as_f64().unwrap();
        assert!(d.abs() < 2.0, "{c}");
    }
    let report = served.join().unwrap().unwrap();
    assert_eq!(report.ended, "stopped by the controller");
    assert_eq!(report.commands, 2001 + 1);
}
