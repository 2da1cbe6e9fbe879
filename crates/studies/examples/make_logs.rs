//! Writes the synthetic example logs under data/logs from tractive's own
//! models (no real log ships with the project):
//! `cargo run --release -p tractive-io --example make_logs`.
//!
//! `coastdown_leaf.csv`: the `nissan_leaf_2013` preset (with its 80 kg
//! driver) coasting on the flat in still air at 20 C and sea level, twice:
//! from 130 and from 100 km/h down to 10 km/h, sampled at 10 Hz. The speed
//! reading carries the 3 % accuracy of seed 000's Table 1, read as a
//! three-sigma bound: Gaussian noise of 1 % of the reading.
//!
//! `drive_leaf_udds.csv`: the same Leaf driven over the UDDS by tractive,
//! logged at 10 Hz as a data logger would (speed interpolated between the
//! engine's samples, pack current and voltage held over each step), each
//! reading with the same 1 % noise; columns named as a logger might name
//! them, for `tractive compare`.
//!
//! `motor_points_leaf.csv`: 300 operating points of the Leaf's machine
//! (its loss polynomial), spread at random over its torque-speed envelope,
//! motoring and generating, as a dynamometer would log them: torque, speed
//! and electrical (AC) power, each with the same 1 % noise.
//!
//! `dc_locked_rotor.csv`, `dc_no_load.csv`, `dc_spin_down.csv`: bench tests
//! of a separately-excited DC machine (seed 001 slides 26-27), simulated by
//! tractive's DC machine model ([`dc_test_machine`]: the ES-10E-33 of
//! data/machines with a brush-drop armature resistance table), every
//! reading with the same 1 % noise, for `tractive fit dc-motor`.
use tractive_core::components::vehicle::RotatingInertia;

fn main() {
    let v = tractive_io::preset("nissan_leaf_2013").unwrap();
    let env = tractive_core::Environment::default();
    let mass = v.mass_kg + v.payload_kg;
    let rho = env.air_density();
    let road = v.road_load.coefficients(mass, rho);
    let m_eff = match v.rotating_inertia {
        RotatingInertia::MassFactor { factor } => factor * mass,
        RotatingInertia::Components { wheels_kg_m2 } => {
            let n = v.driveline.gear_ratio;
            mass + (v.motor.inertia_kg_m2 * n * n + wheels_kg_m2) / v.wheel_radius_m.powi(2)
        }
    };
    let mut csv = format!(
        "# Synthetic coast-down of the nissan_leaf_2013 preset (tractive's road-load model), not a measurement.\n\
         # Truth: A = {:.3} N, B = {:.3} N/(m/s), C = {:.5} N/(m/s)^2 (crr 0.009, Cd 0.28, 2.29 m^2, air {rho:.4} kg/m^3);\n\
         # test mass {mass} kg, equivalent inertial mass {m_eff:.1} kg (inertia factor {:.4}).\n\
         # Speed noise: 1 % of reading (3 % accuracy as three sigma). Two runs, a 60 s gap between them.\n\
         time_s,speed_kmh\n",
        road.f0_n,
        road.f1_n_per_mps,
        road.f2_n_per_mps2,
        m_eff / mass
    );
    let mut offset = 0.0;
    for (v0_kmh, seed) in [(130.0, 1u64), (100.0, 2)] {
        let (t, s) = tractive_studies::coastdown::synthesize(
            [road.f0_n, road.f1_n_per_mps, road.f2_n_per_mps2],
            m_eff,
            (v0_kmh / 3.6, 10.0 / 3.6),
            0.1,
            0.01,
            seed,
        );
        for (ti, si) in t.iter().zip(&s) {
            csv.push_str(&format!("{:.1},{:.3}\n", offset + ti, si * 3.6));
        }
        offset += t.last().copied().unwrap_or(0.0) + 60.0;
    }
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/logs");
    tractive_io::output::write_atomic(&dir.join("coastdown_leaf.csv"), csv.as_bytes()).unwrap();
    tractive_io::output::write_atomic(
        &dir.join("drive_leaf_udds.csv"),
        drive_log(&v, &env).as_bytes(),
    )
    .unwrap();
    tractive_io::output::write_atomic(
        &dir.join("motor_points_leaf.csv"),
        motor_points(&v.motor).as_bytes(),
    )
    .unwrap();
    let (locked, no_load, spin) = dc_motor_tests();
    for (name, text) in [
        ("dc_locked_rotor.csv", locked),
        ("dc_no_load.csv", no_load),
        ("dc_spin_down.csv", spin),
    ] {
        tractive_io::output::write_atomic(&dir.join(name), text.as_bytes()).unwrap();
    }
    println!("wrote {}", dir.display());
}

