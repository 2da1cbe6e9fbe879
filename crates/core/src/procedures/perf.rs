//! Performance tests: acceleration, quarter-mile (400 m), top speed, and
//! gradeability, each with the component that limits it. They run the same
//! engine as every drive cycle, on traces the vehicle cannot keep up with, so
//! it delivers the most it can at every step.

use serde::Serialize;

use crate::cycle::Cycle;
use crate::engine::results::{Limit, TimeSeries};
use crate::engine::{simulate, SimError, SimOptions};
use crate::util::units::kmh_to_mps;
use crate::{Environment, VehicleParams};

/// A speed the trace asks for that no road vehicle reaches (the fastest a
/// trace may ask for): the vehicle gives all it has.
const FLAT_OUT_KMH: f64 = crate::cycle::MAX_SPEED_MPS * 3.6;
/// Step of the acceleration runs, s: fine enough to time 0-50 km/h to 0.01 s.
const DT: f64 = 0.01;

/// What the performance tests found: acceleration, top speed, gradeability.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PerfResult {
    /// Time from rest to each speed, s (None when not reached within the run).
    pub t_0_40_kmh_s: Option<f64>,
    /// Time from rest to 50 km/h, s.
    pub t_0_50_kmh_s: Option<f64>,
    /// Time from rest to 100 km/h, s.
    pub t_0_100_kmh_s: Option<f64>,
    /// Time and speed at 400 m from rest.
    pub t_400_m_s: Option<f64>,
    /// Speed at 400 m from rest, km/h.
    pub speed_at_400_m_kmh: Option<f64>,
    /// What limited the acceleration most of the time from rest to 100 km/h (or to 95 % of top speed).
    pub acceleration_limit: Limit,
    /// The top speed on the flat, km/h.
    pub top_speed_kmh: f64,
    /// What held the top speed.
    pub top_speed_limit: Limit,
    /// Top speed on the given grade.
    pub grade_pct: f64,
    /// The top speed on `grade_pct`, km/h.
    pub top_speed_on_grade_kmh: f64,
    /// Steepest grade the vehicle can hold at `gradeability_speed_kmh`, and from
    /// standstill, % (50 % at most: the search's bound; the tyres' grip
    /// limits it when the vehicle has `tyres`).
    pub gradeability_speed_kmh: f64,
    /// The steepest grade held at `gradeability_speed_kmh`, %.
    pub max_grade_at_speed_pct: f64,
    /// The steepest grade the vehicle starts on from standstill, %.
    pub max_grade_from_standstill_pct: f64,
}

/// Flat out from rest for `duration_s` on `env` (its grade applies).
fn flat_out(
    v: &VehicleParams,
    env: &Environment,
    duration_s: f64,
    dt: f64,
) -> Result<TimeSeries, SimError> {
    let n = (duration_s / dt).round() as usize + 1;
    let time: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
    let mut speed = vec![kmh_to_mps(FLAT_OUT_KMH); n];
    speed[0] = 0.0;
    let c = Cycle::new("flat_out", time, speed).map_err(|e| {
        SimError::Param(crate::util::check::ParamError::new("cycle", e.to_string()))
    })?;
    let opts = SimOptions {
        record_timeseries: true,
        ..SimOptions::default()
    };
    Ok(simulate(v, env, &c, &opts)?
        .timeseries
        .unwrap_or_else(|| unreachable!("recorded")))
}

/// Time at which `values` (rising) first reaches `target`, linearly interpolated.
fn crossing(time: &[f64], values: &[f64], target: f64) -> Option<(usize, f64)> {
    (1..values.len()).find(|&k| values[k] >= target).map(|k| {
        let (v0, v1) = (values[k - 1], values[k]);
        let w = if v1 > v0 {
            (target - v0) / (v1 - v0)
        } else {
            1.0
        };
        (k, time[k - 1] + w * (time[k] - time[k - 1]))
    })
}

/// The limit in force for most of rows `from..to`.
fn main_limit(limits: &[f64], from: usize, to: usize) -> Limit {
    let n = Limit::ALL.len();
    let mut counts = vec![0usize; n];
    for l in &limits[from..to.max(from)] {
        counts[(*l as usize).min(n - 1)] += 1;
    }
    let code = (0..n).max_by_key(|&c| counts[c]).unwrap_or(0);
    Limit::ALL[code]
}

/// Top speed: flat out for long enough to settle (the last 5 s gain under 0.05 km/h).
fn top_speed(v: &VehicleParams, env: &Environment) -> Result<(f64, Limit), SimError> {
    let mut duration = 120.0;
    loop {
        let ts = flat_out(v, env, duration, 0.5)?;
        let speed = ts.column("speed_kmh").unwrap_or_default();
        let limits = ts.column("limit_code").unwrap_or_default();
        let n = speed.len();
        let settled = speed[n - 1] - speed[n - 11] < 0.05;
        if settled || duration >= 3600.0 {
            return Ok((speed[n - 1], main_limit(&limits, n - 11, n)));
        }
        duration *= 2.0;
    }
}

