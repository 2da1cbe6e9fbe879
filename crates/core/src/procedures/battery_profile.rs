//! Stand-alone battery runs: a pack on a current or power profile, as on a
//! test bench (constant-current discharge to cut-off, pulse trains, HPPC, or
//! a logged profile).

use serde::Serialize;

use crate::components::battery::{BatteryParams, BatteryState};
use crate::util::units::ZERO_CELSIUS_K;

/// What a profile prescribes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Demand {
    /// Pack current, A (positive discharging).
    Current,
    /// Pack terminal power, W (positive discharging).
    Power,
}

/// A piecewise-constant profile: `value[i]` holds from `time_s[i]` until
/// `time_s[i + 1]`, the last value until `end_s`.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// What the profile's values are: current or power.
    pub demand: Demand,
    /// When each value starts, s (increasing from 0).
    pub time_s: Vec<f64>,
    /// The values: A, or W (positive discharging).
    pub value: Vec<f64>,
    /// When the profile ends, s.
    pub end_s: f64,
}

impl Profile {
    /// One value from 0 until `end_s`.
    pub fn constant(demand: Demand, value: f64, end_s: f64) -> Self {
        Profile {
            demand,
            time_s: vec![0.0],
            value: vec![value],
            end_s,
        }
    }

    /// `count` pulses of `on_s` seconds at `current_a`, each followed by `off_s` of rest.
    pub fn pulse_train(current_a: f64, on_s: f64, off_s: f64, count: usize) -> Self {
        let mut time_s = Vec::with_capacity(2 * count);
        let mut value = Vec::with_capacity(2 * count);
        for k in 0..count {
            let t0 = k as f64 * (on_s + off_s);
            time_s.extend([t0, t0 + on_s]);
            value.extend([current_a, 0.0]);
        }
        Profile {
            demand: Demand::Current,
            time_s,
            value,
            end_s: count as f64 * (on_s + off_s),
        }
    }

    /// A hybrid pulse power characterisation: at each SOC level from full down
    /// in steps of `soc_step`, rest `rest_s`, a 10 s discharge pulse at 1 C, 40 s
    /// rest, a 10 s charge pulse at 0.75 C (not at the first, full level, where
    /// it would overcharge), 40 s rest, then a discharge at about 1 C, for a
    /// whole number of seconds, that brings the level down by exactly
    /// `soc_step`. `capacity_ah` is the pack's.
    pub fn hppc(capacity_ah: f64, soc_step: f64, levels: usize, rest_s: f64) -> Self {
        let one_c = capacity_ah;
        let mut time_s = Vec::new();
        let mut value = Vec::new();
        let mut t = 0.0;
        let mut push = |d: f64, i: f64, t: &mut f64| {
            time_s.push(*t);
            value.push(i);
            *t += d;
        };
        for level in 0..levels {
            let charge = if level == 0 { 0.0 } else { 0.75 };
            push(rest_s, 0.0, &mut t);
            push(10.0, one_c, &mut t);
            push(40.0, 0.0, &mut t);
            push(10.0, -charge * one_c, &mut t);
            push(40.0, 0.0, &mut t);
            // The pulses took out a net (10 - 10 x charge) s worth of 1 C; the step takes the rest.
            let net_s = 10.0 * (1.0 - charge);
            let seconds = (soc_step * 3600.0).round().max(1.0);
            push(
                seconds,
                one_c * (soc_step * 3600.0 - net_s) / seconds,
                &mut t,
            );
        }
        push(rest_s, 0.0, &mut t);
        Profile {
            demand: Demand::Current,
            time_s,
            value,
            end_s: t,
        }
    }

    /// The value in force at time `t`, with a cursor for a forward walk.
    fn at(&self, t: f64, cursor: &mut usize) -> f64 {
        while *cursor + 1 < self.time_s.len() && self.time_s[*cursor + 1] <= t {
            *cursor += 1;
        }
        self.value[*cursor]
    }
}

