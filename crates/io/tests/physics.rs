//! Physics invariants and closed-form reference cases, over the real presets.

use tractive_core::components::battery::CellModel;
use tractive_core::util::units::{G, J_PER_KWH};
use tractive_core::{simulate, Cycle, Environment, SimOptions, SimResult, VehicleParams};
use tractive_io::{cycles, presets};

fn preset(name: &str) -> VehicleParams {
    tractive_io::preset(name).unwrap()
}

fn run(v: &VehicleParams, env: &Environment, c: &Cycle) -> SimResult {
    simulate(v, env, c, &SimOptions::default()).unwrap()
}

/// A scenario from TOML text (cycle paths relative to the working directory).
fn scenario(text: &str) -> Result<tractive_io::Scenario, tractive_io::ScenarioError> {
    tractive_io::load_str(
        "<test>",
        text,
        std::path::Path::new("."),
        &Default::default(),
    )
}

/// One of the bundled scenarios in `data/scenarios`.
fn bundled_scenario(file: &str) -> tractive_io::Scenario {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/scenarios")
        .join(file);
    tractive_io::load_file(&path, &Default::default()).unwrap()
}

fn col(r: &SimResult, name: &str) -> Vec<f64> {
    r.timeseries.as_ref().unwrap().column(name).unwrap()
}

