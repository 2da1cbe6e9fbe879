//! Traction battery: a pack of identical cells in series x parallel, a cell
//! model (Rint for now; further circuit models join the `CellModel` enum), the
//! limits a battery management system applies, and coulomb-counted SOC.

use serde::{Deserialize, Serialize};

use crate::check::{self, Checked, ParamError};
use crate::interp::{lerp_table, Table};
use crate::num::{fmax, fmin};
use crate::units::{serde_ah, serde_kw_opt};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BatteryParams {
    pub cells_in_series: u32,
    #[serde(default = "one")]
    pub cells_in_parallel: u32,
    /// State of charge at the start of a run, 0..1.
    pub initial_soc: f64,
    /// Usable window: no traction power below `soc_min`, no charging above `soc_max`.
    #[serde(default)]
    pub soc_min: f64,
    #[serde(default = "one_f")]
    pub soc_max: f64,
    /// Pack current limits, A (absent = no limit beyond the voltage limits).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_discharge_current_a: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_charge_current_a: Option<f64>,
    /// Pack power limits at the terminals (file: kW).
    #[serde(
        rename = "max_discharge_power_kw",
        with = "serde_kw_opt",
        default,
        skip_serializing_if = "Option::is_none"
    )]
    pub max_discharge_power_w: Option<f64>,
    #[serde(
        rename = "max_charge_power_kw",
        with = "serde_kw_opt",
        default,
        skip_serializing_if = "Option::is_none"
    )]
    pub max_charge_power_w: Option<f64>,
    pub cell: CellModel,
}

fn one() -> u32 {
    1
}
fn one_f() -> f64 {
    1.0
}

/// The cell's electrical model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
pub enum CellModel {
    /// Open-circuit voltage from a table over SOC behind one resistance, with
    /// separate values for discharge and charge (seed 002 Table 1, seed 004 eq. 7).
    Rint(RintCell),
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RintCell {
    /// Rated capacity (file: Ah; struct: C).
    #[serde(rename = "capacity_ah", with = "serde_ah")]
    pub capacity_c: f64,
    pub r_discharge_ohm: f64,
    pub r_charge_ohm: f64,
    /// OCV table: SOC breakpoints (0..1, increasing) and cell voltage at each.
    pub ocv_soc: Vec<f64>,
    pub ocv_v: Vec<f64>,
    /// Cell terminal voltage limits, V.
    pub min_voltage_v: f64,
    pub max_voltage_v: f64,
}

/// What changes during a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatteryState {
    pub soc: f64,
    /// Segment of the OCV table the SOC was last found in (a lookup hint only).
    pub ocv_segment: usize,
}

/// The most the pack can deliver or accept now, at its terminals, W (both >= 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerLimits {
    pub discharge_w: f64,
    pub charge_w: f64,
}

/// A pack ready to step: everything a step needs, in pack units, with the
/// divisions done once. Built by [`BatteryParams::pack`].
#[derive(Debug, Clone, PartialEq)]
pub struct Pack {
    ocv: Table,
    r_discharge: f64,
    r_charge: f64,
    inv_r_discharge: f64,
    inv_r_charge: f64,
    min_voltage_v: f64,
    max_voltage_v: f64,
    max_discharge_current_a: f64,
    max_charge_current_a: f64,
    max_discharge_power_w: f64,
    max_charge_power_w: f64,
    soc_min: f64,
    soc_max: f64,
    inv_capacity_c: f64,
}

impl Pack {
    /// Open-circuit voltage and resistances now, moving the state's table hint along.
    #[inline]
    pub fn now(&self, s: &mut BatteryState) -> PackNow {
        PackNow {
            soc: s.soc,
            ocv: self.ocv.at(s.soc, &mut s.ocv_segment),
            r_discharge: self.r_discharge,
            r_charge: self.r_charge,
        }
    }

