//! `tractive fit dc-motor`: a separately-excited DC machine's parameters
//! from bench tests (seed 001 slides 26-27), each a CSV of constant-input
//! steps (plateaus) at any rate up to 1 kHz:
//!
//! - **locked rotor** (`time_s`, `armature_voltage_v`, `armature_current_a`,
//!   optionally `field_voltage_v`, `field_current_a`): the armature
//!   resistance at each plateau's current, V / I, as a table over current
//!   (the brush drop makes it fall); each circuit's time constant L / R from
//!   the area between its current and the plateau it rises to, so L.
//! - **no load** (`time_s`, `armature_voltage_v`, `armature_current_a`,
//!   `field_current_a`, `speed_rpm`): at each plateau the back EMF
//!   E = V - R(I) I gives K_m(i_f) = E / (i_f w) (a table over field
//!   current), and the electromagnetic torque K_m i_f I, all spent on
//!   friction, gives viscous and Coulomb friction by least squares.
//! - **spin-down** (`time_s`, `speed_rpm`, armature open): the rotor's
//!   inertia from J (w_0 - w_end) = integral of (B w + T_c) dt.
//!
//! A plateau runs from one step of the test's input to the next (a jump of
//! the median-of-5 input by more than 5 % of its range); its steady value is
//! the mean over its last half.

use crate::error::StudyError;
use tractive_io::table::NumericCsv;

/// A run of samples between two steps of the input: [start, end).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Plateau {
    start: usize,
    end: usize,
}

impl Plateau {
    /// Mean of `y` over the plateau's last half (settled).
    fn settled(&self, y: &[f64]) -> f64 {
        let from = self.start + (self.end - self.start) / 2;
        y[from..self.end].iter().sum::<f64>() / (self.end - from) as f64
    }
}

fn median5(y: &[f64], k: usize) -> f64 {
    let lo = k.saturating_sub(2);
    let hi = (k + 3).min(y.len());
    let mut w: Vec<f64> = y[lo..hi].to_vec();
    w.sort_by(f64::total_cmp);
    w[w.len() / 2]
}

/// The plateaus of a stepped input `u` (at least `min_len` samples each).
fn plateaus(u: &[f64], min_len: usize) -> Vec<Plateau> {
    let (lo, hi) = u
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let threshold = 0.05 * (hi - lo).max(1e-12);
    let m: Vec<f64> = (0..u.len()).map(|k| median5(u, k)).collect();
    let mut edges = vec![0];
    for k in 1..u.len() {
        // A step: the median moves by more than the threshold and stays there.
        if (m[k] - m[edges[edges.len() - 1].max(k.saturating_sub(3))]).abs() > threshold
            && k - edges[edges.len() - 1] >= min_len
        {
            edges.push(k);
        }
    }
    edges.push(u.len());
    edges
        .windows(2)
        .map(|w| Plateau {
            start: w[0],
            end: w[1],
        })
        .filter(|p| p.end - p.start >= min_len)
        .collect()
}

/// The time constant of the rise into plateau `p` of `y` (from the settled
/// value of the plateau before, `before`): the area between the settled
/// value and the signal over the plateau's first half, over the step's size.
fn time_constant(t: &[f64], y: &[f64], p: &Plateau, before: f64) -> Option<f64> {
    let settled = p.settled(y);
    let size = settled - before;
    if size.abs() < 1e-9 {
        return None;
    }
    let half = p.start + (p.end - p.start) / 2;
    let mut area = 0.0;
    for k in (p.start + 1)..half {
        let (a, b) = (settled - y[k - 1], settled - y[k]);
        area += 0.5 * (a + b) * (t[k] - t[k - 1]);
    }
    // The plateau's first sample is the step's instant: the input already
    // stepped, the current not yet (a logger samples both at once).
    Some(area / size)
}

