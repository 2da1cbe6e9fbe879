//! The permanent-magnet synchronous machine in the rotor's dq frame (seed
//! 003 eqs. 15-21, seed 002 eqs. 8-10) behind a voltage-source inverter
//! with field-oriented control: PI current loops with decoupling of the
//! speed voltages, current references from a least-current calibration
//! (MTPA, and field weakening where the voltage limit binds, computed from
//! the machine's equations at steady state), a voltage-feedback weakening
//! loop for when the battery sags below the calibration's supply, the
//! voltage limit of space-vector modulation (V_dc / sqrt 3), and iron and
//! mechanical losses as a drag torque. Averaged (not switching) inverter.
//! Park's transform is amplitude-invariant: power is 3/2 (v_d i_d + v_q i_q).

use serde::{Deserialize, Serialize};

use crate::limit::Limit;
use crate::util::check::{self, Checked};

use super::{budget_torque, Budget, Calibration, Control, Drive, Refs};

/// 1 / sqrt 3: the phase-voltage amplitude space-vector modulation reaches per volt of DC bus.
pub(crate) const FRAC_1_SQRT_3: f64 = 0.577_350_269_189_625_8;

/// A permanent-magnet synchronous machine in the rotor's dq frame (seed
/// 003's model): its circuit, magnets and mechanics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PmsmParams {
    /// Stator phase resistance, ohm.
    pub stator_resistance_ohm: f64,
    /// d-axis inductance, H.
    pub d_inductance_h: f64,
    /// q-axis inductance, H.
    pub q_inductance_h: f64,
    /// Permanent-magnet flux linkage, V s (peak, per phase).
    pub magnet_flux_wb: f64,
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
    /// Iron losses k_h w + k_e w^2 (W, w in rad/s): hysteresis and eddy currents.
    #[serde(default)]
    pub hysteresis_w_per_rad_s: f64,
    /// Eddy-current loss coefficient k_e, W/(rad/s)^2.
    #[serde(default)]
    pub eddy_w_per_rad_s2: f64,
}

/// The PMSM's inverter and its current control.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InverterParams {
    /// Largest phase-current amplitude, A.
    pub max_current_a: f64,
    /// Conversion efficiency, both directions. Default 0.97.
    #[serde(default = "default_efficiency")]
    pub efficiency: f64,
    /// Bandwidth of the d and q current loops, Hz. Default 500.
    #[serde(default = "default_bandwidth")]
    pub current_loop_hz: f64,
    /// Shaft power rating, both directions (file: kW; absent: the current
    /// and voltage limits only).
    #[serde(
        rename = "max_power_kw",
        with = "crate::util::units::serde_kw_opt",
        default,
        skip_serializing_if = "Option::is_none"
    )]
    pub max_power_w: Option<f64>,
}

fn default_efficiency() -> f64 {
    0.97
}
fn default_bandwidth() -> f64 {
    500.0
}

