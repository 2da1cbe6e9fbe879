//! Thevenin 2-RC: the cell's open-circuit voltage over SOC, a series
//! resistance and two RC branches (seed 000 eqs. 6-9), optionally tabulated
//! over SOC and temperature.

use std::cell::Cell;

use serde::{Deserialize, Serialize};

use super::pack::{BatteryOperating, BranchStep, CellLines, CellStep, Line, OcvTable, StepScale};
use super::{BatteryState, OcvCurve};
use crate::util::check::{self, Checked};
use crate::util::interp::{bilinear, lerp_table};
use crate::util::units::ZERO_CELSIUS_K;

/// Series resistance R0 and two RC branches: a short time constant (R1, C1)
/// and a long one (R2, C2). Values per cell; optional tables over SOC and
/// temperature replace the constants they give.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TheveninCell {
    /// Series resistance R0, ohm.
    pub r0_ohm: f64,
    /// R0 while charging, when it differs. Default: `r0_ohm`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r0_charge_ohm: Option<f64>,
    /// Short branch's resistance R1, ohm.
    pub r1_ohm: f64,
    /// Short branch's capacitance C1, F.
    pub c1_f: f64,
    /// Long branch's resistance R2, ohm.
    pub r2_ohm: f64,
    /// Long branch's capacitance C2, F.
    pub c2_f: f64,
    /// Open-circuit voltage over SOC.
    pub ocv: OcvCurve,
    /// Tables over SOC and temperature replacing the constants they give.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tables: Option<TheveninTables>,
}

/// Thevenin parameters over SOC (columns) and temperature (rows; one row:
/// the same at every temperature, as a test at one ambient gives them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TheveninTables {
    /// The SOC axis (columns), 0 to 1, increasing.
    pub soc: Vec<f64>,
    /// The temperature axis (rows), degC, increasing.
    pub temperature_c: Vec<f64>,
    /// R0 per (temperature, SOC), ohm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r0_ohm: Option<Vec<Vec<f64>>>,
    /// R1 per (temperature, SOC), ohm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r1_ohm: Option<Vec<Vec<f64>>>,
    /// C1 per (temperature, SOC), F.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c1_f: Option<Vec<Vec<f64>>>,
    /// R2 per (temperature, SOC), ohm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r2_ohm: Option<Vec<Vec<f64>>>,
    /// C2 per (temperature, SOC), F.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c2_f: Option<Vec<Vec<f64>>>,
}

/// The Thevenin cell's values at one SOC and temperature.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TheveninBranches {
    /// R0 while discharging, ohm.
    pub r0_discharge: f64,
    /// R0 while charging, ohm.
    pub r0_charge: f64,
    /// (R, C) of the two branches.
    pub rc: [(f64, f64); 2],
}

impl TheveninCell {
    /// The cell's values at `soc` and `temperature_k` (tables bilinear, held
    /// at their edges).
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
            // One temperature (a test at one ambient): over SOC alone.
            Some(values) if t.temperature_c.len() == 1 => lerp_table(&t.soc, &values[0], soc),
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

