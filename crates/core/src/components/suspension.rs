//! The body's pitch on its suspension (seed 002, eq. 32):
//! `[vehicle.tyres.suspension]`, on the two-axle body of `[vehicle.tyres]`.
//!
//! Seed 002's vehicle-dynamics block writes the pitch acceleration as the
//! moment of the longitudinal tyre force at the centre of gravity's height
//! and of the two axles' normal loads, over the pitch inertia:
//! J theta'' = F_x h + F_zf a - F_zr b (theta nose-up, a and b the axles'
//! distances from the centre of gravity). A rigid body (theta'' = 0) gives
//! the axle loads of eqs. 29-30, the transfer F_x h / L at once. On springs
//! the load moves from one axle to the other only as the body pitches and
//! the suspension's force grows: F_zr - F_zr,static = (K theta + C theta') / L
//! = -(F_zf - F_zf,static). So
//!
//!   J theta'' + C theta' + K theta = h F_x,
//!
//! whose steady state is the rigid transfer (F_x h / L) at the angle
//! h F_x / K. The seed gives no suspension: the rates, damping and inertia
//! are the user's, with these readings:
//! - K = L^2 k_f k_r / (k_f + k_r) from the axles' vertical rates at the
//!   wheels: a transfer dF compresses the rear by dF / k_r and lifts the front
//!   by dF / k_f, so the body turns by dF (1/k_f + 1/k_r) / L. The body's
//!   heave follows the pitch without an inertia of its own (one state, not two).
//! - C = 2 zeta sqrt(K J), from the pitch mode's damping ratio zeta.
//! - J defaults to m a b, a dynamic index k^2 / (a b) of one, which
//!   Gillespie (Fundamentals of Vehicle Dynamics, 1992, ch. 5) gives as
//!   typical of passenger cars.
//!
//! The longitudinal force does no work on the pitch in this model: the
//! spring's few joules stay out of the energy balance, which the pitch
//! changes only through the axle loads (grip and slip).

use serde::{Deserialize, Serialize};

use crate::util::check::{self, Checked};
use crate::util::units::G;

/// `[vehicle.tyres.suspension]`: the axles' rates and the pitch mode's damping.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuspensionParams {
    /// The front axle's vertical rate at the wheels (springs and tyres in
    /// series, both wheels together), N/m.
    pub front_rate_n_per_m: f64,
    /// The rear axle's, N/m.
    pub rear_rate_n_per_m: f64,
    /// Damping ratio of the pitch mode (passenger cars: 0.2 to 0.4).
    pub pitch_damping_ratio: f64,
    /// Pitch inertia of the body about its centre of gravity, kg m^2
    /// (default: the mass times a b, a dynamic index of one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pitch_inertia_kg_m2: Option<f64>,
}

impl SuspensionParams {
    /// Every value in its allowed range.
    pub fn validate(&self) -> Checked {
        check::in_range("front_rate_n_per_m", self.front_rate_n_per_m, 1e3, 1e8)?;
        check::in_range("rear_rate_n_per_m", self.rear_rate_n_per_m, 1e3, 1e8)?;
        check::in_range("pitch_damping_ratio", self.pitch_damping_ratio, 0.01, 5.0)?;
        if let Some(j) = self.pitch_inertia_kg_m2 {
            check::in_range("pitch_inertia_kg_m2", j, 1.0, 1e7)?;
        }
        Ok(())
    }

    /// The pitch model of a body of `mass_kg` with its centre of gravity
    /// `cg_height_m` high, `front_m` behind the front axle and `rear_m`
    /// ahead of the rear one.
    pub fn pitch(&self, mass_kg: f64, cg_height_m: f64, front_m: f64, rear_m: f64) -> Pitch {
        let (kf, kr) = (self.front_rate_n_per_m, self.rear_rate_n_per_m);
        let wheelbase = front_m + rear_m;
        let stiffness = wheelbase * wheelbase * kf * kr / (kf + kr);
        // A centre of gravity over an axle (a b = 0) still has the inertia of
        // a body about its own centre: at least that of a 1 m radius of
        // gyration's hundredth, so the mode stays finite.
        let inertia = self
            .pitch_inertia_kg_m2
            .unwrap_or((mass_kg * front_m * rear_m).max(1e-2 * mass_kg));
        Pitch {
            stiffness,
            damping: 2.0 * self.pitch_damping_ratio * (stiffness * inertia).sqrt(),
            inertia,
            cg_height_m,
            inv_wheelbase: 1.0 / wheelbase,
        }
    }
}

