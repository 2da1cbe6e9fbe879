//! What both engines share in a run: the set-up (the pack's state, the
//! thermal network and its totals, the varying loads, the grade, the time
//! series with its columns and initial row, the totals), the per-step
//! record that feeds both the totals and the time series, the thermal
//! step, and the close into a summary. An engine only says how its vehicle
//! moves within a step.

use crate::components::battery::BatteryState;
use crate::components::environment::Environment;
use crate::components::suspension::PitchState;
use crate::components::thermal::{Air, ThermalParams, ThermalState, BATTERY};
use crate::components::vehicle::VehicleParams;
use crate::cycle::{Cycle, GradeProfile};
use crate::engine::accounting::{
    initial_thermal_row, RunEnd, StepRecord, ThermalTotals, Totals, TyreTotals, VaryingLoads,
};
use crate::engine::options::SimOptions;
use crate::engine::results::{
    Summary, ThermalRow, TimeSeries, CABIN_COLUMNS, PITCH_COLUMNS, THERMAL_COLUMNS, TYRE_COLUMNS,
};

/// What an engine asks of the chassis at set-up.
pub(crate) struct Setup<'a> {
    /// The thermal network the run steps (None: the engine leaves it out).
    pub thermal: Option<&'a ThermalParams>,
    /// Whether the run records the tyres' columns, and the pitch's after them.
    pub tyres: bool,
    pub pitch: bool,
    /// The engine's own columns, first among the extra ones.
    pub engine_columns: &'a [&'static str],
    /// Rows to reserve for the time series.
    pub rows: usize,
    /// Wheel radius (m) and gear ratio, for the columns derived on read.
    pub radius_m: f64,
    pub gear_ratio: f64,
}

/// A run's shared state, from set-up to summary. `EXTRAS` false compiles
/// the optional models (thermal network, cabin, scheduled loads, tyres) out
/// of the step: a run without them runs the loop it had before there were any.
pub(crate) struct Chassis<'a, const EXTRAS: bool> {
    pub v: &'a VehicleParams,
    pub env: &'a Environment,
    cycle: &'a Cycle,
    pub thermal: Option<&'a ThermalParams>,
    pub heat: Option<ThermalState>,
    pub th: ThermalTotals,
    /// The pack is the thermal network's battery node.
    couples_battery: bool,
    pub loads: VaryingLoads<'a>,
    pub tyre_totals: TyreTotals,
    air_density: f64,
    /// The pack's open-circuit voltage at the start, V.
    pub first_ocv_v: f64,
}

impl<'a, const EXTRAS: bool> Chassis<'a, EXTRAS> {
    pub fn new(
        v: &'a VehicleParams,
        env: &'a Environment,
        cycle: &'a Cycle,
        opts: &SimOptions,
        setup: Setup<'a>,
    ) -> (Self, StepLog, BatteryState) {
        let state = v.battery.initial_state(env.ambient_temp_k);
        let pack_heat = v.battery.thermal.as_ref().map(|p| (p, state.temperature_k));
        let heat = setup
            .thermal
            .map(|t| t.initial_state(env.ambient_temp_k, pack_heat));
        let th = match (setup.thermal, &heat) {
            (Some(t), Some(h)) => ThermalTotals::new(t, h),
            _ => ThermalTotals::default(),
        };
        let loads = VaryingLoads::new(v, env);
        // Columns of the optional models, in the order their values are pushed.
        let mut extra = setup.engine_columns.to_vec();
        if setup.thermal.is_some() {
            extra.extend(THERMAL_COLUMNS);
        }
        if loads.has_cabin() {
            extra.extend(CABIN_COLUMNS);
        }
        if setup.tyres {
            extra.extend(TYRE_COLUMNS);
            if setup.pitch {
                extra.extend(PITCH_COLUMNS);
            }
        }
        let ts = opts.record_timeseries.then(|| {
            TimeSeries::with_rows(setup.rows, setup.radius_m, setup.gear_ratio)
                .with_extra_columns(extra)
        });
        let first_ocv_v = v.battery.ocv_at(state.soc);
        let chassis = Chassis {
            v,
            env,
            cycle,
            thermal: setup.thermal,
            couples_battery: setup.thermal.is_some() && v.pack_on_cooling_loop(),
            heat,
            th,
            loads,
            tyre_totals: TyreTotals::default(),
            air_density: env.air_density(),
            first_ocv_v,
        };
        let log = StepLog {
            acc: Totals::new(first_ocv_v, opts.trace_tolerance_mps),
            ts,
        };
        (chassis, log, state)
    }

