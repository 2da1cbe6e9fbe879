//! A measured log replayed and compared: the simulation follows the log's
//! measured speed, and each mapped signal is set beside its simulated twin
//! with the usual error statistics.
//!
//! The log may be sampled at any rate up to 1 kHz. The speed trace the
//! simulation follows is the log's mean speed over a step centred on each
//! sample (means, unlike point samples, do not alias high-rate noise into
//! the trace). Compared signals are read the way the engine gives them:
//! powers, currents, voltages and forces as means over each step, speeds,
//! distance, SOC and temperatures as means over a step centred on its end.

use crate::error::StudyError;
use tractive_core::{Cycle, TimeSeries};
use tractive_io::files::FileError;

use tractive_io::table::NumericCsv;

/// One `--map SIGNAL=COLUMN[*FACTOR]`: a tractive time-series column (its
/// unit in its name) and the log column that measures it, scaled into that unit.
#[derive(Debug, Clone, PartialEq)]
pub struct Mapping {
    /// The tractive column (its unit in its name).
    pub signal: String,
    /// The log's column that measures it.
    pub column: String,
    /// The factor scaling the log's values into the column's unit.
    pub factor: f64,
}

/// Parse `SIGNAL=COLUMN` or `SIGNAL=COLUMN*FACTOR`.
pub fn parse_mapping(arg: &str) -> Result<Mapping, StudyError> {
    let (signal, rhs) = arg.split_once('=').ok_or_else(|| {
        format!("--map {arg}: expected SIGNAL=COLUMN, e.g. battery_current_a=I_batt")
    })?;
    let (column, factor) = match rhs.split_once('*') {
        Some((c, f)) => (
            c,
            f.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite() && *x != 0.0)
                .ok_or_else(|| {
                    StudyError::setting(format!("--map {arg}: '{f}' is not a non-zero number"))
                })?,
        ),
        None => (rhs, 1.0),
    };
    let signal = signal.trim().to_string();
    let dynamic = tractive_core::engine::dynamic::column_names();
    if TimeSeries::index_of(&signal).is_none() && !dynamic.contains(&signal.as_str()) {
        let mut names: Vec<&str> = tractive_core::engine::results::COLUMNS.to_vec();
        names.extend(dynamic);
        let hint = tractive_io::suggest::hint(&signal, names.iter().copied(), 0.8, || {
            format!("signals: {}", names.join(", "))
        });
        return Err(StudyError::setting(format!(
            "--map {arg}: `{signal}` is not a time-series column; {hint}"
        )));
    }
    Ok(Mapping {
        signal,
        column: column.trim().to_string(),
        factor,
    })
}

/// A measured log: its time and the mapped columns, scaled.
pub struct MeasuredLog {
    /// The log's file name.
    pub file: String,
    /// Sample times, s.
    pub time_s: Vec<f64>,
    /// (mapping, values) per mapped signal, speed first.
    pub signals: Vec<(Mapping, Vec<f64>)>,
}

/// Read the log's `time_s` and mapped columns. One mapping must give the
/// speed (`speed_kmh`): the trace to follow.
pub fn read_log(file: &str, text: &str, maps: &[Mapping]) -> Result<MeasuredLog, StudyError> {
    let t = NumericCsv::parse(file, text)?;
    let time = t.time_column(t.require(&["time_s"])?)?;
    if time.len() < 2 {
        return Err(StudyError::from(FileError::file(
            file,
            format!("{} rows; a log needs at least 2", time.len()),
        )));
    }
    let span = time[time.len() - 1] - time[0];
    let rate = (time.len() - 1) as f64 / span;
    if rate > 1000.0 * 1.001 {
        return Err(StudyError::from(FileError::file(
            file,
            format!("sampled at {rate:.0} Hz; up to 1 kHz is read (decimate it first)"),
        )));
    }
    if !maps.iter().any(|m| m.signal == "speed_kmh") {
        return Err(StudyError::setting("map the measured speed: --map speed_kmh=COLUMN (with *0.036 for cm/s, *3.6 for m/s, ...)"));
    }
    let mut signals = Vec::new();
    let mut ordered: Vec<&Mapping> = maps.iter().filter(|m| m.signal == "speed_kmh").collect();
    ordered.extend(maps.iter().filter(|m| m.signal != "speed_kmh"));
    for m in ordered {
        let c = t.require(&[m.column.as_str()])?;
        let values = t.column(c)?.into_iter().map(|x| x * m.factor).collect();
        signals.push((m.clone(), values));
    }
    Ok(MeasuredLog {
        file: file.to_string(),
        time_s: time.iter().map(|x| x - time[0]).collect(),
        signals,
    })
}

