//! The physical machines and their controllers, one file each: the
//! separately-excited DC machine behind a chopper, the PMSM behind a
//! field-oriented inverter, the BLDC machine behind a six-step inverter.
//! [`MachineParams`] is what a vehicle file gives (`[vehicle.machine]`);
//! each machine's steady state serves the quasi-static map, its [`Drive`]
//! the dynamic engine.

pub mod bldc;
pub mod dc_drive;
pub mod dc_machine;
pub mod pmsm;
pub mod standalone;

use serde::{Deserialize, Serialize};

use crate::components::machine::dc_machine::DcMachineParams;
use crate::components::motor::{MotorLosses, MotorParams};
use crate::limit::Limit;
use crate::util::check::{Checked, ParamError};
use crate::util::interp::{UniformGrid, UniformTable};

pub use bldc::{BldcParams, SixStepParams};
pub use dc_drive::{ChopperParams, CurrentRating};
pub use pmsm::{InverterParams, PmsmParams};
pub use standalone::{DriveStep, MachineDrive};

/// A physical machine with its controller, for the dynamic mode
/// (`[vehicle.machine]`). The quasi-static mode uses `[vehicle.motor]`;
/// `tractive motor map` derives one from the other.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum MachineParams {
    /// Separately-excited DC machine behind a two-quadrant chopper.
    SeparatelyExcitedDc {
        /// The machine.
        dc: DcMachineParams,
        /// Its chopper.
        chopper: ChopperParams,
    },
    /// Permanent-magnet synchronous machine (dq) behind a field-oriented inverter.
    Pmsm {
        /// The machine.
        pmsm: PmsmParams,
        /// Its inverter.
        inverter: InverterParams,
    },
    /// Brushless DC machine (trapezoidal back EMF) behind a six-step inverter.
    Bldc {
        /// The machine.
        bldc: BldcParams,
        /// Its inverter.
        inverter: SixStepParams,
    },
}

impl MachineParams {
    /// The machine's and its controller's values in their allowed ranges.
    pub fn validate(&self) -> Checked {
        match self {
            MachineParams::SeparatelyExcitedDc { dc, chopper } => {
                dc.validate().map_err(|e| e.within("dc"))?;
                chopper.validate().map_err(|e| e.within("chopper"))
            }
            MachineParams::Pmsm { pmsm, inverter } => {
                pmsm.validate().map_err(|e| e.within("pmsm"))?;
                inverter.validate().map_err(|e| e.within("inverter"))
            }
            MachineParams::Bldc { bldc, inverter } => {
                bldc.validate().map_err(|e| e.within("bldc"))?;
                inverter.validate().map_err(|e| e.within("inverter"))
            }
        }
    }

    /// Rotor inertia, kg m^2.
    pub fn inertia_kg_m2(&self) -> f64 {
        match self {
            MachineParams::SeparatelyExcitedDc { dc, .. } => dc.inertia_kg_m2,
            MachineParams::Pmsm { pmsm, .. } => pmsm.inertia_kg_m2,
            MachineParams::Bldc { bldc, .. } => bldc.inertia_kg_m2,
        }
    }

    /// The longest inner step that integrates this machine and its current
    /// loops stably and accurately, s: half its fastest electrical time
    /// constant (RK4's error there is below 1e-3 per step), and a current
    /// loop that moves at most half a radian of its bandwidth per step.
    pub fn max_inner_step_s(&self) -> f64 {
        let (tau, loop_hz) = match self {
            MachineParams::SeparatelyExcitedDc { dc, chopper } => (
                (dc.armature_inductance_h / dc.armature_resistance_ohm.at(0.0))
                    .min(dc.field_inductance_h / dc.field_resistance_ohm),
                chopper.armature_loop_hz.max(chopper.field_loop_hz),
            ),
            MachineParams::Pmsm { pmsm, inverter } => (
                pmsm.d_inductance_h.min(pmsm.q_inductance_h) / pmsm.stator_resistance_ohm,
                inverter.current_loop_hz,
            ),
            MachineParams::Bldc { bldc, inverter } => (
                bldc.phase_inductance_h / bldc.phase_resistance_ohm,
                inverter.current_loop_hz,
            ),
        };
        (0.5 * tau).min(0.5 / (2.0 * std::f64::consts::PI * loop_hz))
    }

