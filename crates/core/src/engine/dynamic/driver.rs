//! The driver: a PI (optionally PID) controller on the speed error with
//! feed-forward of the force the trace needs, producing one command in
//! [-1, 1] (throttle above zero, brake below), and the performance indices
//! of seed 003 (eqs. 8-11) on its error.

use crate::engine::options::DriverParams;

/// The driver's memory: the integral of the error and the filtered derivative.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Driver {
    integral: f64,
    last_error: Option<f64>,
    derivative: f64,
    /// The pedals' position, lagging the decision.
    pedal: f64,
    /// (step, its decay factor) of the pedal lag, a cache only.
    lag_cache: (f64, f64),
}

impl Driver {
    /// The command for speed error `e` (m/s) after a step of `h` seconds,
    /// with `feedforward` the command the trace alone would need. The
    /// integral stops growing while the command is saturated in the
    /// direction the error pushes it (conditional integration: no windup).
    #[inline]
    pub fn command(&mut self, p: &DriverParams, e: f64, feedforward: f64, h: f64) -> f64 {
        if p.kd > 0.0 {
            if let Some(last) = self.last_error {
                let raw = (e - last) / h;
                let a = h / (p.derivative_filter_s + h);
                self.derivative += a * (raw - self.derivative);
            }
            self.last_error = Some(e);
        }
        let unclamped =
            |integral: f64| feedforward + p.kp * e + p.ki * integral + p.kd * self.derivative;
        let trial = self.integral + e * h;
        let u = unclamped(trial);
        let decision = if (u > 1.0 && e > 0.0) || (u < -1.0 && e < 0.0) {
            unclamped(self.integral).clamp(-1.0, 1.0)
        } else {
            self.integral = trial;
            u.clamp(-1.0, 1.0)
        };
        // The pedals follow the decision with a first-order lag (exact for
        // a decision held over the step).
        self.pedal = if p.pedal_lag_s > 0.0 {
            // The step is nearly always the same: its decay is kept.
            if self.lag_cache.0 != h {
                self.lag_cache = (h, (-h / p.pedal_lag_s).exp());
            }
            decision + (self.pedal - decision) * self.lag_cache.1
        } else {
            decision
        };
        self.pedal
    }
}

/// IAE, ISE, ITAE and ITSE of the speed error (m/s), integrated by the
/// rectangle rule at the inner step.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Indices {
    pub iae: f64,
    pub ise: f64,
    pub itae: f64,
    pub itse: f64,
    pub max_abs: f64,
}

impl Indices {
    #[inline]
    pub fn add(&mut self, t: f64, e: f64, h: f64) {
        let a = e.abs();
        self.iae += a * h;
        self.ise += e * e * h;
        self.itae += t * a * h;
        self.itse += t * e * e * h;
        if a > self.max_abs {
            self.max_abs = a;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_integral_does_not_wind_up_while_saturated() {
        let p = DriverParams {
            kp: 1.0,
            ki: 1.0,
            pedal_lag_s: 0.0,
            ..Default::default()
        };
        let mut d = Driver::default();
        // A large error for a long time: the command saturates at 1 and the
        // integral stays where it was when it did.
        for _ in 0..1000 {
            assert_eq!(d.command(&p, 5.0, 0.0, 0.01), 1.0);
        }
        assert!(d.integral.abs() < 1e-12, "{}", d.integral);
        // As soon as the error turns, the command follows it down at once.
        assert!(d.command(&p, -0.5, 0.0, 0.01) < 0.0);
    }

    #[test]
    fn indices_of_a_constant_error_are_closed_forms() {
        // e = 2 for 10 s: IAE 20, ISE 40, ITAE 2 x 50 = 100, ITSE 4 x 50 = 200.
        let mut ix = Indices::default();
        let h = 1e-4;
        for k in 0..100_000 {
            ix.add((k as f64 + 0.5) * h, 2.0, h);
        }
        for (got, want) in [
            (ix.iae, 20.0),
            (ix.ise, 40.0),
            (ix.itae, 100.0),
            (ix.itse, 200.0),
        ] {
            assert!((got - want).abs() < 1e-6 * want, "{got} against {want}");
        }
    }
}
