//! Traction battery: a pack of identical cells in series x parallel, a cell
//! model (`CellModel`: Rint, Thevenin 2-RC, Shepherd/Tremblay), Peukert
//! capacity, a lumped thermal state with temperature-dependent resistance and
//! capacity, and the limits a battery management system applies.
//!
//! Every model reduces, for one step of constant current, to the same two
//! "lines" (one for discharge, one for charge): the step-average terminal
//! voltage is `V = e - r I`. The engine solves `P = V I` on the right line
//! whatever the model, and [`Pack::update`] then advances the model's states
//! exactly for that current.

mod models;

use serde::{Deserialize, Serialize};

pub use models::{
    Chemistry, ChemistryProperties, OcvCurve, RintCell, ShepherdCell, ShepherdPreset, TheveninCell,
    TheveninTables,
};

use crate::util::check::{self, Checked, ParamError};
use crate::util::interp::{bilinear, Table};
use crate::util::num::{fmax, fmin};
use crate::util::units::{
    serde_ah, serde_celsius, serde_celsius_opt, serde_kw_opt, ZERO_CELSIUS_K,
};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BatteryParams {
    pub cells_in_series: u32,
    #[serde(default = "one")]
    pub cells_in_parallel: u32,
    /// Rated capacity of one cell (file: Ah; struct: C).
    #[serde(rename = "cell_capacity_ah", with = "serde_ah")]
    pub cell_capacity_c: f64,
    /// Cell terminal voltage limits, V: the BMS reduces current to stay within them.
    pub cell_min_voltage_v: f64,
    pub cell_max_voltage_v: f64,
    /// State of charge at the start of a run, 0..1.
    pub initial_soc: f64,
    /// Usable window: no traction power at or below `soc_min`, no charging at or above `soc_max`.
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
    /// Current and power limits scaled over SOC and temperature, as a BMS does.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub derating: Option<Derating>,
    /// Peukert's law: discharge capacity falls at high currents.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peukert: Option<Peukert>,
    /// The pack's own temperature (lumped) and its effect on resistance and capacity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thermal: Option<PackThermal>,
    /// Cell chemistry, for the pack mass when `mass_kg` is not given (seed 003 Table 5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chemistry: Option<Chemistry>,
    /// Pack mass, kg (reported; the vehicle's `mass_kg` already includes it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_kg: Option<f64>,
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
    /// OCV(SOC) behind one resistance, separate for discharge and charge
    /// (seed 002 Table 1, seed 004 eq. 7).
    Rint(RintCell),
    /// OCV(SOC), a series resistance and two RC branches (seed 000 eqs. 6-9).
    #[serde(rename = "thevenin_2rc")]
    Thevenin2Rc(TheveninCell),
    /// The Shepherd / Tremblay generic battery model built from data-sheet points
    /// (seed 001 slide 40, seed 003 eqs. 29-31).
    Shepherd(ShepherdCell),
}

/// Limits scaled by factors over SOC (columns) and temperature (rows).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Derating {
    pub soc: Vec<f64>,
    pub temperature_c: Vec<f64>,
    /// Factors 0..1 on the discharge current and power limits.
    pub discharge: Vec<Vec<f64>>,
    /// Factors 0..1 on the charge current and power limits.
    pub charge: Vec<Vec<f64>>,
}

/// Q(I) = Q (I_ref / I)^(k - 1) for discharge currents above I_ref (seed 004 eq. 8);
/// never more than the rated capacity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Peukert {
    /// Peukert exponent k (1 = ideal; lead-acid 1.1 to 1.3).
    pub exponent: f64,
    /// Pack current at which the rated capacity holds, A (typically the 20-hour rate).
    pub reference_current_a: f64,
}

/// Lumped pack temperature: C dT/dt = heat - G (T - T_ambient), heat = the
/// cells' losses (I^2 R and the RC branches' dissipation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PackThermal {
    pub heat_capacity_j_per_k: f64,
    /// Conductance to ambient air, W/K (convection over the pack surface).
    pub conductance_w_per_k: f64,
    /// Temperature at the start (file: C). Default: ambient.
    #[serde(
        rename = "initial_temp_c",
        with = "serde_celsius_opt",
        default,
        skip_serializing_if = "Option::is_none"
    )]
    pub initial_temp_k: Option<f64>,
    /// Where the cell parameters were measured (file: C). Default 25 C.
    #[serde(
        rename = "reference_temp_c",
        with = "serde_celsius",
        default = "default_reference_temp"
    )]
    pub reference_temp_k: f64,
    /// Resistances scale by exp(-a (T - T_ref)): a > 0 raises resistance in the cold.
    #[serde(default)]
    pub resistance_coefficient_per_k: f64,
    /// Capacity scales by 1 + b (T - T_ref), kept within 0.2..1.2.
    #[serde(default)]
    pub capacity_coefficient_per_k: f64,
}

fn default_reference_temp() -> f64 {
    25.0 + ZERO_CELSIUS_K
}