/// The invariants every run must satisfy.
fn check_invariants(v: &VehicleParams, c: &Cycle, r: &SimResult) {
    let s = &r.summary;
    let label = format!("{} on {}", v.name, c.name);
    // Energy balance: battery terminal energy = road load + every loss + aux +
    // friction brakes + change in kinetic and potential energy. 1e-6 relative
    // is far above f64 rounding over ~2000 steps (~1e-13) and far below any
    // modelling term, so a missing or double-counted flow fails it.
    let parts = s.rolling_resistance_energy_kwh
        + s.aero_drag_energy_kwh
        + s.motor_loss_kwh
        + s.inverter_loss_kwh
        + s.driveline_loss_kwh
        + s.aux_energy_kwh
        + s.friction_brake_energy_kwh
        + s.kinetic_energy_change_kwh
        + s.potential_energy_change_kwh;
    let scale = s.battery_energy_out_kwh + s.battery_energy_in_kwh;
    assert!(
        (s.battery_net_energy_kwh - parts).abs() <= 1e-6 * scale.max(1e-9),
        "{label}: battery {} kWh vs accounted {parts} kWh",
        s.battery_net_energy_kwh
    );
    // The summary's kinetic energy change comes from the end speeds; the
    // inertial force times the distance of each step must add up to it.
    let speed = col(r, "speed_kmh");
    let v0 = speed[0] / 3.6;
    let v1 = speed[speed.len() - 1] / 3.6;
    let dke = 0.5 * v.effective_mass_kg() * (v1 * v1 - v0 * v0) / J_PER_KWH;
    assert!(
        (s.kinetic_energy_change_kwh - dke).abs() <= 1e-9 * (1.0 + dke.abs()),
        "{label}: KE {dke}"
    );
    let (inertia, dist) = (col(r, "force_inertia_n"), col(r, "distance_m"));
    let work: f64 = (1..dist.len())
        .map(|k| inertia[k] * (dist[k] - dist[k - 1]))
        .sum::<f64>()
        / J_PER_KWH;
    let scale_ke =
        0.5 * v.effective_mass_kg() * speed.iter().fold(0.0f64, |m, x| m.max(x / 3.6)).powi(2)
            / J_PER_KWH;
    assert!(
        (work - dke).abs() <= 1e-9 * scale_ke.max(1e-9) * dist.len() as f64,
        "{label}: inertial work {work} vs KE {dke}"
    );
    // The wheels: traction minus regeneration at the wheel equals road work.
    let wheel =
        s.wheel_traction_energy_kwh - s.wheel_regen_energy_kwh - s.friction_brake_energy_kwh;
    let road = s.rolling_resistance_energy_kwh
        + s.aero_drag_energy_kwh
        + s.kinetic_energy_change_kwh
        + s.potential_energy_change_kwh;
    assert!(
        (wheel - road).abs() <= 1e-6 * scale.max(1e-9),
        "{label}: wheel {wheel} vs road {road}"
    );
    // Inside the cells: OCV x I = terminal power + heat + power into the RC
    // branches or the polarisation, every step.
    let ts = r.timeseries.as_ref().unwrap();
    let column = |name: &str| ts.column(name).unwrap();
    let (i, ocv, p) = (
        column("battery_current_a"),
        column("battery_ocv_v"),
        column("battery_power_w"),
    );
    let (loss, stored) = (column("battery_loss_w"), column("battery_stored_power_w"));
    // Rint's one-way efficiency: the cells give I / eta or take I eta.
    let eta = match &v.battery.cell {
        CellModel::Rint(c) => c.efficiency,
        _ => 1.0,
    };
    for k in 1..i.len() {
        let chemical = i[k] * if i[k] >= 0.0 { 1.0 / eta } else { eta };
        let lhs = ocv[k] * chemical;
        let residual = lhs - loss[k] - stored[k] - p[k];
        assert!(
            residual.abs() <= 1e-6 * lhs.abs().max(1.0),
            "{label}: step {k}: residual {residual} W"
        );
    }
    // No power from nothing: every loss and brake term is non-negative.
    for name in [
        "motor_loss_w",
        "inverter_loss_w",
        "driveline_loss_w",
        "battery_loss_w",
        "friction_brake_power_w",
        "regen_power_w",
    ] {
        assert!(
            col(r, name).iter().all(|x| *x >= -1e-9),
            "{label}: negative {name}"
        );
    }
    // SOC stays within [soc_min, soc_max]: traction stops at soc_min; only the
    // auxiliary loads keep drawing there, at most aux power x duration at the
    // lowest terminal voltage.
    let b = &v.battery;
    let cap_ah = b.capacity_c() / 3600.0;
    let aux_ah = v.aux_power_w() * s.duration_s / 3600.0 / s.min_battery_voltage_v.max(1.0);
    let peukert = b.peukert.as_ref().map_or(1.0, |p| {
        (s.max_battery_current_a / p.reference_current_a)
            .max(1.0)
            .powf(p.exponent - 1.0)
    });
    for soc in &col(r, "soc_pct") {
        assert!(
            *soc <= 100.0 * b.soc_max.max(b.initial_soc) + 1e-9,
            "{label}: SOC {soc}"
        );
        assert!(
            *soc >= 100.0 * (b.soc_min - 1.001 * peukert * aux_ah / cap_ah) - 1e-9,
            "{label}: SOC {soc}"
        );
    }
    // Coulomb counting agrees with the charge totals (Peukert only makes SOC
    // fall faster; Rint's efficiency takes out / eta and stores in x eta).
    let eta = match &b.cell {
        CellModel::Rint(c) => c.efficiency,
        _ => 1.0,
    };
    let expect = b.initial_soc - (s.charge_out_ah / eta - s.charge_in_ah * eta) / cap_ah;
    if b.peukert.is_none() && b.thermal.is_none() {
        assert!(
            (s.final_soc - expect).abs() < 1e-9,
            "{label}: SOC {} vs {expect}",
            s.final_soc
        );
    } else {
        assert!(
            s.final_soc <= expect + 1e-9,
            "{label}: SOC {} above {expect}",
            s.final_soc
        );
    }
    // Regeneration never exceeds the charge limits.
    if let Some(max_i) = b.max_charge_current_a {
        assert!(
            i.iter().all(|x| *x >= -max_i * (1.0 + 1e-9)),
            "{label}: charge current over {max_i} A"
        );
    }
    if let Some(max_p) = b.max_charge_power_w {
        assert!(
            p.iter().all(|x| *x >= -max_p * (1.0 + 1e-9)),
            "{label}: charge power over {max_p} W"
        );
    }
    // Never faster than the trace.
    let target = col(r, "target_speed_kmh");
    assert!(
        speed.iter().zip(&target).all(|(a, t)| *a <= *t + 1e-9),
        "{label}: ahead of trace"
    );
    assert!(s.max_speed_deficit_kmh.unwrap() >= 0.0 && s.distance_lost_km.unwrap() >= -1e-12);
    assert!(s.battery_saturated_steps == 0, "{label}: battery saturated");
}

