//! Writes the synthetic example logs under data/logs from tractive's own
//! models (no real log ships with the project):
//! `cargo run --release -p tractive-io --example make_logs`.
//!
//! `coastdown_leaf.csv`: the `nissan_leaf_2013` preset (with its 80 kg
//! driver) coasting on the flat in still air at 20 C and sea level, twice:
//! from 130 and from 100 km/h down to 10 km/h, sampled at 10 Hz. The speed
//! reading carries the 3 % accuracy of seed 000's Table 1, read as a
//! three-sigma bound: Gaussian noise of 1 % of the reading.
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
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/logs/coastdown_leaf.csv");
    tractive_io::output::write_atomic(&path, csv.as_bytes()).unwrap();
    println!("wrote {}", path.display());
}
