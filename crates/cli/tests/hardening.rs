//! The real binary against broken and hostile input, and the promises about
//! what it writes: each test is named after what it keeps closed (the
//! hardening findings). A failure must be an ordinary exit with code 1 and
//! a located message, never a signal.

mod common;

use std::path::Path;
use std::process::Output;

use common::*;

/// Exited with an error of its own (code 1, not a signal), saying `what`.
fn refused(o: &Output, what: &[&str]) {
    assert_eq!(o.status.code(), Some(1), "{}", stderr(o));
    let e = stderr(o);
    for w in what {
        assert!(e.contains(w), "missing `{w}` in: {e}");
    }
    assert!(!e.contains("panicked"), "{e}");
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

/// A GPX track: one fix a second for `n` seconds from 2024-05-01T08:00:00Z,
/// moving north, and `extra` track points after them.
fn gpx(n: usize, extra: &str) -> String {
    let mut pts = String::new();
    for k in 0..n {
        pts += &format!(
            "<trkpt lat=\"{:.6}\" lon=\"8.5\"><time>2024-05-01T08:{:02}:{:02}Z</time></trkpt>",
            47.0 + 1e-4 * k as f64,
            k / 60,
            k % 60
        );
    }
    format!("<gpx><trk><trkseg>{pts}{extra}</trkseg></trk></gpx>")
}

#[test]
fn nothing_aborts_whatever_the_input() {
    let dir = temp_dir("aborts");
    // A log whose times run to 1e300 s (the replayed trace's length).
    let log = write(&dir, "log.csv", "time_s,v\n0,0\n1,10\n1e300,10\n");
    let o = tractive(&["compare", "--measured", &log, "--map", "speed_kmh=v"]);
    refused(&o, &["log.csv, line 4", "time_s"]);
    // A GPS trace with one stray fix twenty years on (a week rollover): the
    // stray fix is split off with a warning, the track kept.
    let trip = write(
        &dir,
        "trip.gpx",
        &gpx(
            120,
            "<trkpt lat=\"47.1\" lon=\"8.5\"><time>2044-05-01T08:00:00Z</time></trkpt>",
        ),
    );
    let o = tractive(&["cycles", "show", &trip, "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let stats: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!(stats["duration_s"].as_f64().unwrap() < 200.0, "{stats}");
    let o = tractive(&["run", "--cycle", &trip]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("1 of 121 GPS fixes left out"),
        "{}",
        stderr(&o)
    );
    // A pedal log and a battery profile with a year-long step.
    let pedals = write(&dir, "p.csv", "time_s,throttle\n0,0\n1e9,0.5\n");
    let o = tractive(&["run", "--vehicle", "bench_light_ev", "--pedals", &pedals]);
    refused(&o, &["p.csv, line 3", "steps may be at most"]);
    let profile = write(&dir, "prof.csv", "time_s,current_a\n0,1\n1e9,1\n");
    let o = tractive(&[
        "battery",
        "--battery",
        "gel_12v60ah_6s",
        "--profile",
        &profile,
    ]);
    refused(&o, &["prof.csv, line 3"]);
    // A constant profile of 1e8 one-second steps: sized before it is run.
    let o = tractive(&[
        "battery",
        "--battery",
        "gel_12v60ah_6s",
        "--profile",
        "cc:0",
        "--max-s",
        "1e8",
    ]);
    refused(&o, &["at most 10000000"]);
    // A YAML alias bomb: ten aliases of ten of ten... (10^8 nodes).
    let mut bomb = String::from("a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n");
    for k in 1..9 {
        let refs = vec![format!("*a{}", k - 1); 10].join(", ");
        bomb += &format!("a{k}: &a{k} [{refs}]\n");
    }
    let yaml = write(&dir, "bomb.yaml", &bomb);
    let o = tractive(&["import", "fastsim", &yaml]);
    refused(&o, &["bomb.yaml:", "expands to more than"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn no_nan_or_inf_leaves_a_successful_run() {
    let dir = temp_dir("nan");
    let fast = write(&dir, "fast.csv", "time_s,speed_kmh\n0,0\n1,1e308\n2,0\n");
    refused(
        &tractive(&["run", "--cycle", &fast]),
        &["fast.csv, line 3", "faster than the 500 km/h"],
    );
    let long = write(&dir, "long.csv", "time_s,speed_kmh\n0,0\n1e9,10\n");
    refused(
        &tractive(&["run", "--cycle", &long]),
        &["long.csv, line 3", "steps may be at most 86400"],
    );
    let current = write(&dir, "i.csv", "time_s,current_a\n0,-1e308\n10,0\n");
    refused(
        &tractive(&[
            "battery",
            "--battery",
            "gel_12v60ah_6s",
            "--profile",
            &current,
        ]),
        &["i.csv, line 2", "out of range"],
    );
    refused(
        &tractive(&["battery", "--profile", "cc:-1e308"]),
        &["out of range"],
    );
    refused(
        &tractive(&["dyno", "--bench-inertia-kgm2", "1e308"]),
        &["bench inertia", "out of range"],
    );
    // What does succeed holds only numbers.
    let o = tractive(&["run", "--json"]);
    assert!(o.status.success());
    let s = stdout(&o);
    assert!(!s.contains("NaN") && !s.contains("inf"), "{s}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_error_names_where() {
    let dir = temp_dir("where");
    // A case study: its line and column.
    let study = write(
        &dir,
        "study.toml",
        "[base]\ncycle = \"ece15\"\nvehicle = \"bench_light_ev\"\n[[case]]\nname = \"a\"\nset = { \"vehicle.mass_kg\" = -1.0 }\n",
    );
    refused(
        &tractive(&["cases", &study]),
        &["study.toml (case 'a'):6:9: vehicle.mass_kg"],
    );
    let broken = write(
        &dir,
        "broken.toml",
        "[base]\ncycle = \"ece15\"\nvehicle = \n",
    );
    refused(&tractive(&["cases", &broken]), &["broken.toml:3:"]);
    // A machine file: the key and its line, not serde's `.`.
    let machine = write(&dir, "m.toml", "supply_v = 72.0\nkind = \"bldcc\"\n");
    refused(
        &tractive(&["motor", "map", &machine]),
        &["m.toml:2:1: kind: unknown variant `bldcc`"],
    );
    // A vehicle file given with --vehicle: named, at its own line.
    let preset = stdout(&tractive(&["vehicles", "show", "bench_light_ev"]));
    let line = preset
        .lines()
        .position(|l| l.starts_with("mass_kg"))
        .unwrap()
        + 1;
    let car = write(
        &dir,
        "car.toml",
        &preset.replacen("mass_kg = ", "mass_kg = -5 # ", 1),
    );
    let o = tractive(&["run", "--vehicle", &car]);
    refused(
        &o,
        &[
            "vehicle file",
            &format!("car.toml):{line}:1: vehicle.mass_kg"),
        ],
    );
    assert!(
        !stderr(&o).contains("<default scenario>:"),
        "{}",
        stderr(&o)
    );
    let half = write(&dir, "half.toml", "name = \"car\"\nmass_kg = 1000\n");
    let o = tractive(&["run", "--vehicle", &half]);
    refused(&o, &["(vehicle file", "half.toml): vehicle: missing field"]);
    // A validation row: the table's line and column, not the powertrain file.
    let table = write(
        &dir,
        "t.csv",
        "vehicle,test_weight_kg,a_n,b_n_per_mps,c_n_per_mps2,dc_udds_Wh_per_km\ncar,1e9,100,1,0.4,200\n",
    );
    refused(
        &tractive(&["validate", &table]),
        &["t.csv, line 2 (data row 1), column 'test_weight_kg'"],
    );
    // Text that is not UTF-8: the byte, its line and column.
    let latin1 = dir.join("latin1.toml");
    std::fs::write(&latin1, b"cycle = \"udds\"\nname = \"caf\xe9\"\n").unwrap();
    refused(
        &tractive(&["run", latin1.to_str().unwrap()]),
        &["latin1.toml:2:12: byte 26 is not UTF-8"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_run_directory_never_mixes_runs() {
    let dir = temp_dir("mixes");
    let out = dir.join("out");
    let o = tractive(&[
        "run",
        "--vehicle",
        "bench_light_ev",
        "--cycle",
        "ece15",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("timeseries.csv").exists());
    // Leftovers of a killed run beside it: a staging folder and a
    // temporary file of processes that no longer exist.
    let stale = dir.join(".out.tractive-4294967-0");
    std::fs::create_dir_all(&stale).unwrap();
    std::fs::write(stale.join("timeseries.csv"), "old").unwrap();
    std::fs::write(dir.join(".sweep.csv.4294967.tmp"), "old").unwrap();
    // A second run without a time series, over the first: refused unless
    // asked, then the folder holds only the new run's files.
    let summary_only = write(
        &dir,
        "s.toml",
        "cycle = \"ece15\"\nvehicle = \"bench_light_ev\"\n[options]\nrecord_timeseries = false\n",
    );
    let args = ["run", summary_only.as_str(), "--out", out.to_str().unwrap()];
    refused(
        &tractive(&args),
        &["holds earlier results; --force replaces them"],
    );
    let o = tractive(&[&args[..], &["--force"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        !out.join("timeseries.csv").exists(),
        "the old time series is gone"
    );
    assert!(!stdout(&o).contains("timeseries.csv"), "{}", stdout(&o));
    assert!(stdout(&o).contains("summary.json"), "{}", stdout(&o));
    assert!(!stale.exists(), "the stale staging folder was removed");
    let o = tractive(&[
        "sweep",
        "--set",
        "vehicle.payload_kg=0,50",
        "--out",
        dir.join("sweep.csv").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        !dir.join(".sweep.csv.4294967.tmp").exists(),
        "the stale temporary file was removed"
    );
    // Nothing else is left beside the folder.
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.starts_with(".out.")), "{names:?}");
    // `plot` then draws nothing of the first run: it has no time series.
    let o = tractive(&["plot", out.to_str().unwrap()]);
    assert!(
        !o.status.success() || !stdout(&o).contains("speed.png"),
        "{}",
        stdout(&o)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn outputs_never_overwrite_inputs() {
    let dir = temp_dir("inputs");
    let trip = write(&dir, "d.gpx", &gpx(120, ""));
    let before = std::fs::read_to_string(&trip).unwrap();
    refused(
        &tractive(&["cycles", "import", &trip, "--out", &trip]),
        &["is an input of this command"],
    );
    refused(
        &tractive(&["cycles", "import", &trip, "--out", &trip, "--force"]),
        &["is an input"],
    );
    assert_eq!(std::fs::read_to_string(&trip).unwrap(), before);
    let yaml = dir.join("z.yaml");
    std::fs::copy(data("fastsim/2022_Renault_Zoe_ZE50_R135.yaml"), &yaml).unwrap();
    let y = yaml.to_str().unwrap();
    refused(
        &tractive(&["import", "fastsim", y, "--out", y, "--force"]),
        &["is an input"],
    );
    // Existing results: kept unless --force.
    let csv = dir.join("c.csv");
    let c = csv.to_str().unwrap();
    assert!(tractive(&["cycles", "import", &trip, "--out", c])
        .status
        .success());
    refused(
        &tractive(&["cycles", "import", &trip, "--out", c]),
        &["exists; --force replaces it"],
    );
    assert!(
        tractive(&["cycles", "import", &trip, "--out", c, "--force"])
            .status
            .success()
    );
    // A folder of the user's own files is never replaced.
    let mine = dir.join("mine");
    std::fs::create_dir_all(&mine).unwrap();
    std::fs::write(mine.join("thesis.tex"), "keep me").unwrap();
    refused(
        &tractive(&["run", "--out", mine.to_str().unwrap(), "--force"]),
        &["holds files tractive did not write"],
    );
    assert_eq!(
        std::fs::read_to_string(mine.join("thesis.tex")).unwrap(),
        "keep me"
    );
    // Nor a run folder holding this run's own input.
    let out = dir.join("out");
    assert!(tractive(&["run", "--out", out.to_str().unwrap()])
        .status
        .success());
    let cycle = out.join("cycle.csv");
    std::fs::write(&cycle, "time_s,speed_kmh\n0,0\n10,20\n20,0\n").unwrap();
    refused(
        &tractive(&[
            "run",
            "--cycle",
            cycle.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--force",
        ]),
        &["holds an input of this command"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn numbers_that_say_what_they_are() {
    let dir = temp_dir("numbers");
    // A mistyped key: refused before any run, with the suggestion.
    refused(
        &tractive(&["sweep", "--set", "vehicle.mas_kg=1000,2000"]),
        &[
            "--set vehicle.mas_kg: unknown field",
            "did you mean `mass_kg`?",
        ],
    );
    // Every run failing is a failure.
    refused(
        &tractive(&["sweep", "--set", "vehicle.mass_kg=-1,-2"]),
        &["every run failed"],
    );
    // A run that goes nowhere: no energy per km.
    let standstill = write(&dir, "still.csv", "time_s,speed_kmh\n0,0\n60,0\n");
    let o = tractive(&["run", "--cycle", &standstill]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("n/a (no distance driven)"),
        "{}",
        stdout(&o)
    );
    assert!(!stdout(&o).contains("-0.0000"), "{}", stdout(&o));
    let o = tractive(&["run", "--cycle", &standstill, "--json"]);
    let s: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!(s["energy_wh_per_km"].is_null(), "{s}");
    // A pedal replay without a speed column has no trace to report on.
    let pedals = write(
        &dir,
        "p.csv",
        "time_s,throttle\n0,0\n1,0.3\n20,0.3\n21,0\n30,0\n",
    );
    let o = tractive(&[
        "run",
        "--vehicle",
        "bench_light_ev",
        "--pedals",
        &pedals,
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    for key in [
        "iae_m",
        "max_tracking_error_kmh",
        "max_speed_deficit_kmh",
        "distance_lost_km",
    ] {
        assert!(s[key].is_null(), "{key}: {s}");
    }
    let o = tractive(&["run", "--vehicle", "bench_light_ev", "--pedals", &pedals]);
    assert!(
        stdout(&o).contains("n/a (no trace to follow)"),
        "{}",
        stdout(&o)
    );
    // Text names things as JSON does.
    let o = tractive(&["perf", "--vehicle", "bradley_muev"]);
    assert!(o.status.success());
    let text = stdout(&o);
    assert!(!text.contains("Motor") && text.contains("motor_"), "{text}");
    // A range test on a cycle that ends while moving.
    let moving = write(&dir, "moving.csv", "time_s,speed_kmh\n0,0\n30,50\n600,50\n");
    let o = tractive(&[
        "range",
        "--cycle",
        &moving,
        "--vehicle",
        "bench_light_ev",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!(r["range_km"].as_f64().unwrap() > 10.0, "{r}");
    let _ = std::fs::remove_dir_all(&dir);
}