#[test]
fn energy_balance_closes_on_every_preset_and_cycle() {
    let env = Environment::default();
    for name in presets::names() {
        let v = preset(name);
        for cname in cycles::bundled_names() {
            let c = cycles::bundled(cname).unwrap();
            check_invariants(&v, &c, &run(&v, &env, &c));
        }
    }
}

#[test]
fn energy_balance_closes_with_grade_wind_and_cold_air() {
    let env = Environment {
        ambient_temp_k: 263.15,
        altitude_m: 1500.0,
        headwind_mps: 5.0,
        ..Default::default()
    };
    let base = cycles::bundled("wltc_class3b").unwrap();
    // A rolling road: elevation as a sine of distance, +-30 m.
    let d = tractive_core::cycle::cumulative_distance(base.time_s(), base.speed_mps());
    let h: Vec<f64> = d.iter().map(|x| 30.0 * (x / 1500.0).sin()).collect();
    let hilly = base.clone().with_elevation(&h).unwrap();
    for name in presets::names() {
        let v = preset(name);
        let r = run(&v, &env, &hilly);
        check_invariants(&v, &hilly, &r);
        // A vehicle that follows the trace climbs exactly the profile's net height.
        if r.summary.distance_lost_km.unwrap().abs() < 1e-12 {
            let dpe = v.total_mass_kg() * G * (h[h.len() - 1] - h[0]) / J_PER_KWH;
            assert!(
                (r.summary.potential_energy_change_kwh - dpe).abs() < 1e-9,
                "{name}: PE {dpe}"
            );
        }
    }
}

/// A full battery on a long steep descent: no regeneration is allowed, so the
/// friction brakes hold the trace, and the run finishes.
#[test]
fn full_battery_on_a_steep_downhill_finishes_on_the_friction_brakes() {
    let mut v = preset("nissan_leaf_2013");
    v.battery.initial_soc = 1.0;
    let c = cycles::bundled("udds").unwrap();
    let env = Environment {
        grade_pct: Some(-8.0),
        ..Default::default()
    };
    let r = run(&v, &env, &c);
    check_invariants(&v, &c, &r);
    assert_eq!(r.summary.battery_energy_in_kwh, 0.0);
    assert!(r.summary.friction_brake_energy_kwh > 1.0);
    assert_eq!(r.summary.max_speed_deficit_kmh.unwrap(), 0.0);
    // Falling 8 % over 12 km releases m g h of potential energy.
    let h = 11990.2 * 0.08 / (1.0f64 + 0.0064).sqrt();
    assert!(
        (r.summary.potential_energy_change_kwh + v.total_mass_kg() * G * h / J_PER_KWH).abs()
            < 1e-3
    );
}

/// A motor far too small for the cycle: the vehicle falls behind, reports it, and finishes.
#[test]
fn undersized_motor_falls_behind_and_reports_the_shortfall() {
    let mut v = preset("nissan_leaf_2013");
    v.motor.peak_power_w = 8e3;
    let c = cycles::bundled("us06").unwrap();
    let r = run(&v, &Environment::default(), &c);
    check_invariants(&v, &c, &r);
    let s = &r.summary;
    assert!(
        s.max_speed_deficit_kmh.unwrap() > 20.0,
        "{:?}",
        s.max_speed_deficit_kmh
    );
    assert!(s.time_below_trace_s.unwrap() > 100.0);
    assert!(s.distance_lost_km.unwrap() > 1.0);
    assert!(s.time_motor_limited_s > 100.0);
    assert!(
        (s.trace_distance_km.unwrap() - s.distance_km - s.distance_lost_km.unwrap()).abs() < 1e-12
    );
    // Where it is limited, the motor runs on its power envelope.
    let p = col(&r, "motor_mech_power_w");
    assert!(p.iter().cloned().fold(0.0, f64::max) <= 8e3 * (1.0 + 1e-9));
}

