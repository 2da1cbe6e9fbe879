//! Monte-Carlo uncertainty: parameters drawn around their values with
//! relative tolerances, optional noise on the input speed trace; mean,
//! standard deviation and percentiles of each output, and the share of the
//! output's variance each parameter explains (seed 000, III.B: "Y % output
//! accuracy for X % input and Z % parameter accuracy").
//!
//! Tolerances are one standard deviation of a normal distribution. The share
//! of variance is the squared correlation between the parameter's draws and
//! the output (exact for an output linear in independent parameters; their sum
//! below 1 shows interactions, non-linearity or the input noise).

use crate::error::StudyError;
use std::path::Path;

use rayon::prelude::*;
use serde::Serialize;
use tractive_core::{Cycle, Summary};

use crate::progress::Progress;
use crate::sweep;
use tractive_io::scenario::{KnownCycle, Patch, Scenario, ScenarioError};

/// A parameter and its relative tolerance (0.02 = 2 %).
#[derive(Debug, Clone, PartialEq)]
pub struct Tolerance {
    /// The dotted scenario key.
    pub key: String,
    /// One-sigma tolerance relative to its value (0.02 = 2 %).
    pub relative: f64,
}

/// Parse `KEY=2%` or `KEY=0.02`.
pub fn parse_tolerance(arg: &str) -> Result<Tolerance, StudyError> {
    let (key, tol) = arg.split_once('=').ok_or_else(|| {
        StudyError::setting(format!(
            "`{arg}`: expected KEY=TOLERANCE, e.g. vehicle.mass_kg=2%"
        ))
    })?;
    let t = tol.trim();
    let value = match t.strip_suffix('%') {
        Some(p) => p.trim().parse::<f64>().map(|x| x / 100.0),
        None => t.parse::<f64>(),
    }
    .ok()
    .filter(|v| v.is_finite() && *v >= 0.0 && *v <= 1.0)
    .ok_or_else(|| {
        StudyError::setting(format!(
            "`{arg}`: '{t}' is not a tolerance from 0 % to 100 %"
        ))
    })?;
    Ok(Tolerance {
        key: key.trim().to_string(),
        relative: value,
    })
}

/// One output's spread over the Monte Carlo samples.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OutputStats {
    /// The summary key.
    pub output: String,
    /// Samples that finished (fewer than asked if the run was interrupted).
    pub samples: usize,
    /// Its value in the base scenario.
    pub base: f64,
    /// Mean over the samples.
    pub mean: f64,
    /// Standard deviation over the samples.
    pub std: f64,
    /// Standard deviation over |base|, % (the "Y % output accuracy").
    pub relative_std_pct: f64,
    /// 5th percentile.
    pub p5: f64,
    /// Median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
    /// (parameter or "input noise", share of variance 0..1).
    pub variance_share: Vec<(String, f64)>,
}

/// The outputs reported by default.
pub const OUTPUTS: [&str; 6] = [
    "energy_wh_per_km",
    "battery_net_energy_kwh",
    "final_soc",
    "max_battery_power_kw",
    "regen_energy_kwh",
    "max_speed_deficit_kmh",
];

/// Deterministic normal draws (xorshift + Box-Muller).
struct Normal(u64);
impl Normal {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn draw(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// The scenario as a full table (preset resolved), so dotted keys find their values.
fn resolved_table(sc: &Scenario, cycle_ref: &str) -> Result<toml::Table, StudyError> {
    let mut t = toml::Table::new();
    t.insert("cycle".into(), toml::Value::String(cycle_ref.to_string()));
    t.insert(
        "vehicle".into(),
        toml::Value::try_from(&sc.vehicle).map_err(|e| e.to_string())?,
    );
    t.insert(
        "environment".into(),
        toml::Value::try_from(&sc.environment).map_err(|e| e.to_string())?,
    );
    t.insert(
        "options".into(),
        toml::Value::try_from(&sc.options).map_err(|e| e.to_string())?,
    );
    Ok(t)
}

fn get_path<'a>(table: &'a toml::Table, path: &str) -> Option<&'a toml::Value> {
    let mut parts = path.split('.');
    let mut v = table.get(parts.next()?)?;
    for p in parts {
        v = v.as_table()?.get(p)?;
    }
    Some(v)
}