/// What changes during a run: plain numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatteryState {
    pub soc: f64,
    /// Cell temperature, K.
    pub temperature_k: f64,
    /// Voltages across the two RC branches (Thevenin), V per cell.
    pub v_rc: [f64; 2],
    /// Low-pass filtered current (Shepherd's i*), A per cell.
    pub i_filtered: f64,
    /// Segment of the OCV table the SOC was last found in (a lookup hint only).
    pub ocv_segment: usize,
    /// The exponential factors of the last step, reused while the step and the
    /// time constants stay the same (a cache only).
    pub decay_cache: DecayCache,
    /// The Thevenin cell's step constants (a cache only).
    pub thevenin_cache: TheveninStep,
}

/// The Thevenin cell's per-step constants, remembered with the (dt,
/// temperature factor) they were computed for (a cache only).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TheveninStep {
    key: [f64; 2],
    decay: [f64; 2],
    /// Step-average share of each branch voltage, times the cells in series.
    share_ns: [f64; 2],
    gain: [f64; 2],
    half_c: [f64; 2],
    /// Pack R0 (discharge, charge), and each line's resistance and its inverse.
    r0: (f64, f64),
    r_line: (f64, f64),
    inv_r_line: (f64, f64),
}

impl Default for TheveninStep {
    fn default() -> Self {
        TheveninStep {
            key: [f64::NAN; 2],
            decay: [0.0; 2],
            share_ns: [0.0; 2],
            gain: [0.0; 2],
            half_c: [0.0; 2],
            r0: (0.0, 0.0),
            r_line: (0.0, 0.0),
            inv_r_line: (0.0, 0.0),
        }
    }
}

/// exp(-dt / tau) and tau / dt (1 - exp(-dt / tau)) for up to two time
/// constants, remembered with the (dt, tau1, tau2) they were computed for.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DecayCache {
    key: [f64; 3],
    decay: [f64; 2],
    share: [f64; 2],
    dt: f64,
    inv_dt: f64,
    /// (r, 1/r) of the discharge and charge lines of the last step.
    inv_r: [(f64, f64); 2],
}

impl DecayCache {
    /// 1 / dt, remembered for the last dt.
    #[inline]
    fn inv_dt(&mut self, dt: f64) -> f64 {
        if dt != self.dt {
            self.dt = dt;
            self.inv_dt = 1.0 / dt;
        }
        self.inv_dt
    }

    /// Decays and shares for `dt` and the time constants `tau` (0 = unused slot).
    #[inline]
    fn get(&mut self, dt: f64, tau: [f64; 2]) -> ([f64; 2], [f64; 2]) {
        let key = [dt, tau[0], tau[1]];
        if key != self.key {
            for ((t, decay), share) in tau.iter().zip(&mut self.decay).zip(&mut self.share) {
                if *t > 0.0 {
                    *decay = (-dt / t).exp();
                    *share = t / dt * (1.0 - *decay);
                }
            }
            self.key = key;
        }
        (self.decay, self.share)
    }
}

/// The most the pack can deliver or accept now, at its terminals, W (both >= 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerLimits {
    pub discharge_w: f64,
    pub charge_w: f64,
}

/// Step-average terminal voltage as a function of current on one branch:
/// V = e - r I (pack level).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    pub e_v: f64,
    pub r_ohm: f64,
    /// 1 / r_ohm, kept so the per-step solve multiplies instead of dividing.
    pub inv_r: f64,
}

impl Line {
    /// A line whose 1/r comes from `cache` when r has not changed since the
    /// last step (constant resistances: no division per step).
    #[inline]
    fn new(e_v: f64, r_ohm: f64, cache: &mut (f64, f64)) -> Self {
        if cache.0 != r_ohm {
            *cache = (r_ohm, 1.0 / r_ohm);
        }
        Line {
            e_v,
            r_ohm,
            inv_r: cache.1,
        }
    }
}

/// The pack for one step: everything the power solve and the state update need.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PackNow {
    pub soc: f64,
    /// Pack open-circuit voltage (for Shepherd: the voltage at zero current and no polarisation), V.
    pub ocv_v: f64,
    pub discharge: Line,
    pub charge: Line,
    /// Ohmic (R0) resistance of the pack for each direction, ohm.
    r0_discharge: f64,
    r0_charge: f64,
    /// What the model's state update needs.
    model: ModelNow,
    capacity_c: f64,
    discharge_factor: f64,
    charge_factor: f64,
    /// The most current this step may draw before SOC would pass `soc_min`,
    /// and take before it would pass `soc_max`, A (terminal currents: Rint's
    /// efficiency and Peukert's law taken in).
    max_step_current_a: f64,
    max_step_charge_a: f64,
    inv_capacity_c: f64,
}

impl PackNow {
    /// The most current this step may draw before SOC would pass `soc_min`, A.
    #[inline]
    pub fn max_step_current_a(&self) -> f64 {
        self.max_step_current_a
    }
}

/// Which cell model the per-step functions are compiled for: the engine
/// dispatches on it once per run (`Pack::kind`), so the step itself carries no
/// model `match` (static dispatch, one copy of the loop per model).
pub mod kind {
    pub const RINT: u8 = 0;
    pub const THEVENIN: u8 = 1;
    pub const SHEPHERD: u8 = 2;
}