/// A hill the motor cannot climb: the vehicle stops and stays, the run finishes.
#[test]
fn impossible_hill_stops_the_vehicle_without_aborting() {
    let mut v = preset("bench_light_ev");
    v.motor.peak_torque_nm = 20.0;
    let c = cycles::bundled("ece15").unwrap();
    let env = Environment {
        grade_pct: Some(40.0),
        ..Default::default()
    };
    let r = run(&v, &env, &c);
    check_invariants(&v, &c, &r);
    assert!(r.summary.distance_km < 0.05, "{}", r.summary.distance_km);
    assert!(r.summary.max_speed_deficit_kmh.unwrap() > 45.0);
}

/// An empty battery: no traction power below soc_min; the vehicle coasts and the run finishes.
#[test]
fn empty_battery_gives_no_traction() {
    let mut v = preset("bradley_muev");
    v.battery.initial_soc = v.battery.soc_min;
    v.regen.enabled = false;
    let c = cycles::bundled("ece15").unwrap();
    let r = run(&v, &Environment::default(), &c);
    assert_eq!(r.summary.distance_km, 0.0);
    assert!(r.summary.time_battery_limited_s > 100.0, "{:?}", r.summary);
}

/// Constant speed on the flat: the wheel force is crr m g + 1/2 rho cd A v^2,
/// and the battery power follows by hand through driveline, motor, inverter,
/// aux and the Rint quadratic.
/// The cooling loop inside a run: the whole vehicle's energy balance still
/// closes with the pump and fan drawn from the battery, and every joule of
/// motor and inverter loss is heat stored or given to the air.
#[test]
fn energy_balances_close_with_the_thermal_model() {
    let v = preset("seed002_pmsm_car");
    assert!(v.thermal.is_some());
    for (cycle, ambient_c, initial_c) in [("udds", 20.0, None), ("us06", 35.0, Some(55.0))] {
        let mut v = v.clone();
        v.thermal.as_mut().unwrap().initial_temp_k = initial_c.map(|c: f64| c + 273.15);
        let env = Environment {
            ambient_temp_k: ambient_c + 273.15,
            ..Default::default()
        };
        let c = cycles::bundled(cycle).unwrap();
        let r = run(&v, &env, &c);
        check_invariants(&v, &c, &r);
        let s = &r.summary;
        let th = s.thermal.as_ref().unwrap();
        let kwh = |w: Vec<f64>| w.iter().sum::<f64>() / J_PER_KWH; // 1 s steps
                                                                   // The heat generated is the motor and inverter losses, as summarised.
        assert!((th.heat_generated_kwh - s.motor_loss_kwh - s.inverter_loss_kwh).abs() < 1e-12);
        assert!(th.thermal_balance_residual_kwh.abs() < 1e-9 * th.heat_generated_kwh.max(1e-3));
        assert!(
            s.energy_balance_residual_kwh.abs() < 1e-9,
            "{cycle}: {}",
            s.energy_balance_residual_kwh
        );
        // Pump and fan are aux loads, drawn from the battery, reported per load.
        let pump = s.aux_energy_by_load_kwh["coolant pump"];
        let fan = s.aux_energy_by_load_kwh["radiator fan"];
        assert!((pump - kwh(col(&r, "pump_power_w"))).abs() < 1e-12);
        assert!((fan - kwh(col(&r, "fan_power_w"))).abs() < 1e-12);
        assert!((s.aux_energy_kwh - (0.5 * s.duration_s / 3600.0 + pump + fan)).abs() < 1e-12);
        // Heat flows in the time series sum to the summary's totals.
        assert!((kwh(col(&r, "heat_to_ambient_w")) - th.heat_to_ambient_kwh).abs() < 1e-9);
        assert!((kwh(col(&r, "radiator_heat_w")) - th.radiator_heat_kwh).abs() < 1e-9);
        assert!(col(&r, "motor_temp_c").iter().all(|t| t.is_finite()));
    }
}

