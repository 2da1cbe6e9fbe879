//! The road a servo dynamometer must emulate (seed 004's bench): the
//! traction motor follows the speed reference while the dynamometer on the
//! same shaft applies the load torque, so that the motor works as it would
//! in the vehicle on the chosen cycle.
//!
//! The profile comes from a quasi-static run of the scenario: the motor's
//! speed and torque at each step already hold the road load, the vehicle's
//! inertia, the driveline's losses and the regenerative/friction split (the
//! friction brakes are not on the bench: the dynamometer absorbs their
//! share). The inertia physically on the shaft (rotors, coupling) is
//! accelerated by the motor anyway, so the dynamometer leaves out its part:
//!
//! `T_load = T_motor - J_bench dw/dt`
//!
//! Step k (from sample k-1 to sample k) holds the step's mean motor torque
//! and its mean angular acceleration; the speed reference is the speed at
//! sample k.

use crate::error::StudyError;
use serde::Serialize;
use tractive_core::util::units::RPM_PER_RAD_S;
use tractive_core::SimError;

use tractive_io::scenario::Scenario;

/// Columns of the profile, in order.
pub const COLUMNS: [&str; 6] = [
    "time_s",
    "speed_reference_rpm",
    "motor_torque_nm",
    "bench_inertia_torque_nm",
    "load_torque_nm",
    "load_power_w",
];

/// The dynamometer's references, one row per cycle sample (row 0: at rest
/// or at the first speed, no torque).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DynoProfile {
    /// The bench's inertia that stands in for the vehicle's mass, kg m^2.
    pub bench_inertia_kg_m2: f64,
    /// Sample times, s.
    pub time_s: Vec<f64>,
    /// The speed the dynamometer holds, rpm.
    pub speed_reference_rpm: Vec<f64>,
    /// The torque the traction motor gives the shaft, N m.
    pub motor_torque_nm: Vec<f64>,
    /// J_bench dw/dt, N m.
    pub bench_inertia_torque_nm: Vec<f64>,
    /// What the dynamometer applies against the motor, N m (positive: it
    /// brakes the shaft; negative: it drives it and the motor regenerates).
    pub load_torque_nm: Vec<f64>,
    /// load torque x speed, W (positive: the dynamometer absorbs power).
    pub load_power_w: Vec<f64>,
}

/// The largest inertia on a bench's shaft, kg m^2 (a bench's rotors,
/// coupling and flywheel are a few kg m^2; 100 is a large flywheel).
pub const MAX_BENCH_INERTIA_KG_M2: f64 = 100.0;

/// The profile for `scenario` with `bench_inertia_kg_m2` on the shaft.
pub fn profile(scenario: &Scenario, bench_inertia_kg_m2: f64) -> Result<DynoProfile, StudyError> {
    if !(0.0..=MAX_BENCH_INERTIA_KG_M2).contains(&bench_inertia_kg_m2) {
        return Err(StudyError::setting(format!(
            "bench inertia: {bench_inertia_kg_m2} kg m^2 is out of range; allowed 0 to {MAX_BENCH_INERTIA_KG_M2}"
        )));
    }
    let mut sc = scenario.clone();
    sc.options.mode = tractive_core::engine::options::Mode::QuasiStatic;
    sc.options.record_timeseries = true;
    sc.options.pedals = None;
    let result = sc
        .run()
        .map_err(|e: SimError| StudyError::run("the quasi-static run", e))?;
    let ts = result.timeseries.ok_or("the run recorded no time series")?;
    let col = |name: &str| ts.column(name).expect("a standard column");
    let (time, rpm, torque) = (
        col("time_s"),
        col("motor_speed_rpm"),
        col("motor_torque_nm"),
    );
    let n = time.len();
    let mut inertia = vec![0.0; n];
    let mut load = vec![0.0; n];
    let mut power = vec![0.0; n];
    for k in 1..n {
        let alpha = (rpm[k] - rpm[k - 1]) / RPM_PER_RAD_S / (time[k] - time[k - 1]);
        inertia[k] = bench_inertia_kg_m2 * alpha;
        load[k] = torque[k] - inertia[k];
        power[k] = load[k] * 0.5 * (rpm[k] + rpm[k - 1]) / RPM_PER_RAD_S;
    }
    Ok(DynoProfile {
        bench_inertia_kg_m2,
        time_s: time,
        speed_reference_rpm: rpm,
        motor_torque_nm: torque,
        bench_inertia_torque_nm: inertia,
        load_torque_nm: load,
        load_power_w: power,
    })
}

/// The profile as CSV, columns [`COLUMNS`].
pub fn csv(p: &DynoProfile) -> String {
    let rows = (0..p.time_s.len()).map(|k| {
        [
            p.time_s[k],
            p.speed_reference_rpm[k],
            p.motor_torque_nm[k],
            p.bench_inertia_torque_nm[k],
            p.load_torque_nm[k],
            p.load_power_w[k],
        ]
    });
    tractive_io::output::table_csv(&COLUMNS, rows)
}
