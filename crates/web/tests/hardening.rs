//! The local server against hostile requests, over loopback: each test is
//! named after what it keeps closed (the hardening findings). A marker file
//! stands for the user's secrets: no answer may quote it.

mod common;

use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

use common::*;
use tractive_web::{Config, Limits};

/// A folder with a secret file and a data folder beside it.
fn secrets(tag: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let dir = std::env::temp_dir().join(format!("tractive-web-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let data = dir.join("data");
    std::fs::create_dir_all(&data).unwrap();
    std::fs::write(
        dir.join("secret.csv"),
        "time_s,speed_kmh\nSECRET-MARKER,0\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("secret.toml"),
        "name = \"SECRET-MARKER\"\nmass_kg = oops\n",
    )
    .unwrap();
    std::fs::write(
        data.join("trip.csv"),
        "time_s,speed_kmh\n0,0\n10,36\n20,0\n",
    )
    .unwrap();
    (dir, data)
}

fn refused_without_quoting(addr: SocketAddr, path: &str, body: &str) -> String {
    let (s, b) = http(addr, "POST", path, body);
    assert_eq!(s, 400, "{body} -> {b}");
    assert!(json(&b)["error"]["message"].is_string(), "{b}");
    assert!(!b.contains("SECRET-MARKER") && !b.contains("root:"), "{b}");
    b
}

#[test]
fn no_file_can_be_read_through_the_api() {
    let (dir, _) = secrets("files");
    let addr = start(Limits::default());
    let secret_csv = dir.join("secret.csv").display().to_string();
    let secret_toml = dir.join("secret.toml").display().to_string();
    for cycle in [
        secret_csv.as_str(),
        "/etc/passwd",
        "/proc/self/environ",
        "/etc/shadow",
    ] {
        let b = refused_without_quoting(
            addr,
            "/api/validate",
            &format!("cycle = \"{cycle}\"\nvehicle = \"bench_light_ev\"\n"),
        );
        assert!(b.contains("reads no files"), "{b}");
    }
    let b = refused_without_quoting(
        addr,
        "/api/runs",
        &format!("cycle = \"ece15\"\nvehicle = \"{secret_toml}\"\n"),
    );
    assert!(b.contains("reads no files"), "{b}");
    refused_without_quoting(
        addr,
        "/api/validate",
        &format!(
            "vehicle = \"bench_light_ev\"\n[options]\nmode = \"dynamic\"\npedals = \"{secret_csv}\"\n"
        ),
    );
    refused_without_quoting(
        addr,
        "/api/cases",
        &format!("[base]\ncycle = \"{secret_csv}\"\nvehicle = \"bench_light_ev\"\n[[case]]\nname = \"a\"\n"),
    );
    refused_without_quoting(
        addr,
        "/api/dyno",
        &format!("cycle = \"{secret_csv}\"\nvehicle = \"bench_light_ev\"\n"),
    );
    // JSON bodies too.
    refused_without_quoting(
        addr,
        "/api/scenario",
        &format!("{{\"cycle\": \"{secret_csv}\", \"vehicle\": \"bench_light_ev\"}}"),
    );
    // A vehicle by path, relative or absolute.
    for name in [
        secret_toml.replace('/', "%2F"),
        "..%2F..%2Fsecret.toml".to_string(),
    ] {
        let (s, b) = http(addr, "GET", &format!("/api/vehicles/{name}"), "");
        assert_eq!(s, 404, "{b}");
        assert!(!b.contains("SECRET-MARKER"), "{b}");
    }
    // What the server does read: bundled names and data sent inline.
    let inline = "vehicle = \"bench_light_ev\"\n[cycle]\nname = \"trip\"\ncsv = \"time_s,speed_kmh\\n0,0\\n10,36\\n20,0\\n\"\n";
    let done = run(addr, inline);
    assert_eq!(done["state"], "done", "{done}");
    assert_eq!(done["summary"]["cycle"], "trip");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_data_folder_serves_its_own_files_and_nothing_outside_it() {
    let (dir, data) = secrets("data-dir");
    let addr = start_with(Config {
        data_dir: Some(data.clone()),
        ..Default::default()
    });
    let done = run(addr, "vehicle = \"bench_light_ev\"\ncycle = \"trip.csv\"\n");
    assert_eq!(done["state"], "done", "{done}");
    let outside = dir.join("secret.csv").display().to_string();
    #[cfg(unix)]
    std::os::unix::fs::symlink(dir.join("secret.csv"), data.join("link.csv")).unwrap();
    for cycle in ["../secret.csv", outside.as_str(), "link.csv"] {
        let b = refused_without_quoting(
            addr,
            "/api/validate",
            &format!("vehicle = \"bench_light_ev\"\ncycle = \"{cycle}\"\n"),
        );
        assert!(
            b.contains("outside the server's data folder") || b.contains("cannot read"),
            "{b}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn no_other_web_page_can_drive_it() {
    let addr = start(Limits::default());
    let tok = token(addr);
    let body = "cycle = \"ece15\"\nvehicle = \"bench_light_ev\"\n";
    let pending = || json(&http(addr, "GET", "/api/status", "").1)["pending"].clone();
    // A cross-origin "simple" request: text/plain, no preflight, no token.
    let (s, b) = raw_request(
        addr,
        &format!("POST /api/runs HTTP/1.1\r\nHost: {addr}\r\nOrigin: http://evil.example\r\nContent-Type: text/plain\r\n"),
        body,
    );
    assert_eq!(s, 403, "{b}");
    assert!(json(&b)["error"]["message"]
        .as_str()
        .unwrap()
        .contains("another web page"));
    // Even with the token and a JSON type, another Origin is refused.
    let (s, b) = raw_request(
        addr,
        &format!("POST /api/runs HTTP/1.1\r\nHost: {addr}\r\nOrigin: http://evil.example\r\nX-Tractive-Token: {tok}\r\nContent-Type: application/toml\r\n"),
        body,
    );
    assert_eq!(s, 403, "{b}");
    // A foreign Host (DNS rebinding: evil.example resolving to 127.0.0.1).
    let (s, b) = raw_request(
        addr,
        &format!(
            "GET /api/vehicles HTTP/1.1\r\nHost: evil.example:{}\r\nX-Tractive-Token: {tok}\r\n",
            addr.port()
        ),
        "",
    );
    assert!(s == 403 && b.contains("own address"), "{s} {b}");
    // No Host at all (HTTP/1.0).
    let (s, _) = raw_request(addr, "GET /api/vehicles HTTP/1.0\r\n", "");
    assert_eq!(s, 403);
    // No token, or a wrong one.
    for t in ["", "X-Tractive-Token: 0000\r\n"] {
        let (s, b) = raw_request(
            addr,
            &format!(
                "POST /api/runs HTTP/1.1\r\nHost: {addr}\r\n{t}Content-Type: application/toml\r\n"
            ),
            body,
        );
        assert!(s == 403 && b.contains("token"), "{s} {b}");
    }
    // Without a JSON or TOML content type.
    for kind in [
        "text/plain",
        "application/x-www-form-urlencoded",
        "multipart/form-data",
    ] {
        let (s, b) = raw_request(
            addr,
            &format!("POST /api/runs HTTP/1.1\r\nHost: {addr}\r\nX-Tractive-Token: {tok}\r\nContent-Type: {kind}\r\n"),
            body,
        );
        assert_eq!(s, 415, "{kind}: {b}");
    }
    assert_eq!(pending(), 0, "nothing was queued");
    // The server's own page, from its own origin, is served; the token in
    // the query works where a browser cannot set a header.
    let (s, html) = raw_request(
        addr,
        &format!("GET / HTTP/1.1\r\nHost: localhost:{}\r\n", addr.port()),
        "",
    );
    assert!(s == 200 && html.contains(&tok), "{s}");
    let (s, _) = raw_request(
        addr,
        &format!(
            "GET /api/vehicles?token={tok} HTTP/1.1\r\nHost: {addr}\r\nOrigin: http://{addr}\r\n"
        ),
        "",
    );
    assert_eq!(s, 200);
}

#[test]
fn no_request_can_freeze_it() {
    let addr = start(Limits::default());
    // A FIFO nobody writes to, and the terminal's input: named as a cycle,
    // each is refused at once (the server opens no file).
    let fifo = std::env::temp_dir().join(format!("tractive-fifo-{}", std::process::id()));
    let _ = std::fs::remove_file(&fifo);
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .is_ok_and(|s| s.success());
    let mut names = vec!["/dev/stdin".to_string()];
    if made {
        names.push(fifo.display().to_string());
    }
    let t0 = Instant::now();
    let waiting: Vec<_> = names
        .iter()
        .flat_map(|n| [n.clone(), n.clone()])
        .map(|n| {
            std::thread::spawn(move || {
                http(
                    addr,
                    "POST",
                    "/api/validate",
                    &format!("vehicle = \"bench_light_ev\"\ncycle = \"{n}\"\n"),
                )
                .0
            })
        })
        .collect();
    for w in waiting {
        assert_eq!(w.join().unwrap(), 400);
    }
    assert_eq!(http(addr, "GET", "/", "").0, 200);
    assert!(t0.elapsed() < Duration::from_secs(10), "{:?}", t0.elapsed());
    // With a data folder, a FIFO in it is not opened either.
    if made {
        let dir = fifo.parent().unwrap().to_path_buf();
        let addr = start_with(Config {
            data_dir: Some(dir),
            ..Default::default()
        });
        let name = fifo.file_name().unwrap().to_string_lossy().into_owned();
        let (s, b) = http(
            addr,
            "POST",
            "/api/validate",
            &format!("vehicle = \"bench_light_ev\"\ncycle = \"{name}\"\n"),
        );
        assert!(s == 400 && b.contains("not a regular file"), "{s} {b}");
    }
    let _ = std::fs::remove_file(&fifo);
}

#[test]
fn no_request_can_exhaust_memory_or_hold_the_cpu() {
    let addr = start(Limits {
        max_body_bytes: 1 << 16,
        ..Default::default()
    });
    // /dev/zero as a cycle: refused at once, no read.
    refused_without_quoting(
        addr,
        "/api/runs",
        "vehicle = \"bench_light_ev\"\ncycle = \"/dev/zero\"\n",
    );
    // A dynamic run recording every millisecond of a day: its results are
    // sized before it starts, against the per-run budget.
    let b = refused_without_quoting(
        addr,
        "/api/runs",
        "vehicle = \"bench_light_ev\"\ncycle = \"wltc_class3b\"\n[options]\nmode = \"dynamic\"\nrecord_interval_s = 0.001\n",
    );
    assert!(b.contains("MiB of results"), "{b}");
    // A microsecond inner step: its CPU time is bounded before it starts.
    let b = refused_without_quoting(
        addr,
        "/api/runs",
        "vehicle = \"bench_light_ev\"\ncycle = \"wltc_class3b\"\n[options]\nmode = \"dynamic\"\ninner_step_ms = 0.001\n",
    );
    assert!(b.contains("inner steps") || b.contains("s of CPU"), "{b}");
    // Every 4xx is the JSON error: too large, not UTF-8, JSON keys twice.
    let (s, b) = http(addr, "POST", "/api/validate", &"#".repeat(100_000));
    assert_eq!(s, 413);
    assert!(
        json(&b)["error"]["message"]
            .as_str()
            .unwrap()
            .contains("larger"),
        "{b}"
    );
    let mut s = TcpStream::connect(addr).unwrap();
    let raw = [
        format!("POST /api/validate HTTP/1.1\r\nHost: {addr}\r\nX-Tractive-Token: {}\r\nContent-Type: application/toml\r\nContent-Length: 10\r\nConnection: close\r\n\r\ncycle = ", token(addr)).into_bytes(),
        vec![0xff, 0xfe],
    ]
    .concat();
    use std::io::{Read, Write};
    s.write_all(&raw).unwrap();
    let mut answer = String::new();
    s.read_to_string(&mut answer).unwrap();
    assert!(answer.starts_with("HTTP/1.1 400"), "{answer}");
    let body = answer.split_once("\r\n\r\n").unwrap().1;
    assert!(
        json(body)["error"]["message"]
            .as_str()
            .unwrap()
            .contains("byte 8 is not UTF-8"),
        "{body}"
    );
    let (s, b) = http(
        addr,
        "POST",
        "/api/validate",
        "{\"cycle\": \"udds\", \"cycle\": \"ece15\", \"vehicle\": \"bench_light_ev\"}",
    );
    assert!(s == 400 && b.contains("duplicate key `cycle`"), "{b}");
    let (s, b) = http(addr, "PUT", "/api/runs", "");
    assert!(
        s == 405 && json(&b)["error"]["message"].is_string(),
        "{s} {b}"
    );
    let (s, b) = http(addr, "POST", "/api/dyno?bench_inertia_kgm2=1e308", BENCH);
    assert!(s == 400 && b.contains("out of range"), "{b}");
}

#[test]
fn idle_connections_cannot_shut_other_clients_out() {
    let addr = start(Limits {
        max_connections: 16,
        idle_timeout: Duration::from_millis(500),
        ..Default::default()
    });
    // More idle connections than the server keeps open.
    let idle: Vec<TcpStream> = (0..64)
        .filter_map(|_| TcpStream::connect(addr).ok())
        .collect();
    assert!(idle.len() >= 16);
    // A client that comes now is answered within a few idle timeouts.
    let t0 = Instant::now();
    let answered = loop {
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let _ = tx.send(http(addr, "GET", "/api/vehicles", "").0);
        });
        match rx.recv_timeout(Duration::from_secs(5)) {
            Ok(200) => break true,
            _ if t0.elapsed() > Duration::from_secs(20) => break false,
            _ => std::thread::sleep(Duration::from_millis(100)),
        }
    };
    assert!(answered, "no answer while {} connections idled", idle.len());
    drop(idle);
}
