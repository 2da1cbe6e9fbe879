//! The cell models' parameters and their steady-state pieces.

use serde::{Deserialize, Serialize};

use crate::util::check::{self, Checked, ParamError};
use crate::util::interp::{bilinear, lerp_table};
use crate::util::units::ZERO_CELSIUS_K;

use super::CellModel;

/// Open-circuit voltage of a cell over SOC.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OcvCurve {
    /// SOC breakpoints, 0..1, strictly increasing.
    pub soc: Vec<f64>,
    /// Cell voltage at each, V.
    pub voltage_v: Vec<f64>,
}

impl OcvCurve {
    fn validate(&self) -> Checked {
        check::breakpoints("soc", &self.soc, 2)?;
        check::all_in_range("soc", &self.soc, 0.0, 1.0)?;
        check::same_len("voltage_v", self.voltage_v.len(), self.soc.len(), "soc")?;
        check::all_in_range("voltage_v", &self.voltage_v, 0.01, 1000.0)
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RintCell {
    pub r_discharge_ohm: f64,
    pub r_charge_ohm: f64,
    pub ocv: OcvCurve,
    /// One-way efficiency between the cells' chemical energy and the OCV
    /// side of the resistance, applied each way: discharging draws I / eta of
    /// charge, charging stores I eta (round trip eta^2). 1 (the default)
    /// leaves the resistance as the only loss; with a negligible resistance
    /// this is NREL FASTSim's battery (constant `eff_interp`).
    #[serde(default = "unit", skip_serializing_if = "is_unit")]
    pub efficiency: f64,
}

fn unit() -> f64 {
    1.0
}

fn is_unit(x: &f64) -> bool {
    *x == 1.0
}

/// Series resistance R0 and two RC branches: a short time constant (R1, C1)
/// and a long one (R2, C2). Values per cell; optional tables over SOC and
/// temperature replace the constants they give.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TheveninCell {
    pub r0_ohm: f64,
    /// R0 while charging, when it differs. Default: `r0_ohm`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r0_charge_ohm: Option<f64>,
    pub r1_ohm: f64,
    pub c1_f: f64,
    pub r2_ohm: f64,
    pub c2_f: f64,
    pub ocv: OcvCurve,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tables: Option<TheveninTables>,
}

/// Thevenin parameters over SOC (columns) and temperature (rows).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TheveninTables {
    pub soc: Vec<f64>,
    pub temperature_c: Vec<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r0_ohm: Option<Vec<Vec<f64>>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r1_ohm: Option<Vec<Vec<f64>>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c1_f: Option<Vec<Vec<f64>>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r2_ohm: Option<Vec<Vec<f64>>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c2_f: Option<Vec<Vec<f64>>>,
}

/// The Thevenin cell's values at one SOC and temperature.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TheveninBranches {
    pub r0_discharge: f64,
    pub r0_charge: f64,
    /// (R, C) of the two branches.
    pub rc: [(f64, f64); 2],
}

impl TheveninCell {
    pub fn branches(&self, soc: f64, temperature_k: f64) -> TheveninBranches {
        let Some(t) = &self.tables else {
            return TheveninBranches {
                r0_discharge: self.r0_ohm,
                r0_charge: self.r0_charge_ohm.unwrap_or(self.r0_ohm),
                rc: [(self.r1_ohm, self.c1_f), (self.r2_ohm, self.c2_f)],
            };
        };
        let temp_c = temperature_k - ZERO_CELSIUS_K;
        let at = |table: &Option<Vec<Vec<f64>>>, constant: f64| match table {
            Some(values) => bilinear(&t.soc, &t.temperature_c, values, soc, temp_c),
            None => constant,
        };
        let r0 = at(&t.r0_ohm, self.r0_ohm);
        TheveninBranches {
            r0_discharge: r0,
            // A tabulated R0 serves both directions.
            r0_charge: if t.r0_ohm.is_some() {
                r0
            } else {
                self.r0_charge_ohm.unwrap_or(r0)
            },
            rc: [
                (at(&t.r1_ohm, self.r1_ohm), at(&t.c1_f, self.c1_f)),
                (at(&t.r2_ohm, self.r2_ohm), at(&t.c2_f, self.c2_f)),
            ],
        }
    }

    fn validate(&self) -> Checked {
        check::in_range("r0_ohm", self.r0_ohm, 1e-7, 10.0)?;
        if let Some(r) = self.r0_charge_ohm {
            check::in_range("r0_charge_ohm", r, 1e-7, 10.0)?;
        }
        check::in_range("r1_ohm", self.r1_ohm, 1e-7, 10.0)?;
        check::in_range("c1_f", self.c1_f, 1e-3, 1e8)?;
        check::in_range("r2_ohm", self.r2_ohm, 1e-7, 10.0)?;
        check::in_range("c2_f", self.c2_f, 1e-3, 1e8)?;
        self.ocv.validate().map_err(|e| e.within("ocv"))?;
        if let Some(t) = &self.tables {
            t.validate().map_err(|e| e.within("tables"))?;
        }
        Ok(())
    }
}