    /// The bandwidth of the loop that sets the torque (DC: the armature
    /// current's; PMSM and BLDC: the phase currents'), Hz.
    pub fn current_loop_hz(&self) -> f64 {
        match self {
            MachineParams::SeparatelyExcitedDc { chopper, .. } => chopper.armature_loop_hz,
            MachineParams::Pmsm { inverter, .. } => inverter.current_loop_hz,
            MachineParams::Bldc { inverter, .. } => inverter.current_loop_hz,
        }
    }

    /// The inner step used when the scenario gives none, s.
    pub fn default_inner_step_s(&self) -> f64 {
        match self {
            MachineParams::SeparatelyExcitedDc { .. } => 1e-3,
            MachineParams::Pmsm { .. } | MachineParams::Bldc { .. } => 1e-4,
        }
    }

    /// Conversion efficiency of the machine's converter (chopper or inverter).
    pub fn converter_efficiency(&self) -> f64 {
        match self {
            MachineParams::SeparatelyExcitedDc { chopper, .. } => chopper.efficiency,
            MachineParams::Pmsm { inverter, .. } => inverter.efficiency,
            MachineParams::Bldc { inverter, .. } => inverter.efficiency,
        }
    }

    /// Largest steady shaft torque of sign `sign` (motoring +1, generating
    /// -1) at speed `w` from a supply of `supply_v` volts, N m (>= 0).
    pub fn steady_envelope(&self, supply_v: f64, w: f64, sign: f64) -> f64 {
        match self {
            MachineParams::SeparatelyExcitedDc { dc, chopper } => {
                let l = chopper.steady_limits(supply_v);
                if sign > 0.0 {
                    dc.max_torque(w, &l)
                } else {
                    dc.max_generating_torque(w, &l)
                }
            }
            MachineParams::Pmsm { pmsm, inverter } => {
                pmsm.shaft_envelope(inverter, w, supply_v * pmsm::FRAC_1_SQRT_3, sign)
            }
            MachineParams::Bldc { bldc, inverter } => {
                bldc.shaft_envelope(inverter, w, supply_v, sign)
            }
        }
    }

    /// Steady electrical power at shaft torque `t` (negative generating)
    /// and speed `w`, or None beyond the limits, W: DC with the least-loss
    /// field current, PMSM with the least current (MTPA, field weakening
    /// where the voltage limit binds).
    pub fn steady_power(&self, supply_v: f64, t: f64, w: f64) -> Option<f64> {
        match self {
            MachineParams::SeparatelyExcitedDc { dc, chopper } => dc
                .steady_state(t, w, &chopper.steady_limits(supply_v))
                .map(|p| p.elec_w),
            MachineParams::Pmsm { pmsm, inverter } => {
                pmsm.steady_power(inverter, t, w, supply_v * pmsm::FRAC_1_SQRT_3)
            }
            MachineParams::Bldc { bldc, inverter } => bldc.steady_power(inverter, t, w, supply_v),
        }
    }

    /// The steady-state efficiency map at a supply of `supply_v` volts (the
    /// machine alone; the converter's efficiency applies on top).
    pub fn efficiency_map(
        &self,
        supply_v: f64,
        max_speed_rad_s: f64,
        speeds: usize,
        torques: usize,
    ) -> crate::components::machine::dc_machine::MachineMap {
        crate::components::machine::dc_machine::steady_map(
            |w| self.steady_envelope(supply_v, w, 1.0),
            |t, w| self.steady_power(supply_v, t, w),
            max_speed_rad_s,
            speeds,
            torques,
        )
    }

