//! Rint: the cell's open-circuit voltage over SOC behind one resistance,
//! separate for discharge and charge (seed 002 Table 1, seed 004 eq. 7),
//! with an optional one-way efficiency on the chemical side.

use serde::{Deserialize, Serialize};

use super::pack::{CellLines, CellStep, Line, OcvTable, StepScale};
use super::{BatteryState, OcvCurve};
use crate::util::check::{self, Checked};

/// An internal-resistance cell: an open-circuit voltage behind a resistance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RintCell {
    /// Resistance while discharging, ohm.
    pub r_discharge_ohm: f64,
    /// Resistance while charging, ohm.
    pub r_charge_ohm: f64,
    /// Open-circuit voltage over SOC.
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

impl RintCell {
    pub(crate) fn validate(&self) -> Checked {
        check::in_range("r_discharge_ohm", self.r_discharge_ohm, 1e-7, 10.0)?;
        check::in_range("r_charge_ohm", self.r_charge_ohm, 1e-7, 10.0)?;
        check::in_range("efficiency", self.efficiency, 0.5, 1.0)?;
        self.ocv.validate().map_err(|e| e.within("ocv"))
    }
}

/// A Rint cell prepared for a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Rint {
    ocv: OcvTable,
    /// Cell resistances (discharge, charge), ohm.
    r_cell: (f64, f64),
    /// Pack 1/R (discharge, charge) at the reference temperature.
    inv_r: (f64, f64),
    efficiency: f64,
    inv_efficiency: f64,
}

impl Rint {
    pub(crate) fn new(c: &RintCell, ns: f64, np: f64) -> Self {
        let k = ns / np;
        Rint {
            ocv: OcvTable::new(&c.ocv, ns),
            r_cell: (c.r_discharge_ohm, c.r_charge_ohm),
            inv_r: (1.0 / (c.r_discharge_ohm * k), 1.0 / (c.r_charge_ohm * k)),
            efficiency: c.efficiency,
            inv_efficiency: 1.0 / c.efficiency,
        }
    }
}

impl CellStep for Rint {
    #[inline(always)]
    fn lines(&self, s: &BatteryState, _dt: f64, at: &StepScale) -> CellLines {
        let ocv = self.ocv.at(s.soc);
        let r0 = (self.r_cell.0 * at.k, self.r_cell.1 * at.k);
        // Constant resistances: the inverses were computed with the pack
        // (dividing by a factor of exactly 1 changes nothing).
        let inv = if at.r_factor == 1.0 {
            self.inv_r
        } else {
            (self.inv_r.0 / at.r_factor, self.inv_r.1 / at.r_factor)
        };
        CellLines {
            ocv_v: ocv,
            r0_ohm: r0,
            discharge: Line {
                e_v: ocv,
                r_ohm: r0.0,
                inv_r: inv.0,
            },
            charge: Line {
                e_v: ocv,
                r_ohm: r0.1,
                inv_r: inv.1,
            },
            step: Default::default(),
        }
    }

    #[inline(always)]
    fn cell_current(&self, terminal_current_a: f64) -> f64 {
        let i = terminal_current_a;
        i * if i >= 0.0 {
            self.inv_efficiency
        } else {
            self.efficiency
        }
    }

    fn efficiency(&self) -> f64 {
        self.efficiency
    }

    #[inline(always)]
    fn split(&self, ocv_v: f64, current_a: f64, internal_w: f64, _r0_ohm: f64) -> (f64, f64) {
        // All of (OCV - V) I is heat, plus the chemical-side loss:
        // OCV I (1/eta - 1) out, OCV |I| (1 - eta) in.
        let chemical = if current_a >= 0.0 {
            ocv_v * current_a * (self.inv_efficiency - 1.0)
        } else {
            -ocv_v * current_a * (1.0 - self.efficiency)
        };
        (internal_w + chemical, 0.0)
    }

    fn instant_voltage(&self, s: &BatteryState, current_a: f64, at: &StepScale) -> f64 {
        let r = if current_a >= 0.0 {
            self.r_cell.0
        } else {
            self.r_cell.1
        };
        self.ocv.at(s.soc) - r * at.k * current_a
    }
}