impl PmsmParams {
    /// Every value in its allowed range.
    pub fn validate(&self) -> Checked {
        super::check_top_speed(self.max_speed_rad_s)?;
        check::in_range(
            "stator_resistance_ohm",
            self.stator_resistance_ohm,
            1e-6,
            10.0,
        )?;
        check::in_range("d_inductance_h", self.d_inductance_h, 1e-7, 1.0)?;
        check::in_range("q_inductance_h", self.q_inductance_h, 1e-7, 1.0)?;
        check::in_range("magnet_flux_wb", self.magnet_flux_wb, 1e-4, 10.0)?;
        check::in_range("pole_pairs", self.pole_pairs as f64, 1.0, 50.0)?;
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

    /// Electromagnetic torque, N m (eq. 20 with p pole pairs).
    #[inline]
    pub fn torque(&self, i_d: f64, i_q: f64) -> f64 {
        1.5 * self.pole_pairs as f64
            * (self.magnet_flux_wb + (self.d_inductance_h - self.q_inductance_h) * i_d)
            * i_q
    }

    /// Time derivatives of i_d and i_q at mechanical speed `w` (eqs. 18-19).
    #[inline]
    pub fn derivatives(&self, i_d: f64, i_q: f64, v_d: f64, v_q: f64, w: f64) -> (f64, f64) {
        let inv = (1.0 / self.d_inductance_h, 1.0 / self.q_inductance_h);
        self.derivatives_with(inv, i_d, i_q, v_d, v_q, w)
    }

    /// [`PmsmParams::derivatives`] with the inductances' inverses given
    /// (1/L_d, 1/L_q): the drive keeps them, sparing two divisions per RK4 stage.
    #[inline]
    pub fn derivatives_with(
        &self,
        inv: (f64, f64),
        i_d: f64,
        i_q: f64,
        v_d: f64,
        v_q: f64,
        w: f64,
    ) -> (f64, f64) {
        let we = self.pole_pairs as f64 * w;
        let r = self.stator_resistance_ohm;
        (
            (v_d - r * i_d + we * self.q_inductance_h * i_q) * inv.0,
            (v_q - r * i_q - we * (self.d_inductance_h * i_d + self.magnet_flux_wb)) * inv.1,
        )
    }

    /// Steady-state dq voltages for currents at speed `w`.
    #[inline]
    pub fn steady_voltages(&self, i_d: f64, i_q: f64, w: f64) -> (f64, f64) {
        let we = self.pole_pairs as f64 * w;
        let r = self.stator_resistance_ohm;
        (
            r * i_d - we * self.q_inductance_h * i_q,
            r * i_q + we * (self.d_inductance_h * i_d + self.magnet_flux_wb),
        )
    }

    /// Friction and iron losses as a torque against the rotor, N m.
    #[inline]
    pub fn drag(&self, w: f64) -> f64 {
        if w == 0.0 {
            return 0.0;
        }
        // Power k_h |w| + k_e w^2 is torque k_h sign(w) + k_e w.
        (self.coulomb_nm + self.hysteresis_w_per_rad_s) * w.signum()
            + (self.viscous_nm_per_rad_s + self.eddy_w_per_rad_s2) * w
    }

    /// The least-current steady state giving electromagnetic torque `t` at
    /// speed `w` within a current amplitude `i_max` and a voltage amplitude
    /// `v_max`: (i_d, i_q), or None. Searched over i_d in [-i_max, 0] (MTPA
    /// where the voltage allows, field weakening where it does not).
    pub fn least_current(&self, t: f64, w: f64, i_max: f64, v_max: f64) -> Option<(f64, f64)> {
        const STEPS: usize = 400;
        let mut best: Option<(f64, f64, f64)> = None;
        for k in 0..=STEPS {
            let i_d = -i_max * k as f64 / STEPS as f64;
            let k_t = 1.5
                * self.pole_pairs as f64
                * (self.magnet_flux_wb + (self.d_inductance_h - self.q_inductance_h) * i_d);
            if k_t <= 0.0 {
                continue;
            }
            let i_q = t / k_t;
            let i2 = i_d * i_d + i_q * i_q;
            let (v_d, v_q) = self.steady_voltages(i_d, i_q, w);
            if i2 > i_max * i_max || v_d * v_d + v_q * v_q > v_max * v_max {
                continue;
            }
            if best.is_none_or(|b| i2 < b.2) {
                best = Some((i_d, i_q, i2));
            }
        }
        best.map(|(d, q, _)| (d, q))
    }

    /// Largest steady electromagnetic torque of sign `sign` at `w`, N m (>= 0).
    pub fn max_torque(&self, w: f64, i_max: f64, v_max: f64, sign: f64) -> f64 {
        let peak = 3.0
            * self.pole_pairs as f64
            * i_max
            * (self.magnet_flux_wb + (self.q_inductance_h - self.d_inductance_h).abs() * i_max);
        if self.least_current(sign * 1e-9, w, i_max, v_max).is_none() {
            return 0.0;
        }
        let (mut lo, mut hi) = (0.0, peak);
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            if self.least_current(sign * mid, w, i_max, v_max).is_some() {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }
}

impl PmsmParams {
    /// Largest steady shaft torque of sign `sign` at `w` (>= 0) behind
    /// inverter `c` at a phase-voltage amplitude `v_max`, N m.
    pub fn shaft_envelope(&self, c: &InverterParams, w: f64, v_max: f64, sign: f64) -> f64 {
        (self.max_torque(w, c.max_current_a, v_max, sign) - sign * self.drag(w))
            .min(c.power_torque_limit(w))
            .max(0.0)
    }

    /// Steady electrical power at shaft torque `t` and speed `w` under the
    /// least current, or None beyond the limits, W.
    pub fn steady_power(&self, c: &InverterParams, t: f64, w: f64, v_max: f64) -> Option<f64> {
        let t_em = t + self.drag(w);
        self.least_current(t_em, w, c.max_current_a, v_max)
            .map(|(d, q)| t_em * w + 1.5 * self.stator_resistance_ohm * (d * d + q * q))
    }
}

impl InverterParams {
    /// Every value in its allowed range.
    pub fn validate(&self) -> Checked {
        check::in_range("max_current_a", self.max_current_a, 1.0, 10_000.0)?;
        check::efficiency("efficiency", self.efficiency)?;
        check::in_range("current_loop_hz", self.current_loop_hz, 1.0, 20_000.0)?;
        if let Some(p) = self.max_power_w {
            check::in_range("max_power_kw", p / 1e3, 0.1, 5000.0)?;
        }
        Ok(())
    }

    /// The largest shaft torque the power rating allows at `w`, N m.
    #[inline]
    pub fn power_torque_limit(&self, w: f64) -> f64 {
        match self.max_power_w {
            Some(p) if w > 0.0 => p / w,
            _ => f64::INFINITY,
        }
    }
}

/// The modulation the weakening loop keeps below: headroom for the current loops.
const WEAKEN_ABOVE: f64 = 0.95;

/// The inverter and its machine at run time.
pub(crate) struct PmsmDrive {
    /// The machine at its present copper temperature, and as given.
    m: PmsmParams,
    base: PmsmParams,
    c: InverterParams,
    /// The least-current d-axis current over (torque, speed), and the envelopes.
    calibration: Calibration,
    kp_d: f64,
    kp_q: f64,
    ki: f64,
    int_d: f64,
    int_q: f64,
    /// Extra d-axis current from the voltage-feedback weakening loop, A (<= 0),
    /// and its rate, A/s per unit of modulation over the headroom.
    weakening_a: f64,
    weakening_rate: f64,
    /// 1/L_d and 1/L_q.
    inv_l: (f64, f64),
}

impl PmsmDrive {
    pub fn new(m: &PmsmParams, c: &InverterParams, supply_v: f64, max_speed_rad_s: f64) -> Self {
        let i_max = c.max_current_a;
        let v_max = supply_v * FRAC_1_SQRT_3;
        let envelope = |w: f64, sign: f64| m.shaft_envelope(c, w, v_max, sign);
        // The d current of the least current at each point (full weakening
        // where not even zero torque is possible).
        let calibration = Calibration::new(
            max_speed_rad_s,
            |w| envelope(w, 1.0),
            |w| envelope(w, -1.0),
            |t, w| m.least_current(t, w, i_max, v_max).map(|p| p.0),
            -i_max,
        );
        let wc = 2.0 * std::f64::consts::PI * c.current_loop_hz;
        PmsmDrive {
            m: m.clone(),
            base: m.clone(),
            c: c.clone(),
            calibration,
            kp_d: m.d_inductance_h * wc,
            kp_q: m.q_inductance_h * wc,
            ki: m.stator_resistance_ohm * wc,
            int_d: 0.0,
            int_q: 0.0,
            weakening_a: 0.0,
            // A tenth of the current loops' bandwidth, over the full current.
            weakening_rate: 2.0 * std::f64::consts::PI * c.current_loop_hz * 0.1 * c.max_current_a,
            inv_l: (1.0 / m.d_inductance_h, 1.0 / m.q_inductance_h),
        }
    }
}

impl Drive for PmsmDrive {
    const COLUMNS: [&'static str; 6] = [
        "d_current_a",
        "q_current_a",
        "d_voltage_v",
        "q_voltage_v",
        "modulation_index",
        "phase_current_amplitude_a",
    ];
    const NAME: &'static str = "pmsm";

    #[inline]
    fn envelope(&self, w: f64) -> (f64, f64) {
        self.calibration.envelope(w)
    }

    fn reference(
        &mut self,
        _x: [f64; 2],
        w: f64,
        shaft_torque: f64,
        _v_bus: f64,
        b: &Budget,
    ) -> Refs {
        let m = &self.m;
        let (t_ref, limit) = budget_torque(shaft_torque + m.drag(w), w, self.c.efficiency, b);
        Refs {
            values: [self.calibration.reference(t_ref, w), t_ref],
            torque_nm: t_ref - m.drag(w),
            limit,
        }
    }

    #[inline]
    fn regulate(&mut self, x: [f64; 2], r: &Refs, w: f64, v_bus: f64, h: f64) -> Control {
        let m = &self.m;
        let [i_d, i_q] = x;
        let [i_d_table, t_ref] = r.values;
        let mut limit = Limit::None;
        let i_max = self.c.max_current_a;
        let i_d_ref = (i_d_table + self.weakening_a).clamp(-i_max, 0.0);
        let k_t = 1.5
            * m.pole_pairs as f64
            * (m.magnet_flux_wb + (m.d_inductance_h - m.q_inductance_h) * i_d_ref);
        let q_room = (i_max * i_max - i_d_ref * i_d_ref).max(0.0).sqrt();
        let mut i_q_ref = t_ref / k_t.max(1e-9);
        if i_q_ref.abs() > q_room {
            i_q_ref = q_room.copysign(i_q_ref);
            limit = if t_ref > 0.0 {
                Limit::MotorTorque
            } else {
                Limit::RegenMotor
            };
        }
        // PI loops with the speed voltages decoupled.
        let we = m.pole_pairs as f64 * w;
        let (e_d, e_q) = (i_d_ref - i_d, i_q_ref - i_q);
        let ff_d = -we * m.q_inductance_h * i_q;
        let ff_q = we * (m.d_inductance_h * i_d + m.magnet_flux_wb);
        let (trial_d, trial_q) = (self.int_d + e_d * h, self.int_q + e_q * h);
        let mut v_d = ff_d + self.kp_d * e_d + self.ki * trial_d;
        let mut v_q = ff_q + self.kp_q * e_q + self.ki * trial_q;
        let v_limit = v_bus.max(1e-3) * FRAC_1_SQRT_3;
        let modulation = (v_d * v_d + v_q * v_q).sqrt() / v_limit;
        if modulation > 1.0 {
            // Saturated: scale onto the circle, keep the integrals.
            v_d /= modulation;
            v_q /= modulation;
        } else {
            self.int_d = trial_d;
            self.int_q = trial_q;
        }
        // Weakening loop: more negative d current while the modulation is
        // above its headroom, back toward the calibration's below it.
        self.weakening_a = (self.weakening_a
            + self.weakening_rate * (WEAKEN_ABOVE - modulation) * h)
            .clamp(-i_max, 0.0);
        Control {
            u: [v_d, v_q],
            duty: [modulation.min(1.0), (i_d * i_d + i_q * i_q).sqrt()],
            limit,
        }
    }

    #[inline]
    fn current_derivatives(&self, x: [f64; 2], u: [f64; 2], w: f64) -> [f64; 2] {
        let (dd, dq) = self
            .m
            .derivatives_with(self.inv_l, x[0], x[1], u[0], u[1], w);
        [dd, dq]
    }

    #[inline]
    fn torque(&self, x: [f64; 2]) -> f64 {
        self.m.torque(x[0], x[1])
    }

    #[inline]
    fn terminal_power(&self, x: [f64; 2], u: [f64; 2]) -> f64 {
        1.5 * (u[0] * x[0] + u[1] * x[1])
    }

    #[inline]
    fn copper_loss(&self, x: [f64; 2]) -> f64 {
        1.5 * self.m.stator_resistance_ohm * (x[0] * x[0] + x[1] * x[1])
    }

    #[inline]
    fn drag_torque(&self, w: f64) -> f64 {
        self.m.drag(w)
    }

    fn stored_energy(&self, x: [f64; 2]) -> f64 {
        0.75 * (self.m.d_inductance_h * x[0] * x[0] + self.m.q_inductance_h * x[1] * x[1])
    }

    #[inline]
    fn converter_efficiency(&self) -> f64 {
        self.c.efficiency
    }

    #[inline]
    fn current_amplitude(&self, x: [f64; 2]) -> f64 {
        (x[0] * x[0] + x[1] * x[1]).sqrt()
    }

    #[inline]
    fn after_step(&mut self, _x: [f64; 2], _h: f64) {}

    fn set_copper_factor(&mut self, factor: f64) {
        self.m.stator_resistance_ohm = self.base.stator_resistance_ohm * factor;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The assumed Leaf-class machine of the vw_ecrafter_leaf preset.
    pub(crate) fn em57() -> PmsmParams {
        PmsmParams {
            stator_resistance_ohm: 0.012,
            d_inductance_h: 0.2e-3,
            q_inductance_h: 0.5e-3,
            magnet_flux_wb: 0.08,
            pole_pairs: 4,
            inertia_kg_m2: 0.05,
            max_speed_rad_s: None,
            viscous_nm_per_rad_s: 0.0,
            coulomb_nm: 0.0,
            hysteresis_w_per_rad_s: 0.0,
            eddy_w_per_rad_s2: 0.0,
        }
    }

    #[test]
    fn steady_state_currents_give_the_dq_torque_and_settle_there() {
        // Fixed speed, the steady voltages of (i_d, i_q) applied from rest:
        // the currents settle at (i_d, i_q) and the torque is
        // 1.5 p (psi i_q + (L_d - L_q) i_d i_q).
        let m = em57();
        let (i_d, i_q, w) = (-120.0, 300.0, 250.0);
        let (v_d, v_q) = m.steady_voltages(i_d, i_q, w);
        let (mut d, mut q) = (0.0, 0.0);
        // 2 s: the slower axis' L/R is 42 ms, so the transient is e^-48 of its start.
        let h = 1e-5;
        for _ in 0..200_000 {
            [d, q] = crate::util::num::rk4(
                |x| {
                    let (dd, dq) = m.derivatives(x[0], x[1], v_d, v_q, w);
                    [dd, dq]
                },
                [d, q],
                h,
            );
        }
        assert!((d - i_d).abs() < 1e-6 && (q - i_q).abs() < 1e-6, "{d} {q}");
        let want = 1.5 * 4.0 * (0.08 * i_q + (0.2e-3 - 0.5e-3) * i_d * i_q);
        assert!((m.torque(d, q) - want).abs() < 1e-9 * want);
    }

    #[test]
    fn locked_rotor_current_rises_with_l_over_r() {
        // w = 0: the axes decouple, i = V/R (1 - e^(-t R / L)).
        let m = em57();
        let (v, h) = (1.2, 1e-6);
        let mut d = 0.0;
        for k in 1..=100_000 {
            [d] = crate::util::num::rk4(|x| [m.derivatives(x[0], 0.0, v, 0.0, 0.0).0], [d], h);
            let t = k as f64 * h;
            let want = v / 0.012 * (1.0 - (-t * 0.012 / 0.2e-3).exp());
            assert!((d - want).abs() < 1e-7 * (v / 0.012), "t {t}");
        }
    }

    #[test]
    fn mtpa_uses_reluctance_torque_and_weakening_extends_the_speed() {
        let m = em57();
        let (i_max, v_max) = (600.0, 360.0 / 3f64.sqrt());
        // At low speed the least current for a torque has i_d < 0 (L_d < L_q:
        // reluctance torque helps) and beats i_d = 0.
        let t = 200.0;
        let (d, q) = m.least_current(t, 10.0, i_max, v_max).unwrap();
        assert!(d < -10.0, "{d}");
        let i_q0 = t / (1.5 * 4.0 * 0.08);
        assert!(d * d + q * q < i_q0 * i_q0);
        // Above the magnet's no-load speed (psi p w > v_max) only a negative
        // d current makes any torque possible.
        let w_noload = v_max / (4.0 * 0.08);
        let (d, _) = m.least_current(10.0, 1.5 * w_noload, i_max, v_max).unwrap();
        assert!(d < -0.25 * 0.08 / 0.2e-3, "{d}");
        assert!(m.max_torque(1.5 * w_noload, i_max, v_max, 1.0) > 20.0);
    }
}
