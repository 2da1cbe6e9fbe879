//! The brushless DC machine (seed 004 eqs. 1-6): three phases with
//! trapezoidal back EMF of amplitude E_m = k_e w, driven by a six-step
//! inverter with 120-degree commutation, at averaged (not switching) level.
//! Two phases conduct at a time in series, so the line circuit is
//! d V_bus = 2 R i + 2 (L - M) di/dt + 2 E_m (eqs. 1-3 for the two
//! conducting phases, eq. 4 for the third), and the converted power is
//! P_e = 2 E_m i (eq. 5) with torque T_e = P_e / w = 2 k_e i (eq. 6).
//! Commutation ripple and the freewheeling of the outgoing phase are not
//! modelled. The second state is the rotor's electrical angle, which picks
//! the conducting phases: phase A's current is +i for electrical angles in
//! [30, 150) degrees, -i in [210, 330), zero otherwise.

use serde::{Deserialize, Serialize};

use crate::limit::Limit;
use crate::util::check::{self, Checked};

use super::{budget_torque, Budget, Calibration, Control, Drive, Refs};

/// A brushless DC machine with trapezoidal back-EMF, driven six-step (seed
/// 004's bench machine).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BldcParams {
    /// Per phase, ohm.
    pub phase_resistance_ohm: f64,
    /// Self minus mutual inductance per phase, L - M, H.
    pub phase_inductance_h: f64,
    /// Back-EMF amplitude per phase per rad/s of the rotor, V s.
    pub back_emf_v_s_per_rad: f64,
    /// Pole pairs (electrical speed over mechanical).
    pub pole_pairs: u32,
    /// Rotor inertia, kg m^2.
    pub inertia_kg_m2: f64,
    /// The machine's top speed (file: rpm): the quasi-static motor derived
    /// from it is mapped up to here, and neither mode drives it faster.
    #[serde(
        rename = "max_speed_rpm",
        with = "crate::util::units::serde_rpm_opt",
        default,
        skip_serializing_if = "Option::is_none"
    )]
    pub max_speed_rad_s: Option<f64>,
    /// Viscous friction, N m per rad/s.
    #[serde(default)]
    pub viscous_nm_per_rad_s: f64,
    /// Coulomb (dry) friction while turning, N m.
    #[serde(default)]
    pub coulomb_nm: f64,
    /// Iron losses k_h w + k_e w^2 (W, w in rad/s).
    #[serde(default)]
    pub hysteresis_w_per_rad_s: f64,
    /// Eddy-current loss coefficient k_e, W/(rad/s)^2.
    #[serde(default)]
    pub eddy_w_per_rad_s2: f64,
}

/// The BLDC machine's six-step inverter and its current control.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SixStepParams {
    /// Largest line (phase) current, A.
    pub max_current_a: f64,
    /// Conversion efficiency, both directions. Default 0.96.
    #[serde(default = "default_efficiency")]
    pub efficiency: f64,
    /// Bandwidth of the current loop, Hz. Default 200.
    #[serde(default = "default_bandwidth")]
    pub current_loop_hz: f64,
}

fn default_efficiency() -> f64 {
    0.96
}
fn default_bandwidth() -> f64 {
    200.0
}

impl BldcParams {
    /// Every value in its allowed range.
    pub fn validate(&self) -> Checked {
        super::check_top_speed(self.max_speed_rad_s)?;
        check::in_range(
            "phase_resistance_ohm",
            self.phase_resistance_ohm,
            1e-6,
            100.0,
        )?;
        check::in_range("phase_inductance_h", self.phase_inductance_h, 1e-7, 1.0)?;
        check::in_range(
            "back_emf_v_s_per_rad",
            self.back_emf_v_s_per_rad,
            1e-4,
            100.0,
        )?;
        check::in_range("pole_pairs", self.pole_pairs as f64, 1.0, 100.0)?;
        check::in_range("inertia_kg_m2", self.inertia_kg_m2, 1e-6, 100.0)?;
        check::in_range("viscous_nm_per_rad_s", self.viscous_nm_per_rad_s, 0.0, 10.0)?;
        check::in_range("coulomb_nm", self.coulomb_nm, 0.0, 100.0)?;
        check::in_range(
            "hysteresis_w_per_rad_s",
            self.hysteresis_w_per_rad_s,
            0.0,
            100.0,
        )?;
        check::in_range("eddy_w_per_rad_s2", self.eddy_w_per_rad_s2, 0.0, 10.0)
    }

    /// Electromagnetic torque at line current `i`, N m (eqs. 5-6).
    #[inline]
    pub fn torque(&self, i: f64) -> f64 {
        2.0 * self.back_emf_v_s_per_rad * i
    }

    /// Friction and iron losses as a torque against the rotor, N m.
    #[inline]
    pub fn drag(&self, w: f64) -> f64 {
        if w == 0.0 {
            return 0.0;
        }
        (self.coulomb_nm + self.hysteresis_w_per_rad_s) * w.signum()
            + (self.viscous_nm_per_rad_s + self.eddy_w_per_rad_s2) * w
    }

