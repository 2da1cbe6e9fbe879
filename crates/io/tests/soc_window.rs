//! The SOC stays in its window, in both engines: loads stop on an empty
//! pack (their unmet energy reported), a full pack takes no more than it
//! has room for, an initial SOC outside the window is refused, and the SOC
//! gate's refusal of regeneration is a limit like the others.

use std::path::Path;

use tractive_core::limit::Limit;
use tractive_io::Scenario;

fn scenario(text: &str) -> Scenario {
    tractive_io::load_str("<test>", text, Path::new("."), &Default::default())
        .unwrap_or_else(|e| panic!("{e}"))
}

/// `hold_s` seconds standing still, sampled each second, as an inline cycle.
fn standstill(hold_s: usize) -> String {
    let rows: String = (0..=hold_s).map(|t| format!("{t},0\\n")).collect();
    format!("[cycle]\nname = \"standstill\"\ncsv = \"time_s,speed_kmh\\n{rows}\"\n")
}

fn soc_column(r: &tractive_core::SimResult) -> Vec<f64> {
    r.timeseries.as_ref().unwrap().column("soc_pct").unwrap()
}

#[test]
fn aux_loads_stop_when_the_pack_is_empty() {
    // The bench car's 4.3 kWh pack (soc_min 20 %) under a 500 W load for a
    // day: the load empties the usable 2.9 kWh in about six hours, then stops.
    let text = format!(
        "{}[vehicle]\npreset = \"bench_light_ev\"\naux_loads = [{{ name = \"heater\", power_w = 500.0 }}]\n",
        standstill(86_400)
    );
    let sc = scenario(&text);
    let r = sc.run().unwrap();
    let s = &r.summary;
    let floor = 100.0 * sc.vehicle.battery.soc_min;
    let lowest = soc_column(&r).iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(lowest >= floor - 1e-9, "SOC {lowest} % below {floor} %");
    assert!(
        (100.0 * s.final_soc - floor).abs() < 1e-6,
        "{}",
        s.final_soc
    );
    let demand_kwh = 0.5 * 24.0;
    assert!(s.aux_unmet_energy_kwh > 0.5 * demand_kwh, "{s:?}");
    assert!(
        (s.aux_energy_kwh + s.aux_unmet_energy_kwh - demand_kwh).abs() < 1e-9,
        "{} + {}",
        s.aux_energy_kwh,
        s.aux_unmet_energy_kwh
    );
    assert!(s.energy_balance_residual_kwh.abs() < 1e-9, "{s:?}");
}

#[test]
fn aux_loads_stop_when_the_pack_is_empty_in_dynamic_mode_too() {
    // A 0.5 Ah version of the pack (36 Wh) and a 500 W load: empty within
    // a few minutes of standing still.
    let text = format!(
        "{}[vehicle]\npreset = \"bench_light_ev\"\naux_loads = [{{ name = \"heater\", power_w = 500.0 }}]\n[vehicle.battery]\ncell_capacity_ah = 0.5\n[options]\nmode = \"dynamic\"\ninner_step_ms = 0.25\n",
        standstill(600)
    );
    let sc = scenario(&text);
    let r = sc.run().unwrap();
    let s = &r.summary;
    let floor = 100.0 * sc.vehicle.battery.soc_min;
    let lowest = soc_column(&r).iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(lowest >= floor - 1e-6, "SOC {lowest} % below {floor} %");
    assert!(s.aux_unmet_energy_kwh > 0.0, "{s:?}");
}

#[test]
fn a_run_from_an_empty_pack_stays_at_its_floor() {
    let sc = scenario(
        "cycle = \"udds\"\n[vehicle]\npreset = \"nissan_leaf_2013\"\n[vehicle.battery]\ninitial_soc = 0.0\nsoc_min = 0.0\n",
    );
    let r = sc.run().unwrap();
    let lowest = soc_column(&r).iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(lowest >= -1e-12, "SOC {lowest} %");
    // An empty pack cannot move the car: it falls behind, and says so.
    assert!(r.summary.max_speed_deficit_kmh.unwrap() > 10.0);
}

#[test]
fn a_full_pack_on_a_descent_lands_on_soc_max() {
    // Down a 6 % grade from just below a 98 % ceiling, the gate open to 100 %.
    let sc = scenario(
        "cycle = \"hwfet\"\n[environment]\ngrade_pct = -6.0\n[vehicle]\npreset = \"nissan_leaf_2013\"\n[vehicle.regen]\nmax_soc = 1.0\n[vehicle.battery]\nsoc_max = 0.98\ninitial_soc = 0.979\n",
    );
    let r = sc.run().unwrap();
    let soc = soc_column(&r);
    let highest = soc.iter().cloned().fold(0.0, f64::max);
    assert!(highest <= 98.0 + 1e-9, "SOC {highest} %");
    assert!(highest > 98.0 - 1e-6, "it reached the ceiling: {highest} %");
    // Full, the pack refuses charge: the friction brakes take it.
    assert!(r.summary.friction_brake_energy_kwh > 0.1, "{:?}", r.summary);
    assert!(r.summary.energy_balance_residual_kwh.abs() < 1e-9);
}

#[test]
fn an_initial_soc_outside_the_window_is_an_error() {
    for (soc, window) in [("0.99", "soc_max = 0.95"), ("0.05", "soc_min = 0.1")] {
        let e = tractive_io::load_str(
            "s.toml",
            &format!("cycle = \"udds\"\n[vehicle]\npreset = \"nissan_leaf_2013\"\n[vehicle.battery]\n{window}\ninitial_soc = {soc}\n"),
            Path::new("."),
            &Default::default(),
        )
        .unwrap_err();
        assert_eq!(
            e.field.as_deref(),
            Some("vehicle.battery.initial_soc"),
            "{e}"
        );
        assert!(e.message.contains("usable window"), "{e}");
    }
}

#[test]
fn regeneration_refused_by_the_soc_gate_is_a_limit() {
    // The bench car's gate closes at 90 %; from 95 % every braking step is
    // refused regeneration, in both engines.
    for mode in ["quasi-static", "dynamic"] {
        let sc = scenario(&format!(
            "cycle = \"ece15\"\n[vehicle]\npreset = \"bench_light_ev\"\n[vehicle.battery]\ninitial_soc = 0.95\n[options]\nmode = \"{mode}\"\n"
        ));
        let r = sc.run().unwrap();
        let s = &r.summary;
        let codes = r.timeseries.as_ref().unwrap().column("limit_code").unwrap();
        assert!(
            codes.contains(&(Limit::RegenSoc as u8 as f64)),
            "{mode}: no step limited by the gate"
        );
        assert!(s.time_regen_limited_s > 10.0, "{mode}: {s:?}");
        assert!(s.battery_energy_in_kwh < 1e-9, "{mode}: {s:?}");
    }
}
