//! Performance tests against closed form.

use tractive_core::components::motor::MotorLosses;
use tractive_core::components::road_load::RoadLoad;
use tractive_core::components::tyre::{Axle, Surface, TyreParams};
use tractive_core::limit::Limit;
use tractive_core::procedures::perf::performance;
use tractive_core::util::units::G;
use tractive_core::{Environment, VehicleParams};

/// The bench car's motor as the closed forms below take it: 100 N m and
/// 4.2 kW, no losses, up to 10 000 rad/s (the preset derives its own from
/// its BLDC machine).
fn ideal_motor(v: &mut VehicleParams) {
    v.motor.peak_torque_nm = 100.0;
    v.motor.peak_power_w = 4200.0;
    v.motor.regen_peak_torque_nm = None;
    v.motor.regen_peak_power_w = None;
    v.motor.inverter_efficiency = 1.0;
    v.motor.losses = MotorLosses::ConstantEfficiency { efficiency: 1.0 };
    v.motor.max_speed_rad_s = 10_000.0;
}

/// No road load, no losses, no battery current limit, a motor of `power_w`
/// up to 10 000 rad/s: the acceleration is the motor's torque (or the
/// tyres' grip) alone.
fn frictionless(v: &mut VehicleParams, power_w: f64) {
    ideal_motor(v);
    v.road_load = RoadLoad::Physical {
        crr: 0.0,
        cd: 0.0,
        frontal_area_m2: 0.0,
    };
    v.motor.peak_power_w = power_w;
    v.battery.max_discharge_current_a = None;
    v.aux_loads.clear();
}

/// No road load, no losses, a constant 100 N m through a 0.278 m wheel on 200
/// kg: a = 360 N / 200 kg = 1.8 m/s^2 exactly, so 0-100 km/h takes
/// 27.78 / 1.8 s and 400 m takes sqrt(2 x 400 / 1.8) s. The engine's steps are
/// exact for constant acceleration; the crossings are interpolated within a
/// 0.01 s step, so 1 ms is a generous bound.
#[test]
fn constant_force_acceleration_matches_closed_form() {
    let mut v = tractive_io::preset("bench_light_ev").unwrap();
    frictionless(&mut v, 1e6);
    let a = 100.0 / 0.278 / 200.0;
    let p = performance(&v, &Environment::default(), 0.0, 50.0).unwrap();
    let t100 = (100.0 / 3.6) / a;
    assert!(
        (p.t_0_100_kmh_s.unwrap() - t100).abs() < 1e-3,
        "{:?} vs {t100}",
        p.t_0_100_kmh_s
    );
    assert!((p.t_0_50_kmh_s.unwrap() - t100 / 2.0).abs() < 1e-3);
    let t400 = (2.0 * 400.0 / a).sqrt();
    assert!(
        (p.t_400_m_s.unwrap() - t400).abs() < 1e-3,
        "{:?} vs {t400}",
        p.t_400_m_s
    );
    assert_eq!(
        p.acceleration_limit,
        tractive_core::limit::Limit::MotorTorque
    );
}

/// Top speed where motor power meets the road load, and gradeability where the
/// peak torque meets m g sin: both from the same physics by hand.
#[test]
fn top_speed_and_gradeability_follow_the_force_balance() {
    let mut v = tractive_io::preset("bench_light_ev").unwrap();
    ideal_motor(&mut v);
    v.battery.max_discharge_current_a = None;
    v.aux_loads.clear();
    let env = Environment {
        air_density_kg_m3: Some(1.2),
        ..Default::default()
    };
    let p = performance(&v, &env, 0.0, 20.0).unwrap();
    // 4.2 kW = (0.01 x 200 x g + 0.5 x 1.2 x 0.3 x 0.9 v^2) v
    let f = |s: f64| (0.01 * 200.0 * 9.80665 + 0.5 * 1.2 * 0.3 * 0.9 * s * s) * s - 4200.0;
    let (mut lo, mut hi) = (1.0, 100.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            hi = mid
        } else {
            lo = mid
        }
    }
    assert!(
        (p.top_speed_kmh - lo * 3.6).abs() < 0.05,
        "{} vs {}",
        p.top_speed_kmh,
        lo * 3.6
    );
    // Holding 20 km/h: the wheel force is the smaller of peak torque and power, against
    // rolling (cos), aero and grade (sin); the bisection's grade is within 0.01 %.
    let s = 20.0 / 3.6;
    let force = (100.0f64 / 0.278).min(4200.0 / s) - 0.5 * 1.2 * 0.3 * 0.9 * s * s;
    let (mut glo, mut ghi) = (0.0, 0.5);
    for _ in 0..60 {
        let g: f64 = 0.5 * (glo + ghi);
        let cos = 1.0 / (1.0 + g * g).sqrt();
        if 200.0 * 9.80665 * (0.01 * cos + g * cos) <= force {
            glo = g
        } else {
            ghi = g
        }
    }
    assert!(
        (p.max_grade_at_speed_pct - 100.0 * glo).abs() < 0.02,
        "{} vs {}",
        p.max_grade_at_speed_pct,
        100.0 * glo
    );
}

/// On ice, with no road load and a motor far stronger than the grip, the van
/// accelerates at the rear tyres' peak force: m_eff a = D F_z with the rear
/// load (a_f m g + h m a) / L, so a = D a_f m g / L / (m_eff - D h m / L).
/// The engine's step is exact for constant acceleration and the crossing is
/// interpolated within a 0.01 s step, so 1 ms bounds the time to 40 km/h.
#[test]
fn grip_limited_acceleration_matches_closed_form() {
    let mut v = tractive_io::preset("vw_ecrafter_leaf").unwrap();
    v.tyres = Some(TyreParams::new(Surface::Ice, Axle::Rear, 0.254, 1.0, 1.346));
    frictionless(&mut v, 1e7);
    v.motor.peak_torque_nm = 1e4;
    v.battery.max_discharge_power_w = None;
    let (m, m_eff) = (v.total_mass_kg(), v.effective_mass_kg());
    let (d, a_f, h, l) = (0.1, 1.0, 0.254, 2.346);
    let a = d * a_f * m * G / l / (m_eff - d * h * m / l);
    let p = performance(&v, &Environment::default(), 0.0, 50.0).unwrap();
    let t40 = (40.0 / 3.6) / a;
    let got = p.t_0_40_kmh_s.unwrap();
    assert!((got - t40).abs() < 1e-3, "{got} s vs {t40} s");
    assert_eq!(p.acceleration_limit, Limit::Traction);
    // On the level the grip, not the motor, also caps the steepest start.
    let dry = {
        let mut w = v.clone();
        w.tyres.as_mut().unwrap().surface = Surface::DryTarmac;
        performance(&w, &Environment::default(), 0.0, 50.0).unwrap()
    };
    assert!(p.max_grade_from_standstill_pct < dry.max_grade_from_standstill_pct);
}
