//! Drive cycles (speed traces with optional road grade) and their statistics.

use serde::Serialize;
use thiserror::Error;

use crate::util::units::mps_to_kmh;

/// Road grade along the route, as a function of distance travelled.
///
/// Grade is looked up by the vehicle's achieved distance, not by time, so a
/// vehicle that falls behind the trace still meets each hill where it is.
#[derive(Debug, Clone, PartialEq)]
pub enum GradeProfile {
    /// The same grade everywhere (rise over run, 0.03 = 3 %).
    Constant(f64),
    /// Piecewise-constant grade: `grade[i]` holds from `distance_m[i]` up to
    /// `distance_m[i + 1]` (the last value holds beyond). Distances strictly increase.
    ByDistance {
        /// Where each segment starts, m of distance driven.
        distance_m: Vec<f64>,
        /// Each segment's grade (rise over run).
        grade: Vec<f64>,
    },
}

impl GradeProfile {
    /// Whether the grade is zero everywhere.
    pub fn is_flat(&self) -> bool {
        match self {
            GradeProfile::Constant(g) => *g == 0.0,
            GradeProfile::ByDistance { grade, .. } => grade.iter().all(|g| *g == 0.0),
        }
    }

    /// Grade at `distance`, advancing `cursor` (a segment index kept by the caller,
    /// so a monotone walk costs O(1) per step).
    #[inline]
    pub fn at(&self, distance: f64, cursor: &mut usize) -> f64 {
        match self {
            GradeProfile::Constant(g) => *g,
            GradeProfile::ByDistance { distance_m, grade } => {
                let n = distance_m.len();
                while *cursor + 1 < n && distance_m[*cursor + 1] <= distance {
                    *cursor += 1;
                }
                while *cursor > 0 && distance_m[*cursor] > distance {
                    *cursor -= 1;
                }
                grade[*cursor]
            }
        }
    }
}

/// The most samples any time axis tractive builds may have: a cycle, a
/// resampled log or GPS trace, a recorded time series, a battery profile's
/// steps (10 million: a 1 kHz log of 2.8 hours, a 1 Hz trace of 115 days;
/// a time series of that length holds about 2 GB). Longer axes are refused
/// before they are allocated.
pub const MAX_SAMPLES: usize = 10_000_000;

/// The fastest speed a trace may ask for, m/s (500 km/h: beyond any road
/// vehicle; a faster sample is a unit mistake or a corrupt file).
pub const MAX_SPEED_MPS: f64 = 500.0 / 3.6;

/// The longest step between two samples, s (a day: a longer gap is a stray
/// time stamp, not a drive).
pub const MAX_STEP_S: f64 = 86_400.0;

/// The longest trace, s (about 3.2 years: range tests repeat a cycle
/// thousands of times; anything longer is a corrupt time stamp).
pub const MAX_DURATION_S: f64 = 1e8;

/// How many samples an axis of `span` seconds at `step` seconds has
/// (`floor(span / step) + 1`), or why it cannot be built: more than
/// [`MAX_SAMPLES`], or not a finite count. `what` names the axis.
pub fn axis_samples(what: &str, span: f64, step: f64) -> Result<usize, String> {
    let n = (span / step).floor() + 1.0;
    if !(n.is_finite() && n >= 1.0) {
        return Err(format!(
            "{what}: {span} s at a step of {step} s is not a time axis"
        ));
    }
    if n > MAX_SAMPLES as f64 {
        return Err(format!(
            "{what}: {span:.6e} s at a step of {step} s would be {n:.3e} samples; at most {MAX_SAMPLES} are allowed"
        ));
    }
    Ok(n as usize)
}

/// A speed trace sampled at increasing times. Built only through the checked
/// constructors, so a `Cycle` is always valid (times finite and strictly
/// increasing, speeds finite and non-negative, at least two samples) and the
/// engine does not check it again on every run.
#[derive(Debug, Clone, PartialEq)]
pub struct Cycle {
    /// The cycle's name (a bundled name, or the file it came from).
    pub name: String,
    time_s: Vec<f64>,
    speed_mps: Vec<f64>,
    grade: GradeProfile,
}