/// The running integral of a piecewise-linear signal: means over any
/// interval in O(log n), whatever the log's rate.
struct Integral<'a> {
    t: &'a [f64],
    y: &'a [f64],
    cum: Vec<f64>,
}

impl<'a> Integral<'a> {
    fn new(t: &'a [f64], y: &'a [f64]) -> Self {
        let mut cum = vec![0.0; t.len()];
        for i in 1..t.len() {
            cum[i] = cum[i - 1] + 0.5 * (y[i - 1] + y[i]) * (t[i] - t[i - 1]);
        }
        Integral { t, y, cum }
    }

    /// The signal at `x` (held beyond the ends).
    fn value(&self, x: f64) -> f64 {
        self.value_in(self.segment(x), x)
    }

    /// The signal at `x` on segment `j`.
    fn value_in(&self, j: usize, x: f64) -> f64 {
        let (t0, t1) = (self.t[j], self.t[j + 1]);
        let w = ((x - t0) / (t1 - t0)).clamp(0.0, 1.0);
        self.y[j] + w * (self.y[j + 1] - self.y[j])
    }

    fn segment(&self, x: f64) -> usize {
        self.t
            .partition_point(|&b| b <= x)
            .saturating_sub(1)
            .min(self.t.len() - 2)
    }

    /// The integral from the first sample to `x` (within the log).
    fn to(&self, x: f64) -> f64 {
        let x = x.clamp(self.t[0], self.t[self.t.len() - 1]);
        let j = self.segment(x);
        self.cum[j] + 0.5 * (self.y[j] + self.value_in(j, x)) * (x - self.t[j])
    }

    /// The mean over [a, b] (the value at `a` when the interval is empty).
    fn mean(&self, a: f64, b: f64) -> f64 {
        if b > a {
            (self.to(b) - self.to(a)) / (b - a)
        } else {
            self.value(a)
        }
    }
}

/// Means of `y(t)` (piecewise linear between samples) over each step
/// `(edges[k-1], edges[k]]`; the first value is `y` at `edges[0]`.
pub fn step_means(t: &[f64], y: &[f64], edges: &[f64]) -> Vec<f64> {
    let f = Integral::new(t, y);
    std::iter::once(f.value(edges[0]))
        .chain(edges.windows(2).map(|w| f.mean(w[0], w[1])))
        .collect()
}

/// Means of `y(t)` over a step centred on each time (within the log): a
/// quantity the engine gives at the end of its step (a speed, the SOC), read
/// without aliasing the log's noise.
pub fn centred_means(t: &[f64], y: &[f64], centres: &[f64], step_s: f64) -> Vec<f64> {
    let f = Integral::new(t, y);
    let (lo, hi) = (t[0], t[t.len() - 1]);
    centres
        .iter()
        .map(|&c| f.mean((c - step_s / 2.0).max(lo), (c + step_s / 2.0).min(hi)))
        .collect()
}

/// Columns the engine gives at the end of each step; the others are means over it.
const AT_STEP_END: [&str; 6] = [
    "speed_kmh",
    "target_speed_kmh",
    "distance_m",
    "soc_pct",
    "battery_temp_c",
    "speed_deficit_kmh",
];

/// The replay's step in its allowed range: 0.01 to 60 s.
pub fn check_step(step_s: f64) -> tractive_core::util::check::Checked {
    tractive_core::util::check::in_range("step", step_s, 0.01, 60.0)
}

