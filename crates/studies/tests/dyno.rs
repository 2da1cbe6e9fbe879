//! The dynamometer profile: the road load at the shaft on a cruise, the
//! bench's own inertia left to the motor, and the energy it absorbs.

use std::path::Path;

use tractive_core::components::road_load::RoadLoad;
use tractive_core::util::units::{G, RPM_PER_RAD_S};
use tractive_io::{load_str, Overrides};
use tractive_studies::dyno;

fn bench() -> tractive_io::Scenario {
    let text = "cycle = \"ece15\"\nvehicle = { preset = \"bench_light_ev\" }\n\
                [environment]\nair_density_kg_m3 = 1.2\n";
    load_str("<test>", text, Path::new("."), &Overrides::default()).unwrap()
}

#[test]
fn on_a_cruise_the_load_is_the_road_load_at_the_shaft() {
    let sc = bench();
    let p = dyno::profile(&sc, 0.0).unwrap();
    let v = &sc.vehicle;
    let RoadLoad::Physical {
        crr,
        cd,
        frontal_area_m2,
    } = v.road_load
    else {
        panic!("the bench vehicle has a physical road load")
    };
    let m = v.total_mass_kg();
    let trace = sc.cycle.speed_mps();
    let mut cruises = 0;
    for k in 1..p.time_s.len() {
        if trace[k] > 1.0 && trace[k] == trace[k - 1] {
            let u = trace[k];
            let force = crr * m * G + 0.5 * 1.2 * cd * frontal_area_m2 * u * u;
            let shaft = v
                .driveline
                .factors()
                .motor_torque_for(force * v.wheel_radius_m);
            assert!(
                (p.load_torque_nm[k] - shaft).abs() < 1e-9 * shaft.abs().max(1.0),
                "t = {}: {} vs {shaft}",
                p.time_s[k],
                p.load_torque_nm[k]
            );
            let rpm = u / v.wheel_radius_m * v.driveline.gear_ratio * RPM_PER_RAD_S;
            assert!((p.speed_reference_rpm[k] - rpm).abs() < 1e-9 * rpm);
            cruises += 1;
        }
    }
    assert!(cruises > 50, "{cruises} cruise steps");
}

#[test]
fn the_bench_inertia_is_left_to_the_motor_and_nets_to_zero_over_the_cycle() {
    let sc = bench();
    let (free, loaded) = (
        dyno::profile(&sc, 0.0).unwrap(),
        dyno::profile(&sc, 0.5).unwrap(),
    );
    let mut accelerating = 0;
    let (mut e_free, mut e_loaded) = (0.0, 0.0);
    for k in 1..free.time_s.len() {
        let dt = free.time_s[k] - free.time_s[k - 1];
        let alpha =
            (free.speed_reference_rpm[k] - free.speed_reference_rpm[k - 1]) / RPM_PER_RAD_S / dt;
        let expected = free.load_torque_nm[k] - 0.5 * alpha;
        assert!((loaded.load_torque_nm[k] - expected).abs() < 1e-9);
        if alpha > 1.0 {
            accelerating += 1;
            assert!(loaded.load_torque_nm[k] < free.load_torque_nm[k]);
        }
        e_free += free.load_power_w[k] * dt;
        e_loaded += loaded.load_power_w[k] * dt;
    }
    assert!(accelerating > 20);
    // From rest to rest the flywheel gives back what it took: the energy the
    // dynamometer absorbs is the same with or without it.
    assert!(
        (e_free - e_loaded).abs() < 1e-9 * e_free.abs(),
        "{e_free} J vs {e_loaded} J"
    );
    let csv = dyno::csv(&loaded);
    assert_eq!(csv.lines().count(), loaded.time_s.len() + 1);
    assert!(csv.starts_with(&dyno::COLUMNS.join(",")));
}

#[test]
fn a_negative_bench_inertia_is_refused() {
    let err = dyno::profile(&bench(), -1.0).unwrap_err().to_string();
    assert!(
        err.contains("bench inertia") && err.contains("allowed 0 to 100"),
        "{err}"
    );
}