/// What is wrong with a trace, by sample index (0-based).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CycleError {
    /// Fewer samples than two (how many there were).
    #[error("a cycle needs at least 2 samples, got {0}")]
    TooShort(usize),
    /// Time and speed columns of different lengths.
    #[error("time and speed have different lengths ({time} and {speed})")]
    LengthMismatch {
        /// Samples of time.
        time: usize,
        /// Samples of speed.
        speed: usize,
    },
    /// A time that does not increase on the one before.
    #[error("sample {index}: time {time_s} s is not greater than the previous time {previous_s} s; time must increase strictly")]
    TimeNotIncreasing {
        /// The sample, 0-based.
        index: usize,
        /// Its time, s.
        time_s: f64,
        /// The time before it, s.
        previous_s: f64,
    },
    /// A time that is not a finite number.
    #[error("sample {index}: time {time_s} is not a finite number")]
    TimeNotFinite {
        /// The sample, 0-based.
        index: usize,
        /// Its time, s.
        time_s: f64,
    },
    /// A speed that is negative or not a finite number.
    #[error(
        "sample {index}: speed {speed} is not allowed; speed must be a finite number, 0 or greater"
    )]
    BadSpeed {
        /// The sample, 0-based.
        index: usize,
        /// Its speed, m/s.
        speed: f64,
    },
    /// A grade that is not finite or beyond +-100 %.
    #[error("sample {index}: grade {grade} is not allowed; grade must be finite and between -100 % and 100 %")]
    BadGrade {
        /// The sample, 0-based.
        index: usize,
        /// Its grade (rise over run).
        grade: f64,
    },
    /// More samples than a cycle may have (how many there were).
    #[error("{0} samples; a cycle may have at most {MAX_SAMPLES}")]
    TooLong(usize),
    /// A speed faster than a trace may ask for.
    #[error("sample {index}: speed {speed_kmh} km/h is faster than the {} km/h a trace may ask for", MAX_SPEED_MPS * 3.6)]
    TooFast {
        /// The sample, 0-based.
        index: usize,
        /// Its speed, km/h.
        speed_kmh: f64,
    },
    /// A step between samples longer than a trace may have.
    #[error("sample {index}: a step of {step_s} s since the previous sample; steps may be at most {MAX_STEP_S} s (a stray time stamp?)")]
    StepTooLong {
        /// The sample, 0-based.
        index: usize,
        /// The step since the sample before, s.
        step_s: f64,
    },
    /// A trace longer in time than a run may be (its span, s).
    #[error("the trace spans {0} s; at most {MAX_DURATION_S} s is allowed")]
    TooLongInTime(f64),
}

/// Cumulative distance by the trapezoidal rule, the same rule the engine
/// integrates position with.
pub fn cumulative_distance(time_s: &[f64], speed_mps: &[f64]) -> Vec<f64> {
    let mut d = Vec::with_capacity(time_s.len());
    let mut acc = 0.0;
    d.push(0.0);
    for i in 1..time_s.len() {
        acc += 0.5 * (speed_mps[i - 1] + speed_mps[i]) * (time_s[i] - time_s[i - 1]);
        d.push(acc);
    }
    d
}

impl Cycle {
    /// A flat cycle from times and speeds, checked.
    pub fn new(
        name: impl Into<String>,
        time_s: Vec<f64>,
        speed_mps: Vec<f64>,
    ) -> Result<Self, CycleError> {
        let c = Cycle {
            name: name.into(),
            time_s,
            speed_mps,
            grade: GradeProfile::Constant(0.0),
        };
        c.check()?;
        Ok(c)
    }

    /// Attach a grade given per time sample (rise over run); sample `i`'s grade holds
    /// from where the trace is at `time_s[i]` to where it is at `time_s[i + 1]`.
    pub fn with_grade_per_sample(mut self, grade: &[f64]) -> Result<Self, CycleError> {
        for (index, &g) in grade.iter().enumerate() {
            if !g.is_finite() || g.abs() > 1.0 {
                return Err(CycleError::BadGrade {
                    index,
                    grade: g * 100.0,
                });
            }
        }
        let d = cumulative_distance(&self.time_s, &self.speed_mps);
        self.grade = compress_profile(&d, grade);
        Ok(self)
    }