    /// Power limits from current, voltage, power and SOC limits. Discharge power
    /// is also capped at the maximum-power point OCV^2 / 4R.
    #[inline]
    pub fn limits(&self, now: &PackNow) -> PowerLimits {
        let PackNow {
            soc,
            ocv,
            r_discharge: r_dis,
            r_charge: r_chg,
        } = *now;
        let discharge_w = if soc <= self.soc_min {
            0.0
        } else {
            // Current at V_min, but never past the maximum-power point at OCV / 2.
            let i = fmin(
                fmin(fmax(ocv - self.min_voltage_v, 0.0), 0.5 * ocv) * self.inv_r_discharge,
                self.max_discharge_current_a,
            );
            fmin(ocv * i - i * i * r_dis, self.max_discharge_power_w)
        };
        let charge_w = if soc >= self.soc_max {
            0.0
        } else {
            let i = fmin(
                fmax(self.max_voltage_v - ocv, 0.0) * self.inv_r_charge,
                self.max_charge_current_a,
            );
            fmin(ocv * i + i * i * r_chg, self.max_charge_power_w)
        };
        PowerLimits {
            discharge_w,
            charge_w,
        }
    }

    /// Terminal voltage and current for a terminal power `p_w` (positive
    /// discharging): the root of R I^2 - OCV I + P = 0 nearer to zero current,
    /// I = (OCV - sqrt(OCV^2 - 4 R P)) / 2R. (The subtraction loses relative
    /// precision only as 4RP/OCV^2 -> 0: at 1 W on a 350 V pack it is still
    /// 1e-10; the form keeps a division off the step-to-step SOC chain.)
    #[inline]
    pub fn operate(&self, now: &PackNow, p_w: f64) -> BatteryOperating {
        let ocv = now.ocv;
        let (r, half_inv_r) = if p_w >= 0.0 {
            (now.r_discharge, 0.5 * self.inv_r_discharge)
        } else {
            (now.r_charge, 0.5 * self.inv_r_charge)
        };
        let disc = ocv * ocv - 4.0 * r * p_w;
        let (current, saturated) = if disc >= 0.0 {
            ((ocv - disc.sqrt()) * half_inv_r, false)
        } else {
            (ocv * half_inv_r, true)
        };
        BatteryOperating {
            current_a: current,
            terminal_v: ocv - current * r,
            ocv_v: ocv,
            loss_w: current * current * r,
            saturated,
        }
    }

    /// Coulomb counting over `dt` at constant current.
    #[inline]
    pub fn update(&self, s: &mut BatteryState, current_a: f64, dt: f64) {
        // dt / Q first: it does not depend on the current, so the SOC chain has one multiply.
        s.soc -= current_a * (dt * self.inv_capacity_c);
    }
}

/// The pack's state-dependent electrical values at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PackNow {
    pub soc: f64,
    /// Pack open-circuit voltage, V.
    pub ocv: f64,
    /// Pack resistance while discharging and while charging, ohm.
    pub r_discharge: f64,
    pub r_charge: f64,
}

/// The pack's operating point for one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatteryOperating {
    /// Positive discharging, A.
    pub current_a: f64,
    pub terminal_v: f64,
    pub ocv_v: f64,
    /// I^2 R, W.
    pub loss_w: f64,
    /// The terminal power asked for was beyond what the pack can transfer at
    /// all (more than OCV^2 / 4R); the pack delivered its maximum instead.
    pub saturated: bool,
}

impl BatteryParams {
    fn rint(&self) -> &RintCell {
        match &self.cell {
            CellModel::Rint(c) => c,
        }
    }

    /// Pack capacity, C.
    pub fn capacity_c(&self) -> f64 {
        self.rint().capacity_c * self.cells_in_parallel as f64
    }

    pub fn initial_state(&self) -> BatteryState {
        BatteryState {
            soc: self.initial_soc,
            ocv_segment: 0,
        }
    }

