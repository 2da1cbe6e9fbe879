//! Tyre slip and grip (`[vehicle.tyres]`): closed forms, the energy balance
//! with the contact patches' loss, and the columns' consistency.

use tractive_core::components::tyre::{Axle, Surface, TyreParams};
use tractive_core::engine::options::Mode;
use tractive_core::limit::Limit;
use tractive_core::util::units::G;
use tractive_core::{simulate, Environment, SimOptions, SimResult, VehicleParams};

/// Seed 003's van with its Table 1 body on `surface`.
fn van(surface: Surface) -> VehicleParams {
    let mut v = tractive_io::preset("vw_ecrafter_leaf").unwrap();
    v.tyres = Some(TyreParams::new(surface, Axle::Rear, 0.254, 1.0, 1.346));
    v.validate().unwrap();
    v
}

fn udds(v: &VehicleParams) -> SimResult {
    udds_in(v, Mode::QuasiStatic)
}

fn udds_in(v: &VehicleParams, mode: Mode) -> SimResult {
    let c = tractive_io::cycles::bundled("udds").unwrap();
    let opts = SimOptions {
        mode,
        ..SimOptions::default()
    };
    simulate(v, &Environment::default(), &c, &opts).unwrap()
}

fn col(r: &SimResult, name: &str) -> Vec<f64> {
    r.timeseries.as_ref().unwrap().column(name).unwrap()
}

/// The whole balance, with the slip's loss among the flows: 1e-9 of the
/// throughput is far above rounding and far below the slip's share (about
/// 2 % of the net energy here), so leaving the slip out fails it.
#[test]
fn the_energy_balance_closes_with_the_contact_patches_loss() {
    let r = udds(&van(Surface::DryTarmac));
    let s = &r.summary;
    let t = s.tyres.as_ref().unwrap();
    let parts = s.rolling_resistance_energy_kwh
        + s.aero_drag_energy_kwh
        + s.motor_loss_kwh
        + s.inverter_loss_kwh
        + s.driveline_loss_kwh
        + t.tyre_slip_loss_kwh
        + s.aux_energy_kwh
        + s.friction_brake_energy_kwh
        + s.kinetic_energy_change_kwh
        + s.potential_energy_change_kwh;
    let scale = s.battery_energy_out_kwh + s.battery_energy_in_kwh;
    assert!((s.battery_net_energy_kwh - parts).abs() < 1e-9 * scale);
    assert!(t.tyre_slip_loss_kwh > 0.005 * s.battery_net_energy_kwh);
    // The same van on rigid wheels uses less: the slip turns its motor faster
    // for the same torque.
    let rigid = udds(&tractive_io::preset("vw_ecrafter_leaf").unwrap()).summary;
    assert!(s.battery_net_energy_kwh > rigid.battery_net_energy_kwh + 0.5 * t.tyre_slip_loss_kwh);
    assert!(rigid.tyres.is_none());
    // Dry tarmac carries every UDDS step.
    assert_eq!(t.time_traction_limited_s, 0.0);
}

/// Row by row: the driven axle carries the wheel force at the recorded slip
/// (the Magic Formula of the recorded load), the load is seed 002's
/// transfer, the loss is force x speed x slip, and the motor's speed (derived
/// from the wheels') makes the motor loss column sum to the summary's.
#[test]
fn each_row_is_the_magic_formula_at_its_slip_and_load() {
    let v = van(Surface::DryTarmac);
    let tyres = v.tyres.as_ref().unwrap().model();
    let r = udds(&v);
    let (slip, load, loss) = (
        col(&r, "slip_ratio"),
        col(&r, "driven_axle_load_n"),
        col(&r, "tyre_slip_loss_w"),
    );
    let (force, speed, accel) = (
        col(&r, "wheel_force_n"),
        col(&r, "speed_kmh"),
        col(&r, "acceleration_mps2"),
    );
    let (aero, friction) = (col(&r, "force_aero_n"), col(&r, "friction_brake_power_w"));
    let m = v.total_mass_kg();
    let mut driving = 0;
    for k in 1..slip.len() {
        let moving = speed[k - 1] > 0.0 && speed[k] > 0.0;
        if speed[k - 1] == 0.0 && speed[k] == 0.0 {
            // Standing: the static share, no slip.
            assert!((load[k] - m * G / 2.346).abs() < 1e-6 * load[k] && slip[k] == 0.0);
        }
        if !moving {
            continue;
        }
        let expected = (1.0 * m * G + 0.254 * (m * accel[k] + aero[k])) / 2.346;
        assert!((load[k] - expected).abs() < 1e-6 * expected, "row {k}");
        if force[k] > 0.0 {
            driving += 1;
            let ratio = tyres.formula.force_ratio(slip[k]);
            assert!(
                (ratio * load[k] - force[k]).abs() < 1e-6 * force[k],
                "row {k}"
            );
            let v_mean = 0.5 * (speed[k - 1] + speed[k]) / 3.6;
            assert!((loss[k] - force[k] * v_mean * slip[k]).abs() < 1e-6 * loss[k].max(1e-3));
        } else if friction[k] == 0.0 && force[k] < 0.0 {
            // All of the braking on the motor's axle: negative slip.
            assert!(slip[k] < 0.0, "row {k}");
        }
    }
    assert!(driving > 400, "{driving}");
    let motor_loss_j: f64 = col(&r, "motor_loss_w").iter().skip(1).sum();
    let s = &r.summary;
    assert!((motor_loss_j / 3.6e6 - s.motor_loss_kwh).abs() < 1e-9 * s.motor_loss_kwh);
}

