//! Range tests.

use tractive_core::components::battery::CellModel;
use tractive_core::procedures::range::{range_test, RangeEnd};
use tractive_core::{simulate, Cycle, Environment, SimOptions};

/// At constant speed the range is the usable energy over the consumption: with
/// a flat OCV and a near-ideal cell, the energy the terminals can give from
/// soc_max to soc_min is V Q (soc_max - soc_min); the consumption comes from
/// one hour at that speed. The run ends inside a step, so the range is exact to
/// within the distance of one step (25 m).
#[test]
fn constant_speed_range_is_usable_energy_over_consumption() {
    let mut v = tractive_io::preset("nissan_leaf_2013").unwrap();
    let CellModel::Rint(cell) = &mut v.battery.cell else {
        panic!("Leaf is Rint")
    };
    cell.ocv.voltage_v = vec![3.7; cell.ocv.soc.len()];
    cell.r_discharge_ohm = 1e-7;
    cell.r_charge_ohm = 1e-7;
    let speed = 25.0;
    let hour = Cycle::new(
        "hold_90kmh",
        (0..=3600).map(f64::from).collect(),
        vec![speed; 3601],
    )
    .unwrap();
    let env = Environment::default();
    let one = simulate(&v, &env, &hour, &SimOptions::default())
        .unwrap()
        .summary;
    let wh_per_km = one.energy_wh_per_km.unwrap();
    let b = &v.battery;
    let usable_wh =
        3.7 * b.cells_in_series as f64 * b.capacity_c() / 3600.0 * (b.soc_max - b.soc_min);
    let r = range_test(&v, &env, &[&hour], 3.2, &SimOptions::default()).unwrap();
    assert_eq!(r.end, RangeEnd::BatteryEmpty);
    let expect_km = usable_wh / wh_per_km;
    assert!(
        (r.range_km - expect_km).abs() <= 0.025 + 1e-6 * expect_km,
        "{} km vs {expect_km} km",
        r.range_km
    );
    assert!(
        (r.energy_used_kwh - usable_wh / 1000.0).abs() < 1e-3,
        "{} kWh vs {}",
        r.energy_used_kwh,
        usable_wh / 1000.0
    );
    assert!((r.final_soc - b.soc_min).abs() < 1e-6);
}

#[test]
fn a_vehicle_that_cannot_keep_up_ends_on_trace_miss() {
    let v = tractive_io::preset("bradley_muev").unwrap();
    let udds = tractive_io::cycles::bundled("udds").unwrap();
    let r = range_test(
        &v,
        &Environment::default(),
        &[&udds],
        3.2,
        &SimOptions::default(),
    )
    .unwrap();
    assert_eq!(r.end, RangeEnd::TraceMiss);
    assert_eq!((r.repetition, r.cycle.as_str()), (1, "udds"));
    assert!(r.final_soc > 0.5);
}

#[test]
fn multi_cycle_sequence_ends_in_a_named_cycle() {
    let v = tractive_io::preset("tesla_model3_rwd").unwrap();
    let seq = tractive_io::cycles::sequence("j1634").unwrap();
    let parts: Vec<&Cycle> = seq.iter().collect();
    let r = range_test(
        &v,
        &Environment::default(),
        &parts,
        3.2,
        &SimOptions::default(),
    )
    .unwrap();
    assert_eq!(r.end, RangeEnd::BatteryEmpty);
    assert!(seq.iter().any(|c| c.name == r.cycle), "{}", r.cycle);
    // The whole usable energy went, within what one last step can leave.
    let usable_kwh = v.battery.usable_energy_j() / 3.6e6;
    assert!(
        r.energy_used_kwh > 0.97 * usable_kwh && r.energy_used_kwh <= usable_kwh,
        "{} of {usable_kwh}",
        r.energy_used_kwh
    );
}