/// The model-specific part of [`PackNow`].
#[derive(Debug, Clone, Copy, PartialEq)]
enum ModelNow {
    Rint,
    /// Per RC branch: decay d over the step, gain R (1 - d) on the cell current (ohm), and 1/2 C times the number of cells (F).
    Thevenin {
        decay: [f64; 2],
        gain: [f64; 2],
        half_c: [f64; 2],
    },
    /// Decay of the current filter over the step.
    Shepherd {
        decay: f64,
    },
}

/// The pack's operating point for one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatteryOperating {
    /// Positive discharging, A.
    pub current_a: f64,
    /// Step-average terminal voltage, V.
    pub terminal_v: f64,
    pub ocv_v: f64,
    /// Heat released in the cells, W (>= 0).
    pub loss_w: f64,
    /// Rate of change of energy held in the RC branches or the polarisation, W.
    pub stored_w: f64,
    /// The power asked for was beyond what the pack can transfer at all
    /// (more than e^2 / 4r); the pack delivered its maximum instead.
    pub saturated: bool,
}

/// A pack ready to step, built once per run by [`BatteryParams::pack`].
#[derive(Debug, Clone, PartialEq)]
pub struct Pack {
    params: BatteryParams,
    ns: f64,
    np: f64,
    ocv: Option<Table>,
    /// Shepherd's E0, K, A, B, computed once.
    shepherd: Option<models::ShepherdConstants>,
    ambient_k: f64,
    min_voltage_v: f64,
    max_voltage_v: f64,
    max_discharge_current_a: f64,
    max_charge_current_a: f64,
    max_discharge_power_w: f64,
    max_charge_power_w: f64,
    /// Rint: pack 1/R for discharge and charge at the reference temperature.
    inv_r_rint: (f64, f64),
    /// Cells in series over cells in parallel: pack resistance per cell resistance.
    series_over_parallel: f64,
    inv_np: f64,
    inv_capacity_c: f64,
    /// Rint's one-way efficiency and its reciprocal (1 for the other models).
    efficiency: f64,
    inv_efficiency: f64,
    /// Peukert's reference current and exponent, and the fastest SOC drop
    /// (in amperes of rated charge) any current the pack may give causes:
    /// between the two the step's SOC floor is solved through Peukert's law.
    /// Without one the reference is infinite.
    peukert_from_a: f64,
    peukert: (f64, f64, f64),
    /// The pack's temperature is advanced by a thermal network outside (the
    /// vehicle's cooling loop), not by the pack's own exchange with the air.
    temperature_outside: bool,
}

impl BatteryParams {
    /// Pack capacity at the reference temperature, C.
    pub fn capacity_c(&self) -> f64 {
        self.cell_capacity_c * self.cells_in_parallel as f64
    }

    pub fn initial_state(&self, ambient_k: f64) -> BatteryState {
        BatteryState {
            soc: self.initial_soc,
            temperature_k: self
                .thermal
                .as_ref()
                .and_then(|t| t.initial_temp_k)
                .unwrap_or(ambient_k),
            v_rc: [0.0; 2],
            i_filtered: 0.0,
            ocv_segment: 0,
            decay_cache: DecayCache::default(),
            thevenin_cache: TheveninStep::default(),
        }
    }

    /// Pack open-circuit voltage at a SOC, V.
    pub fn ocv_at(&self, soc: f64) -> f64 {
        self.cells_in_series as f64 * self.cell.ocv(soc, self.cell_capacity_c)
    }

    /// Energy between `soc_min` and `soc_max` at open-circuit voltage, J.
    pub fn usable_energy_j(&self) -> f64 {
        let n = 1000;
        let span = self.soc_max - self.soc_min;
        let q = self.capacity_c();
        (0..n)
            .map(|i| {
                self.ocv_at(self.soc_min + span * (i as f64 + 0.5) / n as f64) * q * span / n as f64
            })
            .sum()
    }

    /// Pack mass, kg: given, or from the rated energy and the chemistry's specific energy.
    pub fn pack_mass_kg(&self) -> Option<f64> {
        self.mass_kg.or_else(|| {
            let energy_wh = self.ocv_at(0.5) * self.capacity_c() / 3600.0;
            self.chemistry
                .map(|c| energy_wh / c.properties().specific_energy_wh_per_kg)
        })
    }

