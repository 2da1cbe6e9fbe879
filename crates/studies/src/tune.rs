//! `tractive tune`: the driver's PI gains that minimise one of seed 003's
//! performance indices (IAE, ISE, ITAE, ITSE; its Table 7) on a scenario's
//! cycle in dynamic mode. A log-spaced grid over (kp, ki), then a pattern
//! search around the best point with the step halving in log space; every
//! run in parallel, deterministic (the result does not depend on the
//! thread count).

use crate::error::StudyError;
use crate::progress::Progress;
use rayon::prelude::*;
use tractive_core::engine::options::Mode;
use tractive_core::engine::results::DynamicSummary;

use tractive_io::scenario::Scenario;

/// The index to minimise.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Index {
    /// Integral of the absolute speed error (seed 003 eq. 8).
    Iae,
    /// Integral of the squared error.
    Ise,
    /// Integral of time times the absolute error.
    Itae,
    /// Integral of time times the squared error.
    Itse,
}

impl Index {
    /// The index named `s` (`iae`, `ise`, `itae`, `itse`).
    pub fn parse(s: &str) -> Result<Index, StudyError> {
        match s.to_ascii_lowercase().as_str() {
            "iae" => Ok(Index::Iae),
            "ise" => Ok(Index::Ise),
            "itae" => Ok(Index::Itae),
            "itse" => Ok(Index::Itse),
            other => Err(StudyError::setting(format!(
                "--index {other}: allowed iae, ise, itae, itse"
            ))),
        }
    }

    /// The index of a run (none without a trace to follow).
    pub fn of(self, d: &DynamicSummary) -> Option<f64> {
        match self {
            Index::Iae => d.iae_m,
            Index::Ise => d.ise_m2_per_s,
            Index::Itae => d.itae_m_s,
            Index::Itse => d.itse_m2,
        }
    }
}

/// One evaluated pair of gains.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// The proportional gain.
    pub kp: f64,
    /// The integral gain.
    pub ki: f64,
    /// The run's tracking indices.
    pub indices: DynamicSummary,
    /// The value of the index minimised.
    pub value: f64,
}

/// The search's ranges and effort.
#[derive(Debug, Clone)]
pub struct TuneOptions {
    /// The index minimised.
    pub index: Index,
    /// The range of kp searched (lowest, highest).
    pub kp_range: (f64, f64),
    /// The range of ki searched (lowest, highest).
    pub ki_range: (f64, f64),
    /// Grid points per gain.
    pub grid: usize,
    /// Halvings of the pattern search's step.
    pub refinements: usize,
}

impl Default for TuneOptions {
    fn default() -> Self {
        TuneOptions {
            index: Index::Iae,
            kp_range: (0.02, 5.0),
            ki_range: (0.002, 2.0),
            grid: 7,
            refinements: 6,
        }
    }
}

/// What the tuning found.
#[derive(Debug, Clone)]
pub struct TuneResult {
    /// Every trial, best first.
    pub trials: Vec<Trial>,
    /// The best gains lie on the edge of the range searched (kp, ki).
    pub at_edge: (bool, bool),
    /// The scenario's own gains, for comparison.
    pub baseline: Trial,
}

/// Equal gains up to rounding (a point reached twice by the search).
fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

fn evaluate(base: &Scenario, kp: f64, ki: f64, index: Index) -> Result<Trial, StudyError> {
    let mut sc = base.clone();
    sc.options.mode = Mode::Dynamic;
    sc.options.record_timeseries = false;
    sc.options.driver.kp = kp;
    sc.options.driver.ki = ki;
    let r = sc
        .run()
        .map_err(|e| StudyError::run(format!("kp {kp}, ki {ki}"), e))?;
    let indices = r
        .summary
        .dynamic
        .ok_or_else(|| "the run has no dynamic summary".to_string())?;
    let value = index.of(&indices).ok_or_else(|| {
        "the run has no trace to follow (a pedal log without a measured speed): nothing to tune on".to_string()
    })?;
    Ok(Trial {
        kp,
        ki,
        value,
        indices,
    })
}

/// The trials at `points`, in parallel; once `progress` is stopped, points
/// not yet started are left out.
fn evaluate_all(
    base: &Scenario,
    points: &[(f64, f64)],
    index: Index,
    progress: &Progress,
) -> Result<Vec<Trial>, StudyError> {
    let trials: Vec<Option<Trial>> = points
        .par_iter()
        .map(|&(kp, ki)| {
            if progress.stopped() {
                return Ok(None);
            }
            let trial = evaluate(base, kp, ki, index)?;
            progress.finish_one();
            Ok(Some(trial))
        })
        .collect::<Result<_, StudyError>>()?;
    Ok(trials.into_iter().flatten().collect())
}