/// Copper resistance follows the machine's temperature: the first step's
/// loss at a 100 K hotter machine exceeds the reference loss by exactly
/// kc T^2 x 0.00393 x 100.
#[test]
fn copper_losses_rise_with_the_machine_temperature() {
    let mut v = preset("seed002_pmsm_car");
    let c = Cycle::new("const", (0..3).map(f64::from).collect(), vec![20.0; 3]).unwrap();
    let env = Environment::default();
    let loss_at = |v: &VehicleParams| col(&run(v, &env, &c), "motor_loss_w")[1];
    v.thermal.as_mut().unwrap().initial_temp_k = Some(20.0 + 273.15);
    let cold = loss_at(&v);
    v.thermal.as_mut().unwrap().initial_temp_k = Some(120.0 + 273.15);
    let hot = loss_at(&v);
    let t = col(&run(&v, &env, &c), "motor_torque_nm")[1];
    let tractive_core::components::motor::MotorLosses::Polynomial { kc_w_per_nm2, .. } =
        v.motor.losses
    else {
        panic!()
    };
    let expected =
        kc_w_per_nm2 * t * t * tractive_core::components::thermal::COPPER_ALPHA_PER_K * 100.0;
    assert!(
        (hot - cold - expected).abs() < 1e-9 * cold,
        "{hot} - {cold} vs {expected}"
    );
}

/// A machine at its temperature limit keeps only `derate_floor` of its torque
/// envelope: on US06 it is torque-limited far longer than the cool machine,
/// falls further behind, and never exceeds the derated torque.
#[test]
fn a_hot_machine_is_derated_and_the_run_reports_it() {
    let mut v = preset("seed002_pmsm_car");
    let c = cycles::bundled("us06").unwrap();
    let env = Environment::default();
    let cool = run(&v, &env, &c).summary;
    let th = v.thermal.as_mut().unwrap();
    th.initial_temp_k = Some(th.motor.max_temp_k + 5.0);
    let hot = run(&v, &env, &c).summary;
    let h = hot.thermal.as_ref().unwrap();
    assert!(
        h.time_derated_s > 0.0 && h.time_motor_above_limit_s > 0.0,
        "{h:?}"
    );
    assert!(
        hot.time_motor_limited_s > cool.time_motor_limited_s + 10.0,
        "hot {} s vs cool {} s",
        hot.time_motor_limited_s,
        cool.time_motor_limited_s
    );
    assert!(hot.max_speed_deficit_kmh.unwrap() > cool.max_speed_deficit_kmh.unwrap() + 1.0);
    assert_eq!(cool.thermal.as_ref().unwrap().time_derated_s, 0.0);
    let r = run(&v, &env, &c);
    let torque = col(&r, "motor_torque_nm");
    let derate = col(&r, "torque_derate");
    for k in 1..torque.len() {
        assert!(
            torque[k] <= v.motor.peak_torque_nm * derate[k] + 1e-6,
            "step {k}: {} N m",
            torque[k]
        );
    }
}

/// Seed 002's cooling result (section 3.13, figures 23-24), from the bundled
/// hot-day scenario: at 27 C the coolant stays below its 60 C limit, and the
/// motor warms while it delivers power and cools while it does not.
#[test]
fn seed002_hot_day_coolant_below_60_c_and_motor_heating_follows_power() {
    let sc = bundled_scenario("seed002_hot_day.toml");
    assert!((sc.environment.ambient_temp_k - 300.15).abs() < 1e-9);
    let r = sc.run().unwrap();
    let th = r.summary.thermal.as_ref().unwrap();
    assert!(
        th.coolant_max_temp_c < 60.0 && th.time_coolant_above_limit_s == 0.0,
        "{th:?}"
    );
    assert!(
        th.radiator_heat_kwh > 0.0,
        "the thermostat opens and the radiator works"
    );
    let power = col(&r, "motor_mech_power_w");
    let temp = col(&r, "motor_temp_c");
    let rise = |keep: &dyn Fn(f64) -> bool| {
        let (sum, n) = (1..temp.len())
            .filter(|&k| keep(power[k]))
            .fold((0.0, 0), |(s, n), k| (s + temp[k] - temp[k - 1], n + 1));
        sum / n as f64
    };
    let driving = rise(&|p| p > 15e3);
    let idle = rise(&|p| p.abs() < 1.0);
    assert!(driving > 0.0 && idle < 0.0, "{driving} K/s vs {idle} K/s");
}