    /// The pack prepared for a run at an ambient temperature (K).
    pub fn pack(&self, ambient_k: f64) -> Pack {
        let ns = self.cells_in_series as f64;
        Pack {
            ns,
            np: self.cells_in_parallel as f64,
            ocv: self
                .cell
                .ocv_curve()
                .map(|c| Table::new(&c.soc, &c.voltage_v, ns)),
            shepherd: match &self.cell {
                CellModel::Shepherd(c) => Some(c.constants(self.cell_capacity_c)),
                _ => None,
            },
            ambient_k,
            min_voltage_v: self.cell_min_voltage_v * ns,
            max_voltage_v: self.cell_max_voltage_v * ns,
            max_discharge_current_a: self.max_discharge_current_a.unwrap_or(f64::INFINITY),
            max_charge_current_a: self.max_charge_current_a.unwrap_or(f64::INFINITY),
            max_discharge_power_w: self.max_discharge_power_w.unwrap_or(f64::INFINITY),
            max_charge_power_w: self.max_charge_power_w.unwrap_or(f64::INFINITY),
            inv_r_rint: match &self.cell {
                CellModel::Rint(c) => {
                    let k = ns / self.cells_in_parallel as f64;
                    (1.0 / (c.r_discharge_ohm * k), 1.0 / (c.r_charge_ohm * k))
                }
                _ => (0.0, 0.0),
            },
            inv_capacity_c: 1.0 / self.capacity_c(),
            series_over_parallel: ns / self.cells_in_parallel as f64,
            inv_np: 1.0 / self.cells_in_parallel as f64,
            efficiency: self.rint_efficiency(),
            inv_efficiency: 1.0 / self.rint_efficiency(),
            peukert_from_a: self
                .peukert
                .as_ref()
                .map_or(f64::INFINITY, |pk| pk.reference_current_a),
            peukert: self.peukert.as_ref().map_or((0.0, 1.0, 0.0), |pk| {
                let cell_side =
                    self.max_discharge_current_a.unwrap_or(f64::INFINITY) / self.rint_efficiency();
                let worst = cell_side
                    * (cell_side / pk.reference_current_a)
                        .max(1.0)
                        .powf(pk.exponent - 1.0);
                (pk.reference_current_a, pk.exponent, worst)
            }),
            temperature_outside: false,
            params: self.clone(),
        }
    }

    fn rint_efficiency(&self) -> f64 {
        match &self.cell {
            CellModel::Rint(c) => c.efficiency,
            _ => 1.0,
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
        check::in_range("cell_capacity_ah", self.cell_capacity_c / 3600.0, 1e-3, 1e5)?;
        check::in_range("cell_min_voltage_v", self.cell_min_voltage_v, 0.0, 1000.0)?;
        check::in_range(
            "cell_max_voltage_v",
            self.cell_max_voltage_v,
            self.cell_min_voltage_v,
            1000.0,
        )
        .map_err(|e| {
            ParamError::new(
                e.field,
                format!(
                    "{} (cell_max_voltage_v must not be below cell_min_voltage_v)",
                    e.message
                ),
            )
        })?;
        check::in_range("soc_min", self.soc_min, 0.0, 1.0)?;
        check::in_range("soc_max", self.soc_max, self.soc_min, 1.0).map_err(|e| {
            ParamError::new(
                e.field,
                format!("{} (soc_max must not be below soc_min)", e.message),
            )
        })?;
        check::in_range("initial_soc", self.initial_soc, self.soc_min, self.soc_max).map_err(
            |e| {
                ParamError::new(
                    e.field,
                    format!(
                        "{} (the initial SOC must be within the usable window soc_min..soc_max)",
                        e.message
                    ),
                )
            },
        )?;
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
            ("mass_kg", self.mass_kg),
        ] {
            if let Some(v) = v {
                check::non_negative(key, v)?;
            }
        }
        if let Some(d) = &self.derating {
            d.validate().map_err(|e| e.within("derating"))?;
        }
        if let Some(p) = &self.peukert {
            check::in_range("exponent", p.exponent, 1.0, 2.0).map_err(|e| e.within("peukert"))?;
            check::positive("reference_current_a", p.reference_current_a)
                .map_err(|e| e.within("peukert"))?;
        }
        if let Some(t) = &self.thermal {
            t.validate().map_err(|e| e.within("thermal"))?;
        }
        self.cell
            .validate(self.cell_capacity_c)
            .map_err(|e| e.within("cell"))
    }
}

impl Derating {
    fn validate(&self) -> Checked {
        check::breakpoints("soc", &self.soc, 2)?;
        check::breakpoints("temperature_c", &self.temperature_c, 2)?;
        for (name, table) in [("discharge", &self.discharge), ("charge", &self.charge)] {
            check::grid(
                name,
                table,
                (self.temperature_c.len(), "temperature_c"),
                (self.soc.len(), "soc"),
                0.0,
                1.0,
            )?;
        }
        Ok(())
    }

    /// (discharge, charge) factors at a SOC and temperature (K).
    fn factors(&self, soc: f64, temperature_k: f64) -> (f64, f64) {
        let t = temperature_k - ZERO_CELSIUS_K;
        (
            bilinear(&self.soc, &self.temperature_c, &self.discharge, soc, t),
            bilinear(&self.soc, &self.temperature_c, &self.charge, soc, t),
        )
    }
}

impl PackThermal {
    fn validate(&self) -> Checked {
        check::positive("heat_capacity_j_per_k", self.heat_capacity_j_per_k)?;
        check::non_negative("conductance_w_per_k", self.conductance_w_per_k)?;
        if let Some(t) = self.initial_temp_k {
            check::in_range("initial_temp_c", t - ZERO_CELSIUS_K, -60.0, 100.0)?;
        }
        check::in_range(
            "reference_temp_c",
            self.reference_temp_k - ZERO_CELSIUS_K,
            -60.0,
            100.0,
        )?;
        check::in_range(
            "resistance_coefficient_per_k",
            self.resistance_coefficient_per_k,
            -0.2,
            0.2,
        )?;
        check::in_range(
            "capacity_coefficient_per_k",
            self.capacity_coefficient_per_k,
            -0.05,
            0.05,
        )
    }

