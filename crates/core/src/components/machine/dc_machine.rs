//! The separately-excited DC machine in time (seed 000 eqs. 1-5, seed 001
//! slides 25-27): field and armature circuits with resistance and
//! inductance, back EMF and torque through a field-dependent machine
//! constant, armature resistance over armature current (the brushes), and
//! viscous and Coulomb friction on the rotor.
//!
//! The seeds write `E_g = K_v w i_f` and `T_d = K_t i_f i_a` with `K_t =
//! K_v`, then say the constant is itself a function of the field current,
//! `K_m(i_f)` (eq. 5, fitted to the maker's performance test). Read
//! together, the flux linkage is `K_m(i_f) i_f`, saturating as `K_m` falls
//! with `i_f`: `E_g = K_m(i_f) i_f w` and `T_e = K_m(i_f) i_f i_a`, the same
//! constant both ways, so electrical power `E_g i_a` equals mechanical `T_e
//! w` exactly. This is the building block of the dynamic mode,
//! tested here against the closed forms of its linear special cases.

use serde::{Deserialize, Serialize};

use crate::util::check::{self, Checked};
use crate::util::interp::lerp_table;

/// The machine constant over field current (V s / (rad A) = N m / A^2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum MachineConstant {
    /// `K_m = c0 + c1 i_f + c2 i_f^2` (seed 000 eq. 5: c2 1.16e-4, c1 -0.00396, c0 0.0455).
    Polynomial {
        /// Constant term, N m/A^2.
        c0: f64,
        /// Linear term, N m/A^3.
        c1: f64,
        /// Quadratic term, N m/A^4.
        c2: f64,
    },
    /// Linear between points, held beyond them.
    Table {
        /// Field currents, A, increasing.
        field_current_a: Vec<f64>,
        /// The machine constant at each, N m/A^2.
        km: Vec<f64>,
    },
}

impl MachineConstant {
    /// The machine constant at field current `i_f` (A, either sign).
    pub fn at(&self, i_f: f64) -> f64 {
        let i = i_f.abs();
        match self {
            MachineConstant::Polynomial { c0, c1, c2 } => {
                // The flux K_m i_f of a falling quadratic flattens where its
                // slope c0 + 2 c1 i + 3 c2 i^2 is least, i = -c1 / (3 c2)
                // (11.4 A for seed 000's fit); past it the quadratic turns up
                // and the flux would grow faster than linearly, which no
                // saturating iron does: that is extrapolation beyond the
                // maker's test, so the flux is held there.
                let k = |i: f64| c0 + c1 * i + c2 * i * i;
                let flat = if *c2 > 0.0 && *c1 < 0.0 {
                    -c1 / (3.0 * c2)
                } else {
                    f64::INFINITY
                };
                if i > flat {
                    k(flat) * flat / i
                } else {
                    k(i)
                }
            }
            MachineConstant::Table {
                field_current_a,
                km,
            } => lerp_table(field_current_a, km, i),
        }
    }
}

/// Armature circuit resistance: constant, or over armature current (the
/// brush drop makes it fall as the current rises, seed 001 slide 26).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ArmatureResistance {
    /// One resistance at every current, ohm.
    Constant(f64),
    /// Resistance over armature current.
    Table {
        /// Armature currents, A, increasing.
        current_a: Vec<f64>,
        /// The resistance at each, ohm.
        resistance_ohm: Vec<f64>,
    },
}

impl ArmatureResistance {
    /// Set every resistance to `base`'s times `factor` (`self` a copy of
    /// `base`; in place, without allocating: once per record step).
    pub fn set_scaled(&mut self, base: &Self, factor: f64) {
        match (self, base) {
            (ArmatureResistance::Constant(r), ArmatureResistance::Constant(r0)) => *r = r0 * factor,
            (
                ArmatureResistance::Table { resistance_ohm, .. },
                ArmatureResistance::Table {
                    resistance_ohm: r0, ..
                },
            ) => {
                for (r, r0) in resistance_ohm.iter_mut().zip(r0) {
                    *r = r0 * factor;
                }
            }
            // Not a copy of `base` after all: become one, then scale.
            (this, base) => {
                *this = base.clone();
                this.set_scaled(base, factor);
            }
        }
    }

