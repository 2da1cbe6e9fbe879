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
use tractive_core::vehicle::RotatingInertia;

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
        let (t, s) = tractive_io::coastdown::synthesize(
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
    println!("wrote {}", dir.display());
}

fn drive_log(v: &tractive_core::VehicleParams, env: &tractive_core::Environment) -> String {
    let udds = tractive_io::cycles::bundled("udds").unwrap();
    let r = tractive_core::simulate(v, env, &udds, &Default::default()).unwrap();
    let ts = r.timeseries.unwrap();
    let col = |name: &str| ts.column(name).unwrap();
    let (t, speed) = (col("time_s"), col("speed_kmh"));
    let (current, voltage) = (col("battery_current_a"), col("battery_voltage_v"));
    let mut gauss = tractive_io::coastdown::gaussian(3);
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

fn motor_points(m: &tractive_core::motor::MotorParams) -> String {
    let mut gauss = tractive_io::coastdown::gaussian(4);
    let mut uniform = tractive_io::coastdown::uniform(5);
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
            noisy(w * tractive_core::units::RPM_PER_RAD_S, g2),
            noisy(p, g3)
        ));
    }
    out
}