    /// (resistance factor, capacity factor) at a temperature (K).
    fn factors(&self, temperature_k: f64) -> (f64, f64) {
        let dt = temperature_k - self.reference_temp_k;
        (
            (-self.resistance_coefficient_per_k * dt).exp(),
            (1.0 + self.capacity_coefficient_per_k * dt).clamp(0.2, 1.2),
        )
    }
}

impl Pack {
    pub fn params(&self) -> &BatteryParams {
        &self.params
    }

    /// The model kind of this pack (see [`kind`]).
    pub fn kind(&self) -> u8 {
        match self.params.cell {
            CellModel::Rint(_) => kind::RINT,
            CellModel::Thevenin2Rc(_) => kind::THEVENIN,
            CellModel::Shepherd(_) => kind::SHEPHERD,
        }
    }

    /// Leave the pack's temperature to a thermal network outside (see
    /// `ThermalParams::battery_to_coolant_w_per_k`): `update` no longer moves it.
    pub fn with_temperature_outside(mut self) -> Self {
        self.temperature_outside = true;
        self
    }

    /// The pack for a step of `dt` seconds from state `s` (moves the OCV lookup hint).
    pub fn now(&self, s: &mut BatteryState, dt: f64) -> PackNow {
        match self.kind() {
            kind::RINT => self.now_k::<{ kind::RINT }>(s, dt),
            kind::THEVENIN => self.now_k::<{ kind::THEVENIN }>(s, dt),
            _ => self.now_k::<{ kind::SHEPHERD }>(s, dt),
        }
    }

    /// The terminal current that takes the SOC down by `room_a` x dt of
    /// rated charge over a step (to `soc_min`): Rint's efficiency on the
    /// cells' side, and Peukert's law where the current passes its reference.
    #[inline]
    fn step_discharge_cap(&self, room_a: f64) -> f64 {
        // Only where a current the pack may give could reach the floor (no
        // Peukert law: `peukert_from_a` is infinite).
        if room_a > self.peukert_from_a && room_a < self.peukert.2 {
            let (i_ref, k, _) = self.peukert;
            (room_a * i_ref.powf(k - 1.0)).powf(1.0 / k) * self.efficiency
        } else {
            room_a * self.efficiency
        }
    }