    /// The resistance at armature current `i_a` (A, either sign).
    pub fn at(&self, i_a: f64) -> f64 {
        match self {
            ArmatureResistance::Constant(r) => *r,
            ArmatureResistance::Table {
                current_a,
                resistance_ohm,
            } => lerp_table(current_a, resistance_ohm, i_a.abs()),
        }
    }
}

/// A separately excited DC machine's circuit constants (seed 000's
/// equivalent circuit: armature and field circuits coupled by K_m(i_f)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DcMachineParams {
    /// Armature circuit resistance, ohm (a number, or a table over current).
    pub armature_resistance_ohm: ArmatureResistance,
    /// Armature inductance, H.
    pub armature_inductance_h: f64,
    /// Field winding resistance, ohm.
    pub field_resistance_ohm: f64,
    /// Field winding inductance, H.
    pub field_inductance_h: f64,
    /// The machine constant K_m over field current.
    pub machine_constant: MachineConstant,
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
}

/// Armature current, field current (A) and shaft speed (rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DcState {
    /// Armature current, A.
    pub i_a: f64,
    /// Field current, A.
    pub i_f: f64,
    /// Shaft speed, rad/s.
    pub w: f64,
}

/// What drives the machine over a step: armature and field voltages (V)
/// and the load torque on the shaft (N m).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DcInputs {
    /// Armature voltage, V.
    pub v_a: f64,
    /// Field voltage, V.
    pub v_f: f64,
    /// Load torque on the shaft, N m.
    pub load_nm: f64,
}

impl DcMachineParams {
    /// Flux linkage K_m(i_f) i_f, V s/rad.
    pub fn flux(&self, i_f: f64) -> f64 {
        self.machine_constant.at(i_f) * i_f
    }

    /// Electromagnetic torque, N m.
    pub fn torque(&self, s: &DcState) -> f64 {
        self.flux(s.i_f) * s.i_a
    }

    /// Friction torque against the motion, N m (Coulomb only while turning).
    pub fn friction(&self, w: f64) -> f64 {
        self.viscous_nm_per_rad_s * w
            + if w != 0.0 {
                self.coulomb_nm * w.signum()
            } else {
                0.0
            }
    }

    /// Time derivatives of the armature and field currents (eqs. 1 and 2)
    /// at shaft speed `w`, and the electromagnetic torque (eq. 3).
    #[inline]
    pub fn electrical_derivatives(
        &self,
        i_a: f64,
        i_f: f64,
        w: f64,
        v_a: f64,
        v_f: f64,
    ) -> (f64, f64, f64) {
        let psi = self.flux(i_f);
        (
            (v_a - self.armature_resistance_ohm.at(i_a) * i_a - psi * w)
                / self.armature_inductance_h,
            (v_f - self.field_resistance_ohm * i_f) / self.field_inductance_h,
            psi * i_a,
        )
    }

    /// Copper losses of both circuits, W.
    #[inline]
    pub fn copper_loss(&self, i_a: f64, i_f: f64) -> f64 {
        self.armature_resistance_ohm.at(i_a) * i_a * i_a + self.field_resistance_ohm * i_f * i_f
    }

    /// Time derivatives of (i_a, i_f, w) (eqs. 1, 2 and 4).
    pub fn derivatives(&self, s: &DcState, u: &DcInputs) -> DcState {
        let (di_a, di_f, t_em) = self.electrical_derivatives(s.i_a, s.i_f, s.w, u.v_a, u.v_f);
        DcState {
            i_a: di_a,
            i_f: di_f,
            w: (t_em - self.friction(s.w) - u.load_nm) / self.inertia_kg_m2,
        }
    }