    /// The steady line current and voltage for electromagnetic torque `t`
    /// at `w` (>= 0), or None beyond `i_max` or the supply `v_max`.
    pub fn steady_state(&self, t: f64, w: f64, i_max: f64, v_max: f64) -> Option<(f64, f64)> {
        let i = t / (2.0 * self.back_emf_v_s_per_rad);
        let v = 2.0 * (self.phase_resistance_ohm * i + self.back_emf_v_s_per_rad * w);
        (i.abs() <= i_max && (0.0..=v_max).contains(&v)).then_some((i, v))
    }

    /// Largest steady electromagnetic torque of sign `sign` at `w`, N m (>= 0).
    pub fn max_torque(&self, w: f64, i_max: f64, v_max: f64, sign: f64) -> f64 {
        let (r, e) = (self.phase_resistance_ohm, self.back_emf_v_s_per_rad * w);
        // Motoring: the voltage left over the back EMF; generating: the
        // back EMF must push the current against the resistance (v >= 0).
        let i = if sign > 0.0 {
            ((v_max - 2.0 * e) / (2.0 * r)).min(i_max)
        } else {
            (e / r).min(i_max)
        };
        self.torque(i.max(0.0))
    }

    /// Phase A's share of the line current at electrical angle `theta`: +1, -1 or 0.
    pub fn phase_a(theta: f64) -> f64 {
        let deg = theta.rem_euclid(std::f64::consts::TAU).to_degrees();
        if (30.0..150.0).contains(&deg) {
            1.0
        } else if (210.0..330.0).contains(&deg) {
            -1.0
        } else {
            0.0
        }
    }
}

impl BldcParams {
    /// Largest steady shaft torque of sign `sign` at `w` (>= 0) behind
    /// inverter `c` from a supply of `supply_v` volts, N m.
    pub fn shaft_envelope(&self, c: &SixStepParams, w: f64, supply_v: f64, sign: f64) -> f64 {
        (self.max_torque(w, c.max_current_a, supply_v, sign) - sign * self.drag(w)).max(0.0)
    }

    /// Steady electrical power at shaft torque `t` and speed `w`, or None
    /// beyond the limits, W.
    pub fn steady_power(&self, c: &SixStepParams, t: f64, w: f64, supply_v: f64) -> Option<f64> {
        let t_em = t + self.drag(w);
        self.steady_state(t_em, w, c.max_current_a, supply_v)
            .map(|(i, v)| v * i)
    }
}

impl SixStepParams {
    /// Every value in its allowed range.
    pub fn validate(&self) -> Checked {
        check::in_range("max_current_a", self.max_current_a, 0.1, 10_000.0)?;
        check::efficiency("efficiency", self.efficiency)?;
        check::in_range("current_loop_hz", self.current_loop_hz, 1.0, 20_000.0)
    }
}

/// The six-step inverter and its machine at run time.
pub(crate) struct BldcDrive {
    /// The machine at its present copper temperature, and as given.
    m: BldcParams,
    base: BldcParams,
    c: SixStepParams,
    calibration: Calibration,
    kp: f64,
    ki: f64,
    integral: f64,
}

impl BldcDrive {
    pub fn new(m: &BldcParams, c: &SixStepParams, supply_v: f64, max_speed_rad_s: f64) -> Self {
        let envelope = |w: f64, sign: f64| m.shaft_envelope(c, w, supply_v, sign);
        // The reference is the line current itself (no field to choose).
        let calibration = Calibration::new(
            max_speed_rad_s,
            |w| envelope(w, 1.0),
            |w| envelope(w, -1.0),
            |t, _| Some(t / (2.0 * m.back_emf_v_s_per_rad)),
            0.0,
        );
        let wc = 2.0 * std::f64::consts::PI * c.current_loop_hz;
        // The line circuit is 2 R and 2 (L - M): pole-zero cancellation.
        BldcDrive {
            m: m.clone(),
            base: m.clone(),
            c: c.clone(),
            calibration,
            kp: 2.0 * m.phase_inductance_h * wc,
            ki: 2.0 * m.phase_resistance_ohm * wc,
            integral: 0.0,
        }
    }
}

impl Drive for BldcDrive {
    const COLUMNS: [&'static str; 6] = [
        "line_current_a",
        "electrical_angle_rad",
        "line_voltage_v",
        "back_emf_v",
        "duty",
        "phase_a_current_a",
    ];
    const NAME: &'static str = "bldc";

    #[inline]
    fn envelope(&self, w: f64) -> (f64, f64) {
        self.calibration.envelope(w)
    }

    fn reference(
        &mut self,
        _x: [f64; 2],
        w: f64,
        shaft_torque: f64,
        v_bus: f64,
        b: &Budget,
    ) -> Refs {
        let m = &self.m;
        let (t, mut limit) = budget_torque(shaft_torque + m.drag(w), w, self.c.efficiency, b);
        let i_cap = m.max_torque(w, self.c.max_current_a, v_bus, t.signum())
            / (2.0 * m.back_emf_v_s_per_rad);
        let mut i = t / (2.0 * m.back_emf_v_s_per_rad);
        if i.abs() > i_cap {
            i = i_cap.copysign(i);
            if limit == Limit::None {
                limit = if i > 0.0 {
                    Limit::MotorTorque
                } else {
                    Limit::RegenMotor
                };
            }
        }
        Refs {
            values: [i, 0.0],
            torque_nm: m.torque(i) - m.drag(w),
            limit,
        }
    }

