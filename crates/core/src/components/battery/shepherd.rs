//! Shepherd / Tremblay: the generic battery model built from data-sheet
//! points (seed 001 slide 40, seed 003 eqs. 29-31), with its polarisation
//! acting on a filtered current.

use std::cell::Cell;

use serde::{Deserialize, Serialize};

use super::pack::{BatteryOperating, BranchStep, CellLines, CellStep, Line, StepScale};
use super::BatteryState;
use crate::util::check::{self, Checked, ParamError};

/// The Shepherd / Tremblay generic model (as in the Simulink generic battery):
///
/// discharge: V = E0 - R i - K Q/(Q - it) i* - K Q/(Q - it) it + A exp(-B it)
/// charge:    V = E0 - R i - K Q/(it + 0.1 Q) i* - K Q/(Q - it) it + A exp(-B it)
///
/// with `it` the extracted charge (Ah) and `i*` the current through a
/// first-order filter. E0, K, A and B follow from three points of the
/// manufacturer's discharge curve at the nominal current, given here or taken
/// from a chemistry preset scaled to the cell's capacity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShepherdCell {
    /// Typical data-sheet points for a chemistry; keys given here override them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<ShepherdPreset>,
    /// Voltage when fully charged (at the nominal current), V.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub full_voltage_v: Option<f64>,
    /// End of the exponential zone: voltage (V) and charge extracted (Ah).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exponential_voltage_v: Option<f64>,
    /// Charge extracted at the end of the exponential zone, A h.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exponential_capacity_ah: Option<f64>,
    /// End of the nominal zone: voltage (V) and charge extracted (Ah).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nominal_voltage_v: Option<f64>,
    /// Charge extracted at the end of the nominal zone, A h.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nominal_capacity_ah: Option<f64>,
    /// Current of the data-sheet discharge curve, A.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nominal_current_a: Option<f64>,
    /// Internal resistance, ohm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r_ohm: Option<f64>,
    /// Time constant of the current filter, s. Default 30.
    #[serde(default = "default_filter_time")]
    pub filter_time_s: f64,
}

fn default_filter_time() -> f64 {
    30.0
}

/// A typical discharge-curve shape by chemistry, scaled to the cell (the
/// shapes are listed in the user guide).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShepherdPreset {
    /// Lead-acid.
    LeadAcid,
    /// Lithium-ion, nickel-manganese-cobalt cathode.
    LiIonNmc,
    /// Lithium iron phosphate.
    Lfp,
    /// Nickel-metal hydride.
    Nimh,
}

/// Data-sheet points in full.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShepherdDatasheet {
    /// Voltage when fully charged, V.
    pub full_voltage_v: f64,
    /// Voltage at the end of the exponential zone, V.
    pub exponential_voltage_v: f64,
    /// Charge extracted at the end of the exponential zone, A h.
    pub exponential_capacity_ah: f64,
    /// Voltage at the end of the nominal zone, V.
    pub nominal_voltage_v: f64,
    /// Charge extracted at the end of the nominal zone, A h.
    pub nominal_capacity_ah: f64,
    /// Current of the discharge curve, A.
    pub nominal_current_a: f64,
    /// Internal resistance, ohm.
    pub r_ohm: f64,
    /// Rated capacity, A h.
    pub capacity_ah: f64,
}

/// The fitted constants (Ah-based, as in the model's equations).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShepherdConstants {
    /// Constant voltage E0, V.
    pub e0: f64,
    /// Polarisation constant K, V/A h (or polarisation resistance, ohm).
    pub k: f64,
    /// Amplitude of the exponential zone A, V.
    pub a: f64,
    /// Inverse time constant of the exponential zone B, 1/(A h).
    pub b: f64,
    /// Maximum capacity Q, A h.
    pub q_ah: f64,
    /// Internal resistance, ohm.
    pub r_ohm: f64,
}

/// A typical discharge-curve shape per cell, relative to the nominal voltage
/// and the rated capacity Q.
#[derive(Debug, Clone, Copy)]
struct Shape {
    nominal_v: f64,
    /// Full and exponential-zone voltage over the nominal voltage.
    full: f64,
    exponential_v: f64,
    /// Exponential- and nominal-zone ends over Q.
    exponential_q: f64,
    nominal_q: f64,
    /// Nominal current in C (A per Ah).
    current_c: f64,
    /// Internal resistance times Q, ohm Ah.
    r_times_q: f64,
}