/// The most trials [`tune`] runs with these options (the scenario's own
/// gains, the grid, eight neighbours per refinement): the total for a
/// progress line (fewer run when a neighbour was already tried).
pub fn most_trials(o: &TuneOptions) -> usize {
    1 + o.grid * o.grid + 8 * o.refinements
}

/// Search the gains; errors are the scenario's (checked on its own gains
/// first). Each trial counts one on `progress`; once it is stopped no more
/// trials start and the best of those run is returned.
pub fn tune(
    base: &Scenario,
    o: &TuneOptions,
    progress: &Progress,
) -> Result<TuneResult, StudyError> {
    for (name, (lo, hi)) in [("--kp", o.kp_range), ("--ki", o.ki_range)] {
        if !(lo > 0.0 && hi > lo && hi <= 100.0) {
            return Err(StudyError::setting(format!(
                "{name} {lo}:{hi}: give 0 < low < high <= 100"
            )));
        }
    }
    if !(2..=30).contains(&o.grid) || o.refinements > 20 {
        return Err(StudyError::setting(
            "--grid: allowed 2 to 30; --refinements: up to 20",
        ));
    }
    let baseline = evaluate(
        base,
        base.options.driver.kp,
        base.options.driver.ki,
        o.index,
    )?;
    progress.finish_one();
    // The ends exactly (the pattern search clamps onto them).
    let log_space = |(lo, hi): (f64, f64), k: usize| match k {
        0 => lo,
        k if k == o.grid - 1 => hi,
        k => (lo.ln() + (hi.ln() - lo.ln()) * k as f64 / (o.grid - 1) as f64).exp(),
    };
    let grid: Vec<(f64, f64)> = (0..o.grid)
        .flat_map(|a| (0..o.grid).map(move |b| (a, b)))
        .map(|(a, b)| (log_space(o.kp_range, a), log_space(o.ki_range, b)))
        .collect();
    let mut trials = evaluate_all(base, &grid, o.index, progress)?;
    let best_of = |t: &[Trial]| t.iter().min_by(|a, b| a.value.total_cmp(&b.value)).cloned();
    // Stopped before any grid point: the scenario's own gains are the best known.
    let mut best = best_of(&trials).unwrap_or_else(|| baseline.clone());
    // Pattern search: the eight neighbours at a factor `step` in each gain,
    // the step shrinking by its square root each round.
    let mut step = (o.kp_range.1 / o.kp_range.0).powf(1.0 / (o.grid - 1) as f64);
    for _ in 0..o.refinements {
        step = step.sqrt();
        let clamp = |x: f64, (lo, hi): (f64, f64)| x.clamp(lo, hi);
        let around: Vec<(f64, f64)> = [-1i32, 0, 1]
            .iter()
            .flat_map(|&a| [-1i32, 0, 1].map(move |b| (a, b)))
            .filter(|&(a, b)| (a, b) != (0, 0))
            .map(|(a, b)| {
                (
                    clamp(best.kp * step.powi(a), o.kp_range),
                    clamp(best.ki * step.powi(b), o.ki_range),
                )
            })
            .collect();
        // Points already tried (a neighbour clamped onto the range's edge) are not run again.
        let fresh: Vec<(f64, f64)> = around
            .into_iter()
            .filter(|p| !trials.iter().any(|t| same(t.kp, p.0) && same(t.ki, p.1)))
            .fold(Vec::new(), |mut v, p| {
                if !v.contains(&p) {
                    v.push(p);
                }
                v
            });
        let round = evaluate_all(base, &fresh, o.index, progress)?;
        trials.extend(round.iter().cloned());
        if let Some(candidate) = best_of(&round) {
            if candidate.value < best.value {
                best = candidate;
            }
        }
    }
    trials.sort_by(|a, b| a.value.total_cmp(&b.value));
    let edge = |x: f64, (lo, hi): (f64, f64)| x <= lo * (1.0 + 1e-12) || x >= hi * (1.0 - 1e-12);
    let at_edge = (edge(best.kp, o.kp_range), edge(best.ki, o.ki_range));
    Ok(TuneResult {
        trials,
        at_edge,
        baseline,
    })
}