    /// Advance by `dt` (classical fourth-order Runge-Kutta; the caller picks
    /// `dt` well below the armature's L/R, e.g. 1 ms for a machine of this size).
    pub fn step(&self, s: &DcState, u: &DcInputs, dt: f64) -> DcState {
        let f = |y: [f64; 3]| {
            let d = self.derivatives(
                &DcState {
                    i_a: y[0],
                    i_f: y[1],
                    w: y[2],
                },
                u,
            );
            [d.i_a, d.i_f, d.w]
        };
        let [i_a, i_f, w] = crate::util::num::rk4(f, [s.i_a, s.i_f, s.w], dt);
        DcState { i_a, i_f, w }
    }

    /// Energy held in the inductances and the rotor, J.
    pub fn stored_energy(&self, s: &DcState) -> f64 {
        0.5 * self.armature_inductance_h * s.i_a * s.i_a
            + 0.5 * self.field_inductance_h * s.i_f * s.i_f
            + 0.5 * self.inertia_kg_m2 * s.w * s.w
    }

    /// Every constant in its allowed range.
    pub fn validate(&self) -> Checked {
        super::check_top_speed(self.max_speed_rad_s)?;
        match &self.armature_resistance_ohm {
            ArmatureResistance::Constant(r) => {
                check::in_range("armature_resistance_ohm", *r, 1e-6, 100.0)?
            }
            ArmatureResistance::Table {
                current_a,
                resistance_ohm,
            } => {
                check::breakpoints("armature_resistance_ohm.current_a", current_a, 2)?;
                check::same_len(
                    "armature_resistance_ohm.resistance_ohm",
                    resistance_ohm.len(),
                    current_a.len(),
                    "current_a",
                )?;
                check::all_in_range(
                    "armature_resistance_ohm.resistance_ohm",
                    resistance_ohm,
                    1e-6,
                    100.0,
                )?;
            }
        }
        check::in_range(
            "armature_inductance_h",
            self.armature_inductance_h,
            1e-7,
            10.0,
        )?;
        check::in_range(
            "field_resistance_ohm",
            self.field_resistance_ohm,
            1e-4,
            1000.0,
        )?;
        check::in_range("field_inductance_h", self.field_inductance_h, 1e-6, 100.0)?;
        check::in_range("inertia_kg_m2", self.inertia_kg_m2, 1e-6, 100.0)?;
        check::in_range("viscous_nm_per_rad_s", self.viscous_nm_per_rad_s, 0.0, 10.0)?;
        check::in_range("coulomb_nm", self.coulomb_nm, 0.0, 100.0)?;
        if let MachineConstant::Table {
            field_current_a,
            km,
        } = &self.machine_constant
        {
            check::breakpoints("machine_constant.field_current_a", field_current_a, 2)?;
            check::same_len(
                "machine_constant.km",
                km.len(),
                field_current_a.len(),
                "field_current_a",
            )?;
            check::all_in_range("machine_constant.km", km, 0.0, 10.0)?;
        }
        Ok(())
    }
}

/// What the supply and the controller allow at steady state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DcLimits {
    /// The chopper's supply (the battery), V: armature and field voltages stay within it.
    pub supply_v: f64,
    /// The controller's armature current limit, A.
    pub max_armature_a: f64,
    /// The field supply's current limit, A.
    pub max_field_a: f64,
}

/// A steady operating point: the field current that loses least for the
/// torque and speed asked, and what it takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DcOperatingPoint {
    /// Armature current, A.
    pub i_a: f64,
    /// Field current, A.
    pub i_f: f64,
    /// Armature voltage, V.
    pub v_a: f64,
    /// Field voltage, V.
    pub v_f: f64,
    /// Electrical power drawn (negative generating), W.
    pub elec_w: f64,
    /// Copper losses of both circuits and friction, W.
    pub loss_w: f64,
}

/// Field-current candidates searched at steady state.
const FIELD_STEPS: usize = 400;

