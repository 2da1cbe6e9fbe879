//! The separately-excited DC machine behind a two-quadrant chopper (the
//! Alltrax DCX-600 of seeds 000 and 001): armature and field PWM duty from
//! the torque the driver asks for, with armature- and field-current
//! feedback (seed 001 slide 22), the battery as supply, the armature
//! current's time ratings as a thermal-state limit, the field current
//! limit, and a limit on the current regeneration feeds back into the
//! battery (seed 000 section II.D). Averaged model: duty d gives d V_bus.

use serde::{Deserialize, Serialize};

use crate::components::machine::dc_machine::{DcLimits, DcMachineParams};
use crate::limit::Limit;
use crate::util::check::{self, Checked, ParamError};

use super::{Budget, Calibration, Control, Drive, Refs};

/// A current the controller may carry for a time, starting cold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurrentRating {
    /// The current, A.
    pub current_a: f64,
    /// How long it may flow, s.
    pub duration_s: f64,
}

/// The DC machine's chopper controller: current limits and ratings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChopperParams {
    /// Peak armature current, A (DCX-600: 600).
    pub max_armature_a: f64,
    /// Time ratings, shortest first (DCX-600: 600 A for 2 min, 350 A for
    /// 5 min, 250 A for 1 h). The longest is taken as continuous; the
    /// shortest sets the time constant of the controller's thermal state
    /// (see docs/dynamic.md). Empty: the peak at all times.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub armature_ratings: Vec<CurrentRating>,
    /// Field current limit, A (DCX-600: 30).
    pub max_field_a: f64,
    /// Most current regeneration may push into the battery, A (absent: the
    /// battery's own charge limits only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_regen_battery_a: Option<f64>,
    /// Power conversion efficiency of the chopper, both directions. Default 0.97.
    #[serde(default = "default_efficiency")]
    pub efficiency: f64,
    /// Bandwidth of the armature current loop, Hz. Default 50.
    #[serde(default = "default_armature_bandwidth")]
    pub armature_loop_hz: f64,
    /// Bandwidth of the field current loop, Hz. Default 5.
    #[serde(default = "default_field_bandwidth")]
    pub field_loop_hz: f64,
}

fn default_efficiency() -> f64 {
    0.97
}
fn default_armature_bandwidth() -> f64 {
    50.0
}
fn default_field_bandwidth() -> f64 {
    5.0
}

impl ChopperParams {
    /// Every value in its allowed range.
    pub fn validate(&self) -> Checked {
        check::in_range("max_armature_a", self.max_armature_a, 1.0, 5000.0)?;
        check::in_range("max_field_a", self.max_field_a, 0.01, 500.0)?;
        check::efficiency("efficiency", self.efficiency)?;
        check::in_range("armature_loop_hz", self.armature_loop_hz, 0.1, 5000.0)?;
        check::in_range("field_loop_hz", self.field_loop_hz, 0.01, 500.0)?;
        if let Some(i) = self.max_regen_battery_a {
            check::in_range("max_regen_battery_a", i, 0.0, 5000.0)?;
        }
        for (k, r) in self.armature_ratings.iter().enumerate() {
            let at = |e: ParamError| e.within(&format!("armature_ratings[{k}]"));
            check::in_range("current_a", r.current_a, 1.0, self.max_armature_a).map_err(at)?;
            check::in_range("duration_s", r.duration_s, 1.0, 1e6).map_err(at)?;
            if k > 0 {
                let prev = &self.armature_ratings[k - 1];
                if r.duration_s <= prev.duration_s || r.current_a >= prev.current_a {
                    return Err(at(ParamError::new(
                        "duration_s",
                        "ratings go from the shortest (highest current) to the longest (lowest current)",
                    )));
                }
            }
        }
        Ok(())
    }

    /// The machine's steady-state limits from a supply of `supply_v` volts.
    pub fn steady_limits(&self, supply_v: f64) -> DcLimits {
        DcLimits {
            supply_v,
            max_armature_a: self.max_armature_a,
            max_field_a: self.max_field_a,
        }
    }