/// Every dotted key whose value is a number (for "did you mean").
fn numeric_keys(table: &toml::Table, prefix: &str) -> Vec<String> {
    let mut keys = Vec::new();
    for (k, v) in table {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(t) => keys.extend(numeric_keys(t, &key)),
            toml::Value::Float(_) | toml::Value::Integer(_) => keys.push(key),
            _ => {}
        }
    }
    keys
}

/// The trace with each speed sample scaled by `1 + relative·z` (clamped at 0), grade kept.
fn noisy_cycle(cycle: &Cycle, relative: f64, z: &[f64]) -> Result<Cycle, String> {
    let speeds = cycle
        .speed_mps()
        .iter()
        .zip(z)
        .map(|(v, e)| (v * (1.0 + relative * e)).max(0.0))
        .collect();
    Cycle::new(cycle.name.clone(), cycle.time_s().to_vec(), speeds)
        .map(|c| c.with_grade_profile(cycle.grade().clone()))
        .map_err(|e| e.to_string())
}

/// r² between a parameter's draws and an output (0 when either is constant).
fn squared_correlation(xs: &[f64], ys: &[f64]) -> f64 {
    let n = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let sxy: f64 = xs.iter().zip(ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    let syy: f64 = ys.iter().map(|y| (y - my).powi(2)).sum();
    if sxx > 0.0 && syy > 0.0 {
        sxy * sxy / (sxx * syy)
    } else {
        0.0
    }
}

/// What a Monte Carlo draws and what it reports.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// The parameters drawn and their tolerances.
    pub params: Vec<Tolerance>,
    /// Relative one-sigma noise on each speed sample (0: none).
    pub speed_noise: f64,
    /// How many samples to draw.
    pub samples: usize,
    /// The random seed (the same seed draws the same samples).
    pub seed: u64,
    /// Summary keys to report.
    pub outputs: Vec<String>,
}

impl Settings {
    /// Settings from the command line's words: `params` as `KEY=TOL`,
    /// `input_noise` as `speed=TOL`, no `outputs` meaning [`OUTPUTS`].
    /// At least one tolerance or the input noise must be given.
    pub fn from_specs(
        params: &[String],
        input_noise: Option<&str>,
        samples: usize,
        seed: u64,
        outputs: Vec<String>,
    ) -> Result<Settings, StudyError> {
        let params = params
            .iter()
            .map(|p| parse_tolerance(p))
            .collect::<Result<Vec<_>, _>>()?;
        let speed_noise = match input_noise {
            None => 0.0,
            Some(spec) => {
                let t = parse_tolerance(spec)?;
                if t.key != "speed" {
                    return Err(format!("--input-noise {spec}: only speed=TOL is supported").into());
                }
                t.relative
            }
        };
        if params.is_empty() && speed_noise == 0.0 {
            return Err("give at least one --param KEY=TOL or --input-noise speed=TOL".into());
        }
        let outputs = if outputs.is_empty() {
            OUTPUTS.iter().map(|s| s.to_string()).collect()
        } else {
            outputs
        };
        Ok(Settings {
            params,
            speed_noise,
            samples,
            seed,
            outputs,
        })
    }
}