/// The measured speed as a cycle at `step_s`: a mean over a step centred on each sample.
pub fn trace(log: &MeasuredLog, step_s: f64) -> Result<Cycle, StudyError> {
    check_step(step_s)?;
    let end = log.time_s[log.time_s.len() - 1];
    let n = tractive_core::cycle::axis_samples("the replayed log", end, step_s)
        .map_err(|m| FileError::file(&log.file, m))?
        - 1;
    let edges: Vec<f64> = (0..=n).map(|k| k as f64 * step_s).collect();
    let speed = &log.signals[0].1;
    let means = centred_means(&log.time_s, speed, &edges, step_s);
    let mps: Vec<f64> = means.iter().map(|v| (v / 3.6).max(0.0)).collect();
    Cycle::new("measured", edges, mps)
        .map_err(|e| FileError::file(&log.file, format!("the measured speed: {e}")).into())
}

/// The log's throttle and brake (mapped as `throttle` and `brake`, 0..1)
/// as a pedal log for the dynamic mode; a missing brake is zero.
pub fn pedal_log(
    log: &MeasuredLog,
) -> Result<tractive_core::engine::options::PedalLog, StudyError> {
    let find = |name: &str| log.signals.iter().find(|(m, _)| m.signal == name);
    let Some((_, throttle)) = find("throttle") else {
        return Err(
            "--pedals: map the measured throttle: --map throttle=COLUMN (0..1; *0.01 for percent)"
                .into(),
        );
    };
    let brake = find("brake").map_or_else(|| vec![0.0; throttle.len()], |(_, b)| b.clone());
    let p = tractive_core::engine::options::PedalLog {
        time_s: log.time_s.clone(),
        throttle: throttle.clone(),
        brake,
        // The log's measured speed is mapped (it is required).
        has_trace: true,
    };
    p.validate()
        .map_err(|e| FileError::file(&log.file, format!("{}: {}", e.field, e.message)))?;
    Ok(p)
}

/// Error statistics of one signal, simulated against measured.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SignalStats {
    /// The tractive column.
    pub signal: String,
    /// The log's column.
    pub column: String,
    /// Root mean square error, in the column's unit.
    pub rmse: f64,
    /// Mean absolute error.
    pub mae: f64,
    /// The largest absolute error.
    pub max_error: f64,
    /// Pearson correlation.
    pub correlation: f64,
    /// (integral simulated - integral measured) / |integral measured|, %:
    /// energy for a power, charge for a current.
    pub integral_error_pct: f64,
    /// Simulated and measured step means, row by row.
    #[serde(skip)]
    pub simulated: Vec<f64>,
    /// The measured step means, row by row.
    #[serde(skip)]
    pub measured: Vec<f64>,
}