/// What the locked-rotor test gives.
#[derive(Debug, Clone, PartialEq)]
pub struct LockedRotor {
    /// (current, resistance) per plateau, sorted by current.
    pub resistance: Vec<(f64, f64)>,
    /// Armature inductance from the current's rise, H.
    pub armature_inductance_h: Option<f64>,
    /// Field winding resistance, ohm.
    pub field_resistance_ohm: Option<f64>,
    /// Field winding inductance, H.
    pub field_inductance_h: Option<f64>,
}

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// A circuit's plateaus: (current, V / I) each, and the mean L from the rises.
fn circuit(t: &[f64], v: &[f64], i: &[f64]) -> (Vec<(f64, f64)>, Option<f64>) {
    let ps = plateaus(v, 20);
    let mut points = Vec::new();
    let mut inductances = Vec::new();
    for (k, p) in ps.iter().enumerate() {
        let (vs, is) = (p.settled(v), p.settled(i));
        if is.abs() < 1e-3 * i.iter().fold(0.0f64, |a, x| a.max(x.abs())) {
            continue;
        }
        let r = vs / is;
        points.push((is.abs(), r));
        let (before, v_before) = if k > 0 {
            (ps[k - 1].settled(i), ps[k - 1].settled(v))
        } else {
            (0.0, 0.0)
        };
        // Only steps large enough to measure (a tenth of the plateau's
        // current). With L di/dt = V - g(i), g(i) = R(i) i, the area between
        // the settled current and the rise is L (i1 - i0) / s for g linear
        // between the plateaus, s = (V1 - V0) / (i1 - i0) its chord: so
        // L = tau s, exact for a piecewise-linear R(i) i (a resistance that
        // falls with current makes the rise slower than L / R(i1)).
        if (is - before).abs() > 0.1 * is.abs() {
            if let Some(tau) = time_constant(t, i, p, before) {
                let chord = (vs - v_before) / (is - before);
                if tau > 0.0 && chord > 0.0 {
                    inductances.push(tau * chord);
                }
            }
        }
    }
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    (points, mean(&inductances))
}

/// The armature and field circuits from a locked-rotor log
/// (`time_s`, and voltages and currents).
pub fn locked_rotor(log: &NumericCsv) -> Result<LockedRotor, StudyError> {
    let t = log.time_column(log.require(&["time_s"])?)?;
    let v = log.column(log.require(&["armature_voltage_v"])?)?;
    let i = log.column(log.require(&["armature_current_a"])?)?;
    let (resistance, armature_inductance_h) = circuit(&t, &v, &i);
    if resistance.len() < 2 {
        return Err(StudyError::from(log.whole(format!("found {} voltage plateau(s) with current; the locked-rotor test needs steps at two or more voltages", resistance.len()
        ))));
    }
    let (mut field_resistance_ohm, mut field_inductance_h) = (None, None);
    if let (Some(cv), Some(ci)) = (
        log.find(&["field_voltage_v"]),
        log.find(&["field_current_a"]),
    ) {
        let (points, l) = circuit(&t, &log.column(cv)?, &log.column(ci)?);
        field_resistance_ohm = mean(&points.iter().map(|p| p.1).collect::<Vec<_>>());
        field_inductance_h = l;
    }
    Ok(LockedRotor {
        resistance,
        armature_inductance_h,
        field_resistance_ohm,
        field_inductance_h,
    })
}

/// The armature resistance at current `i` from the locked-rotor table.
fn resistance_at(table: &[(f64, f64)], i: f64) -> f64 {
    let xs: Vec<f64> = table.iter().map(|p| p.0).collect();
    let ys: Vec<f64> = table.iter().map(|p| p.1).collect();
    tractive_core::util::interp::lerp_table(&xs, &ys, i.abs())
}

/// The log's `speed_rpm` in rad/s.
fn speed_rad_s(log: &NumericCsv) -> Result<Vec<f64>, StudyError> {
    Ok(log
        .column(log.require(&["speed_rpm"])?)?
        .iter()
        .map(|n| n / tractive_core::util::units::RPM_PER_RAD_S)
        .collect())
}

/// What the no-load test gives.
#[derive(Debug, Clone, PartialEq)]
pub struct NoLoad {
    /// (field current, K_m) per field level, sorted.
    pub machine_constant: Vec<(f64, f64)>,
    /// Viscous friction, N m per rad/s.
    pub viscous_nm_per_rad_s: f64,
    /// Coulomb (dry) friction, N m.
    pub coulomb_nm: f64,
    /// R^2 of the friction line.
    pub friction_r2: f64,
}