impl ShepherdPreset {
    /// Chosen from typical manufacturer curves; listed in the user guide.
    fn shape(self) -> Shape {
        let (nominal_v, full, exponential_v, exponential_q, nominal_q, current_c, r_times_q) =
            match self {
                ShepherdPreset::LeadAcid => (2.0, 1.070, 1.035, 0.03, 0.90, 0.05, 0.040),
                ShepherdPreset::LiIonNmc => (3.6, 1.1636, 1.0804, 0.0491, 0.9043, 0.4348, 0.036),
                ShepherdPreset::Lfp => (3.2, 1.109, 1.047, 0.05, 0.90, 0.2, 0.026),
                ShepherdPreset::Nimh => (1.2, 1.16, 1.07, 0.05, 0.85, 0.2, 0.014),
            };
        Shape {
            nominal_v,
            full,
            exponential_v,
            exponential_q,
            nominal_q,
            current_c,
            r_times_q,
        }
    }
}

impl ShepherdCell {
    /// A cell with every data-sheet point taken from a chemistry preset.
    pub fn from_preset(preset: ShepherdPreset) -> Self {
        ShepherdCell {
            preset: Some(preset),
            full_voltage_v: None,
            exponential_voltage_v: None,
            exponential_capacity_ah: None,
            nominal_voltage_v: None,
            nominal_capacity_ah: None,
            nominal_current_a: None,
            r_ohm: None,
            filter_time_s: default_filter_time(),
        }
    }

    /// The complete data sheet for a cell of the given capacity (C).
    pub fn datasheet(&self, capacity_c: f64) -> Result<ShepherdDatasheet, ParamError> {
        let q = capacity_c / 3600.0;
        let shape = self.preset.map(|p| p.shape());
        let pick = |field: &str, given: Option<f64>, from_preset: &dyn Fn(Shape) -> f64| {
            given.or_else(|| shape.map(from_preset)).ok_or_else(|| {
                ParamError::new(field, "missing; give it, or a `preset` (lead_acid, li_ion_nmc, lfp, nimh) to take typical values from")
            })
        };
        let nominal = pick("nominal_voltage_v", self.nominal_voltage_v, &|s| {
            s.nominal_v
        })?;
        Ok(ShepherdDatasheet {
            full_voltage_v: pick("full_voltage_v", self.full_voltage_v, &|s| s.full * nominal)?,
            exponential_voltage_v: pick(
                "exponential_voltage_v",
                self.exponential_voltage_v,
                &|s| s.exponential_v * nominal,
            )?,
            exponential_capacity_ah: pick(
                "exponential_capacity_ah",
                self.exponential_capacity_ah,
                &|s| s.exponential_q * q,
            )?,
            nominal_voltage_v: nominal,
            nominal_capacity_ah: pick("nominal_capacity_ah", self.nominal_capacity_ah, &|s| {
                s.nominal_q * q
            })?,
            nominal_current_a: pick("nominal_current_a", self.nominal_current_a, &|s| {
                s.current_c * q
            })?,
            r_ohm: pick("r_ohm", self.r_ohm, &|s| s.r_times_q / q)?,
            capacity_ah: q,
        })
    }

    /// E0, K, A, B from the data sheet (Tremblay & Dessaint 2009): B = 3 / Q_exp,
    /// and the model through the three points at the nominal current, solved
    /// exactly; an error names the point that makes no curve.
    pub fn constants(&self, capacity_c: f64) -> Result<ShepherdConstants, ParamError> {
        self.datasheet(capacity_c)?.constants().ok_or_else(|| {
            ParamError::new(
                "nominal_voltage_v",
                "the data-sheet points give no Shepherd curve; check that voltage falls from full to exponential to nominal",
            )
        })
    }

    /// Cell voltage at zero current with no polarisation (the model's
    /// open-circuit voltage); NaN for a cell that does not validate.
    pub fn ocv(&self, soc: f64, capacity_c: f64) -> f64 {
        self.constants(capacity_c)
            .map_or(f64::NAN, |c| c.open_circuit(c.extracted_ah(soc, 1.0)))
    }