/// Each mapped signal of `log` beside the run's.
pub fn compare(log: &MeasuredLog, ts: &TimeSeries) -> Vec<SignalStats> {
    let time = ts.column("time_s").unwrap_or_default();
    let step = if time.len() > 1 {
        time[1] - time[0]
    } else {
        1.0
    };
    // Step lengths, for the integrals (row k covers (t[k-1], t[k])).
    let dt: Vec<f64> = time.windows(2).map(|w| w[1] - w[0]).collect();
    log.signals
        .iter()
        .map(|(m, values)| {
            let sim = ts.column(&m.signal).unwrap_or_default();
            let meas = if AT_STEP_END.contains(&m.signal.as_str()) {
                centred_means(&log.time_s, values, &time, step)
            } else {
                step_means(&log.time_s, values, &time)
            };
            // Row 0 is the initial state, not a step: leave it out.
            let (s, y) = (&sim[1..], &meas[1..]);
            let n = s.len() as f64;
            let err: Vec<f64> = s.iter().zip(y).map(|(a, b)| a - b).collect();
            let mean = |v: &[f64]| v.iter().sum::<f64>() / n;
            let (ms, my) = (mean(s), mean(y));
            let cov: f64 = s.iter().zip(y).map(|(a, b)| (a - ms) * (b - my)).sum();
            let vs: f64 = s.iter().map(|a| (a - ms).powi(2)).sum();
            let vy: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
            let int = |v: &[f64]| v.iter().zip(&dt).map(|(a, d)| a * d).sum::<f64>();
            let (is, iy) = (int(s), int(y));
            SignalStats {
                signal: m.signal.clone(),
                column: m.column.clone(),
                rmse: (err.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
                mae: err.iter().map(|e| e.abs()).sum::<f64>() / n,
                max_error: err.iter().fold(0.0, |a, e| a.max(e.abs())),
                correlation: if vs > 0.0 && vy > 0.0 {
                    cov / (vs * vy).sqrt()
                } else {
                    f64::NAN
                },
                integral_error_pct: if iy != 0.0 {
                    100.0 * (is - iy) / iy.abs()
                } else {
                    f64::NAN
                },
                simulated: sim,
                measured: meas,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_means_of_a_ramp_and_of_a_fast_log() {
        // y = t sampled at 10 Hz: the mean over (k-1, k] is k - 0.5.
        let t: Vec<f64> = (0..=50).map(|k| k as f64 * 0.1).collect();
        let m = step_means(&t, &t, &[0.0, 1.0, 2.0, 3.0]);
        for (k, v) in m.iter().enumerate().skip(1) {
            assert!((v - (k as f64 - 0.5)).abs() < 1e-12, "{k}: {v}");
        }
        // A 1 kHz square wave of +-1 averages to 0 over each second.
        let t: Vec<f64> = (0..=3000).map(|k| k as f64 * 1e-3).collect();
        let y: Vec<f64> = (0..=3000)
            .map(|k| if (k / 5) % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let m = step_means(&t, &y, &[0.0, 1.0, 2.0]);
        assert!(m[1].abs() < 0.01 && m[2].abs() < 0.01, "{m:?}");
    }

    #[test]
    fn mappings_parse_and_unknown_signals_are_named() {
        let m = parse_mapping("battery_current_a=I_batt*0.1").unwrap();
        assert_eq!((m.column.as_str(), m.factor), ("I_batt", 0.1));
        let e = parse_mapping("battery_curent_a=I").unwrap_err().to_string();
        assert!(e.contains("did you mean") || e.contains("signals"), "{e}");
        assert!(parse_mapping("speed_kmh").is_err());
    }
}

/// A log replayed on a scenario's vehicle: the run and each mapped signal's
/// statistics.
#[derive(Debug, Clone)]
pub struct Replay {
    /// The run (always with its time series).
    pub result: tractive_core::SimResult,
    /// Each mapped signal, simulated against measured (not the pedals when
    /// they drove the run: they match by construction).
    pub stats: Vec<SignalStats>,
}

/// Replay `log` on `sc`'s vehicle at `step_s`: the vehicle follows the
/// log's speed, or with `pedals` its throttle and brake drive the dynamic
/// mode; then [`compare`].
pub fn replay(
    sc: &tractive_io::Scenario,
    log: &MeasuredLog,
    step_s: f64,
    pedals: bool,
) -> Result<Replay, StudyError> {
    let mut sc = sc.clone();
    sc.cycle = trace(log, step_s)?;
    sc.options.record_timeseries = true;
    if pedals {
        sc.options.pedals = Some(pedal_log(log)?);
        sc.options.mode = tractive_core::engine::options::Mode::Dynamic;
    }
    let result = sc
        .run()
        .map_err(|e| StudyError::run(format!("{} replaying {}", sc.vehicle.name, log.file), e))?;
    let Some(ts) = result.timeseries.as_ref() else {
        return Err("the run recorded no time series".into());
    };
    let mut stats = compare(log, ts);
    if pedals {
        stats.retain(|s| s.signal != "throttle" && s.signal != "brake");
    }
    Ok(Replay { result, stats })
}
