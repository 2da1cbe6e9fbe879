//! Road-load coefficients from coast-down tests, and synthetic coast-down
//! logs to try the fit on.
//!
//! A coasting vehicle (no drive, no brakes) decelerates by its road load:
//! `m_eff dv/dt = -(A + B v + C (v + w)^2) - m g sin(angle)`. The usual
//! regression of deceleration on speed: the log is cut into windows side
//! by side, each window's deceleration at its centre comes from a local
//! quadratic fit (a Savitzky-Golay derivative, which differentiates without
//! amplifying sensor noise), then A, B and C follow by ordinary least
//! squares, with confidence intervals from the residual variance (valid
//! because the windows do not overlap: their noise is independent). Several coasting runs may sit in one log,
//! separated by a gap in time (a `run` column is not needed).

use tractive_io::files::FileError;
use tractive_io::table::NumericCsv;

/// A coast-down log: time, speed and optionally grade and headwind per sample.
#[derive(Debug, Clone, PartialEq)]
pub struct CoastLog {
    /// Sample times, s (a new run starts where time goes back).
    pub time_s: Vec<f64>,
    /// Speed, m/s.
    pub speed_mps: Vec<f64>,
    /// Rise over run.
    pub grade: Vec<f64>,
    /// Headwind, m/s (negative: tailwind).
    pub headwind_mps: Vec<f64>,
}

/// Read `time_s`, a speed column with its unit (`speed_kmh`, `speed_mps`,
/// `speed_mph`), optional `grade_pct` and `headwind_mps`.
pub fn read_log(file: &str, text: &str) -> Result<CoastLog, FileError> {
    let t = NumericCsv::parse(file, text)?;
    let time = t.time_column(t.require(&["time_s"])?)?;
    let (c, scale) = if let Some(c) = t.find(&["speed_mps"]) {
        (c, 1.0)
    } else if let Some(c) = t.find(&["speed_kmh"]) {
        (c, 1.0 / 3.6)
    } else if let Some(c) = t.find(&["speed_mph"]) {
        (c, tractive_core::util::units::MPS_PER_MPH)
    } else {
        return Err(FileError::file(
            file,
            format!(
                "no speed column (speed_mps, speed_kmh or speed_mph); found: {}",
                t.headers.join(", ")
            ),
        ));
    };
    let speed: Vec<f64> = t.column(c)?.into_iter().map(|v| v * scale).collect();
    let optional = |names: &[&str], scale: f64| -> Result<Vec<f64>, FileError> {
        match t.find(names) {
            Some(c) => Ok(t.column(c)?.into_iter().map(|x| x * scale).collect()),
            None => Ok(vec![0.0; time.len()]),
        }
    };
    Ok(CoastLog {
        grade: optional(&["grade_pct"], 0.01)?,
        headwind_mps: optional(&["headwind_mps"], 1.0)?,
        time_s: time,
        speed_mps: speed,
    })
}

/// What the fit needs besides the log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoastOptions {
    /// Test mass, kg (for the grade force and the equivalent Crr).
    pub mass_kg: f64,
    /// Equivalent inertial mass over test mass (rotating parts), >= 1.
    pub inertia_factor: f64,
    /// For the equivalent CdA, kg/m^3.
    pub air_density: f64,
    /// Width of the local fit that gives the deceleration, s.
    pub window_s: f64,
    /// Samples below this speed are left out (tyres and brakes drag unevenly
    /// near rest), m/s.
    pub min_speed_mps: f64,
}

impl CoastOptions {
    /// The options as a test report gives them (the CLI's and Python's
    /// words): the air density, when not given, that of dry air at
    /// `ambient_c` and sea-level pressure; the lowest speed in km/h.
    pub fn from_test(
        mass_kg: f64,
        inertia_factor: f64,
        air_density: Option<f64>,
        ambient_c: f64,
        window_s: f64,
        min_speed_kmh: f64,
    ) -> CoastOptions {
        let air = tractive_core::Environment {
            ambient_temp_k: ambient_c + tractive_core::util::units::ZERO_CELSIUS_K,
            ..Default::default()
        };
        CoastOptions {
            mass_kg,
            inertia_factor,
            air_density: air_density.unwrap_or_else(|| air.air_density()),
            window_s,
            min_speed_mps: min_speed_kmh / 3.6,
        }
    }
}

/// A fitted coefficient with its 95 % confidence half-width.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Estimate {
    /// The fitted value.
    pub value: f64,
    /// The half-width of its 95 % confidence interval.
    pub ci95: f64,
}

