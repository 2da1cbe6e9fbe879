//! Coast-down fits on synthetic logs from the road-load model: the
//! coefficients come back within their confidence intervals as often as a
//! 95 % interval should.

use tractive_studies::coastdown::{fit, read_log, synthesize, CoastLog, CoastOptions};

// The nissan_leaf_2013 preset with its driver, at 20 C (data/logs/coastdown_leaf.csv's header).
const A: f64 = 138.833;
const C: f64 = 0.38604;
const MASS: f64 = 1573.0;
const M_EFF: f64 = 1623.1;

fn options() -> CoastOptions {
    CoastOptions {
        mass_kg: MASS,
        inertia_factor: M_EFF / MASS,
        air_density: 1.2041,
        window_s: 5.0,
        min_speed_mps: 15.0 / 3.6,
    }
}

#[test]
fn the_shipped_synthetic_log_gives_the_leafs_road_load_back() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/logs/coastdown_leaf.csv"
    );
    let log = read_log(path, &std::fs::read_to_string(path).unwrap()).unwrap();
    let f = fit(path, &log, &options()).unwrap();
    assert_eq!(f.runs, 2);
    assert!((f.a_n.value - A).abs() <= f.a_n.ci95, "{:?}", f.a_n);
    assert!(
        f.b_n_per_mps.value.abs() <= f.b_n_per_mps.ci95,
        "{:?}",
        f.b_n_per_mps
    );
    assert!(
        (f.c_n_per_mps2.value - C).abs() <= f.c_n_per_mps2.ci95,
        "{:?}",
        f.c_n_per_mps2
    );
    // The equivalents: Crr 0.009 and CdA 0.28 x 2.29 = 0.641 m^2.
    assert!((f.crr.value - 0.009).abs() <= f.crr.ci95);
    assert!((f.cda_m2.value - 0.6412).abs() <= f.cda_m2.ci95);
}

#[test]
fn the_intervals_cover_the_truth_about_as_often_as_they_claim() {
    // 40 noisy coast-downs (1 % speed noise, 130 to 10 km/h at 10 Hz): a 95 %
    // interval should miss about 2 of 40; 6 misses (85 % coverage) or more
    // would say the intervals are too narrow (binomial: 1.5 % chance).
    let (mut a_in, mut c_in) = (0, 0);
    for seed in 1..=40 {
        let (t, v) = synthesize(
            [A, 0.0, C],
            M_EFF,
            (130.0 / 3.6, 10.0 / 3.6),
            0.1,
            0.01,
            seed,
        );
        let log = CoastLog {
            grade: vec![0.0; t.len()],
            headwind_mps: vec![0.0; t.len()],
            time_s: t,
            speed_mps: v,
        };
        let f = fit("synthetic", &log, &options()).unwrap();
        a_in += usize::from((f.a_n.value - A).abs() <= f.a_n.ci95);
        c_in += usize::from((f.c_n_per_mps2.value - C).abs() <= f.c_n_per_mps2.ci95);
    }
    eprintln!("A covered {a_in}/40, C covered {c_in}/40");
    assert!(
        a_in >= 35 && c_in >= 35,
        "A covered {a_in}/40, C covered {c_in}/40"
    );
}

#[test]
fn a_grade_and_a_headwind_are_taken_out() {
    // The same coast on a 1 % downhill into a 3 m/s headwind: the fit must
    // still give the flat, still-air coefficients.
    use tractive_core::util::units::G;
    let (mut t, mut v) = (vec![0.0], vec![30.0_f64]);
    let grade: f64 = -0.01;
    let h = 1e-3;
    while v[v.len() - 1] > 5.0 {
        let mut x = v[v.len() - 1];
        for _ in 0..100 {
            let decel =
                |s: f64| -(A + C * (s + 3.0).powi(2) + MASS * G * grade.atan().sin()) / M_EFF;
            let (k1, k2) = (decel(x), decel(x + 0.5 * h * decel(x)));
            let (k3, k4) = (
                decel(x + 0.5 * h * k2),
                decel(x + h * decel(x + 0.5 * h * k2)),
            );
            x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        t.push(t[t.len() - 1] + 0.1);
        v.push(x);
    }
    let n = t.len();
    let log = CoastLog {
        time_s: t,
        speed_mps: v,
        grade: vec![grade; n],
        headwind_mps: vec![3.0; n],
    };
    let f = fit("windy", &log, &options()).unwrap();
    assert!(
        (f.a_n.value - A).abs() < 0.5 && (f.c_n_per_mps2.value - C).abs() < 0.002,
        "{f:?}"
    );
}

#[test]
fn bad_logs_say_what_is_wrong() {
    let e = read_log("c.csv", "time_s,speed\n0,10\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("speed_kmh"), "{e}");
    let e = read_log("c.csv", "time_s,speed_kmh\n0,100\n0,99\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("c.csv") && e.contains("time_s"), "{e}");
    let log = read_log("c.csv", "time_s,speed_kmh\n0,100\n1,99\n2,98\n").unwrap();
    let e = fit("c.csv", &log, &options()).unwrap_err().to_string();
    assert!(e.contains("usable windows"), "{e}");
}

#[test]
fn a_bad_cell_names_the_file_once_with_its_line_and_column() {
    let e = tractive_studies::coastdown::read_log("l.csv", "time_s,speed_kmh\n0,50\n1,x\n")
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "l.csv, line 3 (data row 2), column 'speed_kmh': 'x' is not a finite number"
    );
    let e = tractive_studies::motor_fit::read_points(
        "p.csv",
        "torque_nm,speed_rpm,elec_power_w\n1,x,3\n",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.starts_with("p.csv, line 2 (data row 1), column 'speed_rpm'"),
        "{e}"
    );
    assert_eq!(e.matches("p.csv").count(), 1, "{e}");
}