    /// The steady-state loss grid at the same operating points, over signed
    /// torque and from standstill, with the drag at zero torque.
    pub fn loss_grid(
        &self,
        supply_v: f64,
        max_speed_rad_s: f64,
        speeds: usize,
        torques: usize,
    ) -> crate::components::machine::dc_machine::LossGrid {
        crate::components::machine::dc_machine::steady_loss_grid(
            |w| self.steady_envelope(supply_v, w, 1.0),
            |w| self.steady_envelope(supply_v, w, -1.0),
            |t, w| self.steady_power(supply_v, t, w),
            max_speed_rad_s,
            speeds,
            torques,
        )
    }

    /// The machine's top speed, rad/s (its `max_speed_rpm`), if given.
    pub fn max_speed_rad_s(&self) -> Option<f64> {
        match self {
            MachineParams::SeparatelyExcitedDc { dc, .. } => dc.max_speed_rad_s,
            MachineParams::Pmsm { pmsm, .. } => pmsm.max_speed_rad_s,
            MachineParams::Bldc { bldc, .. } => bldc.max_speed_rad_s,
        }
    }

    /// The quasi-static engine's motor this machine gives at steady state
    /// from a supply of `supply_v` volts, mapped from standstill to
    /// `max_speed_rad_s` over `grid`: its envelope as peak torque, peak
    /// power and top speed, its rotor inertia, its converter's efficiency,
    /// and its losses as a loss map (which, unlike an efficiency map, holds
    /// the drag at zero torque) or an efficiency map. An error when the
    /// limits allow no torque at the lowest speed.
    pub fn quasi_static_motor(
        &self,
        supply_v: f64,
        max_speed_rad_s: f64,
        grid: MapGrid,
    ) -> Result<MotorParams, ParamError> {
        use crate::components::machine::dc_machine::{
            loss_grid_speeds, loss_grid_with_peaks, map_speeds, map_torques,
        };
        grid.validate()?;
        check_top_speed(Some(max_speed_rad_s))?;
        let no_torque = || {
            ParamError::new(
                "machine",
                format!(
                    "at {supply_v:.1} V the limits allow no torque at the lowest speed of the map; check the supply and the controller's current limits"
                ),
            )
        };
        // The envelope over the efficiency map's speeds gives the motor's
        // peaks either way; only an efficiency map needs its whole grid (a
        // loss map solves its own grid of steady states).
        let (speed_rad_s, envelope, losses) = match grid.losses {
            MapKind::LossMap => {
                let speeds = map_speeds(max_speed_rad_s, grid.speeds);
                let envelope: Vec<f64> = speeds
                    .iter()
                    .map(|&w| self.steady_envelope(supply_v, w, 1.0))
                    .collect();
                let peak = envelope.iter().fold(0.0f64, |a, &b| a.max(b));
                // The efficiency map's first cell: its lowest torque at its lowest speed.
                let lowest = map_torques(peak, grid.torques)[0];
                if self.steady_power(supply_v, lowest, speeds[0]).is_none() {
                    return Err(no_torque());
                }
                // The loss grid's peaks over its speeds, standstill and the
                // envelope's speeds: the motoring envelope is not solved again.
                let motoring = [self.steady_envelope(supply_v, 0.0, 1.0)]
                    .into_iter()
                    .chain(envelope.iter().copied())
                    .fold(0.0f64, f64::max);
                let generating = loss_grid_speeds(max_speed_rad_s, grid.speeds)
                    .iter()
                    .map(|&w| self.steady_envelope(supply_v, w, -1.0))
                    .fold(0.0f64, f64::max);
                let g = loss_grid_with_peaks(
                    (motoring, generating),
                    |t, w| self.steady_power(supply_v, t, w),
                    max_speed_rad_s,
                    grid.speeds,
                    grid.torques,
                );
                let losses = MotorLosses::LossMap {
                    speed_rad_s: g.speed_rad_s,
                    torque_nm: g.torque_nm,
                    loss_w: g.loss_w,
                };
                (speeds, envelope, losses)
            }
            MapKind::EfficiencyMap => {
                let map = self.efficiency_map(supply_v, max_speed_rad_s, grid.speeds, grid.torques);
                let rows = map.filled().ok_or_else(no_torque)?;
                let losses = MotorLosses::EfficiencyMap {
                    speed_rad_s: map.speed_rad_s.clone(),
                    torque_nm: map.torque_nm,
                    efficiency: rows,
                };
                (map.speed_rad_s, map.envelope_torque_nm, losses)
            }
        };
        let peak_torque_nm = envelope.iter().fold(0.0f64, |a, &b| a.max(b));
        let peak_power_w = envelope
            .iter()
            .zip(&speed_rad_s)
            .fold(0.0f64, |a, (t, w)| a.max(t * w));
        let top = speed_rad_s
            .iter()
            .zip(&envelope)
            .filter(|(_, t)| **t > 0.0)
            .map(|(w, _)| *w)
            .fold(0.0f64, f64::max);
        let motor = MotorParams {
            peak_torque_nm,
            peak_power_w,
            max_speed_rad_s: top,
            regen_peak_torque_nm: None,
            regen_peak_power_w: None,
            inertia_kg_m2: self.inertia_kg_m2(),
            inverter_efficiency: self.converter_efficiency(),
            losses,
        };
        motor.validate().map_err(|e| {
            ParamError::new(
                "machine",
                format!("the map derived from the machine is not a valid motor: {e}"),
            )
        })?;
        Ok(motor)
    }