/// Can the vehicle hold `speed_mps` on `grade` (rise/run)? One step at that
/// speed: held if no limit makes it slow down at all.
fn holds(
    v: &VehicleParams,
    env: &Environment,
    speed_mps: f64,
    grade: f64,
) -> Result<bool, SimError> {
    let env = Environment {
        grade_pct: Some(100.0 * grade),
        ..env.clone()
    };
    let c = Cycle::new("hold", vec![0.0, 1.0], vec![speed_mps; 2]).map_err(|e| {
        SimError::Param(crate::util::check::ParamError::new("cycle", e.to_string()))
    })?;
    let s = simulate(
        v,
        &env,
        &c,
        &SimOptions {
            record_timeseries: false,
            ..SimOptions::default()
        },
    )?
    .summary;
    Ok(s.max_speed_deficit_kmh.is_some_and(|d| d < 1e-9))
}

/// Can the vehicle start on `grade` and reach 5 km/h within 10 s?
fn starts(v: &VehicleParams, env: &Environment, grade: f64) -> Result<bool, SimError> {
    let env = Environment {
        grade_pct: Some(100.0 * grade),
        ..env.clone()
    };
    let ts = flat_out(v, &env, 10.0, 0.1)?;
    Ok(ts
        .column("speed_kmh")
        .unwrap_or_default()
        .iter()
        .any(|s| *s >= 5.0))
}

/// The steepest grade (rise/run, up to 50 %, the environment's limit) for which `ok` holds, by bisection to 0.01 %.
fn steepest(ok: impl Fn(f64) -> Result<bool, SimError>) -> Result<f64, SimError> {
    if !ok(0.0)? {
        return Ok(0.0);
    }
    let (mut lo, mut hi) = (0.0, 0.5);
    if ok(hi)? {
        return Ok(hi);
    }
    while hi - lo > 1e-4 {
        let mid = 0.5 * (lo + hi);
        if ok(mid)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(lo)
}

/// The tests' settings in their allowed ranges: `grade_pct` -30 to 30,
/// `gradeability_speed_kmh` above 0 up to 300.
pub fn check_settings(grade_pct: f64, gradeability_speed_kmh: f64) -> crate::util::check::Checked {
    crate::util::check::in_range("grade_pct", grade_pct, -30.0, 30.0)?;
    crate::util::check::above_up_to("gradeability_speed_kmh", gradeability_speed_kmh, 0.0, 300.0)
}

/// Run the performance tests. `grade_pct`: for the top speed on a grade;
/// `gradeability_speed_kmh`: the speed for the gradeability at speed.
pub fn performance(
    v: &VehicleParams,
    env: &Environment,
    grade_pct: f64,
    gradeability_speed_kmh: f64,
) -> Result<PerfResult, SimError> {
    check_settings(grade_pct, gradeability_speed_kmh)?;
    let flat = Environment {
        grade_pct: Some(0.0),
        ..env.clone()
    };
    // Acceleration: 60 s flat out at 0.01 s steps.
    let ts = flat_out(v, &flat, 60.0, DT)?;
    let (time, speed, dist, limits) = (
        ts.column("time_s").unwrap_or_default(),
        ts.column("speed_kmh").unwrap_or_default(),
        ts.column("distance_m").unwrap_or_default(),
        ts.column("limit_code").unwrap_or_default(),
    );
    let at = |kmh: f64| crossing(&time, &speed, kmh);
    let t400 = crossing(&time, &dist, 400.0);
    let (top, top_limit) = top_speed(v, &flat)?;
    // The acceleration's limit: over the run up to 100 km/h, or to 95 % of the
    // top speed for a slower vehicle (not the time spent at top speed).
    let to = at(100.0f64.min(0.95 * top)).map_or(speed.len(), |(k, _)| k);
    let (top_grade, _) = top_speed(
        v,
        &Environment {
            grade_pct: Some(grade_pct),
            ..env.clone()
        },
    )?;
    let hold_speed = kmh_to_mps(gradeability_speed_kmh);
    Ok(PerfResult {
        t_0_40_kmh_s: at(40.0).map(|x| x.1),
        t_0_50_kmh_s: at(50.0).map(|x| x.1),
        t_0_100_kmh_s: at(100.0).map(|x| x.1),
        t_400_m_s: t400.map(|x| x.1),
        speed_at_400_m_kmh: t400.map(|(k, _)| speed[k]),
        acceleration_limit: main_limit(&limits, 1, to),
        top_speed_kmh: top,
        top_speed_limit: top_limit,
        grade_pct,
        top_speed_on_grade_kmh: top_grade,
        gradeability_speed_kmh,
        max_grade_at_speed_pct: 100.0 * steepest(|g| holds(v, env, hold_speed, g))?,
        max_grade_from_standstill_pct: 100.0 * steepest(|g| starts(v, env, g))?,
    })
}