    pub(crate) fn validate(&self) -> Checked {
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
    pub(crate) fn validate(&self) -> Checked {
        check::breakpoints("soc", &self.soc, 2)?;
        check::breakpoints("temperature_c", &self.temperature_c, 1)?;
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

/// A Thevenin cell prepared for a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Thevenin {
    cell: TheveninCell,
    ocv: OcvTable,
    /// Cells in the pack.
    cells: f64,
    /// The step's constants for the last (dt, temperature factor) (a cache only).
    step: Cell<TheveninStep>,
}

/// The Thevenin cell's per-step constants, remembered with the (dt,
/// temperature factor) they were computed for.
#[derive(Debug, Clone, Copy, PartialEq)]
struct TheveninStep {
    key: [f64; 2],
    branches: BranchStep,
    /// Step-average share of each branch voltage, times the cells in series.
    share_ns: [f64; 2],
    /// Pack R0 (discharge, charge), and each line's resistance and its inverse.
    r0: (f64, f64),
    r_line: (f64, f64),
    inv_r_line: (f64, f64),
}

impl Thevenin {
    pub(crate) fn new(c: &TheveninCell, ns: f64, np: f64) -> Self {
        Thevenin {
            cell: c.clone(),
            ocv: OcvTable::new(&c.ocv, ns),
            cells: ns * np,
            step: Cell::new(TheveninStep {
                key: [f64::NAN; 2],
                branches: BranchStep::default(),
                share_ns: [0.0; 2],
                r0: (0.0, 0.0),
                r_line: (0.0, 0.0),
                inv_r_line: (0.0, 0.0),
            }),
        }
    }

    /// The step's constants for a step `dt` at a state and scale.
    fn step_constants(&self, s: &BatteryState, dt: f64, at: &StepScale) -> TheveninStep {
        let b = self.cell.branches(s.soc, s.temperature_k);
        let (r_factor, k) = (at.r_factor, at.k);
        // Each branch over a step of constant current I (pack level):
        // v_end = v0 d + R I (1 - d), mean = v0 g + R (1 - g) I, g = tau/dt (1 - d).
        let tau = b.rc.map(|(r, c)| r * r_factor * c);
        let mut decay = [0.0; 2];
        let mut share = [0.0; 2];
        for i in 0..2 {
            decay[i] = (-dt / tau[i]).exp();
            share[i] = tau[i] / dt * (1.0 - decay[i]);
        }
        let r_extra = (b.rc[0].0 * (1.0 - share[0]) + b.rc[1].0 * (1.0 - share[1])) * k;
        let r_line = (b.r0_discharge * k + r_extra, b.r0_charge * k + r_extra);
        TheveninStep {
            key: [dt, r_factor],
            branches: BranchStep {
                decay,
                // v_end = v d + (R (1 - d)) I per cell: the gain multiplies the cell current in `advance`.
                gain: [
                    b.rc[0].0 * r_factor * (1.0 - decay[0]),
                    b.rc[1].0 * r_factor * (1.0 - decay[1]),
                ],
                half_c: b.rc.map(|(_, c)| 0.5 * c * self.cells),
            },
            share_ns: share.map(|g| g * at.ns),
            r0: (b.r0_discharge * k, b.r0_charge * k),
            r_line,
            inv_r_line: (1.0 / r_line.0, 1.0 / r_line.1),
        }
    }
}

impl CellStep for Thevenin {
    #[inline(always)]
    fn lines(&self, s: &BatteryState, dt: f64, at: &StepScale) -> CellLines {
        let ocv = self.ocv.at(s.soc);
        // Everything but the RC voltages is constant while dt and the
        // temperature factor are (and no table makes it depend on SOC).
        let mut tc = self.step.get();
        if self.cell.tables.is_some() || tc.key != [dt, at.r_factor] {
            tc = self.step_constants(s, dt, at);
            self.step.set(tc);
        }
        // The two branches' mean voltages added first (independent of each
        // other), then taken from the OCV: a shorter dependency chain.
        let e = ocv - (s.v_rc[0] * tc.share_ns[0] + s.v_rc[1] * tc.share_ns[1]);
        CellLines {
            ocv_v: ocv,
            r0_ohm: tc.r0,
            discharge: Line {
                e_v: e,
                r_ohm: tc.r_line.0,
                inv_r: tc.inv_r_line.0,
            },
            charge: Line {
                e_v: e,
                r_ohm: tc.r_line.1,
                inv_r: tc.inv_r_line.1,
            },
            step: tc.branches,
        }
    }

    #[inline(always)]
    fn advance(
        &self,
        step: &BranchStep,
        s: &mut BatteryState,
        i_cell: f64,
        op: &mut BatteryOperating,
        inv_dt: f64,
    ) {
        let mut stored_j = 0.0;
        for b in 0..2 {
            let v0 = s.v_rc[b];
            let v1 = v0 * step.decay[b] + step.gain[b] * i_cell;
            s.v_rc[b] = v1;
            // 1/2 C (v1^2 - v0^2) per cell, times the cell count.
            stored_j += step.half_c[b] * (v1 * v1 - v0 * v0);
        }
        // Whatever of (OCV - V) I is not stored in the capacitors is heat in R1, R2.
        let stored_w = stored_j * inv_dt;
        op.loss_w += op.stored_w - stored_w;
        op.stored_w = stored_w;
    }

    fn instant_voltage(&self, s: &BatteryState, current_a: f64, at: &StepScale) -> f64 {
        let b = self.cell.branches(s.soc, s.temperature_k);
        let r0 = if current_a >= 0.0 {
            b.r0_discharge
        } else {
            b.r0_charge
        };
        self.ocv.at(s.soc) - r0 * at.k * current_a - (s.v_rc[0] + s.v_rc[1]) * at.ns
    }
}