/// The machine constant and friction from a no-load log, with the
/// locked-rotor test's resistances.
pub fn no_load(log: &NumericCsv, r: &LockedRotor) -> Result<NoLoad, StudyError> {
    log.time_column(log.require(&["time_s"])?)?;
    let v = log.column(log.require(&["armature_voltage_v"])?)?;
    let i = log.column(log.require(&["armature_current_a"])?)?;
    let i_f = log.column(log.require(&["field_current_a"])?)?;
    let w = speed_rad_s(log)?;
    // A plateau ends where either input steps.
    let mut ps = plateaus(&v, 20);
    let field_steps = plateaus(&i_f, 20);
    let mut cuts: Vec<usize> = ps.iter().chain(&field_steps).map(|p| p.start).collect();
    cuts.push(v.len());
    cuts.sort_unstable();
    cuts.dedup();
    ps = cuts
        .windows(2)
        .map(|c| Plateau {
            start: c[0],
            end: c[1],
        })
        .filter(|p| p.end - p.start >= 20)
        .collect();
    let mut km_points = Vec::new();
    let mut friction_rows = Vec::new();
    let mut torques = Vec::new();
    for p in &ps {
        let (vs, is, fs, ws) = (p.settled(&v), p.settled(&i), p.settled(&i_f), p.settled(&w));
        if ws <= 1.0 || fs <= 0.0 {
            continue;
        }
        let e = vs - resistance_at(&r.resistance, is) * is;
        let km = e / (fs * ws);
        km_points.push((fs, km));
        friction_rows.push([ws, 1.0]);
        torques.push(km * fs * is);
    }
    if friction_rows.len() < 3 {
        return Err(StudyError::from(log.whole(format!("found {} steady no-load point(s); the no-load test needs three or more (several voltages or field currents)", friction_rows.len()
        ))));
    }
    // K_m by field level: points within 2 % of a field current merge.
    km_points.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut levels: Vec<(f64, f64, usize)> = Vec::new();
    for (f, k) in km_points {
        match levels.last_mut() {
            Some(l) if (f - l.0 / l.2 as f64).abs() <= 0.02 * f => {
                l.0 += f;
                l.1 += k;
                l.2 += 1;
            }
            _ => levels.push((f, k, 1)),
        }
    }
    let fit = crate::lsq::fit(&friction_rows, &torques).ok_or_else(|| {
        log.whole("the no-load points do not determine the friction (all at one speed?)")
    })?;
    Ok(NoLoad {
        machine_constant: levels
            .iter()
            .map(|l| (l.0 / l.2 as f64, l.1 / l.2 as f64))
            .collect(),
        viscous_nm_per_rad_s: fit.beta[0],
        coulomb_nm: fit.beta[1],
        friction_r2: fit.r_squared(),
    })
}

/// The rotor's inertia from a spin-down with the armature open, kg m^2.
pub fn spin_down(log: &NumericCsv, friction: &NoLoad) -> Result<f64, StudyError> {
    let t = log.time_column(log.require(&["time_s"])?)?;
    let w = speed_rad_s(log)?;
    // While turning only: the Coulomb term stops with the rotor.
    let n = w.iter().position(|&x| x <= 0.02 * w[0]).unwrap_or(w.len());
    if n < 10 {
        return Err(StudyError::from(log.whole(
            "the spin-down needs the rotor turning for at least 10 samples",
        )));
    }
    let drag = |x: f64| friction.viscous_nm_per_rad_s * x + friction.coulomb_nm;
    // The speeds at both ends as means of 5 samples (the noise averages
    // out), the impulse between the middles of those windows.
    let head = w[..5].iter().sum::<f64>() / 5.0;
    let tail = w[n - 5..n].iter().sum::<f64>() / 5.0;
    let mut impulse = 0.0;
    for k in 3..(n - 2) {
        impulse += 0.5 * (drag(w[k - 1]) + drag(w[k])) * (t[k] - t[k - 1]);
    }
    let j = impulse / (head - tail);
    if !(j.is_finite() && j > 0.0) {
        return Err(StudyError::from(
            log.whole("the speed does not fall; is the armature open?"),
        ));
    }
    Ok(j)
}