    /// [`MachineParams::quasi_static_motor`], remembered for the last
    /// machines, supplies and top speeds this process derived: a sweep or
    /// a Monte-Carlo study reloads its vehicle for every run, and a map
    /// costs about as many instructions as fifty quasi-static UDDS runs.
    pub fn quasi_static_motor_memo(
        &self,
        supply_v: f64,
        max_speed_rad_s: f64,
        grid: MapGrid,
    ) -> Result<MotorParams, ParamError> {
        use std::sync::Mutex;
        /// The most maps kept: a study varies a few machines at most.
        const KEPT: usize = 32;
        static DERIVED: Mutex<Vec<(String, MotorParams)>> = Mutex::new(Vec::new());
        // Debug prints every f64 so that it reads back exactly: equal keys
        // are equal machines.
        let key = format!(
            "{self:?} {} {} {grid:?}",
            supply_v.to_bits(),
            max_speed_rad_s.to_bits()
        );
        if let Ok(kept) = DERIVED.lock() {
            if let Some((_, m)) = kept.iter().find(|(k, _)| *k == key) {
                return Ok(m.clone());
            }
        }
        let motor = self.quasi_static_motor(supply_v, max_speed_rad_s, grid)?;
        if let Ok(mut kept) = DERIVED.lock() {
            if kept.len() >= KEPT {
                kept.remove(0);
            }
            kept.push((key, motor.clone()));
        }
        Ok(motor)
    }

    /// What bounds the map, in words.
    pub fn limits_text(&self, supply_v: f64) -> String {
        match self {
            MachineParams::SeparatelyExcitedDc { chopper, .. } => format!(
                "{supply_v} V supply, {} A armature, {} A field; the field current at each point is the one that loses least",
                chopper.max_armature_a, chopper.max_field_a
            ),
            MachineParams::Pmsm { inverter, .. } => format!(
                "{supply_v} V supply, {} A phase current; the least current at each point (MTPA, field weakening at the voltage limit)",
                inverter.max_current_a
            ),
            MachineParams::Bldc { inverter, .. } => format!(
                "{supply_v} V supply, {} A line current, six-step commutation",
                inverter.max_current_a
            ),
        }
    }
}

/// A machine's `max_speed_rpm`, when given: 100 to 50 000 rpm.
pub(crate) fn check_top_speed(max_speed_rad_s: Option<f64>) -> Checked {
    match max_speed_rad_s {
        Some(w) => crate::util::check::in_range(
            "max_speed_rpm",
            w * crate::util::units::RPM_PER_RAD_S,
            100.0,
            50_000.0,
        ),
        None => Ok(()),
    }
}

/// The grid of a quasi-static map derived from a machine.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapGrid {
    /// Points along speed and along torque.
    pub speeds: usize,
    /// Points along torque.
    pub torques: usize,
    /// Which form of quasi-static loss model the map takes.
    pub losses: MapKind,
}