    /// The time series' first row: the initial state (`s`, on the road's
    /// first grade) at the first sample's speed, nothing flowing yet;
    /// `engine_extra` the engine's own columns, `tyres` the driven axle's
    /// load at rest and the body's pitch (with tyres, and a suspension).
    pub fn record_initial(
        &self,
        log: &mut StepLog,
        s: &BatteryState,
        grade: f64,
        engine_extra: &[f64],
        tyres: Option<(f64, Option<PitchState>)>,
    ) {
        let (time, trace) = (self.cycle.time_s(), self.cycle.speed_mps());
        let Some(ts) = log.ts.as_mut() else { return };
        ts.push(
            StepRecord::initial(
                time[0],
                trace[0],
                grade,
                self.first_ocv_v,
                s.temperature_k,
                s.soc,
            )
            .stored_row(),
        );
        if !engine_extra.is_empty() {
            ts.push_extra(engine_extra);
        }
        if let (Some(t), Some(h)) = (self.thermal, &self.heat) {
            ts.push_extra(&initial_thermal_row(t, h));
        }
        if let Some(row) = self.loads.initial_cabin_row() {
            ts.push_extra(&row);
        }
        if let Some((load, pitch)) = tyres {
            log.record_tyres(0.0, load, 0.0, pitch);
        }
    }

    /// The thermal network's hold on the step as it starts: (copper
    /// resistance factor, torque derating, pump and fan load in W).
    #[inline(always)]
    pub fn coupling(&self) -> Option<(f64, f64, f64)> {
        if !EXTRAS {
            return None;
        }
        match (self.thermal, &self.heat) {
            (Some(t), Some(h)) => Some(t.coupling(h)),
            _ => None,
        }
    }

    /// Advance the thermal network over a step with the step's mean heat
    /// (motor, inverter, the pack's loss), the air's speed over the vehicle
    /// and the derating the step ran with; the pack on the loop takes the
    /// network's battery node's temperature. The network's row, if any.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn thermal_step(
        &mut self,
        s: &mut BatteryState,
        motor_w: f64,
        inverter_w: f64,
        battery_loss_w: f64,
        air_speed_mps: f64,
        derate: f64,
        dt: f64,
    ) -> Option<ThermalRow> {
        if !EXTRAS {
            return None;
        }
        let (Some(t), Some(h)) = (self.thermal, self.heat.as_mut()) else {
            return None;
        };
        let row = self.th.advance(
            t,
            h,
            [
                motor_w,
                inverter_w,
                if self.couples_battery {
                    battery_loss_w
                } else {
                    0.0
                },
            ],
            Air {
                speed_mps: air_speed_mps,
                temp_k: self.env.ambient_temp_k,
                density: self.air_density,
            },
            derate,
            dt,
        );
        if self.couples_battery {
            s.temperature_k = h.temp_k[BATTERY];
        }
        Some(row)
    }

    /// Close the run: the constant and scheduled loads, the thermal
    /// network's totals and the summary, with what only the engine knows.
    pub fn close(
        mut self,
        log: StepLog,
        s: &BatteryState,
        end: EngineEnd,
    ) -> (Summary, Option<TimeSeries>) {
        let v = self.v;
        let duration = self.cycle.duration_s();
        // Constant loads over the whole run, and the pump and fan.
        let aux_j = self
            .loads
            .total_j(end.constant_aux_w * duration + self.th.pump_j + self.th.fan_j);
        let mut aux_by_load = self.loads.by_load(v, self.env, duration);
        if let (Some(t), Some(h)) = (self.thermal, &self.heat) {
            self.th.close(t, h, &mut aux_by_load);
        }
        let summary = log.acc.summary(RunEnd {
            vehicle: v,
            cycle: self.cycle,
            env: self.env,
            distance_m: end.distance_m,
            trace_distance_m: end.trace_distance_m,
            followed_trace: end.followed_trace,
            kinetic_j: end.kinetic_j,
            aux_j,
            aux_by_load_j: aux_by_load,
            other_stored_j: end.other_stored_j,
            battery: s,
            thermal: self.heat.map(|h| self.th.summary(&h)),
            tyres: end.tyres.then_some(self.tyre_totals),
        });
        (summary, log.ts)
    }
}

