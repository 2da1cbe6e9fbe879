//! The body's pitch on its suspension (seed 002 eq. 32,
//! `[vehicle.tyres.suspension]`), in both engines: the steady angle and load
//! transfer by hand, the lag of the transfer at a launch and its effect on
//! grip, and a rigid body's run unchanged.

use tractive_core::components::suspension::SuspensionParams;
use tractive_core::components::tyre::{Axle, Surface, TyreParams};
use tractive_core::engine::options::Mode;
use tractive_core::util::units::G;
use tractive_core::{simulate, Cycle, Environment, SimOptions, SimResult, VehicleParams};

/// Seed 003's van with its Table 1 body (0.254 m high, axles 1 m and
/// 1.346 m from the centre of gravity, rear drive) on `surface`; with a
/// suspension of 1.3 Hz front and 1.5 Hz rear ride, damping ratio 0.3.
fn van(surface: Surface, sprung: bool) -> VehicleParams {
    let mut v = tractive_io::preset("vw_ecrafter_leaf").unwrap();
    let mut t = TyreParams::new(surface, Axle::Rear, 0.254, 1.0, 1.346);
    if sprung {
        t.suspension = Some(SuspensionParams {
            front_rate_n_per_m: 133_000.0,
            rear_rate_n_per_m: 133_000.0,
            pitch_damping_ratio: 0.3,
            pitch_inertia_kg_m2: None,
        });
    }
    v.tyres = Some(t);
    v.validate().unwrap();
    v
}

/// At rest for 10 s, 1 m/s^2 up to 15 m/s (25 s), then 35 s at that speed.
fn launch() -> Cycle {
    let time: Vec<f64> = (0..=60).map(f64::from).collect();
    let speed = time
        .iter()
        .map(|&t: &f64| (t - 10.0).clamp(0.0, 15.0))
        .collect();
    Cycle::new("launch", time, speed).unwrap()
}

fn run(v: &VehicleParams, c: &Cycle, mode: Mode) -> SimResult {
    let opts = SimOptions {
        mode,
        ..SimOptions::default()
    };
    simulate(v, &Environment::default(), c, &opts).unwrap()
}

fn col(r: &SimResult, name: &str) -> Vec<f64> {
    r.timeseries.as_ref().unwrap().column(name).unwrap()
}

/// Held long enough, the pitch settles where K theta = h F_x and the
/// transfer is the rigid body's h F_x / L (eqs. 29-30), F_x = m a + F_drag
/// on the level. By hand for the van: K = L^2 k_f k_r / (k_f + k_r) =
/// 2.346^2 x 66 500 = 366 000 N m/rad; accelerating at 1 m/s^2, F_x is
/// 3500 N plus the drag, about 0.14 deg nose up and 390 N more on the rear.
/// Both engines, against the row's own mean acceleration and drag: the
/// quasi-static one within 6e-4 of the transfer (the drag rises by about 26
/// N/s at the end of the ramp and the pitch lags it by 2 zeta / w_n = 0.07 s,
/// 5e-4 of F_x; settled at cruise it is exact to 1e-10), the dynamic one
/// within 1 %: its driver holds the trace's acceleration to a few per cent
/// from driver step to driver step, and the row's acceleration is a mean.
#[test]
fn a_held_acceleration_settles_at_the_angle_and_transfer_by_hand() {
    let v = van(Surface::DryTarmac, true);
    let p = v.tyres.as_ref().unwrap().pitch(v.total_mass_kg()).unwrap();
    let k = 2.346f64.powi(2) * 133_000.0 / 2.0;
    assert!((p.stiffness / k - 1.0).abs() < 1e-12);
    let m = v.total_mass_kg();
    for (mode, tol) in [(Mode::QuasiStatic, 6e-4), (Mode::Dynamic, 1e-2)] {
        let r = run(&v, &launch(), mode);
        let time = col(&r, "time_s");
        let (pitch, load) = (col(&r, "pitch_rad"), col(&r, "driven_axle_load_n"));
        let (accel, aero) = (col(&r, "acceleration_mps2"), col(&r, "force_aero_n"));
        for at in [24.0, 34.0, 59.0] {
            let i = time.iter().position(|t| *t == at).unwrap();
            let force = m * accel[i] + aero[i];
            let angle = 0.254 * force / k;
            let rear = m * G * 1.0 / 2.346 + 0.254 * force / 2.346;
            assert!(
                (pitch[i] - angle).abs() < tol * 0.254 * (m + aero[i]) / k,
                "{mode:?} t {at}: {} against {angle} rad",
                pitch[i]
            );
            assert!(
                (load[i] - rear).abs() < tol * 0.254 * (m + aero[i]) / 2.346,
                "{mode:?} t {at}: {} against {rear} N",
                load[i]
            );
        }
        // Accelerating: nose up by a few tenths of a degree.
        let i = time.iter().position(|t| *t == 24.0).unwrap();
        assert!(pitch[i].to_degrees() > 0.12 && pitch[i].to_degrees() < 0.17);
        // At rest before the launch: settled, level.
        assert_eq!(pitch[5], 0.0);
    }
}