    /// [`Pack::now`] compiled for one model kind `K` (which must be `self.kind()`).
    #[inline(always)]
    pub fn now_k<const K: u8>(&self, s: &mut BatteryState, dt: f64) -> PackNow {
        let p = &self.params;
        let (r_factor, q_factor) = p
            .thermal
            .as_ref()
            .map_or((1.0, 1.0), |t| t.factors(s.temperature_k));
        let (discharge_factor, charge_factor) = p
            .derating
            .as_ref()
            .map_or((1.0, 1.0), |d| d.factors(s.soc, s.temperature_k));
        let capacity_c = p.cell_capacity_c * self.np * q_factor;
        let charge_rate_a = capacity_c * s.decay_cache.inv_dt(dt);
        // Pack resistance = cell resistance x series / parallel.
        let k = r_factor * self.series_over_parallel;
        let mut now = PackNow {
            soc: s.soc,
            ocv_v: 0.0,
            discharge: Line {
                e_v: 0.0,
                r_ohm: 0.0,
                inv_r: 0.0,
            },
            charge: Line {
                e_v: 0.0,
                r_ohm: 0.0,
                inv_r: 0.0,
            },
            r0_discharge: 0.0,
            r0_charge: 0.0,
            model: ModelNow::Rint,
            capacity_c,
            discharge_factor,
            charge_factor,
            max_step_current_a: self
                .step_discharge_cap(fmax(s.soc - p.soc_min, 0.0) * charge_rate_a),
            max_step_charge_a: (p.soc_max - s.soc) * charge_rate_a * self.inv_efficiency,
            inv_capacity_c: if q_factor == 1.0 {
                self.inv_capacity_c
            } else {
                1.0 / capacity_c
            },
        };
        match (K, &p.cell) {
            (kind::RINT, CellModel::Rint(c)) => {
                let ocv = self.ocv_table().at(s.soc, &mut s.ocv_segment);
                now.ocv_v = ocv;
                now.r0_discharge = c.r_discharge_ohm * k;
                now.r0_charge = c.r_charge_ohm * k;
                // Constant resistances: the inverses were computed with the pack.
                let (inv_d, inv_c) = if p.thermal.is_none() {
                    self.inv_r_rint
                } else {
                    (self.inv_r_rint.0 / r_factor, self.inv_r_rint.1 / r_factor)
                };
                now.discharge = Line {
                    e_v: ocv,
                    r_ohm: now.r0_discharge,
                    inv_r: inv_d,
                };
                now.charge = Line {
                    e_v: ocv,
                    r_ohm: now.r0_charge,
                    inv_r: inv_c,
                };
            }
            (kind::THEVENIN, CellModel::Thevenin2Rc(c)) => {
                let ocv = self.ocv_table().at(s.soc, &mut s.ocv_segment);
                now.ocv_v = ocv;
                // Everything but the RC voltages is constant while dt and the
                // temperature factor are (and no table makes it depend on SOC).
                let key = [dt, r_factor];
                if c.tables.is_some() || s.thevenin_cache.key != key {
                    s.thevenin_cache = self.thevenin_step(c, s, dt, r_factor, k);
                    s.thevenin_cache.key = key;
                }
                let tc = s.thevenin_cache;
                now.r0_discharge = tc.r0.0;
                now.r0_charge = tc.r0.1;
                // The two branches' mean voltages added first (independent of each
                // other), then taken from the OCV: a shorter dependency chain.
                let e = ocv - (s.v_rc[0] * tc.share_ns[0] + s.v_rc[1] * tc.share_ns[1]);
                now.model = ModelNow::Thevenin {
                    decay: tc.decay,
                    gain: tc.gain,
                    half_c: tc.half_c,
                };
                now.discharge = Line {
                    e_v: e,
                    r_ohm: tc.r_line.0,
                    inv_r: tc.inv_r_line.0,
                };
                now.charge = Line {
                    e_v: e,
                    r_ohm: tc.r_line.1,
                    inv_r: tc.inv_r_line.1,
                };
            }
            (_, CellModel::Shepherd(c)) => {
                let sh = self
                    .shepherd
                    .unwrap_or_else(|| unreachable!("Shepherd packs carry their constants"));
                let q = sh.q_ah * q_factor;
                // Extracted charge, kept below the capacity where the model diverges.
                let it = ((1.0 - s.soc) * q).clamp(0.0, 0.999 * q);
                let e_oc = sh.e0 - sh.k * q / (q - it) * it + sh.a * (-sh.b * it).exp();
                let (decay, share) = s.decay_cache.get(dt, [c.filter_time_s, 0.0]);
                let g = share[0];
                now.model = ModelNow::Shepherd { decay: decay[0] };
                // Polarisation resistance, discharge and charge forms (cell level, ohm).
                let k_dis = sh.k * q / (q - it);
                let k_chg = sh.k * q / (it + 0.1 * q);
                let r = sh.r_ohm * r_factor;
                // Mean filtered current = i*0 g + (1 - g) I; at pack level the
                // cell current is I / np and the voltage ns times the cell's.
                let i0 = s.i_filtered;
                now.ocv_v = e_oc * self.ns;
                let pack = self.series_over_parallel;
                now.r0_discharge = r * pack;
                now.r0_charge = now.r0_discharge;
                now.discharge = Line::new(
                    (e_oc - k_dis * i0 * g) * self.ns,
                    now.r0_discharge + k_dis * pack * (1.0 - g),
                    &mut s.decay_cache.inv_r[0],
                );
                now.charge = Line::new(
                    (e_oc - k_chg * i0 * g) * self.ns,
                    now.r0_charge + k_chg * pack * (1.0 - g),
                    &mut s.decay_cache.inv_r[1],
                );
            }
            _ => unreachable!("now_k::<{K}> called on a pack of another kind"),
        }
        now
    }

    /// The Thevenin step's constants for a step `dt`, temperature factor and
    /// pack factor `k` (= r_factor x series / parallel).
    fn thevenin_step(
        &self,
        c: &TheveninCell,
        s: &BatteryState,
        dt: f64,
        r_factor: f64,
        k: f64,
    ) -> TheveninStep {
        let b = c.branches(s.soc, s.temperature_k);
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
        let cells = self.ns * self.np;
        TheveninStep {
            key: [f64::NAN; 2],
            decay,
            share_ns: share.map(|g| g * self.ns),
            // v_end = v d + (R (1 - d)) I per cell: the gain multiplies the cell current in `update`.
            gain: [
                b.rc[0].0 * r_factor * (1.0 - decay[0]),
                b.rc[1].0 * r_factor * (1.0 - decay[1]),
            ],
            half_c: b.rc.map(|(_, c)| 0.5 * c * cells),
            r0: (b.r0_discharge * k, b.r0_charge * k),
            r_line,
            inv_r_line: (1.0 / r_line.0, 1.0 / r_line.1),
        }
    }