    /// Continuous current and the thermal time constant fitted to the
    /// ratings: a first-order state x' = ((i / I_c)^2 - x) / tau reaches 1
    /// after the shortest rating's time at its current, from cold.
    pub fn thermal_rating(&self) -> Option<(f64, f64)> {
        let (first, last) = (
            self.armature_ratings.first()?,
            self.armature_ratings.last()?,
        );
        if self.armature_ratings.len() < 2 {
            return Some((last.current_a, f64::INFINITY));
        }
        let i_c = last.current_a;
        let tau = -first.duration_s / (1.0 - (i_c / first.current_a).powi(2)).ln();
        Some((i_c, tau))
    }
}

/// The chopper and its machine at run time.
pub(crate) struct DcDrive {
    /// The machine at its present copper temperature, and as given.
    m: DcMachineParams,
    base: DcMachineParams,
    c: ChopperParams,
    /// Least-loss field current over (torque, speed), and the envelopes.
    calibration: Calibration,
    kp_a: f64,
    ki_a: f64,
    kp_f: f64,
    ki_f: f64,
    int_a: f64,
    int_f: f64,
    /// Share of the calibration's field current kept (field weakening), 0..1.
    weakening: f64,
    /// The controller's thermal state (1 = at its limit) and its constants.
    heat: f64,
    rating: Option<(f64, f64)>,
}

impl DcDrive {
    /// The drive with its calibration computed for a supply of `supply_v`
    /// volts up to `max_speed_rad_s`.
    pub fn new(
        m: &DcMachineParams,
        c: &ChopperParams,
        supply_v: f64,
        max_speed_rad_s: f64,
    ) -> Self {
        let l = c.steady_limits(supply_v);
        // The field that loses least at each point.
        let calibration = Calibration::new(
            max_speed_rad_s,
            |w| m.max_torque(w, &l),
            |w| m.max_generating_torque(w, &l),
            |t, w| m.steady_state(t, w, &l).map(|p| p.i_f),
            c.max_field_a / 400.0,
        );
        let wc_a = 2.0 * std::f64::consts::PI * c.armature_loop_hz;
        let wc_f = 2.0 * std::f64::consts::PI * c.field_loop_hz;
        let r_a = m.armature_resistance_ohm.at(0.0);
        DcDrive {
            m: m.clone(),
            base: m.clone(),
            c: c.clone(),
            calibration,
            // Pole-zero cancellation of each circuit's L/R: the closed loop is
            // first order at the chosen bandwidth.
            kp_a: m.armature_inductance_h * wc_a,
            ki_a: r_a * wc_a,
            kp_f: m.field_inductance_h * wc_f,
            ki_f: m.field_resistance_ohm * wc_f,
            int_a: 0.0,
            int_f: 0.0,
            weakening: 1.0,
            heat: 0.0,
            rating: c.thermal_rating(),
        }
    }

    /// The armature current the ratings allow now, A.
    fn current_limit(&self) -> f64 {
        match self.rating {
            Some((i_c, _)) if self.heat >= 1.0 => i_c,
            _ => self.c.max_armature_a,
        }
    }
}

/// One PI step toward `reference` with output feed-forward `ff`, the output
/// as a duty of `supply` in [0, 1]; the integral holds while the duty is
/// saturated in the direction the error pushes it.
/// Also returns the duty the loop asked for before the clamp.
#[inline]
fn pi_duty(
    integral: &mut f64,
    kp: f64,
    ki: f64,
    error: f64,
    ff: f64,
    supply: f64,
    h: f64,
) -> (f64, f64) {
    let trial = *integral + error * h;
    let duty = (ff + kp * error + ki * trial) / supply;
    if (duty > 1.0 && error > 0.0) || (duty < 0.0 && error < 0.0) {
        let held = (ff + kp * error + ki * *integral) / supply;
        (held.clamp(0.0, 1.0), held)
    } else {
        *integral = trial;
        (duty.clamp(0.0, 1.0), duty)
    }
}