/// Why a stand-alone run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The profile ran to its end.
    EndOfProfile,
    /// The terminal voltage would leave the cell voltage window.
    VoltageLimit,
    /// SOC reached the usable window's bound.
    SocLimit,
}

/// Column names of a stand-alone run. Voltages are instantaneous at the end of
/// each step; power is the step's average terminal power.
pub const COLUMNS: [&str; 10] = [
    "time_s",
    "current_a",
    "voltage_v",
    "ocv_v",
    "power_w",
    "soc_pct",
    "temperature_c",
    "loss_w",
    "v_rc1_v",
    "v_rc2_v",
];

/// The totals of a stand-alone battery run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BatteryRunSummary {
    /// Time run, s.
    pub duration_s: f64,
    /// Why the run ended.
    pub stop_reason: StopReason,
    /// Charge out while discharging, A h.
    pub charge_out_ah: f64,
    /// Charge in while charging, A h.
    pub charge_in_ah: f64,
    /// Energy out of the terminals while discharging, Wh.
    pub energy_out_wh: f64,
    /// Energy into the terminals while charging, Wh.
    pub energy_in_wh: f64,
    /// Energy lost in the cells, Wh.
    pub loss_wh: f64,
    /// State of charge at the start, 0 to 1.
    pub initial_soc: f64,
    /// State of charge at the end, 0 to 1.
    pub final_soc: f64,
    /// The lowest terminal voltage, V.
    pub min_voltage_v: f64,
    /// The highest terminal voltage, V.
    pub max_voltage_v: f64,
    /// The highest cell temperature, degC.
    pub max_temperature_c: f64,
}

/// A stand-alone battery run: its rows and totals.
#[derive(Debug, Clone, PartialEq)]
pub struct BatteryRun {
    /// Rows in the order of [`COLUMNS`]; row k is the state at the end of step k (row 0: the start).
    pub rows: Vec<[f64; 10]>,
    /// The run's totals.
    pub summary: BatteryRunSummary,
}

/// A stand-alone run's settings in their allowed ranges: the step `dt_s`
/// above 0 up to 3600 s, the ambient (K) -60 to 70 degC.
pub fn check_run(dt_s: f64, ambient_k: f64) -> crate::util::check::Checked {
    use crate::util::check;
    check::above_up_to("dt", dt_s, 0.0, 3600.0)?;
    check::in_range("ambient_c", ambient_k - ZERO_CELSIUS_K, -60.0, 70.0)
}