impl DcMachineParams {
    /// The least-loss steady state delivering shaft torque `t` (N m, negative
    /// generating) at speed `w` (rad/s, >= 0), or None when the limits do not
    /// allow it. The field current is searched over (0, max]; the armature
    /// current follows from the torque, the voltages from the circuits.
    pub fn steady_state(&self, t: f64, w: f64, l: &DcLimits) -> Option<DcOperatingPoint> {
        let t_em = t + self.friction(w);
        let mut best: Option<DcOperatingPoint> = None;
        for k in 1..=FIELD_STEPS {
            let i_f = l.max_field_a * k as f64 / FIELD_STEPS as f64;
            let v_f = self.field_resistance_ohm * i_f;
            let psi = self.flux(i_f);
            if v_f > l.supply_v || psi <= 0.0 {
                continue;
            }
            let i_a = t_em / psi;
            let v_a = self.armature_resistance_ohm.at(i_a) * i_a + psi * w;
            if i_a.abs() > l.max_armature_a || v_a.abs() > l.supply_v {
                continue;
            }
            let elec_w = v_a * i_a + v_f * i_f;
            let point = DcOperatingPoint {
                i_a,
                i_f,
                v_a,
                v_f,
                elec_w,
                loss_w: elec_w - t * w,
            };
            if best.is_none_or(|b| point.loss_w < b.loss_w) {
                best = Some(point);
            }
        }
        best
    }
}

/// A machine at steady state over its envelope, as the quasi-static
/// engine's map motor reads it (maps from physics).
#[derive(Debug, Clone, PartialEq)]
pub struct MachineMap {
    /// Largest torque the limits allow at each of `speed_rad_s`, N m.
    pub envelope_torque_nm: Vec<f64>,
    /// The speed axis, rad/s.
    pub speed_rad_s: Vec<f64>,
    /// The torque axis, N m.
    pub torque_nm: Vec<f64>,
    /// Motoring efficiency per (torque, speed); None outside the envelope.
    pub efficiency: Vec<Vec<Option<f64>>>,
}

impl MachineMap {
    /// The efficiency grid with every cell filled, for a map motor (which
    /// needs a value everywhere; the envelope keeps it from being used
    /// outside): a cell above the envelope holds the nearest value below it
    /// in its column, a column past the top speed holds the column before.
    /// None when not even the lowest torque is possible at the lowest speed.
    // Indexed loops: each cell reads the one before it in its row.
    #[allow(clippy::needless_range_loop)]
    pub fn filled(&self) -> Option<Vec<Vec<f64>>> {
        let (nt, nw) = (self.torque_nm.len(), self.speed_rad_s.len());
        let mut out = vec![vec![0.0; nw]; nt];
        for wi in 0..nw {
            let mut last = None;
            for ti in 0..nt {
                last = self.efficiency[ti][wi].or(last);
                out[ti][wi] = match (last, wi) {
                    (Some(e), _) => e,
                    (None, 0) => return None,
                    (None, _) => out[ti][wi - 1],
                };
            }
        }
        Some(out)
    }
}

impl DcMachineParams {
    /// Largest steady torque at speed `w` within the limits (bisection: the
    /// feasible torques at a speed run from zero up to it), N m.
    pub fn max_torque(&self, w: f64, l: &DcLimits) -> f64 {
        self.max_torque_signed(w, l, 1.0)
    }

    /// Largest steady braking (generating) torque at speed `w`, as a positive number, N m.
    pub fn max_generating_torque(&self, w: f64, l: &DcLimits) -> f64 {
        self.max_torque_signed(w, l, -1.0)
    }