/// The pitch mode of a run: J theta'' + C theta' + K theta = h F_x.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pitch {
    /// K, N m/rad.
    pub stiffness: f64,
    /// C, N m s/rad.
    pub damping: f64,
    /// J, kg m^2.
    pub inertia: f64,
    cg_height_m: f64,
    inv_wheelbase: f64,
}

/// The body's pitch: nose-up positive (the squat of accelerating).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PitchState {
    /// rad.
    pub angle_rad: f64,
    /// rad/s.
    pub rate_rad_s: f64,
}

/// The pitch's exact response over a step of fixed length under a moment
/// held through it: from x0, x(t) = x_ss + Phi(t) (x0 - x_ss), x_ss the
/// steady state. `mean` is Phi's mean over the step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PitchStep {
    /// The step's length, s.
    pub dt: f64,
    phi: [[f64; 2]; 2],
    mean: [[f64; 2]; 2],
}

/// The load moved onto the rear axle over a step, as a function of the
/// force at the centre of gravity the step holds (F_x = m a + m g sin(beta)
/// + drag): `per_n` F_x + `offset_n`, N.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transfer {
    /// N of transfer per N of F_x.
    pub per_n: f64,
    /// N.
    pub offset_n: f64,
}

impl Pitch {
    /// The undamped natural frequency, Hz.
    pub fn natural_frequency_hz(&self) -> f64 {
        (self.stiffness / self.inertia).sqrt() / std::f64::consts::TAU
    }

    /// The resting state under F_x held for ever: the angle h F_x / K.
    pub fn steady(&self, force_n: f64) -> PitchState {
        PitchState {
            angle_rad: self.cg_height_m * force_n / self.stiffness,
            rate_rad_s: 0.0,
        }
    }

    /// The load the suspension has moved onto the rear axle in state `s`, N.
    pub fn transfer_n(&self, s: PitchState) -> f64 {
        (self.stiffness * s.angle_rad + self.damping * s.rate_rad_s) * self.inv_wheelbase
    }

    /// The response over a step of `dt` s: Phi = exp(A dt) for
    /// A = [[0, 1], [-K/J, -C/J]] by Cayley-Hamilton (exp(A t) =
    /// e^(s t) (cosh(q t) I + sinh(q t) / q (A - s I)), s = tr A / 2,
    /// q^2 = s^2 - det A; circular functions when q^2 < 0), and its mean
    /// (Phi - I) A^-1 / dt.
    pub fn over(&self, dt: f64) -> PitchStep {
        let w2 = self.stiffness / self.inertia;
        let two_zw = self.damping / self.inertia;
        let a = [[0.0, 1.0], [-w2, -two_zw]];
        let s = -0.5 * two_zw;
        let q2 = s * s - w2;
        // e^(s t) cosh(q t) and e^(s t) sinh(q t) / q: overdamped, as the two
        // decaying exponentials e^((s +- q) t) (s + q < 0), which neither
        // overflow nor lose the slow one over a long step.
        let (ch, sh_over_q) = if q2 > 0.0 {
            let q = q2.sqrt();
            let (slow, fast) = (((s + q) * dt).exp(), ((s - q) * dt).exp());
            (0.5 * (slow + fast), 0.5 * (slow - fast) / q)
        } else {
            let decay = (s * dt).exp();
            if q2 < 0.0 {
                let q = (-q2).sqrt();
                (decay * (q * dt).cos(), decay * (q * dt).sin() / q)
            } else {
                (decay, decay * dt)
            }
        };
        let mut phi = [[0.0; 2]; 2];
        for (i, row) in phi.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                let eye = if i == j { 1.0 } else { 0.0 };
                *x = ch * eye + sh_over_q * (a[i][j] - s * eye);
            }
        }
        // A^-1 = [[-2 zeta w, -1], [w^2, 0]] / w^2.
        let a_inv = [[-two_zw / w2, -1.0 / w2], [1.0, 0.0]];
        let mut mean = [[0.0; 2]; 2];
        for (i, row) in mean.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                let eye = |r: usize, c: usize| if r == c { 1.0 } else { 0.0 };
                *x = (0..2)
                    .map(|k| (phi[i][k] - eye(i, k)) * a_inv[k][j])
                    .sum::<f64>()
                    / dt;
            }
        }
        PitchStep { dt, phi, mean }
    }
}

impl PitchStep {
    fn apply(m: &[[f64; 2]; 2], steady: PitchState, s: PitchState) -> PitchState {
        let d = [
            s.angle_rad - steady.angle_rad,
            s.rate_rad_s - steady.rate_rad_s,
        ];
        PitchState {
            angle_rad: steady.angle_rad + m[0][0] * d[0] + m[0][1] * d[1],
            rate_rad_s: steady.rate_rad_s + m[1][0] * d[0] + m[1][1] * d[1],
        }
    }

