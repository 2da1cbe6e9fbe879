//! Helpers of the API tests: a server per test on a free port, and requests
//! over loopback as the page sends them.
#![allow(dead_code)]

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

use tractive_web::Limits;

/// Each test server's token, by its address (the requests below carry it).
pub static TOKENS: std::sync::Mutex<Vec<(SocketAddr, String)>> = std::sync::Mutex::new(Vec::new());

pub fn token(addr: SocketAddr) -> String {
    let tokens = TOKENS.lock().unwrap();
    tokens.iter().find(|(a, _)| *a == addr).unwrap().1.clone()
}

pub fn start(limits: Limits) -> SocketAddr {
    start_with(tractive_web::Config {
        limits,
        ..Default::default()
    })
}

pub fn start_with(config: tractive_web::Config) -> SocketAddr {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .enable_all()
            .build()
            .unwrap();
        rt.block_on(tractive_web::serve(config, move |r| {
            tx.send((r.addr, r.token.clone())).unwrap()
        }))
        .unwrap();
    });
    let (addr, token) = rx.recv_timeout(Duration::from_secs(10)).unwrap();
    TOKENS.lock().unwrap().push((addr, token));
    addr
}

/// One HTTP/1.1 request as the page sends it (its Host, token and content
/// type): (status, body).
pub fn http(addr: SocketAddr, method: &str, path: &str, body: &str) -> (u16, String) {
    request(addr, "HTTP/1.1", method, path, body)
}

pub fn request(
    addr: SocketAddr,
    version: &str,
    method: &str,
    path: &str,
    body: &str,
) -> (u16, String) {
    let kind = if body.trim_start().starts_with('{') {
        "application/json"
    } else {
        "application/toml"
    };
    let headers = format!(
        "Host: {addr}\r\nX-Tractive-Token: {}\r\nContent-Type: {kind}\r\n",
        token(addr)
    );
    raw_request(
        addr,
        &format!("{method} {path} {version}\r\n{headers}"),
        body,
    )
}

/// A request of `head` (request line and headers, each line ending in
/// CRLF) and `body`: (status, body).
pub fn raw_request(addr: SocketAddr, head: &str, body: &str) -> (u16, String) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    write!(
        s,
        "{head}Content-Length: {}\r\nConnection: close\r\n\r\n{body}",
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

/// A run's event stream to its end, as (event, data) pairs (asked over
/// HTTP/1.0, so the body is not chunked).
pub fn events(addr: SocketAddr, id: u64) -> Vec<(String, String)> {
    events_at(addr, &format!("/api/runs/{id}/events"))
}

/// The event stream at `path` to its end, as (event, data) pairs.
pub fn events_at(addr: SocketAddr, path: &str) -> Vec<(String, String)> {
    let (status, body) = request(addr, "HTTP/1.0", "GET", path, "");
    assert_eq!(status, 200, "{body}");
    body.split("\n\n")
        .filter_map(|block| {
            let mut event = None;
            let mut data = Vec::new();
            for line in block.lines() {
                if let Some(e) = line.strip_prefix("event: ") {
                    event = Some(e.to_string());
                } else if let Some(d) = line.strip_prefix("data: ") {
                    data.push(d);
                }
            }
            // Data lines join with newlines (as EventSource joins them).
            event.map(|e| (e, data.join("\n")))
        })
        .collect()
}

/// This process's resident memory, KiB (0 where /proc is not there).
pub fn rss_kib() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmRSS:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        })
        .unwrap_or(0)
}

pub fn json(body: &str) -> serde_json::Value {
    serde_json::from_str(body).unwrap_or_else(|e| panic!("{e}: {body}"))
}

/// The number `key` of a run's summary, read from the text as written
/// (serde_json's default float parsing may differ in the last place).
pub fn summary_number(body: &str, key: &str) -> f64 {
    let at = body.find(&format!("\"{key}\":")).unwrap() + key.len() + 3;
    let end = body[at..].find([',', '}']).unwrap() + at;
    body[at..end].trim().parse().unwrap()
}

/// Post a run and wait for it to finish; its final state.
pub fn run(addr: SocketAddr, scenario: &str) -> serde_json::Value {
    let (status, body) = http(addr, "POST", "/api/runs", scenario);
    assert_eq!(status, 202, "{body}");
    let id = json(&body)["id"].as_u64().unwrap();
    wait(addr, id)
}

pub fn wait(addr: SocketAddr, id: u64) -> serde_json::Value {
    json(&wait_raw(addr, id))
}

/// The finished state's body as the server wrote it.
pub fn wait_raw(addr: SocketAddr, id: u64) -> String {
    wait_while(addr, id, &["queued", "running"])
}

/// The run's body once its state is none of `states`.
pub fn wait_while(addr: SocketAddr, id: u64, states: &[&str]) -> String {
    let t0 = Instant::now();
    loop {
        let (status, body) = http(addr, "GET", &format!("/api/runs/{id}"), "");
        assert_eq!(status, 200, "{body}");
        let v = json(&body);
        if !states.contains(&v["state"].as_str().unwrap_or_default()) {
            return body;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "run {id} stayed {states:?}"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

pub const BENCH: &str = "cycle = \"ece15\"\nvehicle = \"bench_light_ev\"\n";
