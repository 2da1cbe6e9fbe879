//! The loss polynomial from synthetic dynamometer points of the Leaf's
//! machine (data/logs/motor_points_leaf.csv: 300 points, 1 % noise on
//! torque, speed and electrical power): every coefficient's truth lies in
//! its 95 % interval.

#[test]
fn the_leafs_loss_polynomial_comes_back_within_its_intervals() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/logs/motor_points_leaf.csv"
    );
    let p = tractive_studies::motor_fit::read_points(path, &std::fs::read_to_string(path).unwrap())
        .unwrap();
    let f = tractive_studies::motor_fit::fit(path, &p).unwrap();
    for (name, c, truth) in [
        ("kc", f.kc_w_per_nm2, 0.05),
        ("ki", f.ki_w_per_rad_s, 0.9),
        ("kw", f.kw_w_per_rad3_s3, 3e-7),
        ("c", f.c_w, 120.0),
    ] {
        assert!(
            (c.value - truth).abs() <= c.ci95,
            "{name}: {} +- {} against {truth}",
            c.value,
            c.ci95
        );
    }
    // The copper term carries most of the loss and is the best determined (10 %).
    assert!(f.kc_w_per_nm2.ci95 / f.kc_w_per_nm2.value < 0.15);
}

#[test]
fn points_that_cannot_separate_the_losses_are_refused() {
    // Every point at one speed: iron, windage and fixed losses are one constant.
    let text = "torque_nm,speed_rpm,elec_power_w\n10,1000,1200\n20,1000,2300\n30,1000,3400\n40,1000,4500\n50,1000,5600\n";
    let p = tractive_studies::motor_fit::read_points("m.csv", text).unwrap();
    let e = tractive_studies::motor_fit::fit("m.csv", &p)
        .unwrap_err()
        .to_string();
    assert!(e.contains("m.csv") && e.contains("apart"), "{e}");
    let e = tractive_studies::motor_fit::read_points("m.csv", "torque_nm,speed_rpm\n1,2\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("elec_power_w"), "{e}");
}