/// Run the Monte Carlo on `sc` (whose cycle the scenario names `cycle_ref`,
/// relative to `base_dir`): the draws from the seed, in parallel, deterministic.
pub fn run(
    sc: &Scenario,
    cycle_ref: &str,
    base_dir: &Path,
    settings: &Settings,
    progress: &Progress,
) -> Result<Vec<OutputStats>, StudyError> {
    let Settings {
        params,
        speed_noise,
        samples,
        seed,
        outputs,
    } = settings;
    let (speed_noise, samples, seed) = (*speed_noise, *samples, *seed);
    if !(2..=1_000_000).contains(&samples) {
        return Err(StudyError::setting("--samples must be from 2 to 1000000"));
    }
    let base_table = resolved_table(sc, cycle_ref)?;
    let mut base_values = Vec::with_capacity(params.len());
    for p in params {
        match get_path(&base_table, &p.key).and_then(sweep::as_number) {
            Some(x) => base_values.push(x),
            None => {
                let keys = numeric_keys(&base_table, "");
                let hint = tractive_io::suggest::hint(
                    &p.key,
                    keys.iter().map(String::as_str),
                    0.9,
                    String::new,
                );
                let msg = format!(
                    "`{}` is not a number in this scenario (after its preset is applied). {hint}",
                    p.key
                );
                return Err(msg.trim_end().into());
            }
        }
    }
    let base_summary = sc
        .run()
        .map_err(|e| StudyError::run("the base scenario", e))?
        .summary;
    // All draws first, from one generator: the same numbers whatever the threads.
    let mut rng = Normal(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1);
    let n_speed = sc.cycle.len();
    let draws: Vec<(Vec<f64>, Vec<f64>)> = (0..samples)
        .map(|_| {
            let p: Vec<f64> = params.iter().map(|_| rng.draw()).collect();
            let noise: Vec<f64> = if speed_noise > 0.0 {
                (0..n_speed).map(|_| rng.draw()).collect()
            } else {
                Vec::new()
            };
            (p, noise)
        })
        .collect();
    // The base scenario's cycle, already read: samples do not re-read a CSV.
    let known = KnownCycle::named(cycle_ref, sc.cycle.clone());
    let results: Vec<Option<Result<Summary, ScenarioError>>> = draws
        .par_iter()
        .enumerate()
        .map(|(i, (z, noise))| {
            if progress.stopped() {
                return None;
            }
            let label = format!("uncertainty sample {}", i + 1);
            let sets: Vec<Patch> = params
                .iter()
                .zip(&base_values)
                .zip(z)
                .map(|((p, base), zi)| {
                    Patch::new(&p.key, toml::Value::Float(base * (1.0 + p.relative * zi)))
                })
                .collect();
            let result =
                sweep::variant(&label, &base_table, base_dir, &sets, &known).and_then(|mut s| {
                    if !noise.is_empty() {
                        s.cycle = noisy_cycle(&sc.cycle, speed_noise, noise)
                            .map_err(|message| ScenarioError::at_field(&label, "cycle", message))?;
                    }
                    sweep::summary_of(&label, &s)
                });
            progress.finish_one();
            Some(result)
        })
        .collect();
    // An interrupted run reports on the samples that finished.
    let (draws, results): (Vec<_>, Vec<_>) = draws
        .into_iter()
        .zip(results)
        .filter_map(|(d, r)| Some((d, r?)))
        .unzip();
    if draws.len() < 2 {
        return Err(StudyError::setting(format!(
            "stopped after {} samples; at least 2 are needed",
            draws.len()
        )));
    }
    let summaries: Vec<Summary> = results
        .into_iter()
        .collect::<Result<_, _>>()
        .map_err(|e| e.to_string())?;
    let value = |s: &Summary, key: &str| -> Option<f64> {
        crate::sweep::summary_fields(s)
            .into_iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v)
    };
    outputs
        .iter()
        .map(|out| {
            let ys: Vec<f64> = summaries
                .iter()
                .map(|s| value(s, out))
                .collect::<Option<_>>()
                .ok_or_else(|| {
                    StudyError::setting(format!("`{out}` is not a numeric summary key"))
                })?;
            let n = ys.len() as f64;
            let mean = ys.iter().sum::<f64>() / n;
            let var = ys.iter().map(|y| (y - mean).powi(2)).sum::<f64>() / (n - 1.0);
            let mut sorted = ys.clone();
            sorted.sort_by(f64::total_cmp);
            let pct = |q: f64| tractive_core::util::num::quantile_sorted(&sorted, q);
            let mut shares: Vec<(String, f64)> = params
                .iter()
                .enumerate()
                .map(|(j, p)| {
                    (
                        p.key.clone(),
                        squared_correlation(&draws.iter().map(|d| d.0[j]).collect::<Vec<_>>(), &ys),
                    )
                })
                .collect();
            if speed_noise > 0.0 {
                let explained: f64 = shares.iter().map(|s| s.1).sum();
                // An output that does not vary has no variance to share out.
                let rest = if var > 0.0 {
                    (1.0 - explained).max(0.0)
                } else {
                    0.0
                };
                shares.push(("input noise and interactions".into(), rest));
            }
            let base = value(&base_summary, out).unwrap_or(f64::NAN);
            Ok(OutputStats {
                output: out.clone(),
                samples: ys.len(),
                base,
                mean,
                std: var.sqrt(),
                relative_std_pct: if base != 0.0 {
                    100.0 * var.sqrt() / base.abs()
                } else {
                    0.0
                },
                p5: pct(0.05),
                p50: pct(0.5),
                p95: pct(0.95),
                variance_share: shares,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use tractive_io::scenario::set_path;
    use tractive_io::scenario::{self, load_str, Overrides};

    fn ece15() -> Scenario {
        load_str(
            "<test>",
            "cycle = \"ece15\"\n[vehicle]\npreset = \"tesla_model3_rwd\"\n",
            Path::new("."),
            &Overrides::default(),
        )
        .unwrap()
    }

    /// Settings with a tolerance on `key`.
    fn on(
        key: &str,
        relative: f64,
        speed_noise: f64,
        samples: usize,
        seed: u64,
        outputs: &[&str],
    ) -> Settings {
        Settings {
            params: vec![Tolerance {
                key: key.into(),
                relative,
            }],
            speed_noise,
            samples,
            seed,
            outputs: outputs.iter().map(|s| s.to_string()).collect(),
        }
    }

    fn run_ece15(settings: &Settings, progress: &Progress) -> Result<Vec<OutputStats>, StudyError> {
        run(&ece15(), "ece15", Path::new("."), settings, progress)
    }

    fn energy(stats: &[OutputStats]) -> &OutputStats {
        &stats[0]
    }

    #[test]
    fn tolerances_parse_as_percent_or_fraction_and_bad_ones_are_named() {
        assert_eq!(
            parse_tolerance("vehicle.mass_kg=2%").unwrap(),
            Tolerance {
                key: "vehicle.mass_kg".into(),
                relative: 0.02
            }
        );
        assert_eq!(parse_tolerance("a.b = 0.05").unwrap().relative, 0.05);
        for bad in [
            "vehicle.mass_kg",
            "vehicle.mass_kg=abc",
            "vehicle.mass_kg=150%",
            "vehicle.mass_kg=-1%",
        ] {
            let e = parse_tolerance(bad).unwrap_err().to_string();
            assert!(e.contains(bad.split('=').next().unwrap()), "{e}");
        }
    }

    #[test]
    fn squared_correlation_recovers_variance_shares_of_a_linear_function() {
        // y = 3 z1 + z2 with independent unit normals: shares 9/10 and 1/10.
        let mut rng = Normal(7);
        let z: Vec<(f64, f64)> = (0..20_000).map(|_| (rng.draw(), rng.draw())).collect();
        let y: Vec<f64> = z.iter().map(|(a, b)| 3.0 * a + b).collect();
        let s1 = squared_correlation(&z.iter().map(|p| p.0).collect::<Vec<_>>(), &y);
        let s2 = squared_correlation(&z.iter().map(|p| p.1).collect::<Vec<_>>(), &y);
        // Sampling error of r² here is about 2r(1-r²)/sqrt(n) ≈ 0.0013; 0.01 is over 7 of those.
        assert!(
            (s1 - 0.9).abs() < 0.01 && (s2 - 0.1).abs() < 0.01,
            "{s1} {s2}"
        );
        assert_eq!(squared_correlation(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]), 0.0);
    }

    #[test]
    fn mass_tolerance_spreads_energy_as_its_finite_difference_sensitivity_predicts() {
        let sc = ece15();
        let settings = on("vehicle.mass_kg", 0.01, 0.0, 400, 3, &["energy_wh_per_km"]);
        let stats = run_ece15(&settings, &Progress::default()).unwrap();
        // Central difference at ±1 % mass.
        let at = |f: f64| {
            let mut t = resolved_table(&sc, "ece15").unwrap();
            let m = get_path(&t, "vehicle.mass_kg").unwrap().as_float().unwrap();
            set_path(&mut t, "vehicle.mass_kg", toml::Value::Float(m * f)).unwrap();
            scenario::load_table("<fd>", t, Path::new("."), &Default::default())
                .unwrap()
                .run()
                .unwrap()
                .summary
                .energy_wh_per_km
                .unwrap()
        };
        let predicted_std = (at(1.01) - at(0.99)) / 2.0;
        let e = energy(&stats);
        // A sample std from n = 400 draws has relative error ≈ 1/sqrt(2n) = 3.5 %; allow 3 of those.
        assert!(
            (e.std / predicted_std - 1.0).abs() < 0.106,
            "std {} vs predicted {predicted_std}",
            e.std
        );
        // Energy is near-linear in mass over ±3 %: mass explains nearly all the variance.
        assert!(e.variance_share[0].1 > 0.99, "{:?}", e.variance_share);
        assert!(e.p5 < e.p50 && e.p50 < e.p95);
        // The standard error of the mean is std/sqrt(400); the mean stays within 3 of them.
        assert!(
            (e.mean - e.base).abs() < 3.0 * e.std / 20.0,
            "mean {} base {}",
            e.mean,
            e.base
        );
    }

    #[test]
    fn results_are_the_same_on_one_thread_and_many_and_follow_the_seed() {
        let go = |seed| {
            run_ece15(
                &on("vehicle.mass_kg", 0.03, 0.01, 40, seed, &OUTPUTS),
                &Progress::default(),
            )
            .unwrap()
        };
        let many = go(5);
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| go(5));
        assert_eq!(many, one);
        assert_ne!(go(6)[0].mean, many[0].mean);
        // With input noise the residual is reported, so one parameter's share and it add to 1.
        let shares = &many[0].variance_share;
        assert_eq!(shares.last().unwrap().0, "input noise and interactions");
        assert!(
            (shares.iter().map(|s| s.1).sum::<f64>() - 1.0).abs() < 1e-9,
            "{shares:?}"
        );
        // The Tesla follows ECE-15 exactly: no trace miss, so nothing to share.
        let miss = many
            .iter()
            .find(|s| s.output == "max_speed_deficit_kmh")
            .unwrap();
        assert!(
            miss.std == 0.0 && miss.variance_share.iter().all(|s| s.1 == 0.0),
            "{miss:?}"
        );
    }

    #[test]
    fn keys_that_are_not_numbers_and_bad_sample_counts_are_refused() {
        let none = Progress::default();
        let e = run_ece15(
            &on("vehicle.mass_kgg", 0.01, 0.0, 10, 1, &["energy_wh_per_km"]),
            &none,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("did you mean `vehicle.mass_kg`"), "{e}");
        let e = run_ece15(
            &on("vehicle.mass_kg", 0.01, 0.0, 1, 1, &["energy_wh_per_km"]),
            &none,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("--samples"), "{e}");
        let e = run_ece15(
            &on("vehicle.mass_kg", 0.01, 0.0, 4, 1, &["no_such_output"]),
            &none,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("no_such_output"), "{e}");
    }

    #[test]
    fn a_stopped_run_refuses_to_report_on_too_few_samples() {
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true));
        let settings = on("vehicle.mass_kg", 0.01, 0.0, 10, 1, &["energy_wh_per_km"]);
        let e = run_ece15(&settings, &Progress::new(stop))
            .unwrap_err()
            .to_string();
        assert!(e.contains("stopped after 0 samples"), "{e}");
    }
}