impl TheveninTables {
    fn validate(&self) -> Checked {
        check::breakpoints("soc", &self.soc, 2)?;
        check::breakpoints("temperature_c", &self.temperature_c, 2)?;
        for (name, table, lo, hi) in [
            ("r0_ohm", &self.r0_ohm, 1e-7, 10.0),
            ("r1_ohm", &self.r1_ohm, 1e-7, 10.0),
            ("c1_f", &self.c1_f, 1e-3, 1e8),
            ("r2_ohm", &self.r2_ohm, 1e-7, 10.0),
            ("c2_f", &self.c2_f, 1e-3, 1e8),
        ] {
            let Some(rows) = table else { continue };
            check::grid(
                name,
                rows,
                (self.temperature_c.len(), "temperature_c"),
                (self.soc.len(), "soc"),
                lo,
                hi,
            )?;
        }
        Ok(())
    }
}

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
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exponential_capacity_ah: Option<f64>,
    /// End of the nominal zone: voltage (V) and charge extracted (Ah).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nominal_voltage_v: Option<f64>,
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

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShepherdPreset {
    LeadAcid,
    LiIonNmc,
    Lfp,
    Nimh,
}

/// Data-sheet points in full.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShepherdDatasheet {
    pub full_voltage_v: f64,
    pub exponential_voltage_v: f64,
    pub exponential_capacity_ah: f64,
    pub nominal_voltage_v: f64,
    pub nominal_capacity_ah: f64,
    pub nominal_current_a: f64,
    pub r_ohm: f64,
    pub capacity_ah: f64,
}

/// The fitted constants (Ah-based, as in the model's equations).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShepherdConstants {
    pub e0: f64,
    pub k: f64,
    pub a: f64,
    pub b: f64,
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
    /// and the model through the three points at the nominal current, solved exactly.
    pub fn constants(&self, capacity_c: f64) -> ShepherdConstants {
        self.datasheet(capacity_c)
            .ok()
            .and_then(|d| d.constants())
            .unwrap_or_else(|| {
                unreachable!("validated Shepherd cell has consistent data-sheet points")
            })
    }

    /// Cell voltage at zero current with no polarisation (the model's open-circuit voltage).
    pub fn ocv(&self, soc: f64, capacity_c: f64) -> f64 {
        let c = self.constants(capacity_c);
        let it = ((1.0 - soc) * c.q_ah).clamp(0.0, 0.999 * c.q_ah);
        c.e0 - c.k * c.q_ah / (c.q_ah - it) * it + c.a * (-c.b * it).exp()
    }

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

impl ShepherdDatasheet {
    /// Cell voltage the model gives after extracting `it` Ah at a steady current `i` (A).
    pub fn voltage(c: &ShepherdConstants, r_ohm: f64, it: f64, i: f64) -> f64 {
        let pol = c.k * c.q_ah / (c.q_ah - it);
        c.e0 - r_ohm * i - pol * (it + i) + c.a * (-c.b * it).exp()
    }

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

/// Battery chemistries of seed 003 Table 5, for pack mass and rough sizing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Chemistry {
    LeadAcid,
    Nimh,
    LiIon,
    Lto,
}

/// Typical properties of a chemistry (mid-range of the table's spans).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ChemistryProperties {
    pub cell_voltage_v: f64,
    pub specific_energy_wh_per_kg: f64,
    /// Specific power, W/kg (none published for LTO in the table).
    pub specific_power_w_per_kg: Option<f64>,
}

impl Chemistry {
    pub fn properties(self) -> ChemistryProperties {
        let (v, e, p) = match self {
            Chemistry::LeadAcid => (2.0, 35.0, Some(375.0)),
            Chemistry::Nimh => (1.2, 65.0, Some(400.0)),
            Chemistry::LiIon => (3.8, 120.0, Some(425.0)),
            Chemistry::Lto => (2.5, 75.0, None),
        };
        ChemistryProperties {
            cell_voltage_v: v,
            specific_energy_wh_per_kg: e,
            specific_power_w_per_kg: p,
        }
    }
}

impl CellModel {
    /// The OCV table of the models that have one.
    pub fn ocv_curve(&self) -> Option<&OcvCurve> {
        match self {
            CellModel::Rint(c) => Some(&c.ocv),
            CellModel::Thevenin2Rc(c) => Some(&c.ocv),
            CellModel::Shepherd(_) => None,
        }
    }

    /// Cell open-circuit voltage at a SOC.
    pub fn ocv(&self, soc: f64, capacity_c: f64) -> f64 {
        match self {
            CellModel::Shepherd(c) => c.ocv(soc, capacity_c),
            _ => {
                let c = self
                    .ocv_curve()
                    .unwrap_or_else(|| unreachable!("table models have a curve"));
                lerp_table(&c.soc, &c.voltage_v, soc)
            }
        }
    }

    pub fn validate(&self, capacity_c: f64) -> Checked {
        match self {
            CellModel::Rint(c) => {
                check::in_range("r_discharge_ohm", c.r_discharge_ohm, 1e-7, 10.0)?;
                check::in_range("r_charge_ohm", c.r_charge_ohm, 1e-7, 10.0)?;
                check::in_range("efficiency", c.efficiency, 0.5, 1.0)?;
                c.ocv.validate().map_err(|e| e.within("ocv"))
            }
            CellModel::Thevenin2Rc(c) => c.validate(),
            CellModel::Shepherd(c) => c.validate(capacity_c),
        }
    }
}