/// A coast-down fit: the road-load coefficients and how well they explain the log.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CoastFit {
    /// Constant term A, N.
    pub a_n: Estimate,
    /// Linear term B, N/(m/s).
    pub b_n_per_mps: Estimate,
    /// Quadratic term C, N/(m/s)^2.
    pub c_n_per_mps2: Estimate,
    /// A / (m g).
    pub crr: Estimate,
    /// 2 C / rho, m^2.
    pub cda_m2: Estimate,
    /// Residual RMS of the road-load force, N.
    pub residual_rms_n: f64,
    /// Share of the force's variance the fit explains.
    pub r_squared: f64,
    /// Samples fitted.
    pub samples: usize,
    /// Coast-down runs in the log.
    pub runs: usize,
    /// The speeds fitted over, km/h (lowest, highest).
    pub speed_range_kmh: (f64, f64),
}

/// Fit A, B, C to a coast-down log.
pub fn fit(file: &str, log: &CoastLog, o: &CoastOptions) -> Result<CoastFit, FileError> {
    use tractive_core::util::units::G;
    if !(o.mass_kg > 0.0 && o.inertia_factor >= 1.0 && o.air_density > 0.0 && o.window_s > 0.0) {
        return Err(FileError::file(
            file,
            "mass, inertia factor (>= 1), air density and window must be positive",
        ));
    }
    let n = log.time_s.len();
    // Runs: split where the time jumps by more than five median steps, or the speed rises.
    let mut steps: Vec<f64> = log.time_s.windows(2).map(|w| w[1] - w[0]).collect();
    steps.sort_by(f64::total_cmp);
    let median_dt = steps.get(steps.len() / 2).copied().unwrap_or(1.0);
    let mut runs = Vec::new();
    let mut start = 0;
    for k in 1..=n {
        if k == n || log.time_s[k] - log.time_s[k - 1] > 5.0 * median_dt {
            runs.push(start..k);
            start = k;
        }
    }
    let half = ((o.window_s / 2.0) / median_dt).round().max(2.0) as usize;
    let m_eff = o.mass_kg * o.inertia_factor;
    // Rows: [1, v, (v + w)^2] -> force.
    let mut x: Vec<[f64; 3]> = Vec::new();
    let mut y: Vec<f64> = Vec::new();
    let (mut vmin, mut vmax) = (f64::INFINITY, 0.0_f64);
    for r in &runs {
        if r.len() < 2 * half + 1 {
            continue;
        }
        // One deceleration per window, the windows side by side: overlapping
        // windows share their noise, and the confidence intervals of least
        // squares hold only for independent rows.
        for k in (r.start + half..r.end - half).step_by(2 * half + 1) {
            // The window's fitted speed, not the reading: a noisy regressor
            // would bias A, B and C (they are strongly correlated).
            let (v, accel) = local_fit(
                &log.time_s[k - half..=k + half],
                &log.speed_mps[k - half..=k + half],
                log.time_s[k],
            );
            if v < o.min_speed_mps {
                continue;
            }
            let air = v + log.headwind_mps[k];
            let grade_force = o.mass_kg * G * log.grade[k].atan().sin();
            x.push([1.0, v, air * air.abs()]);
            y.push(-m_eff * accel - grade_force);
            vmin = vmin.min(v);
            vmax = vmax.max(v);
        }
    }
    if y.len() < 6 {
        return Err(FileError::file(file, format!(
            "{} usable windows (coasting above {:.1} km/h, {:.1} s from each run's ends); a fit needs at least 6 windows",
            y.len(), o.min_speed_mps * 3.6, o.window_s / 2.0
        )));
    }
    let f = crate::lsq::fit(&x, &y).ok_or_else(|| {
        FileError::file(
            file,
            "the speeds do not spread enough to tell A, B and C apart; coast from a higher speed",
        )
    })?;
    // The deceleration's noise grows with speed (a speed sensor's error is a
    // share of its reading): the intervals use White's
    // heteroscedasticity-consistent variance (see `lsq`).
    let est = |i: usize| Estimate {
        value: f.beta[i],
        ci95: f.ci95(i),
    };
    let (a, b, c) = (est(0), est(1), est(2));
    Ok(CoastFit {
        crr: Estimate {
            value: a.value / (o.mass_kg * G),
            ci95: a.ci95 / (o.mass_kg * G),
        },
        cda_m2: Estimate {
            value: 2.0 * c.value / o.air_density,
            ci95: 2.0 * c.ci95 / o.air_density,
        },
        a_n: a,
        b_n_per_mps: b,
        c_n_per_mps2: c,
        residual_rms_n: f.residual_rms(),
        r_squared: f.r_squared(),
        samples: y.len(),
        runs: runs.iter().filter(|r| r.len() > 2 * half).count(),
        speed_range_kmh: (vmin * 3.6, vmax * 3.6),
    })
}