    /// Pack open-circuit voltage, V.
    #[inline]
    pub fn ocv(&self, s: &BatteryState) -> f64 {
        let c = self.rint();
        self.cells_in_series as f64 * lerp_table(&c.ocv_soc, &c.ocv_v, s.soc)
    }

    /// Pack resistances (discharge, charge), ohm.
    fn resistances(&self) -> (f64, f64) {
        let c = self.rint();
        let k = self.cells_in_series as f64 / self.cells_in_parallel as f64;
        (c.r_discharge_ohm * k, c.r_charge_ohm * k)
    }

    /// Energy between `soc_min` and `soc_max` at open-circuit voltage, J.
    pub fn usable_energy_j(&self) -> f64 {
        let n = 1000;
        let span = self.soc_max - self.soc_min;
        let q = self.capacity_c();
        (0..n)
            .map(|i| {
                let soc = self.soc_min + span * (i as f64 + 0.5) / n as f64;
                self.ocv(&BatteryState {
                    soc,
                    ocv_segment: 0,
                }) * q
                    * span
                    / n as f64
            })
            .sum()
    }

    /// The pack prepared for a run: pack-level voltages, resistances and
    /// limits with their reciprocals, computed once.
    pub fn pack(&self) -> Pack {
        let c = self.rint();
        let ns = self.cells_in_series as f64;
        let (r_discharge, r_charge) = self.resistances();
        Pack {
            ocv: Table::new(&c.ocv_soc, &c.ocv_v, ns),
            r_discharge,
            r_charge,
            inv_r_discharge: 1.0 / r_discharge,
            inv_r_charge: 1.0 / r_charge,
            min_voltage_v: c.min_voltage_v * ns,
            max_voltage_v: c.max_voltage_v * ns,
            max_discharge_current_a: self.max_discharge_current_a.unwrap_or(f64::INFINITY),
            max_charge_current_a: self.max_charge_current_a.unwrap_or(f64::INFINITY),
            max_discharge_power_w: self.max_discharge_power_w.unwrap_or(f64::INFINITY),
            max_charge_power_w: self.max_charge_power_w.unwrap_or(f64::INFINITY),
            soc_min: self.soc_min,
            soc_max: self.soc_max,
            inv_capacity_c: 1.0 / self.capacity_c(),
        }
    }

    pub fn validate(&self) -> Checked {
        if self.cells_in_series == 0 || self.cells_in_series > 10_000 {
            return Err(ParamError::new(
                "cells_in_series",
                format!(
                    "{} is out of range; allowed 1 to 10000",
                    self.cells_in_series
                ),
            ));
        }
        if self.cells_in_parallel == 0 || self.cells_in_parallel > 10_000 {
            return Err(ParamError::new(
                "cells_in_parallel",
                format!(
                    "{} is out of range; allowed 1 to 10000",
                    self.cells_in_parallel
                ),
            ));
        }
        check::in_range("soc_min", self.soc_min, 0.0, 1.0)?;
        check::in_range("soc_max", self.soc_max, self.soc_min, 1.0).map_err(|e| {
            ParamError::new(
                e.field,
                format!("{} (soc_max must not be below soc_min)", e.message),
            )
        })?;
        check::in_range("initial_soc", self.initial_soc, 0.0, 1.0)?;
        for (key, v) in [
            ("max_discharge_current_a", self.max_discharge_current_a),
            ("max_charge_current_a", self.max_charge_current_a),
            (
                "max_discharge_power_kw",
                self.max_discharge_power_w.map(|w| w / 1e3),
            ),
            (
                "max_charge_power_kw",
                self.max_charge_power_w.map(|w| w / 1e3),
            ),
        ] {
            if let Some(v) = v {
                check::non_negative(key, v)?;
            }
        }
        match &self.cell {
            CellModel::Rint(c) => c.validate().map_err(|e| e.within("cell")),
        }
    }
}