/// The armature duty the field-weakening loop keeps below: headroom for the
/// current loop.
const WEAKEN_BELOW_DUTY: f64 = 0.95;

impl Drive for DcDrive {
    const COLUMNS: [&'static str; 6] = [
        "armature_current_a",
        "field_current_a",
        "armature_voltage_v",
        "field_voltage_v",
        "armature_duty",
        "field_duty",
    ];
    const NAME: &'static str = "separately_excited_dc";

    #[inline]
    fn envelope(&self, w: f64) -> (f64, f64) {
        self.calibration.envelope(w)
    }

    fn reference(
        &mut self,
        x: [f64; 2],
        w: f64,
        shaft_torque: f64,
        v_bus: f64,
        b: &Budget,
    ) -> Refs {
        let m = &self.m;
        let [i_a, i_f] = x;
        let mut limit = Limit::None;
        // The armature current for the torque with the flux there is now
        // (the field is slow), within the ratings, the power the battery
        // can give or take, and the current regeneration may push back.
        let psi = m.flux(i_f).max(1e-6);
        let e_g = psi * w;
        let r_a = m.armature_resistance_ohm.at(i_a);
        let mut i_ref = (shaft_torque + m.friction(w)) / psi;
        let i_max = self.current_limit();
        if i_ref > i_max {
            (i_ref, limit) = (i_max, Limit::MotorTorque);
        } else if i_ref < -i_max {
            (i_ref, limit) = (-i_max, Limit::RegenMotor);
        }
        let eta = self.c.efficiency;
        if i_ref > 0.0 {
            // (e_g + R i) i / eta <= budget
            let p = eta * b.discharge_w;
            let i_p = (-e_g + (e_g * e_g + 4.0 * r_a * p).sqrt()) / (2.0 * r_a);
            if i_ref > i_p {
                (i_ref, limit) = (i_p.max(0.0), Limit::BatteryDischarge);
            }
        } else if i_ref < 0.0 {
            let charge = self
                .c
                .max_regen_battery_a
                .map_or(b.charge_w, |i| b.charge_w.min(i * v_bus));
            // (e_g + R i) i eta >= -charge: the root nearer zero.
            let disc = e_g * e_g - 4.0 * r_a * charge / eta;
            if disc > 0.0 {
                let i_p = (-e_g + disc.sqrt()) / (2.0 * r_a);
                if i_ref < i_p {
                    (i_ref, limit) = (i_p.min(0.0), Limit::RegenBattery);
                }
            }
        }
        Refs {
            values: [i_ref, self.calibration.reference(shaft_torque, w)],
            torque_nm: psi * i_ref - m.friction(w),
            limit,
        }
    }

    #[inline]
    fn regulate(&mut self, x: [f64; 2], r: &Refs, w: f64, v_bus: f64, h: f64) -> Control {
        let m = &self.m;
        let [i_a, i_f] = x;
        let [i_ref, i_f_table] = r.values;
        // The least-loss field of the calibration, weakened further when the
        // armature runs out of voltage (the battery sags below the supply
        // the table was computed at).
        let i_f_ref = (self.weakening * i_f_table).clamp(0.0, self.c.max_field_a);
        let supply = v_bus.max(1e-3);
        let (d_a, asked) = pi_duty(
            &mut self.int_a,
            self.kp_a,
            self.ki_a,
            i_ref - i_a,
            // Decoupling of the back EMF only: the PI's zero cancels the
            // circuit's pole, so the closed loop is first order with no overshoot.
            m.flux(i_f) * w,
            supply,
            h,
        );
        // Field weakening: an integrator on the armature duty's headroom,
        // pulling the field down while the current loop asks for more
        // voltage than there is, letting it back up to the calibration's
        // when there is headroom again (rate: the field loop's bandwidth).
        let rate = 2.0 * std::f64::consts::PI * self.c.field_loop_hz;
        self.weakening = (self.weakening + rate * (WEAKEN_BELOW_DUTY - asked) * h).clamp(0.05, 1.0);
        let (d_f, _) = pi_duty(
            &mut self.int_f,
            self.kp_f,
            self.ki_f,
            i_f_ref - i_f,
            0.0,
            supply,
            h,
        );
        Control {
            u: [d_a * v_bus, d_f * v_bus],
            duty: [d_a, d_f],
            limit: Limit::None,
        }
    }

