//! Tyre grip and slip with the Magic Formula of Pacejka (seed 003, section
//! 3.3), on a two-axle body whose axle loads shift with acceleration, grade
//! and drag (seed 002, eqs. 29-31): `[vehicle.tyres]`.
//!
//! The driven axle's longitudinal force is F_x = F_z D sin(C atan(B k -
//! E (B k - atan(B k)))), k the slip ratio (wheel tread speed over road speed,
//! minus one). Slip settles within milliseconds, against the seconds of a
//! vehicle step, so the model is quasi-steady: each step the slip is the one
//! at which the tyres carry the step's force. That slip turns the wheels (and
//! the motor) faster than the road moves while driving and slower while
//! regenerating, and the difference F_x (w r - v) is the power lost in the
//! contact patch. No force beyond the peak F_z D is carried: the torque is
//! held there (traction control), and the vehicle falls behind the trace.

use serde::{Deserialize, Serialize};

use crate::components::suspension::{Pitch, SuspensionParams};
use crate::util::check::{self, Checked, ParamError};
use crate::util::units::G;

/// A road surface's Magic Formula coefficients: the typical values published
/// with Simscape Driveline's Tire-Road Interaction (Magic Formula) block,
/// after Pacejka, Tire and Vehicle Dynamics (2005).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Surface {
    /// Dry asphalt or concrete.
    #[default]
    DryTarmac,
    /// Wet asphalt or concrete.
    WetTarmac,
    /// Packed snow.
    Snow,
    /// Ice.
    Ice,
}

impl Surface {
    /// (B, C, D, E).
    pub fn coefficients(self) -> [f64; 4] {
        match self {
            Surface::DryTarmac => [10.0, 1.9, 1.0, 0.97],
            Surface::WetTarmac => [12.0, 2.3, 0.82, 1.0],
            Surface::Snow => [5.0, 2.0, 0.3, 1.0],
            Surface::Ice => [4.0, 2.0, 0.1, 1.0],
        }
    }
}

/// Which axle the motor drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Axle {
    /// The front axle.
    Front,
    /// The rear axle.
    Rear,
}

/// `[vehicle.tyres]`: the body's geometry and the tyres' Magic Formula.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TyreParams {
    /// Road surface whose typical coefficients apply (default dry tarmac);
    /// `b`, `c`, `d`, `e` given here replace its values one by one.
    #[serde(default)]
    pub surface: Surface,
    /// Stiffness factor B.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b: Option<f64>,
    /// Shape factor C (above 1: the force peaks, then falls).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c: Option<f64>,
    /// Peak factor D: the peak force over the normal load (peak friction).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub d: Option<f64>,
    /// Curvature factor E.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub e: Option<f64>,
    /// The axle the motor drives.
    pub driven_axle: Axle,
    /// Height of the centre of gravity above the road, m.
    pub cg_height_m: f64,
    /// Distances of the front and the rear axle from the centre of gravity,
    /// along the road, m.
    pub front_axle_to_cg_m: f64,
    /// The rear axle's distance from the centre of gravity, m.
    pub rear_axle_to_cg_m: f64,
    /// The body's pitch on its suspension (absent: a rigid body, whose
    /// axle loads shift at once).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub suspension: Option<SuspensionParams>,
}

impl TyreParams {
    /// Tyres on `surface` (its coefficients as published) under a body of
    /// this geometry.
    pub fn new(
        surface: Surface,
        driven_axle: Axle,
        cg_height_m: f64,
        front_axle_to_cg_m: f64,
        rear_axle_to_cg_m: f64,
    ) -> Self {
        TyreParams {
            surface,
            b: None,
            c: None,
            d: None,
            e: None,
            driven_axle,
            cg_height_m,
            front_axle_to_cg_m,
            rear_axle_to_cg_m,
            suspension: None,
        }
    }

    /// Every value in its allowed range.
    pub fn validate(&self) -> Checked {
        let [b, c, d, e] = self.coefficients();
        check::in_range("b", b, 0.1, 100.0)?;
        // C <= 1 has no peak (the force only approaches D sin(C pi / 2)).
        if !(c > 1.0 && c <= 3.0) {
            return Err(ParamError::new(
                "c",
                format!("shape factor C must be above 1 and at most 3 (got {c})"),
            ));
        }
        check::in_range("d", d, 0.01, 2.0)?;
        // E <= 1 keeps the force rising all the way to its peak.
        check::in_range("e", e, -10.0, 1.0)?;
        check::in_range("cg_height_m", self.cg_height_m, 0.0, 5.0)?;
        check::in_range("front_axle_to_cg_m", self.front_axle_to_cg_m, 0.0, 20.0)?;
        check::in_range("rear_axle_to_cg_m", self.rear_axle_to_cg_m, 0.0, 20.0)?;
        if self.front_axle_to_cg_m + self.rear_axle_to_cg_m < 0.1 {
            return Err(ParamError::new(
                "rear_axle_to_cg_m",
                "the wheelbase (front_axle_to_cg_m + rear_axle_to_cg_m) must be at least 0.1 m",
            ));
        }
        if let Some(s) = &self.suspension {
            s.validate().map_err(|e| e.within("suspension"))?;
        }
        Ok(())
    }