/// Run a pack (validated params) on a profile at a fixed step `dt_s`, at an
/// ambient temperature (K). Profile breakpoints should fall on whole steps
/// for exact piecewise-constant current (each step takes the value in force
/// at its start). The run stops at the end of the profile or when the pack
/// leaves its voltage or SOC window. A profile of more steps than
/// [`crate::cycle::MAX_SAMPLES`] at `dt_s` is refused before it starts.
pub fn run(
    params: &BatteryParams,
    profile: &Profile,
    ambient_k: f64,
    dt_s: f64,
) -> Result<BatteryRun, crate::util::check::ParamError> {
    check_run(dt_s, ambient_k)?;
    let span = profile.end_s - profile.time_s[0];
    crate::cycle::axis_samples("the profile", span, dt_s)
        .map_err(|m| crate::util::check::ParamError::new("dt", m))?;
    let pack = params.pack(ambient_k)?;
    let mut s = params.initial_state(ambient_k);
    let ns = params.cells_in_series as f64;
    let row = |t: f64, i: f64, v: f64, ocv: f64, p: f64, s: &BatteryState, loss: f64| {
        [
            t,
            i,
            v,
            ocv,
            p,
            100.0 * s.soc,
            s.temperature_k - ZERO_CELSIUS_K,
            loss,
            s.v_rc[0] * ns,
            s.v_rc[1] * ns,
        ]
    };
    let ocv0 = params.ocv_at(s.soc);
    let mut rows = vec![row(0.0, 0.0, ocv0, ocv0, 0.0, &s, 0.0)];
    let mut sum = BatteryRunSummary {
        duration_s: 0.0,
        stop_reason: StopReason::EndOfProfile,
        charge_out_ah: 0.0,
        charge_in_ah: 0.0,
        energy_out_wh: 0.0,
        energy_in_wh: 0.0,
        loss_wh: 0.0,
        initial_soc: s.soc,
        final_soc: s.soc,
        min_voltage_v: ocv0,
        max_voltage_v: ocv0,
        max_temperature_c: s.temperature_k - ZERO_CELSIUS_K,
    };
    let (v_lo, v_hi) = (
        params.cell_min_voltage_v * ns,
        params.cell_max_voltage_v * ns,
    );
    // The largest charge current a full pack takes as a trickle: C/100.
    let trickle_a = params.capacity_c() / 3600.0 / 100.0;
    let mut cursor = 0;
    let steps = ((profile.end_s - profile.time_s[0]) / dt_s)
        .round()
        .max(0.0) as usize;
    for k in 0..steps {
        let t0 = profile.time_s[0] + k as f64 * dt_s;
        let demand = profile.at(t0 + 1e-9 * dt_s, &mut cursor);
        let now = pack.now(&s, dt_s);
        let mut op = match profile.demand {
            Demand::Power => pack.operate(&now, demand),
            Demand::Current => {
                let line = if demand >= 0.0 {
                    now.discharge
                } else {
                    now.charge
                };
                // Same bookkeeping as a power step at the power this current gives.
                pack.operate(&now, (line.e_v - line.r_ohm * demand) * demand)
            }
        };
        let i = op.current_a;
        // A trickle of charge into a full pack (a logger's offset of a few
        // mA in a replayed bench log) does not end the run: the pack stays
        // full and the trickle becomes heat, as a full cell's side
        // reactions make it.
        let trickle = i < 0.0 && now.soc >= params.soc_max && -i <= trickle_a;
        let soc_bound = (i > 0.0 && now.soc <= params.soc_min)
            || (i < 0.0 && now.soc >= params.soc_max && !trickle);
        let mut next = s;
        pack.update(&mut next, &now, &mut op, dt_s);
        if trickle {
            // What the charge would have stored is heat instead.
            next.soc = params.soc_max;
            op.loss_w -= op.ocv_v * i;
        }
        let v_end = pack.instant_voltage(&next, i);
        if soc_bound || op.saturated || (i > 0.0 && v_end < v_lo) || (i < 0.0 && v_end > v_hi) {
            sum.stop_reason = if soc_bound {
                StopReason::SocLimit
            } else {
                StopReason::VoltageLimit
            };
            break;
        }
        s = next;
        let p = op.terminal_v * i;
        if i >= 0.0 {
            sum.charge_out_ah += i * dt_s / 3600.0;
            sum.energy_out_wh += p * dt_s / 3600.0;
        } else {
            sum.charge_in_ah -= i * dt_s / 3600.0;
            sum.energy_in_wh -= p * dt_s / 3600.0;
        }
        sum.loss_wh += op.loss_w * dt_s / 3600.0;
        sum.min_voltage_v = sum.min_voltage_v.min(v_end);
        sum.max_voltage_v = sum.max_voltage_v.max(v_end);
        sum.max_temperature_c = sum.max_temperature_c.max(s.temperature_k - ZERO_CELSIUS_K);
        sum.duration_s = t0 + dt_s - profile.time_s[0];
        let ocv_end = params.ocv_at(s.soc);
        rows.push(row(t0 + dt_s, i, v_end, ocv_end, p, &s, op.loss_w));
    }
    sum.final_soc = s.soc;
    Ok(BatteryRun { rows, summary: sum })
}