    #[inline]
    fn current_derivatives(&self, x: [f64; 2], u: [f64; 2], w: f64) -> [f64; 2] {
        let (di_a, di_f, _) = self.m.electrical_derivatives(x[0], x[1], w, u[0], u[1]);
        [di_a, di_f]
    }

    #[inline]
    fn torque(&self, x: [f64; 2]) -> f64 {
        self.m.flux(x[1]) * x[0]
    }

    #[inline]
    fn terminal_power(&self, x: [f64; 2], u: [f64; 2]) -> f64 {
        u[0] * x[0] + u[1] * x[1]
    }

    #[inline]
    fn copper_loss(&self, x: [f64; 2]) -> f64 {
        self.m.copper_loss(x[0], x[1])
    }

    #[inline]
    fn drag_torque(&self, w: f64) -> f64 {
        self.m.friction(w)
    }

    fn stored_energy(&self, x: [f64; 2]) -> f64 {
        0.5 * self.m.armature_inductance_h * x[0] * x[0]
            + 0.5 * self.m.field_inductance_h * x[1] * x[1]
    }

    #[inline]
    fn converter_efficiency(&self) -> f64 {
        self.c.efficiency
    }

    #[inline]
    fn current_amplitude(&self, x: [f64; 2]) -> f64 {
        x[0].abs()
    }

    #[inline]
    fn set_copper_factor(&mut self, factor: f64) {
        self.m
            .armature_resistance_ohm
            .set_scaled(&self.base.armature_resistance_ohm, factor);
        self.m.field_resistance_ohm = self.base.field_resistance_ohm * factor;
    }

    fn after_step(&mut self, x: [f64; 2], h: f64) {
        if let Some((i_c, tau)) = self.rating {
            let target = (x[0] / i_c).powi(2);
            self.heat = target + (self.heat - target) * (-h / tau).exp();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dcx600() -> ChopperParams {
        ChopperParams {
            max_armature_a: 600.0,
            armature_ratings: vec![
                CurrentRating {
                    current_a: 600.0,
                    duration_s: 120.0,
                },
                CurrentRating {
                    current_a: 350.0,
                    duration_s: 300.0,
                },
                CurrentRating {
                    current_a: 250.0,
                    duration_s: 3600.0,
                },
            ],
            max_field_a: 30.0,
            max_regen_battery_a: None,
            efficiency: 0.97,
            armature_loop_hz: 50.0,
            field_loop_hz: 5.0,
        }
    }

    #[test]
    fn the_peak_lasts_its_rating_then_the_continuous_current_holds() {
        let c = dcx600();
        c.validate().unwrap();
        let (i_c, tau) = c.thermal_rating().unwrap();
        assert_eq!(i_c, 250.0);
        // From cold at 600 A the state reaches 1 at 120 s, by construction.
        let x = |t: f64, i: f64| (i / i_c).powi(2) * (1.0 - (-t / tau).exp());
        assert!((x(120.0, 600.0) - 1.0).abs() < 1e-12);
        // The 5-minute rating is met with margin: 350 A lasts longer than 300 s.
        assert!(x(300.0, 350.0) < 1.0);
        // Ratings out of order are refused, naming the entry.
        let mut bad = c.clone();
        bad.armature_ratings.swap(0, 1);
        let e = bad.validate().unwrap_err();
        assert!(e.field.starts_with("armature_ratings[1]"), "{e:?}");
    }
}
