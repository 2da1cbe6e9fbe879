//! The API over loopback: lists, validation errors with their field, runs
//! whose results equal the engine's, bounded bodies and queues,
//! cancellation, and a load test (200 runs from 20 clients).

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::Path;
use std::time::{Duration, Instant};

use tractive_web::Limits;

fn start(limits: Limits) -> SocketAddr {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .enable_all()
            .build()
            .unwrap();
        rt.block_on(tractive_web::serve(0, limits, move |a| tx.send(a).unwrap()))
            .unwrap();
    });
    rx.recv_timeout(Duration::from_secs(10)).unwrap()
}

/// One HTTP/1.1 request: (status, body).
fn http(addr: SocketAddr, method: &str, path: &str, body: &str) -> (u16, String) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: localhost\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let mut raw = String::new();
    s.read_to_string(&mut raw).unwrap();
    let status: u16 = raw[9..12].parse().unwrap();
    let body = raw
        .split_once("\r\n\r\n")
        .map_or("", |(_, b)| b)
        .to_string();
    (status, body)
}

fn json(body: &str) -> serde_json::Value {
    serde_json::from_str(body).unwrap_or_else(|e| panic!("{e}: {body}"))
}

/// The number `key` of a run's summary, read from the text as written
/// (serde_json's default float parsing may differ in the last place).
fn summary_number(body: &str, key: &str) -> f64 {
    let at = body.find(&format!("\"{key}\":")).unwrap() + key.len() + 3;
    let end = body[at..].find([',', '}']).unwrap() + at;
    body[at..end].trim().parse().unwrap()
}

/// Post a run and wait for it to finish; its final state.
fn run(addr: SocketAddr, scenario: &str) -> serde_json::Value {
    let (status, body) = http(addr, "POST", "/api/runs", scenario);
    assert_eq!(status, 202, "{body}");
    let id = json(&body)["id"].as_u64().unwrap();
    wait(addr, id)
}

fn wait(addr: SocketAddr, id: u64) -> serde_json::Value {
    let t0 = Instant::now();
    loop {
        let (status, body) = http(addr, "GET", &format!("/api/runs/{id}"), "");
        assert_eq!(status, 200, "{body}");
        let v = json(&body);
        if !matches!(v["state"].as_str(), Some("queued" | "running")) {
            return v;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "run {id} never finished"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

const BENCH: &str = "cycle = \"ece15\"\nvehicle = \"bench_light_ev\"\n";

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
    let addr = start(Limits {
        max_kept: 64,
        ..Default::default()
    });
    // Each client runs the bench car with its own payload; every answer must
    // be the engine's for that payload.
    let expected = |payload: u32| {
        let text =
            format!("{BENCH}[vehicle]\npreset = \"bench_light_ev\"\npayload_kg = {payload}\n")
                .replace("vehicle = \"bench_light_ev\"\n", "");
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
                    let done = run(addr, &text);
                    assert_eq!(done["state"], "done", "{done}");
                    let id = done["id"].as_u64().unwrap();
                    let (_, summary) =
                        http(addr, "GET", &format!("/api/runs/{id}/summary.json"), "");
                    let got = summary_number(&summary, "battery_net_energy_kwh");
                    assert_eq!(got, want, "client {c} run {k}");
                }
            })
        })
        .collect();
    for c in clients {
        c.join().unwrap();
    }
    // The server kept answering throughout and keeps at most max_kept results.
    assert!(t0.elapsed() < Duration::from_secs(120));
    assert_eq!(
        http(addr, "GET", "/api/runs/1", "").0,
        404,
        "the oldest results were dropped"
    );
    assert_eq!(http(addr, "GET", "/api/runs/200", "").0, 200);
}
