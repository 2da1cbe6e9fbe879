//! The engines against closed-form answers, on core's reference car (no
//! file, no preset): steady road load through the driveline, motor losses
//! and pack, the analytic coast-down, a constant-power discharge, and the
//! energy balance on a synthetic urban trace.

use tractive_core::components::road_load::RoadLoad;
use tractive_core::components::vehicle::AuxLoad;
use tractive_core::reference::{reference_car, reference_car_answers, steady_trace, urban_trace};
use tractive_core::util::units::J_PER_KWH;
use tractive_core::{simulate, Cycle, Environment, SimOptions, SimResult, VehicleParams};

fn run(v: &VehicleParams, c: &Cycle) -> SimResult {
    simulate(v, &Environment::default(), c, &SimOptions::default()).unwrap()
}

fn col(r: &SimResult, name: &str) -> Vec<f64> {
    r.timeseries.as_ref().unwrap().column(name).unwrap()
}

/// At a steady 25 m/s: the wheel force is Crr m g + rho Cd A v^2 / 2, the
/// battery's power that through the driveline, the loss polynomial and the
/// inverter, and the current the smaller root of P = (V - I R) I. Each to
/// 1e-9 relative: the engine computes the same expressions in another order.
#[test]
fn steady_speed_matches_the_hand_computed_road_load_and_powertrain() {
    let a = reference_car_answers();
    let rho = Environment::default().air_density();
    let speed = 25.0;
    let r = run(&reference_car(), &steady_trace(speed, 100));
    let f = a.road_load_n(speed, rho);
    let wheel = col(&r, "wheel_force_n");
    assert!((wheel[50] - f).abs() < 1e-9 * f, "{} vs {f}", wheel[50]);
    let p_bus = a.steady_battery_power_w(speed, rho);
    let p = col(&r, "battery_power_w");
    assert!((p[1] - p_bus).abs() < 1e-9 * p_bus, "{} vs {p_bus}", p[1]);
    let i = a.pack_current_a(p_bus);
    let current = col(&r, "battery_current_a");
    assert!((current[1] - i).abs() < 1e-9 * i, "{} vs {i}", current[1]);
}

/// Coasting with no powertrain on coast-down coefficients: m dv/dt =
/// -(A + C v^2), v(t) = sqrt(A/C) tan(atan(v0 sqrt(C/A)) - sqrt(A C) t / m).
/// The engine's step (mean-speed forces, constant acceleration) is
/// second-order accurate, so the error falls about 4x when the step halves;
/// at 1 s it is a few 1e-4 m/s for this case.
#[test]
fn coast_down_matches_the_analytic_solution() {
    let mut v = reference_car();
    let (a, cc) = (150.0, 0.45);
    v.road_load = RoadLoad::Coastdown {
        a_n: a,
        b_n_per_mps: 0.0,
        c_n_per_mps2: cc,
        test_air_density_kg_m3: None,
    };
    // About 1 rpm: no torque at any road speed, a powertrain that is not there.
    v.motor.max_speed_rad_s = 0.11;
    v.regen.enabled = false;
    let m = v.total_mass_kg();
    let v0 = 30.0;
    let exact = |t: f64| {
        (a / cc).sqrt() * (((v0 * (cc / a).sqrt()).atan()) - (a * cc).sqrt() * t / m).tan()
    };
    let max_err = |dt: f64| {
        let n = (60.0 / dt).round() as usize + 1;
        let time: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
        // The trace asks to hold 30 m/s; the vehicle cannot, and coasts.
        let c = Cycle::new("coast", time.clone(), vec![v0; n]).unwrap();
        let s = col(&run(&v, &c), "speed_kmh");
        time.iter()
            .zip(s)
            .map(|(t, s)| (s / 3.6 - exact(*t)).abs())
            .fold(0.0, f64::max)
    };
    let e1 = max_err(1.0);
    let e_half = max_err(0.5);
    assert!(e1 < 1e-3, "error at 1 s steps: {e1} m/s");
    let order = (e1 / e_half).log2();
    assert!(
        (order - 2.0).abs() < 0.2,
        "convergence order {order} (errors {e1}, {e_half})"
    );
}

/// Parked with a 5 kW heater on the flat-OCV pack: a constant-power
/// discharge, I = (V - sqrt(V^2 - 4 R P)) / 2R, the SOC falling by I t / Q
/// and I^2 R t lost, to 1e-12 (rounding over 3600 steps).
#[test]
fn constant_power_discharge_matches_closed_form() {
    let a = reference_car_answers();
    let mut v = reference_car();
    v.aux_loads = vec![AuxLoad {
        name: "heater".into(),
        power_w: 5000.0,
        ..Default::default()
    }];
    let r = run(&v, &steady_trace(0.0, 3600));
    let i = a.pack_current_a(5000.0);
    let soc = a.initial_soc - i * 3600.0 / a.pack_capacity_c();
    assert!(
        (r.summary.final_soc - soc).abs() < 1e-12,
        "{}",
        r.summary.final_soc
    );
    let loss_kwh = i * i * a.pack_r_ohm() * 3600.0 / J_PER_KWH;
    assert!((r.summary.battery_loss_kwh - loss_kwh).abs() < 1e-12);
}

/// Over traction, regeneration and standstill: the battery's net energy is
/// where it went, to 1e-9 kWh; the kinetic energy is back to zero, and the
/// regenerated energy is positive and less than the braking energy.
#[test]
fn the_energy_balance_closes_on_an_urban_trace() {
    let r = run(&reference_car(), &urban_trace(10));
    let s = &r.summary;
    assert!(
        s.energy_balance_residual_kwh.abs() < 1e-9,
        "{}",
        s.energy_balance_residual_kwh
    );
    assert!(s.kinetic_energy_change_kwh.abs() < 1e-12);
    assert!(s.regen_energy_kwh > 0.0);
    assert!(s.regen_energy_kwh < s.wheel_regen_energy_kwh);
    assert!(
        s.max_speed_deficit_kmh.unwrap() < 1e-9,
        "it follows the trace"
    );
}