/// Value and slope at `t0` of the least-squares quadratic through the
/// points (the Savitzky-Golay smoother and derivative on a uniform grid;
/// exact on any grid).
fn local_fit(t: &[f64], v: &[f64], t0: f64) -> (f64, f64) {
    let rows: Vec<[f64; 3]> = t
        .iter()
        .map(|&ti| {
            let d = ti - t0;
            [1.0, d, d * d]
        })
        .collect();
    crate::lsq::fit(&rows, v).map_or((v[v.len() / 2], 0.0), |f| (f.beta[0], f.beta[1]))
}

/// Reproducible uniform numbers in (0, 1) (xorshift64*), for synthetic logs.
pub fn uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut rng = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
    move || {
        rng ^= rng >> 12;
        rng ^= rng << 25;
        rng ^= rng >> 27;
        ((rng.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
}

/// Reproducible Gaussian noise of unit variance (Box-Muller on [`uniform`]).
pub fn gaussian(seed: u64) -> impl FnMut() -> f64 {
    let mut u = uniform(seed);
    move || {
        let (u1, u2) = (u(), u());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// A synthetic coast-down: the road load `[a, b, c]` (N, N/(m/s), N/(m/s)^2)
/// on `m_eff` kg from `v0` down to `v_end` m/s on the flat, integrated
/// (fourth-order Runge-Kutta at 1 ms) and sampled every `dt` s, each reading
/// off by Gaussian noise of `noise_frac` of itself (seeded).
pub fn synthesize(
    [a, b, c]: [f64; 3],
    m_eff: f64,
    (v0, v_end): (f64, f64),
    dt: f64,
    noise_frac: f64,
    seed: u64,
) -> (Vec<f64>, Vec<f64>) {
    let decel = |v: f64| -(a + b * v + c * v * v) / m_eff;
    let h = 1e-3;
    let per_sample = (dt / h).round() as usize;
    let (mut t, mut v) = (0.0, v0);
    let mut times = vec![0.0];
    let mut speeds = vec![v0];
    let mut gauss = gaussian(seed);
    speeds[0] *= 1.0 + noise_frac * gauss();
    while v > v_end {
        for _ in 0..per_sample {
            let k1 = decel(v);
            let k2 = decel(v + 0.5 * h * k1);
            let k3 = decel(v + 0.5 * h * k2);
            let k4 = decel(v + h * k3);
            v += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        t += dt;
        times.push(t);
        speeds.push(v * (1.0 + noise_frac * gauss()));
    }
    (times, speeds)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_local_fit_of_a_parabola_is_exact() {
        let t: Vec<f64> = (0..11).map(|k| k as f64 * 0.1).collect();
        let v: Vec<f64> = t.iter().map(|x| 20.0 - 0.5 * x + 0.1 * x * x).collect();
        let (value, slope) = local_fit(&t, &v, 0.5);
        assert!((slope - (-0.5 + 0.2 * 0.5)).abs() < 1e-9);
        assert!((value - (20.0 - 0.25 + 0.025)).abs() < 1e-9);
    }

    #[test]
    fn a_noiseless_coast_down_gives_its_coefficients_back() {
        let (t, v) = synthesize([140.0, 2.0, 0.39], 1650.0, (36.0, 4.0), 0.1, 0.0, 1);
        let log = CoastLog {
            grade: vec![0.0; t.len()],
            headwind_mps: vec![0.0; t.len()],
            time_s: t,
            speed_mps: v,
        };
        let o = CoastOptions {
            mass_kg: 1650.0,
            inertia_factor: 1.0,
            air_density: 1.2,
            window_s: 2.0,
            min_speed_mps: 3.0,
        };
        let f = fit("t", &log, &o).unwrap();
        assert!((f.a_n.value - 140.0).abs() < 0.05, "{:?}", f.a_n);
        assert!(
            (f.b_n_per_mps.value - 2.0).abs() < 0.01,
            "{:?}",
            f.b_n_per_mps
        );
        assert!(
            (f.c_n_per_mps2.value - 0.39).abs() < 2e-4,
            "{:?}",
            f.c_n_per_mps2
        );
        assert!(f.r_squared > 0.999_999);
    }
}