    #[inline]
    fn regulate(&mut self, x: [f64; 2], r: &Refs, w: f64, v_bus: f64, h: f64) -> Control {
        let m = &self.m;
        let e_line = 2.0 * m.back_emf_v_s_per_rad * w;
        let error = r.values[0] - x[0];
        let supply = v_bus.max(1e-3);
        let trial = self.integral + error * h;
        let raw = (e_line + self.kp * error + self.ki * trial) / supply;
        let duty = if (raw > 1.0 && error > 0.0) || (raw < 0.0 && error < 0.0) {
            ((e_line + self.kp * error + self.ki * self.integral) / supply).clamp(0.0, 1.0)
        } else {
            self.integral = trial;
            raw.clamp(0.0, 1.0)
        };
        Control {
            u: [duty * v_bus, 0.5 * e_line],
            duty: [duty, BldcParams::phase_a(x[1]) * x[0]],
            limit: Limit::None,
        }
    }

    #[inline]
    fn current_derivatives(&self, x: [f64; 2], u: [f64; 2], w: f64) -> [f64; 2] {
        let m = &self.m;
        let e_line = 2.0 * m.back_emf_v_s_per_rad * w;
        [
            (u[0] - 2.0 * m.phase_resistance_ohm * x[0] - e_line) / (2.0 * m.phase_inductance_h),
            m.pole_pairs as f64 * w,
        ]
    }

    #[inline]
    fn torque(&self, x: [f64; 2]) -> f64 {
        self.m.torque(x[0])
    }

    /// The line voltage times the line current (u[1] is the back EMF, recorded only).
    #[inline]
    fn terminal_power(&self, x: [f64; 2], u: [f64; 2]) -> f64 {
        u[0] * x[0]
    }

    #[inline]
    fn copper_loss(&self, x: [f64; 2]) -> f64 {
        2.0 * self.m.phase_resistance_ohm * x[0] * x[0]
    }

    #[inline]
    fn drag_torque(&self, w: f64) -> f64 {
        self.m.drag(w)
    }

    fn stored_energy(&self, x: [f64; 2]) -> f64 {
        // Two phases of L - M carrying the line current.
        self.m.phase_inductance_h * x[0] * x[0]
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
    fn after_step(&mut self, _x: [f64; 2], _h: f64) {}

    fn set_copper_factor(&mut self, factor: f64) {
        self.m.phase_resistance_ohm = self.base.phase_resistance_ohm * factor;
    }
}

/// Seed 004's hub motor (data/machines/bench_bldc_hub.toml) without drag,
/// for tests.
#[cfg(test)]
pub(crate) fn test_hub() -> BldcParams {
    BldcParams {
        phase_resistance_ohm: 0.05,
        phase_inductance_h: 0.2e-3,
        back_emf_v_s_per_rad: 0.39,
        pole_pairs: 23,
        inertia_kg_m2: 0.05,
        max_speed_rad_s: None,
        viscous_nm_per_rad_s: 0.0,
        coulomb_nm: 0.0,
        hysteresis_w_per_rad_s: 0.0,
        eddy_w_per_rad_s2: 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn converted_power_is_torque_times_speed_and_the_phases_sum_to_zero() {
        let m = test_hub();
        let (i, w) = (40.0, 60.0);
        // Eq. 5: P_e = 2 E_m I_m; eq. 6: T_e = P_e / w.
        let p_e = 2.0 * m.back_emf_v_s_per_rad * w * i;
        assert!((m.torque(i) * w - p_e).abs() < 1e-9 * p_e);
        // Eq. 4 over a revolution: phases A, B (A shifted by 120 degrees) and C sum to zero.
        for k in 0..360 {
            let th = (k as f64 + 0.5).to_radians();
            let third = 2.0 * std::f64::consts::PI / 3.0;
            let sum = BldcParams::phase_a(th)
                + BldcParams::phase_a(th - third)
                + BldcParams::phase_a(th + third);
            assert_eq!(sum, 0.0, "{k} degrees");
        }
    }

    #[test]
    fn locked_rotor_line_current_rises_with_l_over_r() {
        let m = test_hub();
        let c = SixStepParams {
            max_current_a: 130.0,
            efficiency: 0.96,
            current_loop_hz: 200.0,
        };
        let d = BldcDrive::new(&m, &c, 72.0, 84.0);
        let (v, h) = (5.0, 1e-6);
        let mut x = [0.0, 0.0];
        for k in 1..=20_000 {
            x = crate::util::num::rk4(|x| d.current_derivatives(x, [v, 0.0], 0.0), x, h);
            let t = k as f64 * h;
            let want = v / 0.1 * (1.0 - (-t * 0.05 / 0.2e-3).exp());
            assert!((x[0] - want).abs() < 1e-7 * (v / 0.1), "t {t}");
        }
    }
}