/// How a derived map holds the machine's losses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapKind {
    /// Loss power over speed x torque (holds the drag at zero torque).
    LossMap,
    /// Efficiency over speed x torque.
    EfficiencyMap,
}

impl MapGrid {
    /// The grid a vehicle's quasi-static motor is derived on: 24 speeds x 20
    /// torques each way. Finer grids move ECE-15 and UDDS battery energy of
    /// the bundled machines by less than 0.2 % (docs/dynamic.md).
    pub const VEHICLE: MapGrid = MapGrid {
        speeds: 24,
        torques: 20,
        losses: MapKind::LossMap,
    };

    /// The sizes a caller may ask for: 2 to 60 each way.
    pub fn validate(&self) -> Checked {
        for (key, n) in [("speeds", self.speeds), ("torques", self.torques)] {
            if !(2..=60).contains(&n) {
                return Err(ParamError::new(key, format!("{n}: allowed 2 to 60")));
            }
        }
        Ok(())
    }
}

/// What the battery can give and take during a record step, at the
/// machine's converter (the auxiliary loads taken off), W (both >= 0).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Budget {
    pub discharge_w: f64,
    pub charge_w: f64,
}

/// The battery's budget as a bound on electromagnetic torque `t` at speed
/// `w` through a converter of efficiency `eta` (copper losses aside): the
/// torque within it and the limit that held it, if any.
#[inline]
pub(crate) fn budget_torque(t: f64, w: f64, eta: f64, b: &Budget) -> (f64, Limit) {
    if w <= 1e-3 {
        return (t, Limit::None);
    }
    let (t_hi, t_lo) = (eta * b.discharge_w / w, -b.charge_w / (eta * w));
    if t > t_hi {
        (t_hi, Limit::BatteryDischarge)
    } else if t < t_lo {
        (t_lo, Limit::RegenBattery)
    } else {
        (t, Limit::None)
    }
}

/// A controller's output for one inner step.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Control {
    /// The machine's two terminal voltages (DC: armature, field), V.
    pub u: [f64; 2],
    /// The converter's duties (or modulation), 0..1.
    pub duty: [f64; 2],
    /// What held the current below the request, if anything.
    pub limit: Limit,
}

/// A controller's references for one driver step: two values the current
/// loops regulate to (their meaning is the drive's), and what they give.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Refs {
    pub values: [f64; 2],
    /// The shaft torque the references give, within the limits, N m (the
    /// brake blending gives the friction brakes what it falls short by).
    pub torque_nm: f64,
    /// What held the references below the request, if anything.
    pub limit: Limit,
}