    /// The state at the step's end from `s`, under F_x held through it.
    pub fn end(&self, p: &Pitch, s: PitchState, force_n: f64) -> PitchState {
        Self::apply(&self.phi, p.steady(force_n), s)
    }

    /// The mean state over the step from `s`, under F_x held through it.
    pub fn mean_state(&self, p: &Pitch, s: PitchState, force_n: f64) -> PitchState {
        Self::apply(&self.mean, p.steady(force_n), s)
    }

    /// The step's mean transfer onto the rear from `s`, as a function of the
    /// F_x it will hold (linear: the mean state is x_ss + M (s - x_ss)).
    pub fn mean_transfer(&self, p: &Pitch, s: PitchState) -> Transfer {
        let offset_n = p.transfer_n(self.mean_state(p, s, 0.0));
        Transfer {
            per_n: p.transfer_n(self.mean_state(p, s, 1.0)) - offset_n,
            offset_n,
        }
    }
}

/// A run's pitching body: the mode, its state, and its response over the
/// last step length seen (a cycle's steps are mostly of one length).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyPitch {
    /// The pitch mode.
    pub model: Pitch,
    /// The pitch now.
    pub state: PitchState,
    step: Option<PitchStep>,
}

impl BodyPitch {
    /// At rest on a grade whose angle has sine `sin`: settled under the
    /// weight's component along the road, which the brakes hold at the
    /// ground (F_x = m g sin(beta)).
    pub fn at_rest(model: Pitch, mass_kg: f64, sin: f64) -> Self {
        BodyPitch {
            model,
            state: model.steady(mass_kg * G * sin),
            step: None,
        }
    }

    /// The response over `dt`, kept for the next step of the same length.
    fn step_over(&mut self, dt: f64) -> PitchStep {
        match self.step {
            Some(s) if s.dt == dt => s,
            _ => *self.step.insert(self.model.over(dt)),
        }
    }

    /// A step of `dt` begins: its mean transfer onto the rear as a function
    /// of the force it will hold. (Out of line: the engines' loops stay as
    /// they are for a rigid body.)
    pub fn begin(&mut self, dt: f64) -> Transfer {
        let step = self.step_over(dt);
        step.mean_transfer(&self.model, self.state)
    }

    /// The step [`BodyPitch::begin`] began ends, `force_n` held through it.
    pub fn end(&mut self, force_n: f64) {
        if let Some(step) = self.step {
            self.state = step.end(&self.model, self.state, force_n);
        }
    }