    /// Attach a grade derived from elevation per time sample: over each stretch
    /// where the trace moves, sin(angle) = rise / distance along the road.
    pub fn with_elevation(self, elevation_m: &[f64]) -> Result<Self, CycleError> {
        let d = cumulative_distance(&self.time_s, &self.speed_mps);
        let n = d.len();
        let mut grade = vec![0.0; n];
        let mut last = 0.0;
        // Walk backwards so a stop takes the grade of the stretch it starts.
        for i in (0..n).rev() {
            if i + 1 < n && d[i + 1] > d[i] {
                let sin =
                    ((elevation_m[i + 1] - elevation_m[i]) / (d[i + 1] - d[i])).clamp(-0.7, 0.7);
                last = sin / (1.0 - sin * sin).sqrt();
            }
            grade[i] = last;
        }
        self.with_grade_per_sample(&grade)
    }

    /// One cycle after another: times and distances continue, each part keeps
    /// its own grade (by distance). Where one part ends and the next begins the
    /// shared sample is kept once.
    pub fn concat(name: impl Into<String>, parts: &[&Cycle]) -> Result<Self, CycleError> {
        let mut time_s = Vec::new();
        let mut speed_mps = Vec::new();
        let mut dist_pts: Vec<f64> = Vec::new();
        let mut grade_pts: Vec<f64> = Vec::new();
        let (mut t_off, mut d_off, mut counted) = (0.0, 0.0, 0);
        for (p, c) in parts.iter().enumerate() {
            // Where the parts' speeds meet the shared sample is kept once;
            // where they do not, the next part starts 1 s later.
            let meets = p == 0 || speed_mps.last() == Some(&c.speed_mps[0]);
            let (skip, start) = match (p, meets) {
                (0, _) => (0, 0.0),
                (_, true) => (1, t_off),
                (_, false) => (0, t_off + 1.0),
            };
            let total = time_s.len() + c.time_s.len() - skip;
            if total > MAX_SAMPLES {
                return Err(CycleError::TooLong(total));
            }
            let t0 = c.time_s[0];
            for k in skip..c.time_s.len() {
                time_s.push(start + c.time_s[k] - t0);
                speed_mps.push(c.speed_mps[k]);
            }
            match &c.grade {
                GradeProfile::Constant(g) => {
                    dist_pts.push(d_off);
                    grade_pts.push(*g);
                }
                GradeProfile::ByDistance { distance_m, grade } => {
                    dist_pts.extend(distance_m.iter().map(|d| d + d_off));
                    grade_pts.extend_from_slice(grade);
                }
            }
            t_off = *time_s.last().unwrap_or(&0.0);
            // The distance so far, summed as `cumulative_distance` sums it
            // (in order, so the same number), over the new samples only.
            for i in counted.max(1)..time_s.len() {
                d_off += 0.5 * (speed_mps[i - 1] + speed_mps[i]) * (time_s[i] - time_s[i - 1]);
            }
            counted = time_s.len();
        }
        let mut c = Cycle::new(name, time_s, speed_mps)?;
        c.grade = if grade_pts.iter().all(|g| *g == grade_pts[0]) {
            GradeProfile::Constant(grade_pts[0])
        } else {
            // Points at the same distance: the later part's grade wins.
            let mut ds: Vec<f64> = Vec::with_capacity(dist_pts.len());
            let mut gs: Vec<f64> = Vec::with_capacity(dist_pts.len());
            for (d, g) in dist_pts.into_iter().zip(grade_pts) {
                match ds.last() {
                    Some(&last) if d <= last => *gs.last_mut().unwrap_or(&mut 0.0) = g,
                    _ => {
                        ds.push(d);
                        gs.push(g);
                    }
                }
            }
            GradeProfile::ByDistance {
                distance_m: ds,
                grade: gs,
            }
        };
        Ok(c)
    }