    /// Terminal voltage at this instant for a pack current (no step averaging):
    /// what a logger would read at the end of a step.
    pub fn instant_voltage(&self, s: &mut BatteryState, current_a: f64) -> f64 {
        let p = &self.params;
        let r_factor = p
            .thermal
            .as_ref()
            .map_or(1.0, |t| t.factors(s.temperature_k).0);
        let k = r_factor * self.series_over_parallel;
        match &p.cell {
            CellModel::Rint(c) => {
                let r = if current_a >= 0.0 {
                    c.r_discharge_ohm
                } else {
                    c.r_charge_ohm
                };
                self.ocv_table().at(s.soc, &mut s.ocv_segment) - r * k * current_a
            }
            CellModel::Thevenin2Rc(c) => {
                let b = c.branches(s.soc, s.temperature_k);
                let r0 = if current_a >= 0.0 {
                    b.r0_discharge
                } else {
                    b.r0_charge
                };
                self.ocv_table().at(s.soc, &mut s.ocv_segment)
                    - r0 * k * current_a
                    - (s.v_rc[0] + s.v_rc[1]) * self.ns
            }
            CellModel::Shepherd(_) => {
                let sh = self
                    .shepherd
                    .unwrap_or_else(|| unreachable!("Shepherd packs carry their constants"));
                let q_factor = p
                    .thermal
                    .as_ref()
                    .map_or(1.0, |t| t.factors(s.temperature_k).1);
                let q = sh.q_ah * q_factor;
                let it = ((1.0 - s.soc) * q).clamp(0.0, 0.999 * q);
                let pol = if current_a >= 0.0 {
                    sh.k * q / (q - it)
                } else {
                    sh.k * q / (it + 0.1 * q)
                };
                let i_cell = current_a / self.np;
                let e_oc = sh.e0 - sh.k * q / (q - it) * it + sh.a * (-sh.b * it).exp();
                (e_oc - pol * s.i_filtered - sh.r_ohm * r_factor * i_cell) * self.ns
            }
        }
    }

    fn ocv_table(&self) -> &Table {
        self.ocv
            .as_ref()
            .unwrap_or_else(|| unreachable!("OCV-table models have a table"))
    }

    /// Power limits from current, voltage, power and SOC limits (derated over
    /// SOC and temperature). Discharge power is also capped at the
    /// maximum-power point e^2 / 4r.
    #[inline]
    pub fn limits(&self, now: &PackNow) -> PowerLimits {
        PowerLimits {
            discharge_w: self.discharge_limit(now),
            charge_w: self.charge_limit(now),
        }
    }

    /// The most power the pack can deliver this step, W.
    #[inline]
    pub fn discharge_limit(&self, now: &PackNow) -> f64 {
        if now.soc <= self.params.soc_min {
            return 0.0;
        }
        let Line {
            e_v: e,
            r_ohm: r,
            inv_r,
        } = now.discharge;
        // Current at V_min, but never past the maximum-power point at e / 2,
        // and never so much that SOC would pass soc_min within the step.
        let i = fmin(
            fmin(fmax(e - self.min_voltage_v, 0.0), 0.5 * e) * inv_r,
            self.max_discharge_current_a * now.discharge_factor,
        );
        let i = fmin(i, now.max_step_current_a);
        fmin(
            e * i - i * i * r,
            self.max_discharge_power_w * now.discharge_factor,
        )
    }

    /// The most power the pack can accept this step, W.
    #[inline]
    pub fn charge_limit(&self, now: &PackNow) -> f64 {
        if now.soc >= self.params.soc_max {
            return 0.0;
        }
        let Line {
            e_v: e,
            r_ohm: r,
            inv_r,
        } = now.charge;
        // ... and never so much that SOC would pass soc_max within the step
        // (Rint's efficiency takes its share of the charge on the way in).
        let i = fmin(
            fmin(
                fmax(self.max_voltage_v - e, 0.0) * inv_r,
                self.max_charge_current_a * now.charge_factor,
            ),
            now.max_step_charge_a,
        );
        fmin(
            e * i + i * i * r,
            self.max_charge_power_w * now.charge_factor,
        )
    }

    /// Current and step-average terminal voltage for a terminal power `p_w`
    /// (positive discharging): the root of r I^2 - e I + P = 0 nearer to zero.
    #[inline]
    pub fn operate(&self, now: &PackNow, p_w: f64) -> BatteryOperating {
        match self.kind() {
            kind::RINT => self.operate_k::<{ kind::RINT }>(now, p_w),
            kind::THEVENIN => self.operate_k::<{ kind::THEVENIN }>(now, p_w),
            _ => self.operate_k::<{ kind::SHEPHERD }>(now, p_w),
        }
    }

    /// [`Pack::operate`] compiled for one model kind.
    #[inline(always)]
    pub fn operate_k<const K: u8>(&self, now: &PackNow, p_w: f64) -> BatteryOperating {
        let (line, r0) = if p_w >= 0.0 {
            (now.discharge, now.r0_discharge)
        } else {
            (now.charge, now.r0_charge)
        };
        let Line {
            e_v: e,
            r_ohm: r,
            inv_r,
        } = line;
        // The root nearer zero. (e - sqrt(disc)) / 2r keeps a division off the
        // step-to-step SOC chain, but cancels when 4rP << e^2: its relative
        // error is about 2 eps e^2 / (4rP), so below 4rP = 1e-4 e^2 (error
        // above 2e-12) the cancellation-free 2P / (e + sqrt(disc)) is used.
        let four_rp = 4.0 * r * p_w;
        let disc = e * e - four_rp;
        let (current, saturated) = if disc < 0.0 {
            (0.5 * e * inv_r, true)
        } else if four_rp.abs() >= 1e-4 * e * e {
            ((e - disc.sqrt()) * 0.5 * inv_r, false)
        } else {
            (2.0 * p_w / (e + disc.sqrt()), false)
        };
        self.at_current::<K>(now, current, r, r0, saturated)
    }