fn drive_log(v: &tractive_core::VehicleParams, env: &tractive_core::Environment) -> String {
    let udds = tractive_io::cycles::bundled("udds").unwrap();
    let r = tractive_core::simulate(v, env, &udds, &Default::default()).unwrap();
    let ts = r.timeseries.unwrap();
    let col = |name: &str| ts.column(name).unwrap();
    let (t, speed) = (col("time_s"), col("speed_kmh"));
    let (current, voltage) = (col("battery_current_a"), col("battery_voltage_v"));
    let mut gauss = tractive_studies::coastdown::gaussian(3);
    let mut out = String::from(
        "# Synthetic drive log: tractive's nissan_leaf_2013 preset on the UDDS at 20 C, logged at 10 Hz,\n\
         # each reading with Gaussian noise of 1 % of itself (seed 000's 3 % accuracy as three sigma). Not a measurement.\n\
         time_s,vehicle_speed_kmh,pack_current_a,pack_voltage_v\n",
    );
    let n = (t[t.len() - 1] * 10.0).round() as usize;
    for i in 0..=n {
        let time = i as f64 / 10.0;
        // The engine's step k covers (t[k-1], t[k]]: its current and voltage hold there.
        let k = t.partition_point(|&x| x < time).clamp(1, t.len() - 1);
        let w = ((time - t[k - 1]) / (t[k] - t[k - 1])).clamp(0.0, 1.0);
        let s = speed[k - 1] + w * (speed[k] - speed[k - 1]);
        let (g1, g2, g3) = (gauss(), gauss(), gauss());
        out.push_str(&format!(
            "{time:.1},{:.3},{:.3},{:.3}\n",
            (s * (1.0 + 0.01 * g1)).max(0.0),
            current[k] * (1.0 + 0.01 * g2),
            voltage[k] * (1.0 + 0.01 * g3)
        ));
    }
    out
}

fn motor_points(m: &tractive_core::components::motor::MotorParams) -> String {
    let mut gauss = tractive_studies::coastdown::gaussian(4);
    let mut uniform = tractive_studies::coastdown::uniform(5);
    let mut out = String::from(
        "# Synthetic dynamometer points of the nissan_leaf_2013 preset's machine (loss polynomial kc 0.05 W/N^2 m^2,\n\
         # ki 0.9 W s/rad, kw 3e-7 W s^3/rad^3, c 120 W), each reading with 1 % Gaussian noise. Not a measurement.\n\
         torque_nm,speed_rpm,elec_power_w\n",
    );
    for _ in 0..300 {
        let w = m.max_speed_rad_s * (0.02 + 0.98 * uniform());
        let motoring = uniform() < 0.7;
        let t = if motoring {
            m.max_torque(w) * (0.05 + 0.95 * uniform())
        } else {
            -m.max_regen_torque(w) * (0.05 + 0.95 * uniform())
        };
        let p = m.electrical_power(t, w);
        let noisy = |x: f64, g: f64| x * (1.0 + 0.01 * g);
        let (g1, g2, g3) = (gauss(), gauss(), gauss());
        out.push_str(&format!(
            "{:.3},{:.2},{:.1}\n",
            noisy(t, g1),
            noisy(w * tractive_core::util::units::RPM_PER_RAD_S, g2),
            noisy(p, g3)
        ));
    }
    out
}

/// The machine the DC bench logs are simulated from: the bundled ES-10E-33
/// with an armature resistance falling with current (the brush drop).
pub fn dc_test_machine() -> tractive_core::components::machine::dc_machine::DcMachineParams {
    use tractive_core::components::machine::dc_machine::{ArmatureResistance, DcMachineParams};
    DcMachineParams {
        armature_resistance_ohm: ArmatureResistance::Table {
            current_a: vec![0.0, 50.0, 100.0, 200.0, 400.0],
            resistance_ohm: vec![0.030, 0.020, 0.016, 0.013, 0.012],
        },
        max_speed_rad_s: None,
        ..tractive_core::reference::es10e33()
    }
}