    /// A constant-speed phase from rest and back: up at 1 m/s^2, `hold_s` at
    /// `speed_mps`, down at 1 m/s^2, sampled each second.
    pub fn constant_speed(
        name: impl Into<String>,
        speed_mps: f64,
        hold_s: f64,
    ) -> Result<Self, CycleError> {
        let ramp = speed_mps.ceil().max(1.0) as usize;
        let mut v: Vec<f64> = (0..=ramp).map(|k| (k as f64).min(speed_mps)).collect();
        v.extend(std::iter::repeat_n(
            speed_mps,
            hold_s.max(0.0).round() as usize,
        ));
        v.extend((0..=ramp).rev().map(|k| (k as f64).min(speed_mps)));
        Cycle::new(name, (0..v.len()).map(|i| i as f64).collect(), v)
    }

    /// The same trace on another grade profile.
    pub fn with_grade_profile(mut self, grade: GradeProfile) -> Self {
        self.grade = grade;
        self
    }

    /// Sample times, s.
    pub fn time_s(&self) -> &[f64] {
        &self.time_s
    }

    /// Target speeds, m/s.
    pub fn speed_mps(&self) -> &[f64] {
        &self.speed_mps
    }

    /// The road's grade, by distance driven.
    pub fn grade(&self) -> &GradeProfile {
        &self.grade
    }

    /// The number of samples.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// Whether there is no sample (never so for a constructed cycle).
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    fn check(&self) -> Result<(), CycleError> {
        let n = self.time_s.len();
        if n != self.speed_mps.len() {
            return Err(CycleError::LengthMismatch {
                time: n,
                speed: self.speed_mps.len(),
            });
        }
        if n < 2 {
            return Err(CycleError::TooShort(n));
        }
        if n > MAX_SAMPLES {
            return Err(CycleError::TooLong(n));
        }
        for i in 0..n {
            let t = self.time_s[i];
            if !t.is_finite() {
                return Err(CycleError::TimeNotFinite {
                    index: i,
                    time_s: t,
                });
            }
            if i > 0 && t <= self.time_s[i - 1] {
                return Err(CycleError::TimeNotIncreasing {
                    index: i,
                    time_s: t,
                    previous_s: self.time_s[i - 1],
                });
            }
            if i > 0 && t - self.time_s[i - 1] > MAX_STEP_S {
                return Err(CycleError::StepTooLong {
                    index: i,
                    step_s: t - self.time_s[i - 1],
                });
            }
            let v = self.speed_mps[i];
            if !(v.is_finite() && v >= 0.0) {
                return Err(CycleError::BadSpeed { index: i, speed: v });
            }
            if v > MAX_SPEED_MPS {
                return Err(CycleError::TooFast {
                    index: i,
                    speed_kmh: v * 3.6,
                });
            }
        }
        let duration = self.time_s[n - 1] - self.time_s[0];
        if duration > MAX_DURATION_S {
            return Err(CycleError::TooLongInTime(duration));
        }
        Ok(())
    }

    /// The time from the first sample to the last, s.
    pub fn duration_s(&self) -> f64 {
        self.time_s[self.time_s.len() - 1] - self.time_s[0]
    }

    /// The trace's distance (trapezoidal integral of its speed), m.
    pub fn distance_m(&self) -> f64 {
        cumulative_distance(&self.time_s, &self.speed_mps)
            .last()
            .copied()
            .unwrap_or(0.0)
    }

    /// The trace's statistics.
    pub fn stats(&self) -> CycleStats {
        CycleStats::of(self)
    }
}

/// Keep only the points where distance strictly increases, so the profile is a
/// function of distance; a stop keeps the grade of the stretch that follows it.
fn compress_profile(distance: &[f64], grade: &[f64]) -> GradeProfile {
    if grade.iter().all(|g| *g == grade[0]) {
        return GradeProfile::Constant(grade[0]);
    }
    let mut ds = Vec::with_capacity(distance.len());
    let mut gs = Vec::with_capacity(distance.len());
    for i in 0..distance.len() {
        match ds.last() {
            Some(&last) if distance[i] <= last => {
                // Same place as the previous point: the later sample's grade wins.
                *gs.last_mut().expect("gs follows ds") = grade[i];
            }
            _ => {
                ds.push(distance[i]);
                gs.push(grade[i]);
            }
        }
    }
    GradeProfile::ByDistance {
        distance_m: ds,
        grade: gs,
    }
}