/// The cabin inside a run: its HVAC power is an aux load (in the energy
/// balance, by name), and with the HVAC able to, the cabin sits at its set-point.
#[test]
fn cabin_hvac_is_drawn_from_the_battery_and_holds_the_set_point() {
    let mut sc = bundled_scenario("tesla_cabin.toml");
    let base = sc.run().unwrap().summary;
    for (ambient_c, sun) in [(-10.0, 0.0), (35.0, 800.0)] {
        sc.environment.ambient_temp_k = ambient_c + 273.15;
        sc.environment.solar_irradiance_w_m2 = sun;
        let r = sc.run().unwrap();
        check_invariants(&sc.vehicle, &sc.cycle, &r);
        let s = &r.summary;
        assert!(s.energy_balance_residual_kwh.abs() < 1e-9);
        let kwh = |c: &str| col(&r, c).iter().sum::<f64>() / J_PER_KWH; // 1 s steps
        let heating = s.aux_energy_by_load_kwh["cabin heating"];
        let cooling = s.aux_energy_by_load_kwh["cabin cooling"];
        assert!((heating - kwh("hvac_heating_power_w")).abs() < 1e-12);
        assert!((cooling - kwh("hvac_cooling_power_w")).abs() < 1e-12);
        if ambient_c < 0.0 {
            assert!(heating > 1.0 && cooling == 0.0, "{heating} {cooling}");
        } else {
            assert!(cooling > 0.1 && heating == 0.0, "{heating} {cooling}");
        }
        assert!(s.energy_wh_per_km > base.energy_wh_per_km);
        // After the warm-up or cool-down the cabin is held at 21 C.
        let cabin = col(&r, "cabin_temp_c");
        assert!(
            (cabin[cabin.len() - 1] - 21.0).abs() < 1e-6,
            "{}",
            cabin[cabin.len() - 1]
        );
    }
}

/// Loads switched by conditions and scheduled over time: on only when their
/// condition holds, a schedule's energy is its integral over the trip, and
/// the aux column of the time series carries them.
#[test]
fn switched_and_scheduled_aux_loads() {
    let text = r#"
cycle = "udds"
[vehicle]
preset = "tesla_model3_rwd"
[[vehicle.aux_loads]]
name = "headlights"
power_w = 150.0
at_night = true
[[vehicle.aux_loads]]
name = "seat heater"
power_w = 90.0
below_ambient_c = 10.0
[[vehicle.aux_loads]]
name = "data logger"
schedule = { time_s = [0.0, 100.5, 700.0], power_w = [20.0, 60.0, 0.0] }
"#;
    let sc = scenario(text).unwrap();
    // The scenario's list replaces the preset's (its 300 W accessories).
    let base_aux = 0.0;
    let by_load = |night: bool, ambient_c: f64| {
        let mut sc = sc.clone();
        sc.environment.night = night;
        sc.environment.ambient_temp_k = ambient_c + 273.15;
        let r = sc.run().unwrap();
        check_invariants(&sc.vehicle, &sc.cycle, &r);
        assert!(r.summary.energy_balance_residual_kwh.abs() < 1e-9);
        r
    };
    let day = by_load(false, 20.0);
    let s = &day.summary;
    assert_eq!(s.aux_energy_by_load_kwh["headlights"], 0.0);
    assert_eq!(s.aux_energy_by_load_kwh["seat heater"], 0.0);
    // 20 W for 100.5 s, 60 W to 700 s, then nothing: 25.98 kJ.
    let logger_j = 20.0 * 100.5 + 60.0 * 599.5;
    assert!((s.aux_energy_by_load_kwh["data logger"] * J_PER_KWH - logger_j).abs() < 1e-6);
    // The step from 100 s to 101 s averages the two values.
    let aux = col(&day, "aux_power_w");
    let base = aux[1] - 20.0;
    assert!((base - base_aux).abs() < 1e-6, "{base}");
    assert!((aux[101] - base_aux - 40.0).abs() < 1e-6 && (aux[800] - base_aux).abs() < 1e-6);
    let cold_night = by_load(true, 0.0).summary;
    let hours = cold_night.duration_s / 3600.0;
    assert!((cold_night.aux_energy_by_load_kwh["headlights"] - 0.150 * hours).abs() < 1e-12);
    assert!((cold_night.aux_energy_by_load_kwh["seat heater"] - 0.090 * hours).abs() < 1e-12);
    assert!(cold_night.energy_wh_per_km > s.energy_wh_per_km);
}