/// At the launch the springs have not yet moved the load: the first second's
/// mean rear load lies below the rigid body's (the transfer lags, then
/// overshoots), and the balance closes as tightly as without the pitch.
#[test]
fn the_transfer_lags_at_a_launch_and_the_balance_still_closes() {
    let c = launch();
    let sprung = run(&van(Surface::DryTarmac, true), &c, Mode::QuasiStatic);
    let rigid = run(&van(Surface::DryTarmac, false), &c, Mode::QuasiStatic);
    let (ls, lr) = (
        col(&sprung, "driven_axle_load_n"),
        col(&rigid, "driven_axle_load_n"),
    );
    let static_load = lr[5];
    // Row 11 is the launch's first second.
    assert!(ls[11] < lr[11] && ls[11] > static_load);
    let s = &sprung.summary;
    let scale = s.battery_energy_out_kwh + s.battery_energy_in_kwh;
    assert!(s.energy_balance_residual_kwh.abs() < 1e-9 * scale);
    // Settled again while cruising: the two bodies agree.
    let last = ls.len() - 1;
    assert!((ls[last] - lr[last]).abs() < 1e-6 * lr[last]);
}

/// On ice the lagging transfer costs grip at the launch: the rear tyres of
/// the pitching van hold less force in the first second than the rigid
/// van's, so it falls further behind there.
#[test]
fn on_ice_the_lag_costs_grip_at_the_launch() {
    let c = launch();
    let sprung = run(&van(Surface::Ice, true), &c, Mode::QuasiStatic);
    let rigid = run(&van(Surface::Ice, false), &c, Mode::QuasiStatic);
    let (fs, fr) = (col(&sprung, "wheel_force_n"), col(&rigid, "wheel_force_n"));
    assert!(fs[11] < fr[11], "{} against {}", fs[11], fr[11]);
    let (ds, dr) = (col(&sprung, "speed_kmh"), col(&rigid, "speed_kmh"));
    assert!(ds[11] < dr[11]);
}

/// A body without a suspension records no pitch columns, and a bad rate is
/// refused at its key.
#[test]
fn the_pitch_columns_come_with_the_suspension_and_its_keys_are_checked() {
    let r = run(
        &van(Surface::DryTarmac, false),
        &launch(),
        Mode::QuasiStatic,
    );
    assert!(r.timeseries.as_ref().unwrap().column("pitch_rad").is_none());
    let mut v = van(Surface::DryTarmac, true);
    v.tyres
        .as_mut()
        .unwrap()
        .suspension
        .as_mut()
        .unwrap()
        .rear_rate_n_per_m = -5.0;
    let e = v.validate().unwrap_err();
    assert_eq!(e.field, "tyres.suspension.rear_rate_n_per_m");
}

/// The bundled seed-002 scenario: on the US06 the front-drive car pitches
/// nose up launching and down braking, by under a degree either way (its
/// +-2.5 m/s^2 over K = 190 kN m/rad), and the front axle gains load
/// braking (the transfer toward the front) beyond its static share.
#[test]
fn the_bundled_seed002_scenario_pitches_both_ways_within_a_degree() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/scenarios/seed002_pitch.toml");
    let sc = tractive_io::load_file(&path, &Default::default()).unwrap();
    let r = sc.run().unwrap();
    let pitch = col(&r, "pitch_rad");
    let (lo, hi) = pitch
        .iter()
        .fold((0.0f64, 0.0f64), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    assert!(hi.to_degrees() > 0.5 && hi.to_degrees() < 1.0, "{hi}");
    assert!(lo.to_degrees() < -0.5 && lo.to_degrees() > -1.0, "{lo}");
    let load = col(&r, "driven_axle_load_n");
    let v = &sc.vehicle;
    let static_front = v.total_mass_kg() * G * 1.5 / 2.7;
    assert!(load.iter().any(|l| *l > 1.05 * static_front));
}