    /// The sheet's points and filter in their allowed ranges for a cell of
    /// `capacity_c` coulombs.
    pub fn validate(&self, capacity_c: f64) -> Checked {
        check::in_range("filter_time_s", self.filter_time_s, 0.01, 3600.0)?;
        let d = self.datasheet(capacity_c)?;
        check::in_range("full_voltage_v", d.full_voltage_v, 0.1, 100.0)?;
        check::in_range(
            "exponential_voltage_v",
            d.exponential_voltage_v,
            0.1,
            d.full_voltage_v,
        )?;
        check::in_range(
            "nominal_voltage_v",
            d.nominal_voltage_v,
            0.1,
            d.exponential_voltage_v,
        )?;
        check::in_range(
            "exponential_capacity_ah",
            d.exponential_capacity_ah,
            1e-6,
            d.nominal_capacity_ah,
        )?;
        check::in_range(
            "nominal_capacity_ah",
            d.nominal_capacity_ah,
            d.exponential_capacity_ah,
            d.capacity_ah,
        )?;
        check::in_range(
            "nominal_current_a",
            d.nominal_current_a,
            1e-6,
            100.0 * d.capacity_ah,
        )?;
        check::in_range("r_ohm", d.r_ohm, 1e-7, 10.0)?;
        match d.constants() {
            Some(c) if c.k > 0.0 && c.a >= 0.0 => Ok(()),
            _ => Err(ParamError::new(
                "nominal_voltage_v",
                "the data-sheet points give no Shepherd curve with a positive polarisation constant; check that voltage falls from full to exponential to nominal",
            )),
        }
    }
}

impl ShepherdConstants {
    /// Extracted charge at a SOC for a capacity factor, Ah, kept below the
    /// capacity where the model diverges.
    #[inline(always)]
    fn extracted_ah(&self, soc: f64, q_factor: f64) -> f64 {
        let q = self.q_ah * q_factor;
        ((1.0 - soc) * q).clamp(0.0, 0.999 * q)
    }

    /// E0 - K Q/(Q - it) it + A exp(-B it): the voltage at zero current and no polarisation.
    #[inline(always)]
    fn open_circuit_at(&self, q: f64, it: f64) -> f64 {
        self.e0 - self.k * q / (q - it) * it + self.a * (-self.b * it).exp()
    }

    fn open_circuit(&self, it: f64) -> f64 {
        self.open_circuit_at(self.q_ah, it)
    }
}

impl ShepherdDatasheet {
    /// Cell voltage the model gives after extracting `it` Ah at a steady current `i` (A).
    pub fn voltage(c: &ShepherdConstants, r_ohm: f64, it: f64, i: f64) -> f64 {
        let pol = c.k * c.q_ah / (c.q_ah - it);
        c.e0 - r_ohm * i - pol * (it + i) + c.a * (-c.b * it).exp()
    }

    /// The model's constants fitted to the sheet's three points (none when
    /// the points admit no fit).
    pub fn constants(&self) -> Option<ShepherdConstants> {
        let q = self.capacity_ah;
        let b = 3.0 / self.exponential_capacity_ah;
        let i = self.nominal_current_a;
        // Rows: E0 - K q/(q - it) (it + i) + A exp(-b it) = V + R i.
        let row = |it: f64, v: f64| {
            [
                1.0,
                -q / (q - it) * (it + i),
                (-b * it).exp(),
                v + self.r_ohm * i,
            ]
        };
        let m = [
            row(0.0, self.full_voltage_v),
            row(self.exponential_capacity_ah, self.exponential_voltage_v),
            row(self.nominal_capacity_ah, self.nominal_voltage_v),
        ];
        let det = |a: [[f64; 3]; 3]| {
            a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
                - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
                + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
        };
        let coef = |skip: Option<usize>| {
            let mut a = [[0.0; 3]; 3];
            for r in 0..3 {
                for c in 0..3 {
                    a[r][c] = if Some(c) == skip { m[r][3] } else { m[r][c] };
                }
            }
            det(a)
        };
        let d = coef(None);
        if !d.is_finite() || d.abs() < 1e-300 {
            return None;
        }
        let c = ShepherdConstants {
            e0: coef(Some(0)) / d,
            k: coef(Some(1)) / d,
            a: coef(Some(2)) / d,
            b,
            q_ah: q,
            r_ohm: self.r_ohm,
        };
        (c.e0.is_finite() && c.k.is_finite() && c.a.is_finite()).then_some(c)
    }
}