/// What a run records step by step: the totals and the time series (apart
/// from the chassis, so the loop keeps the totals in registers).
pub(crate) struct StepLog {
    pub acc: Totals,
    pub ts: Option<TimeSeries>,
}

impl StepLog {
    /// One recorded step: added to the totals and, with its extra columns
    /// (the engine's, the thermal network's, the cabin's), to the time
    /// series; the tyres' follow ([`StepLog::record_tyres`]).
    #[inline(always)]
    pub fn record<const EXTRAS: bool>(
        &mut self,
        r: &StepRecord,
        engine_extra: &[f64],
        thermal_row: Option<&ThermalRow>,
        cabin_row: Option<&[f64; CABIN_COLUMNS.len()]>,
    ) {
        self.acc.add(r);
        if let Some(ts) = self.ts.as_mut() {
            ts.push(r.stored_row());
            if !engine_extra.is_empty() {
                ts.push_extra(engine_extra);
            }
            if !EXTRAS {
                return;
            }
            if let Some(row) = thermal_row {
                ts.push_extra(row);
            }
            if let Some(row) = cabin_row {
                ts.push_extra(row);
            }
        }
    }

    /// The tyres' columns of the step just recorded, the last of its extra
    /// ones: the slip ratio, the driven axle's load (N), the slip's loss (W)
    /// and, on a suspension, the body's pitch. (A call of its own, behind
    /// the engine's test for tyres: a run without them does no work for it.)
    #[inline(always)]
    pub fn record_tyres(&mut self, slip: f64, load_n: f64, slip_w: f64, pitch: Option<PitchState>) {
        let Some(ts) = self.ts.as_mut() else { return };
        ts.push_extra(&[slip, load_n, slip_w]);
        if let Some(p) = pitch {
            ts.push_extra(&[p.angle_rad, p.rate_rad_s]);
        }
    }
}

/// The road's grade over distance: the environment's constant one, or the cycle's.
pub(crate) struct Road<'a> {
    constant: Option<GradeProfile>,
    cycle: &'a Cycle,
}

impl<'a> Road<'a> {
    pub fn new(env: &Environment, cycle: &'a Cycle) -> Self {
        Road {
            constant: env.grade_pct.map(|g| GradeProfile::Constant(g / 100.0)),
            cycle,
        }
    }

    pub fn grade(&self) -> &GradeProfile {
        self.constant.as_ref().unwrap_or(self.cycle.grade())
    }
}

/// What only the engine knows at a run's end.
pub(crate) struct EngineEnd {
    pub distance_m: f64,
    pub trace_distance_m: f64,
    pub followed_trace: bool,
    /// Change of the body's kinetic energy (with the rotating parts), J.
    pub kinetic_j: f64,
    /// The constant auxiliary load, W.
    pub constant_aux_w: f64,
    /// Change of energy held elsewhere (the dynamic machine's inductances), J.
    pub other_stored_j: f64,
    /// Whether the run had tyres (their totals go in the summary).
    pub tyres: bool,
}