    /// The body's pitch mode on its suspension, for a vehicle of `mass_kg`.
    pub fn pitch(&self, mass_kg: f64) -> Option<Pitch> {
        self.suspension.as_ref().map(|s| {
            s.pitch(
                mass_kg,
                self.cg_height_m,
                self.front_axle_to_cg_m,
                self.rear_axle_to_cg_m,
            )
        })
    }

    /// (B, C, D, E): the surface's, with any given here.
    pub fn coefficients(&self) -> [f64; 4] {
        let [b, c, d, e] = self.surface.coefficients();
        [
            self.b.unwrap_or(b),
            self.c.unwrap_or(c),
            self.d.unwrap_or(d),
            self.e.unwrap_or(e),
        ]
    }

    /// The model a run uses, with its constants derived.
    pub fn model(&self) -> Tyres {
        let [b, c, d, e] = self.coefficients();
        let formula = MagicFormula { b, c, d, e };
        let wheelbase = self.front_axle_to_cg_m + self.rear_axle_to_cg_m;
        // Weight share of the driven axle on the level at rest, and which way
        // the transfer goes: onto the rear when accelerating.
        let (static_share, transfer_sign) = match self.driven_axle {
            Axle::Rear => (self.front_axle_to_cg_m / wheelbase, 1.0),
            Axle::Front => (self.rear_axle_to_cg_m / wheelbase, -1.0),
        };
        Tyres {
            formula,
            peak_slip: formula.slip_for(d),
            static_share,
            transfer_sign,
            transfer_per_n: transfer_sign * self.cg_height_m / wheelbase,
        }
    }
}

/// Longitudinal Magic Formula: F_x / F_z over the slip ratio.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagicFormula {
    /// Stiffness factor B.
    pub b: f64,
    /// Shape factor C.
    pub c: f64,
    /// Peak factor D (peak force over normal load).
    pub d: f64,
    /// Curvature factor E.
    pub e: f64,
}

impl MagicFormula {
    /// F_x / F_z at slip ratio `k` (odd in `k`).
    pub fn force_ratio(&self, k: f64) -> f64 {
        let x = self.b * k;
        self.d * (self.c * (x - self.e * (x - x.atan())).atan()).sin()
    }

    /// The slip ratio >= 0 at which the force ratio is `mu`, on the rising
    /// branch (0 <= mu <= D): exact inversion. sin(C atan(phi)) = mu / D gives
    /// phi; then (1 - E) x + E atan(x) = phi, monotone in x = B k for E <= 1,
    /// by Newton's method, which converges monotonically after at most one
    /// step from any start (the function is concave for E > 0, convex for
    /// E < 0). The start, phi + E phi^3 / 3 from atan(x) = x - x^3 / 3 + ...,
    /// is within O(phi^5) for the small slips of ordinary driving.
    pub fn slip_for(&self, mu: f64) -> f64 {
        let s = (mu / self.d).clamp(0.0, 1.0);
        let phi = (s.asin() / self.c).tan();
        let e = self.e;
        let mut x = phi + e * phi * phi * phi / 3.0;
        for _ in 0..60 {
            let f = (1.0 - e) * x + e * x.atan() - phi;
            let slope = (1.0 - e) + e / (1.0 + x * x);
            let step = f / slope;
            x -= step;
            if step.abs() <= 1e-14 * (1.0 + x.abs()) {
                break;
            }
        }
        x / self.b
    }
}

/// The tyres and axle loads of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tyres {
    /// The Magic Formula of the driven tyres.
    pub formula: MagicFormula,
    /// Slip ratio at the peak force.
    pub peak_slip: f64,
    /// Driven axle's share of the weight on the level at rest.
    static_share: f64,
    /// 1 for a driven rear axle (which a transfer to the rear loads), -1 for
    /// a driven front one.
    transfer_sign: f64,
    /// h / wheelbase, signed: the driven axle's load gained per newton of
    /// force at the centre of gravity (inertia, grade and drag).
    transfer_per_n: f64,
}

impl Tyres {
    /// Normal load on the driven axle, N (seed 002 eqs. 29-30 for the whole
    /// axle): the static share of the weight's normal component, plus the
    /// transfer h (m a + m g sin(beta) + F_drag) / L toward the rear; never
    /// negative (a lifted axle carries nothing).
    pub fn driven_load_n(
        &self,
        mass_kg: f64,
        accel_mps2: f64,
        cos: f64,
        sin: f64,
        drag_n: f64,
    ) -> f64 {
        let weight = mass_kg * G;
        let shift = Self::force_at_cg_n(mass_kg, accel_mps2, sin, drag_n);
        (self.static_share * weight * cos + self.transfer_per_n * shift).max(0.0)
    }

    /// The force the body's acceleration, the grade and the drag ask at the
    /// centre of gravity: m a + m g sin(beta) + F_drag, N (the tyres' net
    /// force F_x of seed 002 eq. 26, whose moment h F_x moves the load).
    #[inline]
    pub fn force_at_cg_n(mass_kg: f64, accel_mps2: f64, sin: f64, drag_n: f64) -> f64 {
        mass_kg * accel_mps2 + mass_kg * G * sin + drag_n
    }

