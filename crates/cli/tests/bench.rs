//! `tractive bench`: a virtual bench served by one process and driven by
//! another over UDP, the five cases live, and bad settings refused.

mod common;

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

use common::*;

/// `tractive bench virtual ARGS` for the bench preset on a free port, and
/// the address it says it listens on (`SCHEME://ADDR`, its first line of stderr).
fn virtual_bench(args: &[&str], scheme: &str) -> (std::process::Child, String) {
    let mut server = Command::new(env!("CARGO_BIN_EXE_tractive"))
        .args([
            "bench",
            "virtual",
            "--vehicle",
            "bench_light_ev",
            "--listen",
            "127.0.0.1:0",
            "--idle-s",
            "20",
        ])
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(server.stderr.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let addr = line
        .trim()
        .rsplit(&format!("{scheme}://"))
        .next()
        .unwrap()
        .to_string();
    (server, addr)
}

#[test]
fn bench_run_drives_a_virtual_bench_in_another_process() {
    let (server, addr) = virtual_bench(&[], "udp");
    let dir = temp_dir("bench-run");
    let o = tractive(&[
        "bench",
        "run",
        &data("scenarios/bench_ece15.toml"),
        "--target",
        &addr,
        "--lockstep",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(
        out.contains("completed") && out.contains("stop sent"),
        "{out}"
    );
    let served = server.wait_with_output().unwrap();
    assert!(
        stdout(&served).contains("stopped by the controller"),
        "{}",
        stdout(&served)
    );
    let log = std::fs::read_to_string(dir.join("bench_log.csv")).unwrap();
    assert!(
        log.starts_with("time_s,speed_reference_rpm,speed_rpm,"),
        "{}",
        &log[..80]
    );
    // ECE-15's 195 s at 200 Hz.
    assert_eq!(log.lines().count(), 1 + 195 * 200 + 1);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("bench_summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["completed"], true);
    assert!(summary["total_energy_j"].as_f64().unwrap() > 7e4);
}

#[test]
fn bench_cases_prints_the_five_cases_live_beside_offline() {
    let o = tractive(&["bench", "cases"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    for case in [
        "1 regen off",
        "2 regen on, flat",
        "3 regen on, uphill",
        "4 regen on, downhill",
        "5 regen on, flat, +50 kg",
    ] {
        let line = out
            .lines()
            .find(|l| l.starts_with(case))
            .unwrap_or_else(|| panic!("{out}"));
        assert!(line.ends_with("completed"), "{line}");
    }
}

/// `tractive ARGS` fails, and its stderr says each of `says`.
fn refused(args: &[&str], says: &[&str]) {
    let o = tractive(args);
    assert!(!o.status.success(), "{args:?} succeeded");
    let e = stderr(&o);
    for s in says {
        assert!(e.contains(s), "{args:?}: {e}");
    }
}

const RUN: [&str; 4] = ["bench", "run", "--vehicle", "bench_light_ev"];

#[test]
fn bench_settings_out_of_range_and_unreachable_targets_are_refused() {
    let run = |more: &[&str], says: &[&str]| refused(&[&RUN[..], more].concat(), says);
    run(
        &["--target", "127.0.0.1:9", "--rate-hz", "5000"],
        &["rate_hz", "allowed 10 to 2000"],
    );
    run(&["--target", "no such host"], &["--target no such host"]);
    // Nothing listens: the loop finds no measurement, ramps and stops.
    run(&["--target", "127.0.0.1:9"], &["lost link"]);
    refused(
        &["bench", "virtual", "--vehicle", "no_such_preset"],
        &["no_such_preset"],
    );
    refused(
        &[
            "bench",
            "virtual",
            "--delay-ms",
            "900",
            "--vehicle",
            "bench_light_ev",
        ],
        // In the flag's own unit.
        &["delay_ms: 900 is out of range; allowed 0 to 500"],
    );
}

#[test]
fn bench_run_drives_a_virtual_bench_over_modbus_tcp() {
    let dir = temp_dir("bench-modbus");
    // A 14 s trip: up to 18 km/h in 4 s, 3 s at speed, braking in 6 s.
    let rows: String = (0..=14)
        .map(|t| {
            let t = t as f64;
            let v = (1.25 * t).min(5.0).min(5.0 * (13.0 - t) / 6.0).max(0.0);
            format!("{t},{}\n", v * 3.6)
        })
        .collect();
    let trip = dir.join("trip.csv");
    std::fs::write(&trip, format!("time_s,speed_kmh\n{rows}")).unwrap();
    let (server, addr) = virtual_bench(&["--protocol", "modbus"], "modbus");
    let o = tractive(&[
        "bench",
        "run",
        "--vehicle",
        "bench_light_ev",
        "--cycle",
        trip.to_str().unwrap(),
        "--protocol",
        "modbus",
        "--target",
        &addr,
        "--rate-hz",
        "100",
        // The tests beside this one load the machine.
        "--stale-ms",
        "1000",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("completed"), "{}", stdout(&o));
    let served = server.wait_with_output().unwrap();
    assert!(
        stdout(&served).contains("stopped by the controller"),
        "{}",
        stdout(&served)
    );
}

#[test]
fn bench_modbus_settings_are_checked() {
    let target = ["--target", "127.0.0.1:9"];
    refused(
        &[&RUN[..], &target, &["--protocol", "modbus", "--lockstep"]].concat(),
        &["pace: lockstep needs"],
    );
    let dir = temp_dir("bench-map");
    let map = dir.join("map.toml");
    std::fs::write(
        &map,
        "[command]\nstart = 0\nspeed_reference_rpm = { offset = 0, type = \"i32\" }\nload_torque_nm = { offset = 1, type = \"i16\" }\n\
         [measurement]\nstart = 0\ncounter = { offset = 0, type = \"u16\" }\nspeed_rpm = { offset = 1, type = \"i32\" }\ntorque_nm = { offset = 3, type = \"i16\" }\n",
    )
    .unwrap();
    let map = map.to_str().unwrap();
    refused(
        &[
            "bench",
            "virtual",
            "--vehicle",
            "bench_light_ev",
            "--protocol",
            "modbus",
            "--registers",
            map,
        ],
        &["map.toml", ":4:", "overlaps command.speed_reference_rpm"],
    );
    refused(
        &[&RUN[..], &target, &["--registers", map]].concat(),
        &["registers: a register map is for the modbus protocol"],
    );
}

/// POST `body` to `path` on the server at `addr` with its token: the
/// response's status line and body.
fn post(addr: &str, token: &str, path: &str, body: &str) -> String {
    use std::io::{Read, Write};
    let mut s = std::net::TcpStream::connect(addr).unwrap();
    write!(
        s,
        "POST {path} HTTP/1.1\r\nHost: {addr}\r\nX-Tractive-Token: {token}\r\nContent-Type: application/toml\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let mut response = String::new();
    s.read_to_string(&mut response).unwrap();
    response
}

#[test]
fn ctrl_c_on_the_server_stops_the_bench_the_page_drives_first() {
    let (bench, bench_addr) = virtual_bench(&[], "udp");
    let mut server = Command::new(env!("CARGO_BIN_EXE_tractive"))
        .args(["serve", "--port", "0", "--bench-target", &bench_addr])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut said = BufReader::new(server.stderr.take().unwrap());
    let (mut addr, mut token) = (String::new(), String::new());
    while token.is_empty() {
        let mut line = String::new();
        assert!(said.read_line(&mut line).unwrap() > 0, "the server ended");
        if let Some(url) = line.split("http://").nth(1) {
            addr = url.split('/').next().unwrap().to_string();
        }
        if line.contains(&bench_addr) {
            assert!(line.contains("drives the virtual bench or UDP"), "{line}");
        }
        if let Some(t) = line.split("token for scripts: ").nth(1) {
            token = t.split_whitespace().next().unwrap().to_string();
        }
    }
    let response = post(
        &addr,
        &token,
        "/api/bench?target=hardware&rate_hz=100&stale_ms=1000",
        "cycle = \"ece15\"\nvehicle = \"bench_light_ev\"\n",
    );
    assert!(response.starts_with("HTTP/1.1 202"), "{response}");
    std::thread::sleep(std::time::Duration::from_millis(500));
    let interrupted = Command::new("kill")
        .args(["-INT", &server.id().to_string()])
        .status()
        .unwrap();
    assert!(interrupted.success());
    assert!(server.wait().unwrap().success());
    // The bench heard the ramp and the stop before the server went.
    let served = bench.wait_with_output().unwrap();
    assert!(
        stdout(&served).contains("stopped by the controller"),
        "{}",
        stdout(&served)
    );
}