/// Locked-rotor, no-load and spin-down logs of [`dc_test_machine`].
fn dc_motor_tests() -> (String, String, String) {
    use tractive_core::components::machine::dc_machine::{DcInputs, DcState};
    let truth = dc_test_machine();
    let mut gauss = tractive_studies::coastdown::gaussian(6);
    let mut noisy = move |x: f64| x * (1.0 + 0.01 * gauss());
    let header = "# Synthetic bench test of a separately-excited DC machine (tractive's model), not a measurement.\n\
                  # Truth: armature R over current 0/50/100/200/400 A: 30/20/16/13/12 mOhm, L_a 60 uH, field 1.2 Ohm, 0.15 H,\n\
                  # K_m = 0.0455 - 0.00396 i_f + 1.16e-4 i_f^2, J 0.04 kg m^2, B 0.002 N m s/rad, Coulomb 0.3 N m.\n\
                  # Every reading with 1 % Gaussian noise (3 % accuracy as three sigma).\n";

    // Locked rotor at 1 kHz: armature voltage steps every 0.5 s, field
    // voltage steps every 1.5 s, the rotor held.
    let mut held = truth.clone();
    held.inertia_kg_m2 = 1e12;
    let mut locked = format!("{header}# Locked rotor.\ntime_s,armature_voltage_v,armature_current_a,field_voltage_v,field_current_a\n");
    let mut s = DcState::default();
    let h = 1e-5;
    for k in 0..4500 {
        let t = k as f64 * 1e-3;
        let v_a = [0.5, 1.0, 2.0, 3.2, 4.8, 2.4, 0.8, 1.6, 4.0][((t / 0.5) as usize).min(8)];
        let v_f = [3.0, 6.0, 12.0][((t / 1.5) as usize).min(2)];
        let u = DcInputs {
            v_a,
            v_f,
            load_nm: 0.0,
        };
        // Sampled at the instant the inputs step, then integrated to the next sample.
        locked += &format!(
            "{t:.3},{:.4},{:.3},{:.3},{:.4}\n",
            noisy(v_a),
            noisy(s.i_a),
            noisy(v_f),
            noisy(s.i_f)
        );
        for _ in 0..100 {
            s = held.step(&s, &u, h);
            s.w = 0.0;
        }
    }

    // No load at 200 Hz: four field currents, three armature voltages each,
    // 1.5 s per step.
    let mut no_load = format!("{header}# No load.\ntime_s,armature_voltage_v,armature_current_a,field_current_a,speed_rpm\n");
    let mut s = DcState::default();
    let h = 1e-5;
    let rpm = tractive_core::util::units::RPM_PER_RAD_S;
    for k in 0..3600 {
        let t = k as f64 * 5e-3;
        let step = ((t / 1.5) as usize).min(11);
        let i_f = [3.0, 5.0, 7.0, 9.0][step / 3];
        let v_a = [12.0, 24.0, 36.0][step % 3];
        let u = DcInputs {
            v_a,
            v_f: 1.2 * i_f,
            load_nm: 0.0,
        };
        no_load += &format!(
            "{t:.3},{:.3},{:.3},{:.4},{:.1}\n",
            noisy(v_a),
            noisy(s.i_a),
            noisy(s.i_f),
            noisy(s.w * rpm)
        );
        for _ in 0..500 {
            s = truth.step(&s, &u, h);
        }
    }

    // Spin-down at 100 Hz from the last no-load speed, armature open.
    let mut spin = format!("{header}# Spin-down, armature open.\ntime_s,speed_rpm\n");
    let mut w = s.w;
    let h = 1e-4;
    for k in 0..20_000 {
        let t = k as f64 * 1e-2;
        spin += &format!("{t:.2},{:.1}\n", noisy(w * rpm).max(0.0));
        if w <= 0.0 {
            break;
        }
        for _ in 0..100 {
            w = (w - h * truth.friction(w) / truth.inertia_kg_m2).max(0.0);
        }
    }
    (locked, no_load, spin)
}