    /// Normal load on the driven axle when the suspension has moved
    /// `to_rear_n` onto the rear axle (a pitching body's, [`Pitch`]), N;
    /// never negative.
    pub fn driven_load_given(&self, mass_kg: f64, cos: f64, to_rear_n: f64) -> f64 {
        (self.static_share * mass_kg * G * cos + self.transfer_sign * to_rear_n).max(0.0)
    }

    /// The slip ratio at which the driven axle carries `force_n` under the
    /// normal load `load_n` (negative while braking), or None beyond the
    /// tyres' peak.
    pub fn slip(&self, force_n: f64, load_n: f64) -> Option<f64> {
        let peak = self.formula.d * load_n;
        if force_n.abs() > peak {
            return None;
        }
        if force_n == 0.0 {
            return Some(0.0);
        }
        let k = self.formula.slip_for(force_n.abs() / load_n);
        Some(k.copysign(force_n))
    }

    /// [`Tyres::slip`], held at the peak slip beyond the grip (the slip a
    /// traction control holds the wheels at).
    pub fn slip_held(&self, force_n: f64, load_n: f64) -> f64 {
        self.slip(force_n, load_n)
            .unwrap_or(self.peak_slip.copysign(force_n))
    }

    /// The most force the driven axle carries under `load_n`, N.
    pub fn grip_n(&self, load_n: f64) -> f64 {
        self.formula.d * load_n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn van(surface: Surface) -> TyreParams {
        // Seed 003's e-Crafter, Table 1: CG 0.254 m high, axles 1 m and
        // 1.346 m from it, rear drive.
        TyreParams::new(surface, Axle::Rear, 0.254, 1.0, 1.346)
    }

    #[test]
    fn the_inverse_recovers_every_slip_on_the_rising_branch() {
        for surface in [
            Surface::DryTarmac,
            Surface::WetTarmac,
            Surface::Snow,
            Surface::Ice,
        ] {
            let t = van(surface).model();
            let f = t.formula;
            // The peak is where the sine reaches one: D, and no slip gives more.
            assert!((f.force_ratio(t.peak_slip) - f.d).abs() < 1e-12 * f.d);
            for i in 1..200 {
                let k = t.peak_slip * i as f64 / 200.0;
                assert!(f.force_ratio(k) < f.d);
                let back = f.slip_for(f.force_ratio(k));
                assert!((back - k).abs() < 1e-9 * t.peak_slip, "{surface:?} {k}");
            }
            // Odd: braking mirrors driving.
            assert_eq!(f.force_ratio(-0.05), -f.force_ratio(0.05));
        }
    }

    #[test]
    fn small_slip_follows_the_slip_stiffness_bcd() {
        let f = van(Surface::DryTarmac).model().formula;
        // dFx/dk at 0 is B C D (times F_z): 19 for dry tarmac.
        let k = 1e-6;
        assert!((f.force_ratio(k) / k - 19.0).abs() < 1e-6);
        let t = van(Surface::DryTarmac).model();
        assert!((t.slip(0.019 * 5000.0, 5000.0).unwrap() - 0.001).abs() < 1e-5);
        assert_eq!(t.slip(1.01 * 5000.0, 5000.0), None);
        assert!(t.slip(-1000.0, 5000.0).unwrap() < 0.0);
    }

    #[test]
    fn axle_loads_are_the_static_split_plus_the_transfer_of_seed_002() {
        let p = van(Surface::DryTarmac);
        let t = p.model();
        let m = 3500.0;
        let w = m * G;
        // At rest on the level the rear carries a / L of the weight.
        let rear = t.driven_load_n(m, 0.0, 1.0, 0.0, 0.0);
        assert!((rear - w * 1.0 / 2.346).abs() < 1e-9);
        // Accelerating at 2 m/s^2: h m a / L more on the rear (eq. 30), and the
        // front's own formula (eq. 29) carries the rest (eq. 31).
        let a = 2.0;
        let rear = t.driven_load_n(m, a, 1.0, 0.0, 0.0);
        let front = {
            let mut q = p.clone();
            q.driven_axle = Axle::Front;
            q.model().driven_load_n(m, a, 1.0, 0.0, 0.0)
        };
        assert!((rear - (1.0 * w + 0.254 * m * a) / 2.346).abs() < 1e-9);
        assert!((front + rear - w).abs() < 1e-9);
        // A lifted axle carries nothing.
        assert_eq!(t.driven_load_n(m, -100.0, 1.0, 0.0, 0.0), 0.0);
    }

    #[test]
    fn bad_coefficients_are_named() {
        let mut p = van(Surface::DryTarmac);
        p.c = Some(0.9);
        assert_eq!(p.validate().unwrap_err().field, "c");
        let mut p = van(Surface::DryTarmac);
        p.e = Some(1.5);
        assert_eq!(p.validate().unwrap_err().field, "e");
    }
}