    /// The operating point at a given pack current (positive discharging).
    pub fn operate_current(&self, now: &PackNow, current_a: f64) -> BatteryOperating {
        let (line, r0) = if current_a >= 0.0 {
            (now.discharge, now.r0_discharge)
        } else {
            (now.charge, now.r0_charge)
        };
        // Only Rint's heat split differs; the other models share theirs.
        if self.kind() == kind::RINT {
            self.at_current::<{ kind::RINT }>(now, current_a, line.r_ohm, r0, false)
        } else {
            self.at_current::<{ kind::THEVENIN }>(now, current_a, line.r_ohm, r0, false)
        }
    }

    #[inline]
    fn at_current<const K: u8>(
        &self,
        now: &PackNow,
        current: f64,
        r: f64,
        r0: f64,
        saturated: bool,
    ) -> BatteryOperating {
        let line = if current >= 0.0 {
            now.discharge
        } else {
            now.charge
        };
        let terminal_v = line.e_v - current * r;
        let internal = (now.ocv_v - terminal_v) * current;
        // The ohmic part is heat. For Thevenin the rest is split exactly in
        // `update` (capacitor energy vs. heat in R1, R2); for Shepherd it is
        // the polarisation's.
        let (loss_w, stored_w) = if K == kind::RINT {
            // Plus the chemical-side loss: OCV I (1/eta - 1) out, OCV |I| (1 - eta) in.
            let chemical = if current >= 0.0 {
                now.ocv_v * current * (self.inv_efficiency - 1.0)
            } else {
                -now.ocv_v * current * (1.0 - self.efficiency)
            };
            (internal + chemical, 0.0)
        } else {
            (r0 * current * current, internal - r0 * current * current)
        };
        BatteryOperating {
            current_a: current,
            terminal_v,
            ocv_v: now.ocv_v,
            loss_w,
            stored_w,
            saturated,
        }
    }

    /// Advance the state over the step at the operating point: coulomb count
    /// (Peukert while discharging), RC branches and filtered current exactly,
    /// pack temperature exactly. For the Thevenin model it moves the RC
    /// resistors' dissipation from `op.stored_w` into `op.loss_w`.
    pub fn update(&self, s: &mut BatteryState, now: &PackNow, op: &mut BatteryOperating, dt: f64) {
        match self.kind() {
            kind::RINT => self.update_k::<{ kind::RINT }>(s, now, op, dt),
            kind::THEVENIN => self.update_k::<{ kind::THEVENIN }>(s, now, op, dt),
            _ => self.update_k::<{ kind::SHEPHERD }>(s, now, op, dt),
        }
    }

    /// [`Pack::update`] compiled for one model kind.
    #[inline(always)]
    pub fn update_k<const K: u8>(
        &self,
        s: &mut BatteryState,
        now: &PackNow,
        op: &mut BatteryOperating,
        dt: f64,
    ) {
        let p = &self.params;
        // The charge the cells give or take: Rint's efficiency on the terminal current.
        let i = if K == kind::RINT {
            let i = op.current_a;
            i * if i >= 0.0 {
                self.inv_efficiency
            } else {
                self.efficiency
            }
        } else {
            op.current_a
        };
        // dt / Q does not depend on the current: one multiply on the SOC chain.
        let dt_over_q = match &p.peukert {
            Some(pk) if i > pk.reference_current_a => {
                dt * now.inv_capacity_c * (i / pk.reference_current_a).powf(pk.exponent - 1.0)
            }
            _ => dt * now.inv_capacity_c,
        };
        s.soc -= i * dt_over_q;
        match now.model {
            ModelNow::Thevenin {
                decay,
                gain,
                half_c,
            } if K == kind::THEVENIN => {
                let i_cell = i * self.inv_np;
                let mut stored_j = 0.0;
                for b in 0..2 {
                    let v0 = s.v_rc[b];
                    let v1 = v0 * decay[b] + gain[b] * i_cell;
                    s.v_rc[b] = v1;
                    // 1/2 C (v1^2 - v0^2) per cell, times the cell count.
                    stored_j += half_c[b] * (v1 * v1 - v0 * v0);
                }
                // Whatever of (OCV - V) I is not stored in the capacitors is heat in R1, R2.
                let stored_w = stored_j * s.decay_cache.inv_dt(dt);
                op.loss_w += op.stored_w - stored_w;
                op.stored_w = stored_w;
            }
            ModelNow::Shepherd { decay } if K == kind::SHEPHERD => {
                let i_cell = i * self.inv_np;
                s.i_filtered = i_cell + (s.i_filtered - i_cell) * decay;
            }
            _ => {}
        }
        if let (Some(t), false) = (&p.thermal, self.temperature_outside) {
            // C dT/dt = Q - G (T - Ta), exact for constant Q.
            let g = t.conductance_w_per_k;
            let heat = op.loss_w;
            if g > 0.0 {
                let t_inf = self.ambient_k + heat / g;
                s.temperature_k =
                    t_inf + (s.temperature_k - t_inf) * (-g * dt / t.heat_capacity_j_per_k).exp();
            } else {
                s.temperature_k += heat * dt / t.heat_capacity_j_per_k;
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod tests;