/// One machine and its controller, as the engine drives them: two
/// electrical states, two terminal voltages, a torque.
pub(crate) trait Drive {
    /// Names of the time-series columns of the two states, the two
    /// voltages and the two duties, in that order.
    const COLUMNS: [&'static str; 6];
    const NAME: &'static str;
    /// Largest motoring and generating shaft torque at speed `w`, N m (>= 0).
    fn envelope(&self, w: f64) -> (f64, f64);
    /// The references for shaft torque `shaft_torque` at speed `w` (rad/s),
    /// within the limits (once per driver step).
    fn reference(&mut self, x: [f64; 2], w: f64, shaft_torque: f64, v_bus: f64, b: &Budget)
        -> Refs;
    /// The voltages that drive the currents toward the references (each inner step).
    fn regulate(&mut self, x: [f64; 2], r: &Refs, w: f64, v_bus: f64, h: f64) -> Control;
    /// Time derivatives of the two states at speed `w` under voltages `u`.
    fn current_derivatives(&self, x: [f64; 2], u: [f64; 2], w: f64) -> [f64; 2];
    /// Electromagnetic torque, N m.
    fn torque(&self, x: [f64; 2]) -> f64;
    /// Electrical power into the machine's terminals, W.
    fn terminal_power(&self, x: [f64; 2], u: [f64; 2]) -> f64;
    fn copper_loss(&self, x: [f64; 2]) -> f64;
    /// Friction (and iron) torque against the rotor at `w`, N m.
    fn drag_torque(&self, w: f64) -> f64;
    /// Energy in the inductances, J.
    fn stored_energy(&self, x: [f64; 2]) -> f64;
    fn converter_efficiency(&self) -> f64;
    fn current_amplitude(&self, x: [f64; 2]) -> f64;
    /// Advance the controller's own slow states (thermal ratings) by `h`.
    fn after_step(&mut self, x: [f64; 2], h: f64);
    /// The copper's resistances times `factor` (its temperature, from the
    /// thermal network); the controller keeps its calibration and gains.
    fn set_copper_factor(&mut self, factor: f64);
}

/// Grid sizes of a controller's calibration.
const CALIBRATION_SPEEDS: usize = 41;
const CALIBRATION_TORQUES: usize = 41;

/// A controller's calibration, computed once per run from the machine's
/// steady state: the motoring and generating envelopes over speed (from 0
/// to the top speed) and one reference quantity (the DC field current, the
/// PMSM's d current) over torque x speed. Read in constant time.
pub(crate) struct Calibration {
    top_speed: f64,
    motoring: UniformTable,
    generating: UniformTable,
    reference: UniformGrid,
}

impl Calibration {
    /// `motoring(w)` and `generating(w)` the largest torques (>= 0) at
    /// speed w; `reference(t, w)` the reference for torque t (negative
    /// braking), None beyond the limits, where the table holds the value of
    /// the nearest feasible torque toward zero at that speed (`fallback`
    /// where not even zero torque is).
    pub fn new(
        top_speed: f64,
        motoring: impl Fn(f64) -> f64,
        generating: impl Fn(f64) -> f64,
        reference: impl Fn(f64, f64) -> Option<f64>,
        fallback: f64,
    ) -> Self {
        let dw = top_speed / (CALIBRATION_SPEEDS - 1) as f64;
        let speeds: Vec<f64> = (0..CALIBRATION_SPEEDS).map(|k| dw * k as f64).collect();
        let mot: Vec<f64> = speeds.iter().map(|&w| motoring(w)).collect();
        let gen: Vec<f64> = speeds.iter().map(|&w| generating(w)).collect();
        let peak = mot.iter().chain(&gen).fold(1.0f64, |a, &b| a.max(b));
        let dt = 2.0 * peak / (CALIBRATION_TORQUES - 1) as f64;
        let torque = |k: usize| -peak + dt * k as f64;
        let zero = CALIBRATION_TORQUES / 2;
        let mut z = vec![vec![fallback; CALIBRATION_SPEEDS]; CALIBRATION_TORQUES];
        // Indexed: each cell reads the one next to it toward zero torque.
        #[allow(clippy::needless_range_loop)]
        for (wi, &w) in speeds.iter().enumerate() {
            let at_zero = reference(0.0, w).unwrap_or(fallback);
            z[zero][wi] = at_zero;
            let mut last = at_zero;
            for ti in (zero + 1)..CALIBRATION_TORQUES {
                last = reference(torque(ti), w).unwrap_or(last);
                z[ti][wi] = last;
            }
            last = at_zero;
            for ti in (0..zero).rev() {
                last = reference(torque(ti), w).unwrap_or(last);
                z[ti][wi] = last;
            }
        }
        Calibration {
            top_speed,
            motoring: UniformTable::new(0.0, dw, mot),
            generating: UniformTable::new(0.0, dw, gen),
            reference: UniformGrid::new(0.0, dw, -peak, dt, &z),
        }
    }

    /// Largest motoring and generating torque at `w`. No motoring past the
    /// top speed: a governor tapers the envelope to zero over its last 2 %,
    /// so the speed settles there instead of the torque chattering on and off.
    #[inline]
    pub fn envelope(&self, w: f64) -> (f64, f64) {
        let w = w.abs();
        let governor = ((self.top_speed - w) / (0.02 * self.top_speed)).clamp(0.0, 1.0);
        (governor * self.motoring.at(w), self.generating.at(w))
    }

    #[inline]
    pub fn reference(&self, torque: f64, w: f64) -> f64 {
        self.reference.at(w, torque)
    }
}