impl RintCell {
    fn validate(&self) -> Checked {
        check::in_range("capacity_ah", self.capacity_c / 3600.0, 1e-3, 1e5)?;
        check::in_range("r_discharge_ohm", self.r_discharge_ohm, 1e-6, 10.0)?;
        check::in_range("r_charge_ohm", self.r_charge_ohm, 1e-6, 10.0)?;
        check::breakpoints("ocv_soc", &self.ocv_soc, 2)?;
        check::same_len("ocv_v", self.ocv_v.len(), self.ocv_soc.len(), "ocv_soc")?;
        check::all_in_range("ocv_soc", &self.ocv_soc, 0.0, 1.0)?;
        check::all_in_range("ocv_v", &self.ocv_v, 0.01, 1000.0)?;
        check::in_range("min_voltage_v", self.min_voltage_v, 0.0, 1000.0)?;
        check::in_range(
            "max_voltage_v",
            self.max_voltage_v,
            self.min_voltage_v,
            1000.0,
        )
        .map_err(|e| {
            ParamError::new(
                e.field,
                format!(
                    "{} (max_voltage_v must not be below min_voltage_v)",
                    e.message
                ),
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn pack() -> BatteryParams {
        BatteryParams {
            cells_in_series: 100,
            cells_in_parallel: 2,
            initial_soc: 0.8,
            soc_min: 0.1,
            soc_max: 0.95,
            max_discharge_current_a: Some(400.0),
            max_charge_current_a: Some(100.0),
            max_discharge_power_w: None,
            max_charge_power_w: Some(30e3),
            cell: CellModel::Rint(RintCell {
                capacity_c: 30.0 * 3600.0,
                r_discharge_ohm: 0.002,
                r_charge_ohm: 0.0025,
                ocv_soc: vec![0.0, 1.0],
                ocv_v: vec![3.4, 4.1],
                min_voltage_v: 2.8,
                max_voltage_v: 4.2,
            }),
        }
    }

    #[test]
    fn power_balances_at_the_terminals() {
        let b = pack();
        let pack = b.pack();
        let now = pack.now(&mut b.initial_state());
        for p in [-30e3, -1.0, 0.0, 1.0, 50e3, 150e3] {
            let op = pack.operate(&now, p);
            assert!((op.terminal_v * op.current_a - p).abs() < 1e-6 * p.abs().max(1.0));
            assert!((op.ocv_v * op.current_a - op.loss_w - p).abs() < 1e-6 * p.abs().max(1.0));
        }
    }

    #[test]
    fn limits_follow_current_and_voltage() {
        let b = pack();
        let mut s = b.initial_state();
        let ocv = b.ocv(&s); // 100 * (3.4 + 0.8 * 0.7) = 396 V
        assert!((ocv - 396.0).abs() < 1e-9);
        let pack = b.pack();
        let l = pack.limits(&pack.now(&mut s));
        // 400 A at 0.1 ohm pack: 396*400 - 400^2*0.1
        assert!((l.discharge_w - (396.0 * 400.0 - 16000.0)).abs() < 1e-6);
        assert!((l.charge_w - 30e3).abs() < 1e-9);
        let mut empty = BatteryState {
            soc: 0.1,
            ocv_segment: 0,
        };
        assert_eq!(pack.limits(&pack.now(&mut empty)).discharge_w, 0.0);
    }

    #[test]
    fn constant_current_discharge_time_of_an_ideal_cell() {
        // 60 Ah pack at 30 A: 2 h from full to empty.
        let mut b = pack();
        b.soc_min = 0.0;
        let pack = b.pack();
        let mut s = BatteryState {
            soc: 1.0,
            ocv_segment: 0,
        };
        let mut t = 0.0;
        while s.soc > 1e-12 {
            pack.update(&mut s, 30.0, 1.0);
            t += 1.0;
        }
        assert_eq!(t, 7200.0);
    }
}