/// FASTSim's motor description (efficiency over output-power share) in a
/// whole run: the balance closes and the motor loss is the curve's.
#[test]
fn power_fraction_motor_runs_and_its_losses_follow_the_curve() {
    let text = r#"
cycle = "udds"
[vehicle]
preset = "tesla_model3_rwd"
[vehicle.motor.losses]
kind = "power_fraction_efficiency"
reference_power_kw = 208.0
power_fraction = [0.0, 0.1, 0.4, 1.0]
efficiency = [0.84, 0.92, 0.95, 0.93]
"#;
    let sc = scenario(text).unwrap();
    let r = sc.run().unwrap();
    check_invariants(&sc.vehicle, &sc.cycle, &r);
    let (mech, loss) = (col(&r, "motor_mech_power_w"), col(&r, "motor_loss_w"));
    for k in 1..mech.len() {
        if mech[k] > 1.0 {
            let f = mech[k] / 208e3;
            let eta = tractive_core::util::interp::lerp_table(
                &[0.0, 0.1, 0.4, 1.0],
                &[0.84, 0.92, 0.95, 0.93],
                f,
            );
            assert!(
                (loss[k] - mech[k] * (1.0 / eta - 1.0)).abs() < 1e-6 * mech[k],
                "step {k}"
            );
        }
    }
}

/// The pack on the cooling loop: its cell losses heat the network, the heat
/// balance still closes, and on a hot day the loop holds the pack nearer the
/// coolant than the air alone does.
#[test]
fn a_pack_on_the_cooling_loop_is_a_node_of_the_network() {
    let text = r#"
cycle = "us06"
[vehicle]
preset = "seed002_pmsm_car"
[vehicle.battery.thermal]
heat_capacity_j_per_k = 250000.0
conductance_w_per_k = 5.0
initial_temp_c = 40.0
[vehicle.thermal]
initial_temp_c = 30.0
battery_to_coolant_w_per_k = 60.0
[environment]
ambient_temp_c = 35.0
"#;
    let coupled = scenario(text).unwrap();
    let mut alone = coupled.clone();
    alone
        .vehicle
        .thermal
        .as_mut()
        .unwrap()
        .battery_to_coolant_w_per_k = None;
    let (rc, ra) = (coupled.run().unwrap(), alone.run().unwrap());
    check_invariants(&coupled.vehicle, &coupled.cycle, &rc);
    let (sc, sa) = (&rc.summary, &ra.summary);
    let (tc, ta) = (sc.thermal.as_ref().unwrap(), sa.thermal.as_ref().unwrap());
    let generated = sc.motor_loss_kwh + sc.inverter_loss_kwh + sc.battery_loss_kwh;
    assert!(
        (tc.heat_generated_kwh - generated).abs() < 1e-12,
        "{} vs {generated}",
        tc.heat_generated_kwh
    );
    assert!(tc.thermal_balance_residual_kwh.abs() < 1e-9 * generated);
    assert!((ta.heat_generated_kwh - sa.motor_loss_kwh - sa.inverter_loss_kwh).abs() < 1e-12);
    assert!(sc.energy_balance_residual_kwh.abs() < 1e-9);
    // Coolant ~30-40 C against 35 C air: the coupled pack cools from 40 C
    // faster than the one that only sees the air.
    assert!(
        sc.battery_final_temp_c < sa.battery_final_temp_c - 0.1,
        "{} vs {}",
        sc.battery_final_temp_c,
        sa.battery_final_temp_c
    );
    // Without the pack's own thermal model the coupling is refused, by name.
    let e = scenario("cycle = \"udds\"\n[vehicle]\npreset = \"seed002_pmsm_car\"\n[vehicle.thermal]\nbattery_to_coolant_w_per_k = 60.0\n")
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("vehicle.thermal.battery_to_coolant_w_per_k: needs the pack's thermal model"),
        "{e}"
    );
}