/// Statistics of a speed trace. Accelerations come from forward differences
/// between samples; "moving" means either end of an interval has speed > 0.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CycleStats {
    /// Time from the first sample to the last, s.
    pub duration_s: f64,
    /// The trace's distance, km.
    pub distance_km: f64,
    /// The highest speed, km/h.
    pub max_speed_kmh: f64,
    /// Distance over the whole duration.
    pub mean_speed_kmh: f64,
    /// Distance over the time spent moving.
    pub mean_moving_speed_kmh: f64,
    /// Time spent at rest, s.
    pub idle_time_s: f64,
    /// Time at rest as a share of the duration, %.
    pub idle_share_pct: f64,
    /// Times the trace comes to rest after moving (the final stop included).
    pub stops: usize,
    /// The largest acceleration between samples.
    pub max_acceleration_mps2: f64,
    /// The largest deceleration between samples (a positive number).
    pub max_deceleration_mps2: f64,
    /// Root mean square of the acceleration over the whole duration.
    pub rms_acceleration_mps2: f64,
    /// Positive kinetic energy per unit distance, sum(max(0, v1^2 - v0^2)) / distance (m/s^2).
    pub positive_kinetic_energy_mps2: f64,
    /// Characteristic acceleration over aerodynamic speed squared (O'Keefe et al., 2007), 1/km.
    pub kinetic_intensity_per_km: f64,
    /// The sum of every climb along the grade profile, m.
    pub elevation_gain_m: f64,
}

