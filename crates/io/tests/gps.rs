//! GPS traces to cycles, on synthetic traces of a known route: the first 505 s
//! of the UDDS (bag 1, five stops) driven along a winding road over a 25 m
//! hill (grade up to 6.3 %), recorded at 1 Hz with receiver noise of 3 m per
//! horizontal axis and 6 m vertically (typical of a phone or a consumer
//! receiver in the open), deterministic.

use tractive_io::gps::{self, GpsOptions};

const R: f64 = 6_371_008.8;
const LAT0: f64 = 47.37;
const LON0: f64 = 8.54;

fn hill(s: f64) -> (f64, f64) {
    let k = std::f64::consts::TAU / 2500.0;
    (400.0 + 25.0 * (k * s).sin(), 25.0 * k * (k * s).cos())
}

/// (true speeds m/s, true distance m, true grade per sample, GPX text).
fn synthetic(seed: u64, with_speed: bool) -> (Vec<f64>, f64, Vec<f64>, String) {
    let udds = tractive_io::cycles::bundled("udds").unwrap();
    let v: Vec<f64> = udds.speed_mps()[..506].to_vec();
    let mut gauss = tractive_studies::coastdown::gaussian(seed);
    let (mut north, mut east, mut s) = (0.0, 0.0, 0.0);
    let mut gpx = String::from("<?xml version=\"1.0\"?>\n<gpx version=\"1.1\" creator=\"tractive test\" xmlns=\"http://www.topografix.com/GPX/1/1\"><trk><trkseg>\n");
    let mut grades = Vec::new();
    for k in 0..v.len() {
        if k > 0 {
            // Constant acceleration over the second: the trapezoid is exact.
            let ds = 0.5 * (v[k - 1] + v[k]);
            let heading = 0.3 * ((s + ds / 2.0) / 500.0).sin() + (s + ds / 2.0) / 2000.0;
            north += heading.cos() * ds;
            east += heading.sin() * ds;
            s += ds;
        }
        let (h, g) = hill(s);
        grades.push(g);
        let n = north + 3.0 * gauss();
        let e = east + 3.0 * gauss();
        let lat = LAT0 + (n / R).to_degrees();
        let lon = LON0 + (e / (R * LAT0.to_radians().cos())).to_degrees();
        let ele = h + 6.0 * gauss();
        let speed = if with_speed {
            format!(
                "<extensions><speed>{:.2}</speed></extensions>",
                (v[k] + 0.1 * gauss()).max(0.0)
            )
        } else {
            String::new()
        };
        gpx.push_str(&format!(
            "<trkpt lat=\"{lat:.7}\" lon=\"{lon:.7}\"><ele>{ele:.1}</ele><time>2024-05-01T08:{:02}:{:02}Z</time>{speed}</trkpt>\n",
            k / 60,
            k % 60
        ));
    }
    gpx.push_str("</trkseg></trk></gpx>\n");
    (v, s, grades, gpx)
}

/// (first, last) sample of each stop after moving.
fn stops(v: &[f64]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut moved = false;
    let mut k = 0;
    while k < v.len() {
        if v[k] > 0.0 {
            moved = true;
            k += 1;
            continue;
        }
        let a = k;
        while k < v.len() && v[k] == 0.0 {
            k += 1;
        }
        if moved {
            out.push((a, k - 1));
        }
    }
    out
}