/// FASTSim's battery (a constant one-way efficiency, no resistance to speak
/// of) in a whole run: the cells' identity and the balance hold, and the
/// losses are the efficiency's.
#[test]
fn a_fastsim_style_battery_runs_and_loses_what_its_efficiency_says() {
    let mut v = preset("tesla_model3_rwd");
    let CellModel::Rint(c) = &mut v.battery.cell else {
        panic!("the Tesla preset is Rint")
    };
    c.r_discharge_ohm = 1e-7;
    c.r_charge_ohm = 1e-7;
    c.efficiency = 0.985;
    let cyc = cycles::bundled("udds").unwrap();
    let r = run(&v, &Environment::default(), &cyc);
    check_invariants(&v, &cyc, &r);
    let s = &r.summary;
    assert!(s.energy_balance_residual_kwh.abs() < 1e-9);
    // Loss = out (1/eta - 1) + in (1 - eta), at the OCV side (the resistance
    // adds under 1e-6 of that here).
    let expected = s.battery_energy_out_kwh * (1.0 / 0.985 - 1.0) + s.battery_energy_in_kwh * 0.015;
    assert!(
        (s.battery_loss_kwh - expected).abs() < 1e-3 * expected,
        "{} vs {expected}",
        s.battery_loss_kwh
    );
}

/// Seed 003's battery-to-motor efficiency: the net shaft energy over the net
/// battery energy. Quasi-statically the battery's terminals deliver exactly
/// the shaft's energy plus the motor's, the inverter's and the auxiliary
/// loads' (1e-9 of the throughput: rounding); the shaft energies are the
/// time series' shaft power summed, driving and braking apart.
#[test]
fn battery_to_shaft_efficiency_is_the_shaft_over_the_battery() {
    let v = preset("vw_ecrafter_leaf");
    let c = cycles::bundled("nedc").unwrap();
    let r = run(&v, &Environment::default(), &c);
    let s = &r.summary;
    let shaft_net = s.motor_shaft_energy_out_kwh - s.motor_shaft_energy_in_kwh;
    let scale = s.battery_energy_out_kwh + s.battery_energy_in_kwh;
    let losses = s.motor_loss_kwh + s.inverter_loss_kwh + s.aux_energy_kwh;
    assert!((s.battery_net_energy_kwh - shaft_net - losses).abs() < 1e-9 * scale);
    let eta = s.battery_to_shaft_efficiency.unwrap();
    assert!((eta - shaft_net / s.battery_net_energy_kwh).abs() < 1e-12);
    assert!(eta > 0.7 && eta < 1.0, "{eta}");
    let (t, p) = (col(&r, "time_s"), col(&r, "motor_mech_power_w"));
    let (mut out, mut back) = (0.0, 0.0);
    for k in 1..t.len() {
        let j = p[k] * (t[k] - t[k - 1]);
        if j >= 0.0 {
            out += j;
        } else {
            back -= j;
        }
    }
    assert!((out / J_PER_KWH - s.motor_shaft_energy_out_kwh).abs() < 1e-9 * scale);
    assert!((back / J_PER_KWH - s.motor_shaft_energy_in_kwh).abs() < 1e-9 * scale);
}