    /// A step of `dt` under `force_n`: the load the suspension then holds
    /// on the rear axle beyond its static share, N.
    #[inline(never)]
    pub fn advance(&mut self, dt: f64, force_n: f64) -> f64 {
        let step = self.step_over(dt);
        self.state = step.end(&self.model, self.state, force_n);
        self.model.transfer_n(self.state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Seed 002's car as `data/scenarios/seed002_pitch.toml` gives it.
    fn car(zeta: f64) -> Pitch {
        SuspensionParams {
            front_rate_n_per_m: 49_900.0,
            rear_rate_n_per_m: 54_300.0,
            pitch_damping_ratio: zeta,
            pitch_inertia_kg_m2: None,
        }
        .pitch(1580.0, 0.55, 1.2, 1.5)
    }

    /// The same mode by classical RK4 at 10 us.
    fn rk4(p: &Pitch, s: PitchState, force: f64, t: f64) -> PitchState {
        let n = (t / 1e-5).round() as usize;
        let h = t / n as f64;
        let f = |x: [f64; 2]| {
            [
                x[1],
                (0.55 * force - p.stiffness * x[0] - p.damping * x[1]) / p.inertia,
            ]
        };
        let mut x = [s.angle_rad, s.rate_rad_s];
        for _ in 0..n {
            let k1 = f(x);
            let k2 = f([x[0] + 0.5 * h * k1[0], x[1] + 0.5 * h * k1[1]]);
            let k3 = f([x[0] + 0.5 * h * k2[0], x[1] + 0.5 * h * k2[1]]);
            let k4 = f([x[0] + h * k3[0], x[1] + h * k3[1]]);
            for i in 0..2 {
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        PitchState {
            angle_rad: x[0],
            rate_rad_s: x[1],
        }
    }

    #[test]
    fn the_exact_step_matches_a_fine_integration_under_over_and_critical_damping() {
        let start = PitchState {
            angle_rad: -0.004,
            rate_rad_s: 0.03,
        };
        for zeta in [0.05, 0.3, 1.0, 2.5] {
            let p = car(zeta);
            for dt in [1e-3, 0.1, 1.0] {
                let exact = p.over(dt).end(&p, start, 4000.0);
                let fine = rk4(&p, start, 4000.0, dt);
                assert!(
                    (exact.angle_rad - fine.angle_rad).abs() < 1e-10,
                    "{zeta} {dt}"
                );
                assert!(
                    (exact.rate_rad_s - fine.rate_rad_s).abs() < 1e-9,
                    "{zeta} {dt}"
                );
            }
        }
    }

    #[test]
    fn an_hour_long_step_settles_at_any_damping_without_overflow() {
        // A cycle's step may be long (a parked hour): the response is the
        // steady state, finite, whatever the damping.
        for zeta in [0.01, 1.0, 5.0] {
            let p = car(zeta);
            let start = PitchState {
                angle_rad: 0.01,
                rate_rad_s: 0.5,
            };
            let s = p.over(3600.0).end(&p, start, 2000.0);
            assert!(
                (s.angle_rad - p.steady(2000.0).angle_rad).abs() < 1e-15,
                "{zeta}"
            );
            assert!(s.rate_rad_s.abs() < 1e-15);
            let m = p.over(3600.0).mean_state(&p, start, 2000.0);
            assert!(m.angle_rad.is_finite() && m.rate_rad_s.is_finite());
        }
    }

    #[test]
    fn the_mean_over_a_step_is_the_mean_of_its_fine_states() {
        let p = car(0.3);
        let start = PitchState {
            angle_rad: 0.002,
            rate_rad_s: -0.01,
        };
        let dt = 0.8;
        // The mean angle by Simpson's rule over 800 exact sub-steps (its
        // error, (h w)^4 / 180, is 4e-13 of the angle here; the 800 steps'
        // rounding about as much).
        let n = 800;
        let sub = p.over(dt / n as f64);
        let (mut s, mut sum) = (start, start.angle_rad);
        for i in 1..=n {
            s = sub.end(&p, s, 3000.0);
            let weight = if i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            sum += weight * s.angle_rad;
        }
        let sum = sum / (3.0 * n as f64);
        let mean = p.over(dt).mean_state(&p, start, 3000.0);
        assert!(
            (mean.angle_rad - sum).abs() < 1e-11 * sum.abs(),
            "{} {sum}",
            mean.angle_rad
        );
        // And the transfer is linear in F_x with those coefficients.
        let t = p.over(dt).mean_transfer(&p, start);
        let direct = p.transfer_n(mean);
        assert!((t.per_n * 3000.0 + t.offset_n - direct).abs() < 1e-9 * direct.abs());
    }

    #[test]
    fn a_held_force_settles_at_the_rigid_transfer_and_the_angle_h_f_over_k() {
        let p = car(0.3);
        let force = 1580.0 * 3.0;
        // By hand: K = L^2 kf kr / (kf + kr) = 2.7^2 x 26 015 N m/rad.
        let k = 2.7 * 2.7 * 49_900.0 * 54_300.0 / (49_900.0 + 54_300.0);
        assert!((p.stiffness - k).abs() < 1e-9 * k);
        let s = p.over(30.0).end(&p, PitchState::default(), force);
        assert!((s.angle_rad - 0.55 * force / k).abs() < 1e-12);
        // Rigid body, eqs. 29-30: h F_x / L moves to the rear.
        assert!((p.transfer_n(s) - 0.55 * force / 2.7).abs() < 1e-6);
    }

    #[test]
    fn a_step_of_force_overshoots_by_the_damped_oscillators_closed_form() {
        let zeta: f64 = 0.3;
        let p = car(zeta);
        let force = 4000.0;
        let steady = p.steady(force).angle_rad;
        // The first peak: at pi / w_d, 1 + exp(-zeta pi / sqrt(1 - zeta^2)).
        let wn = (p.stiffness / p.inertia).sqrt();
        let t_peak = std::f64::consts::PI / (wn * (1.0 - zeta * zeta).sqrt());
        let peak = p.over(t_peak).end(&p, PitchState::default(), force);
        let expected = 1.0 + (-zeta * std::f64::consts::PI / (1.0 - zeta * zeta).sqrt()).exp();
        assert!((peak.angle_rad / steady - expected).abs() < 1e-12);
        assert!(peak.rate_rad_s.abs() < 1e-12);
    }
}