fn rms(a: &[f64], b: &[f64]) -> f64 {
    (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
}

#[test]
fn a_noisy_trace_becomes_the_route_it_was_recorded_on() {
    for seed in 1..=5 {
        let (v_true, s_true, g_true, gpx) = synthetic(seed, false);
        let (cycle, report) =
            gps::cycle_from_text("trip.gpx", "trip", &gpx, &GpsOptions::default()).unwrap();
        assert_eq!(cycle.len(), v_true.len());
        // Distance: within 1 %.
        let d = cycle.distance_m();
        assert!(
            (d / s_true - 1.0).abs() < 0.01,
            "seed {seed}: {d} m against {s_true} m"
        );
        assert!((report.gps_distance_km * 1000.0 / s_true - 1.0).abs() < 0.01);
        // Speed: raw differences of 3 m noise would be off by 4 m/s RMS; the
        // smoother brings it under 1 m/s (measured 0.43-0.46 m/s over five seeds).
        let e_v = rms(cycle.speed_mps(), &v_true);
        assert!(e_v < 1.0, "seed {seed}: speed RMS error {e_v} m/s");
        // Stops are held at zero. A stop shorter than the ten-second window
        // that tells standing from creeping under 3 m of noise may be missed
        // (bag 1's 6 s stop); every longer one is found, none is invented,
        // and inside each (a window's half from its ends) the speed is 0.
        let true_stops = stops(&v_true);
        let found = stops(cycle.speed_mps());
        let long = true_stops.iter().filter(|(a, b)| b - a + 1 >= 10).count();
        assert!(
            found.len() >= long && found.len() <= true_stops.len(),
            "seed {seed}: {found:?} against {true_stops:?}"
        );
        for &(a, b) in true_stops.iter().filter(|(a, b)| b - a + 1 >= 10) {
            assert!(
                cycle.speed_mps()[a + 5..=b - 5].iter().all(|&x| x == 0.0),
                "seed {seed}: stop {a}-{b}"
            );
        }
        // Grade: 6 m vertical noise against a 6.3 % hill; under 1.5 % RMS
        // where the vehicle moves (measured 0.55-0.8 %).
        let dist = tractive_core::cycle::cumulative_distance(cycle.time_s(), cycle.speed_mps());
        let mut cursor = 0;
        let (mut got, mut want) = (Vec::new(), Vec::new());
        for k in 0..cycle.len() {
            let g = cycle.grade().at(dist[k], &mut cursor);
            if v_true[k] > 1.0 {
                got.push(g);
                want.push(g_true[k]);
            }
        }
        let e_g = rms(&got, &want);
        assert!(
            e_g < 0.015,
            "seed {seed}: grade RMS error {:.2} %",
            e_g * 100.0
        );
        eprintln!(
            "seed {seed}: distance {:+.3} %, speed RMS {e_v:.3} m/s, grade RMS {:.2} %",
            (d / s_true - 1.0) * 100.0,
            e_g * 100.0
        );
    }
}

#[test]
fn the_receivers_speed_is_used_when_every_fix_has_one() {
    let (v_true, _, _, gpx) = synthetic(7, true);
    let (cycle, report) =
        gps::cycle_from_text("trip.gpx", "trip", &gpx, &GpsOptions::default()).unwrap();
    assert!(report.receiver_speed);
    let e_v = rms(cycle.speed_mps(), &v_true);
    // Doppler speed with 0.1 m/s noise, stops below 0.5 m/s zeroed.
    assert!(e_v < 0.15, "{e_v}");
}

#[test]
fn csv_logs_and_the_cli_path_give_the_same_cycle() {
    let (_, _, _, gpx) = synthetic(3, false);
    let fixes = gps::parse_gpx("t.gpx", &gpx).unwrap();
    let mut csv = String::from("time_s,lat,lon,elevation_m\n");
    for f in &fixes {
        csv.push_str(&format!(
            "{},{},{},{}\n",
            f.time_s,
            f.lat_deg,
            f.lon_deg,
            f.elevation_m.unwrap()
        ));
    }
    assert!(gps::is_gps_csv(&csv));
    let (a, _) = gps::cycle_from_text("t.gpx", "t", &gpx, &GpsOptions::default()).unwrap();
    let (b, _) = gps::cycle_from_text("t.csv", "t", &csv, &GpsOptions::default()).unwrap();
    assert_eq!(a.speed_mps(), b.speed_mps());
    // As a scenario's cycle file.
    let dir = std::env::temp_dir().join(format!("tractive-gps-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("trip.gpx"), &gpx).unwrap();
    let c = tractive_io::cycles::resolve("trip.gpx", &dir).unwrap();
    assert_eq!(c.speed_mps(), a.speed_mps());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_traces_name_the_point() {
    let err = |text: &str| {
        gps::cycle_from_text("t.gpx", "t", text, &GpsOptions::default())
            .unwrap_err()
            .to_string()
    };
    let pt = |lat: &str, time: &str| {
        format!("<trkpt lat=\"{lat}\" lon=\"8.5\"><time>{time}</time></trkpt>")
    };
    let wrap = |pts: String| format!("<gpx><trk><trkseg>{pts}</trkseg></trk></gpx>");
    let e = err(&wrap(
        pt("47.0", "2024-05-01T08:00:00Z") + &pt("47.0", "2024-05-01T08:00:00Z"),
    ));
    assert!(
        e.contains("fix 2") && e.contains("times must increase"),
        "{e}"
    );
    let e = err(&wrap(pt("north", "2024-05-01T08:00:00Z")));
    assert!(e.contains("track point 1") && e.contains("lat"), "{e}");
    let e = err(&wrap(
        pt("47.0", "noon") + &pt("47.0", "2024-05-01T08:00:01Z"),
    ));
    assert!(e.contains("track point 1") && e.contains("ISO 8601"), "{e}");
    let e = err(&wrap("<trkpt lat=\"47\" lon=\"8\"></trkpt>".into()));
    assert!(e.contains("no <time>"), "{e}");
    let e = err("<gpx><trk>");
    assert!(e.contains("fix(es)"), "{e}");
    let e = gps::cycle_from_text(
        "t.csv",
        "t",
        "time_s,lat,lon\n0,47,8\n1,47,x\n",
        &GpsOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("t.csv") && e.contains("lon") && e.contains("'x'"),
        "{e}"
    );
}