/// A Shepherd cell prepared for a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Shepherd {
    constants: ShepherdConstants,
    filter_time_s: f64,
    /// (dt, decay, share) of the current filter for the last dt (a cache only).
    filter: Cell<(f64, f64, f64)>,
    /// (r, 1/r) of the discharge and charge lines of the last step (a cache only).
    inv_r: [Cell<(f64, f64)>; 2],
}

impl Shepherd {
    /// The cell prepared for a run; an error for data-sheet points that make no curve.
    pub(crate) fn new(c: &ShepherdCell, capacity_c: f64) -> Result<Self, ParamError> {
        Ok(Shepherd {
            constants: c.constants(capacity_c)?,
            filter_time_s: c.filter_time_s,
            filter: Cell::new((f64::NAN, 0.0, 0.0)),
            inv_r: [Cell::new((0.0, 0.0)), Cell::new((0.0, 0.0))],
        })
    }

    /// exp(-dt / tau) and tau / dt (1 - exp(-dt / tau)) of the current filter.
    #[inline(always)]
    fn filter(&self, dt: f64) -> (f64, f64) {
        let mut f = self.filter.get();
        if f.0 != dt {
            let decay = (-dt / self.filter_time_s).exp();
            f = (dt, decay, self.filter_time_s / dt * (1.0 - decay));
            self.filter.set(f);
        }
        (f.1, f.2)
    }
}

impl CellStep for Shepherd {
    #[inline(always)]
    fn lines(&self, s: &BatteryState, dt: f64, at: &StepScale) -> CellLines {
        let sh = &self.constants;
        let q = sh.q_ah * at.q_factor;
        let it = sh.extracted_ah(s.soc, at.q_factor);
        let e_oc = sh.open_circuit_at(q, it);
        let (decay, g) = self.filter(dt);
        // Polarisation resistance, discharge and charge forms (cell level, ohm).
        let k_dis = sh.k * q / (q - it);
        let k_chg = sh.k * q / (it + 0.1 * q);
        let r = sh.r_ohm * at.r_factor;
        // Mean filtered current = i*0 g + (1 - g) I; at pack level the
        // cell current is I / np and the voltage ns times the cell's.
        let i0 = s.i_filtered;
        let pack = at.series_over_parallel;
        let r0 = r * pack;
        CellLines {
            ocv_v: e_oc * at.ns,
            r0_ohm: (r0, r0),
            discharge: Line::cached(
                (e_oc - k_dis * i0 * g) * at.ns,
                r0 + k_dis * pack * (1.0 - g),
                &self.inv_r[0],
            ),
            charge: Line::cached(
                (e_oc - k_chg * i0 * g) * at.ns,
                r0 + k_chg * pack * (1.0 - g),
                &self.inv_r[1],
            ),
            step: BranchStep {
                decay: [decay, 0.0],
                ..BranchStep::default()
            },
        }
    }

    #[inline(always)]
    fn advance(
        &self,
        step: &BranchStep,
        s: &mut BatteryState,
        i_cell: f64,
        _op: &mut BatteryOperating,
        _inv_dt: f64,
    ) {
        s.i_filtered = i_cell + (s.i_filtered - i_cell) * step.decay[0];
    }

    fn instant_voltage(&self, s: &BatteryState, current_a: f64, at: &StepScale) -> f64 {
        let sh = &self.constants;
        let q = sh.q_ah * at.q_factor;
        let it = sh.extracted_ah(s.soc, at.q_factor);
        let pol = if current_a >= 0.0 {
            sh.k * q / (q - it)
        } else {
            sh.k * q / (it + 0.1 * q)
        };
        let i_cell = current_a / at.np;
        (sh.open_circuit_at(q, it) - pol * s.i_filtered - sh.r_ohm * at.r_factor * i_cell) * at.ns
    }
}