/// On ice the regeneration is held to the rear tyres' grip, the friction
/// brakes take the rest, and the van falls behind the UDDS (it does not stop).
#[test]
fn on_ice_grip_limits_driving_and_regeneration() {
    let dry = udds(&van(Surface::DryTarmac)).summary;
    let r = udds(&van(Surface::Ice));
    let s = &r.summary;
    let t = s.tyres.as_ref().unwrap();
    let peak = van(Surface::Ice).tyres.unwrap().model().peak_slip;
    assert!(t.time_traction_limited_s > 100.0, "{t:?}");
    assert!(t.max_slip_ratio <= peak * (1.0 + 1e-12) && t.min_slip_ratio >= -peak * (1.0 + 1e-12));
    assert!(s.friction_brake_energy_kwh > 2.0 * dry.friction_brake_energy_kwh);
    assert!(s.regen_energy_kwh < dry.regen_energy_kwh);
    assert!(
        s.max_speed_deficit_kmh.unwrap() > 5.0
            && s.distance_km > 0.5 * s.trace_distance_km.unwrap()
    );
    let codes = col(&r, "limit_code");
    assert!(codes.contains(&(Limit::Traction as u8 as f64)));
}

/// The dynamic engine carries the same tyres with quasi-steady slip at its
/// driver step: on dry tarmac they cost the same energy over rigid wheels as
/// in the quasi-static engine (within 5 %: the engines' motors differ, the
/// dq machine against its map, and the driver tracks within half a km/h),
/// the balance closes as tightly as on rigid wheels, and a rigid run is the
/// one it always was.
#[test]
fn dynamic_mode_costs_the_same_slip_and_closes_its_balance() {
    let rigid_v = tractive_io::preset("vw_ecrafter_leaf").unwrap();
    let cost = |mode: Mode| {
        let with = udds_in(&van(Surface::DryTarmac), mode).summary;
        let without = udds_in(&rigid_v, mode).summary;
        (
            with.battery_net_energy_kwh - without.battery_net_energy_kwh,
            with,
        )
    };
    let (qs_cost, qs) = cost(Mode::QuasiStatic);
    let (dyn_cost, dynamic) = cost(Mode::Dynamic);
    assert!(
        (dyn_cost / qs_cost - 1.0).abs() < 0.05,
        "{dyn_cost} vs {qs_cost} kWh"
    );
    let (qs_t, dyn_t) = (qs.tyres.unwrap(), dynamic.tyres.clone().unwrap());
    assert!((dyn_t.tyre_slip_loss_kwh / qs_t.tyre_slip_loss_kwh - 1.0).abs() < 0.03);
    let scale = dynamic.battery_energy_out_kwh + dynamic.battery_energy_in_kwh;
    assert!(dynamic.energy_balance_residual_kwh.abs() < 2e-5 * scale);
    assert!(dynamic.dynamic.unwrap().max_tracking_error_kmh.unwrap() < 2.0);
}

/// On ice the dynamic van's traction control holds the wheel force to the
/// rear tyres' grip in every driving row (the row's mean force against the
/// grip at its end load: 2 % for the load's change within the step), uses
/// most of it while limited, and falls behind like the quasi-static van.
#[test]
fn dynamic_mode_on_ice_drives_at_the_grip() {
    let v = van(Surface::Ice);
    let d = v.tyres.as_ref().unwrap().model().formula.d;
    let r = udds_in(&v, Mode::Dynamic);
    let s = &r.summary;
    let (force, load, brake, limit) = (
        col(&r, "wheel_force_n"),
        col(&r, "driven_axle_load_n"),
        col(&r, "friction_brake_power_w"),
        col(&r, "limit_code"),
    );
    let mut at_grip = 0;
    for k in 1..force.len() {
        if brake[k] == 0.0 && force[k] > 0.0 {
            assert!(
                force[k] <= 1.02 * d * load[k],
                "row {k}: {} > {}",
                force[k],
                d * load[k]
            );
            if limit[k] == Limit::Traction as u8 as f64 && force[k] > 0.9 * d * load[k] {
                at_grip += 1;
            }
        }
    }
    assert!(at_grip > 100, "{at_grip}");
    let scale = s.battery_energy_out_kwh + s.battery_energy_in_kwh;
    assert!(s.energy_balance_residual_kwh.abs() < 2e-5 * scale);
    let qs = udds(&v).summary;
    assert!(
        (s.distance_km / qs.distance_km - 1.0).abs() < 0.02,
        "{} vs {}",
        s.distance_km,
        qs.distance_km
    );
}

/// Seed 003's ramp test as bundled: the van in dynamic mode follows the ramp
/// to 20 km/h on its tyres, slipping forward only (it never brakes), and its
/// driver's indices are reported.
#[test]
fn the_bundled_seed_003_ramp_runs_on_its_tyres() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/scenarios/seed003_ramp.toml");
    let sc = tractive_io::load_file(&path, &Default::default()).unwrap();
    let s = sc.run().unwrap().summary;
    let t = s.tyres.unwrap();
    let d = s.dynamic.unwrap();
    assert!(t.max_slip_ratio > 0.0 && t.min_slip_ratio == 0.0, "{t:?}");
    assert!(
        d.max_tracking_error_kmh.unwrap() < 1.0 && d.iae_m.unwrap() > 0.0,
        "{d:?}"
    );
    assert!((s.distance_km - s.trace_distance_km.unwrap()).abs() < 1e-3);
}