impl CycleStats {
    /// The statistics of `c`.
    pub fn of(c: &Cycle) -> Self {
        let n = c.time_s.len();
        let mut dist = 0.0;
        let mut idle = 0.0;
        let mut stops = 0;
        let mut max_acc: f64 = 0.0;
        let mut max_dec: f64 = 0.0;
        let mut sum_a2_dt = 0.0;
        let mut pke = 0.0;
        let mut cube = 0.0;
        let mut max_v: f64 = 0.0;
        let mut gain = 0.0;
        let mut cursor = 0;
        for i in 0..n {
            max_v = max_v.max(c.speed_mps[i]);
            if i + 1 == n {
                break;
            }
            let dt = c.time_s[i + 1] - c.time_s[i];
            let (v0, v1) = (c.speed_mps[i], c.speed_mps[i + 1]);
            let step = 0.5 * (v0 + v1) * dt;
            let g = c.grade.at(dist, &mut cursor);
            gain += (step * g / (1.0 + g * g).sqrt()).max(0.0);
            dist += step;
            if v0 == 0.0 && v1 == 0.0 {
                idle += dt;
            }
            if v0 > 0.0 && v1 == 0.0 {
                stops += 1;
            }
            let a = (v1 - v0) / dt;
            max_acc = max_acc.max(a);
            max_dec = max_dec.min(a);
            sum_a2_dt += a * a * dt;
            pke += (v1 * v1 - v0 * v0).max(0.0);
            // Mean of v^3 over the interval for linear v(t).
            cube += 0.25 * (v0 + v1) * (v0 * v0 + v1 * v1) * dt;
        }
        let duration = c.duration_s();
        let moving = duration - idle;
        let (pke_per_m, ki) = if dist > 0.0 {
            let a_char = 0.5 * pke / dist;
            let v_aero2 = cube / dist;
            (
                pke / dist,
                if v_aero2 > 0.0 {
                    a_char / v_aero2 * 1000.0
                } else {
                    0.0
                },
            )
        } else {
            (0.0, 0.0)
        };
        CycleStats {
            duration_s: duration,
            distance_km: dist / 1000.0,
            max_speed_kmh: mps_to_kmh(max_v),
            mean_speed_kmh: mps_to_kmh(dist / duration),
            mean_moving_speed_kmh: if moving > 0.0 {
                mps_to_kmh(dist / moving)
            } else {
                0.0
            },
            idle_time_s: idle,
            idle_share_pct: 100.0 * idle / duration,
            stops,
            max_acceleration_mps2: max_acc,
            max_deceleration_mps2: -max_dec,
            rms_acceleration_mps2: (sum_a2_dt / duration).sqrt(),
            positive_kinetic_energy_mps2: pke_per_m,
            kinetic_intensity_per_km: ki,
            elevation_gain_m: gain,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trapezoid() -> Cycle {
        // 0 -> 10 m/s in 10 s, hold 10 s, -> 0 in 5 s, rest 5 s.
        let mut t = vec![];
        let mut v = vec![];
        for i in 0..=30 {
            t.push(i as f64);
            let s = match i {
                0..=10 => i as f64,
                11..=20 => 10.0,
                21..=25 => 10.0 - 2.0 * (i - 20) as f64,
                _ => 0.0,
            };
            v.push(s);
        }
        Cycle::new("trap", t, v).unwrap()
    }

    #[test]
    fn statistics_of_a_trapezoid_match_hand_values() {
        let s = trapezoid().stats();
        // 50 m + 100 m + 25 m
        assert!((s.distance_km - 0.175).abs() < 1e-12);
        assert_eq!(s.max_speed_kmh, 36.0);
        assert_eq!(s.idle_time_s, 5.0);
        assert_eq!(s.stops, 1);
        assert!((s.max_acceleration_mps2 - 1.0).abs() < 1e-12);
        assert!((s.max_deceleration_mps2 - 2.0).abs() < 1e-12);
        // a^2 dt: 10 s at 1 + 5 s at 4 = 30 over 30 s
        assert!((s.rms_acceleration_mps2 - 1.0).abs() < 1e-12);
        assert!((s.positive_kinetic_energy_mps2 - 100.0 / 175.0).abs() < 1e-12);
        assert!((s.mean_moving_speed_kmh - 175.0 / 25.0 * 3.6).abs() < 1e-9);
        // Kinetic intensity: (0.5 * 100 / 175) / ((2500 + 10000 + 1250) / 175) per m.
        assert!((s.kinetic_intensity_per_km - (50.0 / 13750.0) * 1000.0).abs() < 1e-12);
    }

    #[test]
    fn concatenation_continues_time_distance_and_grade() {
        let a = trapezoid().with_grade_per_sample(&[0.02; 31]).unwrap();
        let b = trapezoid();
        let c = Cycle::concat("ab", &[&a, &b]).unwrap();
        assert_eq!(c.len(), 61);
        assert_eq!(c.time_s()[60], 60.0);
        assert!((c.distance_m() - 350.0).abs() < 1e-9);
        let mut cur = 0;
        assert_eq!(c.grade().at(100.0, &mut cur), 0.02);
        assert_eq!(c.grade().at(200.0, &mut cur), 0.0);
    }

    #[test]
    fn bad_traces_are_named_by_sample() {
        assert_eq!(
            Cycle::new("x", vec![0.0, 1.0, 1.0], vec![0.0, 1.0, 2.0]),
            Err(CycleError::TimeNotIncreasing {
                index: 2,
                time_s: 1.0,
                previous_s: 1.0
            })
        );
        assert_eq!(
            Cycle::new("x", vec![0.0, 1.0], vec![0.0, -1.0]),
            Err(CycleError::BadSpeed {
                index: 1,
                speed: -1.0
            })
        );
        assert_eq!(
            Cycle::new("x", vec![0.0], vec![0.0]),
            Err(CycleError::TooShort(1))
        );
    }

    #[test]
    fn grade_from_elevation_gives_rise_over_road_distance() {
        let c = trapezoid();
        let d = cumulative_distance(&c.time_s, &c.speed_mps);
        // A steady 5 % rise along the road (sin = 0.05).
        let h: Vec<f64> = d.iter().map(|x| 0.05 * x).collect();
        let c = c.with_elevation(&h).unwrap();
        let mut cur = 0;
        let g = c.grade.at(60.0, &mut cur);
        assert!((g / (1.0 + g * g).sqrt() - 0.05).abs() < 1e-12);
        assert!((c.stats().elevation_gain_m - 0.05 * 175.0).abs() < 1e-9);
    }
}