    fn max_torque_signed(&self, w: f64, l: &DcLimits, sign: f64) -> f64 {
        let psi_max = (1..=FIELD_STEPS)
            .map(|k| self.flux(l.max_field_a * k as f64 / FIELD_STEPS as f64))
            .fold(0.0, f64::max);
        let (mut lo, mut hi) = (0.0, psi_max * l.max_armature_a);
        if self.steady_state(sign * 1e-9, w, l).is_none() {
            return 0.0;
        }
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if self.steady_state(sign * mid, w, l).is_some() {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }

    /// Efficiency over `speeds` speeds up to `max_speed_rad_s` (see [`steady_map`]).
    pub fn efficiency_map(
        &self,
        l: &DcLimits,
        max_speed_rad_s: f64,
        speeds: usize,
        torques: usize,
    ) -> MachineMap {
        steady_map(
            |w| self.max_torque(w, l),
            |t, w| self.steady_state(t, w, l).map(|p| p.elec_w),
            max_speed_rad_s,
            speeds,
            torques,
        )
    }
}

/// A machine's steady-state map from its envelope `max_torque(w)` and the
/// electrical power `power(t, w)` it draws for shaft torque t at speed w
/// (None beyond its limits): `speeds` speeds up to `max_speed_rad_s` (from
/// 1/n of it) and `torques` torques up to the largest the limits allow
/// (from 1/n^2 of it, spaced quadratically).
pub fn steady_map(
    max_torque: impl Fn(f64) -> f64,
    power: impl Fn(f64, f64) -> Option<f64>,
    max_speed_rad_s: f64,
    speeds: usize,
    torques: usize,
) -> MachineMap {
    let speed_rad_s = map_speeds(max_speed_rad_s, speeds);
    let envelope_torque_nm: Vec<f64> = speed_rad_s.iter().map(|&w| max_torque(w)).collect();
    let peak = envelope_torque_nm.iter().fold(0.0f64, |a, &b| a.max(b));
    let torque_nm = map_torques(peak, torques);
    let efficiency = torque_nm
        .iter()
        .map(|&t| {
            speed_rad_s
                .iter()
                .map(|&w| power(t, w).map(|p| t * w / p))
                .collect()
        })
        .collect();
    MachineMap {
        envelope_torque_nm,
        speed_rad_s,
        torque_nm,
        efficiency,
    }
}

/// The speed axis of [`steady_map`]: `speeds` speeds evenly up to
/// `max_speed_rad_s`, standstill left out.
pub fn map_speeds(max_speed_rad_s: f64, speeds: usize) -> Vec<f64> {
    (1..=speeds)
        .map(|k| max_speed_rad_s * k as f64 / speeds as f64)
        .collect()
}

/// The torque axis of [`steady_map`] up to `peak`: denser at low torque,
/// where a vehicle spends most of its time.
pub fn map_torques(peak: f64, torques: usize) -> Vec<f64> {
    (1..=torques)
        .map(|k| peak * (k as f64 / torques as f64).powi(2))
        .collect()
}

/// A machine's steady-state losses over a signed torque axis (generating
/// below zero) and speeds from standstill, every cell filled: the form the
/// quasi-static engine's loss map reads.
#[derive(Debug, Clone, PartialEq)]
pub struct LossGrid {
    /// The speed axis, rad/s, from standstill.
    pub speed_rad_s: Vec<f64>,
    /// The signed torque axis, N m (generating below zero).
    pub torque_nm: Vec<f64>,
    /// `loss_w[torque][speed]`, W.
    pub loss_w: Vec<Vec<f64>>,
}

/// The loss grid of a machine from its envelopes (largest motoring and
/// generating shaft torque at w, both >= 0) and its electrical power
/// `power(t, w)` at shaft torque t (negative generating), None beyond its
/// limits: `speeds` + 1 speeds from 0 to `max_speed_rad_s`, `torques`
/// torques each way (spaced quadratically, denser near zero) and zero.
/// Beyond the envelope a cell holds the loss of the nearest feasible
/// torque toward zero in its column (the envelope keeps the engine from
/// using it); a column where not even zero torque is feasible holds the
/// column before.
pub fn steady_loss_grid(
    motoring: impl Fn(f64) -> f64,
    generating: impl Fn(f64) -> f64,
    power: impl Fn(f64, f64) -> Option<f64>,
    max_speed_rad_s: f64,
    speeds: usize,
    torques: usize,
) -> LossGrid {
    let axis = loss_grid_speeds(max_speed_rad_s, speeds);
    let peak = |f: &dyn Fn(f64) -> f64| axis.iter().map(|&w| f(w)).fold(0.0f64, f64::max);
    let peaks = (peak(&motoring), peak(&generating));
    loss_grid_with_peaks(peaks, power, max_speed_rad_s, speeds, torques)
}

/// The speed axis of [`steady_loss_grid`]: `speeds` + 1 speeds evenly from
/// standstill to `max_speed_rad_s`.
pub fn loss_grid_speeds(max_speed_rad_s: f64, speeds: usize) -> Vec<f64> {
    (0..=speeds)
        .map(|k| max_speed_rad_s * k as f64 / speeds as f64)
        .collect()
}

/// [`steady_loss_grid`] from the envelopes' peaks over its speed axis
/// (motoring, generating), for a caller that has them already.
pub fn loss_grid_with_peaks(
    (t_mot, t_gen): (f64, f64),
    power: impl Fn(f64, f64) -> Option<f64>,
    max_speed_rad_s: f64,
    speeds: usize,
    torques: usize,
) -> LossGrid {
    let speed_rad_s = loss_grid_speeds(max_speed_rad_s, speeds);
    let share = |k: usize| (k as f64 / torques as f64).powi(2);
    let torque_nm: Vec<f64> = (1..=torques)
        .rev()
        .map(|k| -t_gen * share(k))
        .chain(std::iter::once(0.0))
        .chain((1..=torques).map(|k| t_mot * share(k)))
        .collect();
    let zero = torques;
    let mut loss_w = vec![vec![0.0; speed_rad_s.len()]; torque_nm.len()];
    for (wi, &w) in speed_rad_s.iter().enumerate() {
        let loss = |t: f64| power(t, w).map(|p| (p - t * w).max(0.0));
        let at_zero = loss(0.0).unwrap_or(if wi > 0 { loss_w[zero][wi - 1] } else { 0.0 });
        loss_w[zero][wi] = at_zero;
        for side in [1isize, -1] {
            let mut last = at_zero;
            let mut ti = zero as isize + side;
            while ti >= 0 && (ti as usize) < torque_nm.len() {
                let i = ti as usize;
                last = loss(torque_nm[i]).unwrap_or(last);
                loss_w[i][wi] = last;
                ti += side;
            }
        }
    }
    LossGrid {
        speed_rad_s,
        torque_nm,
        loss_w,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn armature_resistance_scales_in_place_from_its_base() {
        let base = ArmatureResistance::Table {
            current_a: vec![0.0, 100.0],
            resistance_ohm: vec![0.02, 0.01],
        };
        let mut hot = base.clone();
        hot.set_scaled(&base, 1.25);
        hot.set_scaled(&base, 1.5);
        assert_eq!(hot.at(0.0), 0.03);
        assert!((hot.at(50.0) - 1.5 * base.at(50.0)).abs() < 1e-15);
        let mut other = ArmatureResistance::Constant(1.0);
        other.set_scaled(&base, 2.0);
        assert_eq!(other.at(100.0), 0.02);
    }

    /// The Bradley car's machine without dry friction (the closed forms
    /// below are linear).
    fn es10e() -> DcMachineParams {
        DcMachineParams {
            coulomb_nm: 0.0,
            ..crate::reference::es10e33()
        }
    }

    #[test]
    fn a_loss_grid_keeps_the_drag_at_zero_torque_and_fills_past_the_envelope() {
        // A machine losing 0.1 T^2 + 0.5 w (drag included) within |T| <= 10 - 0.01 w.
        let limit = |w: f64| 10.0 - 0.01 * w;
        let g = steady_loss_grid(
            limit,
            limit,
            |t, w| (t.abs() <= limit(w)).then_some(t * w + 0.1 * t * t + 0.5 * w),
            400.0,
            4,
            3,
        );
        assert_eq!(g.speed_rad_s, vec![0.0, 100.0, 200.0, 300.0, 400.0]);
        assert_eq!(g.torque_nm.len(), 7);
        let zero = g.torque_nm.iter().position(|t| *t == 0.0).unwrap();
        for (wi, w) in g.speed_rad_s.iter().enumerate() {
            // At zero torque: the drag, which an efficiency map cannot hold.
            assert!((g.loss_w[zero][wi] - 0.5 * w).abs() < 1e-9);
            for (ti, &t) in g.torque_nm.iter().enumerate() {
                let want = if t.abs() <= limit(*w) {
                    0.1 * t * t + 0.5 * w
                } else {
                    // Past the envelope: the nearest feasible torque toward zero.
                    let inner = if ti > zero { ti - 1 } else { ti + 1 };
                    g.loss_w[inner][wi]
                };
                assert!((g.loss_w[ti][wi] - want).abs() < 1e-9, "{t} N m at {w}");
            }
        }
    }

    #[test]
    fn seed_000s_machine_constant_saturates() {
        let m = es10e();
        // K_m falls with the field current while the flux K_m i_f still rises.
        assert!((m.machine_constant.at(0.0) - 0.0455).abs() < 1e-12);
        assert!(m.machine_constant.at(10.0) < m.machine_constant.at(5.0));
        assert!(m.flux(11.0) > m.flux(10.0) && m.flux(10.0) > m.flux(5.0));
        // Past the fit's flattest flux (11.4 A) the flux is held: the
        // quadratic's upturn would make 30 A give five times the flux of 11 A.
        let flat = 0.00396 / (3.0 * 1.16e-4);
        assert!((m.flux(30.0) - m.flux(flat)).abs() < 1e-12);
        assert!((m.flux(flat) - m.flux(flat - 1e-6)).abs() < 1e-6);
        m.validate().unwrap();
    }

    #[test]
    fn locked_rotor_currents_rise_with_their_l_over_r() {
        // Rotor held (huge inertia), armature and field stepped: i = V/R (1 - e^(-t R / L)).
        let mut m = es10e();
        m.inertia_kg_m2 = 1e6;
        let (ra, la, rf, lf) = (0.012, 60e-6, 1.2, 0.15);
        let u = DcInputs {
            v_a: 1.2,
            v_f: 12.0,
            load_nm: 0.0,
        };
        let mut s = DcState::default();
        let dt = 1e-6;
        for k in 1..=20_000 {
            s = m.step(&s, &u, dt);
            let t = k as f64 * dt;
            let want_a = u.v_a / ra * (1.0 - (-t * ra / la).exp());
            assert!(
                (s.i_a - want_a).abs() < 1e-6 * (u.v_a / ra),
                "t {t}: {} against {want_a}",
                s.i_a
            );
        }
        let mut s = DcState::default();
        let dt = 1e-3;
        for k in 1..=1000 {
            s = m.step(&s, &u, dt);
            let t = k as f64 * dt;
            let want_f = u.v_f / rf * (1.0 - (-t * rf / lf).exp());
            assert!((s.i_f - want_f).abs() < 1e-9 * (u.v_f / rf), "t {t}");
        }
    }

    #[test]
    fn speed_step_response_is_first_order_with_its_time_constant() {
        // Field held (flux k fixed), armature inductance negligible: J w' =
        // k (V - k w) / R - B w, so w = w_ss (1 - e^(-t / tau)) with
        // tau = J R / (k^2 + B R) and w_ss = k V / (k^2 + B R).
        let mut m = es10e();
        m.armature_inductance_h = 1e-7; // L/R of 8 us beside tau of 0.16 s
        let mut s = DcState {
            i_f: 10.0,
            ..Default::default()
        };
        let k = m.flux(10.0);
        let (r, b, j) = (0.012, 0.002, 0.04);
        let v = 12.0;
        let u = DcInputs {
            v_a: v,
            v_f: 10.0 * 1.2,
            load_nm: 0.0,
        };
        let tau = j * r / (k * k + b * r);
        let w_ss = k * v / (k * k + b * r);
        let dt = 2e-6;
        let n = (3.0 * tau / dt) as usize;
        for step in 1..=n {
            s = m.step(&s, &u, dt);
            if step % 5000 == 0 {
                let t = step as f64 * dt;
                let want = w_ss * (1.0 - (-t / tau).exp());
                // The armature's lag (L/R = 8 us) delays the response by
                // about L/R: an error of at most (L/R) / tau = 5e-4 of w_ss.
                assert!(
                    (s.w - want).abs() < 1e-3 * w_ss,
                    "t {t}: {} against {want}",
                    s.w
                );
            }
        }
    }

    #[test]
    fn a_steady_state_is_where_the_dynamic_model_settles() {
        // Drive the machine with the voltages the steady-state search chose
        // against the load torque: it must settle at that speed and current.
        let m = es10e();
        let l = DcLimits {
            supply_v: 36.0,
            max_armature_a: 600.0,
            max_field_a: 30.0,
        };
        let (t, w) = (20.0, 150.0);
        let p = m.steady_state(t, w, &l).unwrap();
        assert!(p.v_a <= 36.0 && p.i_a <= 600.0 && p.loss_w > 0.0);
        let u = DcInputs {
            v_a: p.v_a,
            v_f: p.v_f,
            load_nm: t,
        };
        let mut s = DcState {
            i_a: p.i_a,
            i_f: p.i_f,
            w: w * 0.9,
        };
        for _ in 0..200_000 {
            s = m.step(&s, &u, 5e-5);
        }
        assert!(
            (s.w - w).abs() < 1e-6 * w && (s.i_a - p.i_a).abs() < 1e-6 * p.i_a,
            "{s:?} against {p:?}"
        );
        // Beyond the supply: 36 V cannot turn this machine at 3000 rad/s.
        assert!(m.steady_state(5.0, 3000.0, &l).is_none());
    }

    #[test]
    fn the_envelope_falls_with_speed_and_the_map_fills_it() {
        let m = es10e();
        let l = DcLimits {
            supply_v: 36.0,
            max_armature_a: 600.0,
            max_field_a: 30.0,
        };
        let map = m.efficiency_map(&l, 400.0, 8, 6);
        // Current-limited at low speed, voltage-limited (field weakened) above.
        assert!(
            map.envelope_torque_nm
                .windows(2)
                .all(|w| w[1] <= w[0] + 1e-9),
            "{:?}",
            map.envelope_torque_nm
        );
        assert!(map.envelope_torque_nm[0] > 50.0);
        let filled = map.filled().unwrap();
        assert!(filled.iter().flatten().all(|e| *e > 0.0 && *e < 1.0));
        // Every cell under the envelope has an efficiency in (0, 1), none above it.
        for (ti, t) in map.torque_nm.iter().enumerate() {
            for (wi, tmax) in map.envelope_torque_nm.iter().enumerate() {
                let e = map.efficiency[ti][wi];
                if *t <= tmax * 0.999 {
                    assert!(
                        e.is_some_and(|x| x > 0.0 && x < 1.0),
                        "{t} N m at {}: {e:?}",
                        map.speed_rad_s[wi]
                    );
                } else if *t > tmax * 1.001 {
                    assert!(e.is_none());
                }
            }
        }
    }

    #[test]
    fn energy_balances_over_a_run() {
        // Electrical energy in = copper losses + friction + work on the load
        // + change of stored energy (inductances and rotor).
        let m = es10e();
        let mut s = DcState::default();
        let dt = 1e-5;
        let (mut e_in, mut e_loss, mut e_load) = (0.0, 0.0, 0.0);
        for k in 0..200_000 {
            let t = k as f64 * dt;
            let u = DcInputs {
                v_a: if t < 1.0 { 24.0 } else { 6.0 },
                v_f: 12.0,
                load_nm: 5.0 + 5.0 * (t * 3.0).sin(),
            };
            // Trapezoid of the powers over the step.
            let power = |s: &DcState| {
                let p_in = u.v_a * s.i_a + u.v_f * s.i_f;
                let loss = m.armature_resistance_ohm.at(s.i_a) * s.i_a * s.i_a
                    + m.field_resistance_ohm * s.i_f * s.i_f
                    + m.friction(s.w) * s.w;
                (p_in, loss, u.load_nm * s.w)
            };
            let a = power(&s);
            let next = m.step(&s, &u, dt);
            let b = power(&next);
            e_in += 0.5 * (a.0 + b.0) * dt;
            e_loss += 0.5 * (a.1 + b.1) * dt;
            e_load += 0.5 * (a.2 + b.2) * dt;
            s = next;
        }
        let stored = m.stored_energy(&s);
        let residual = e_in - e_loss - e_load - stored;
        assert!(
            residual.abs() < 1e-6 * e_in,
            "in {e_in} J, residual {residual} J"
        );
    }
}
