//! The real-time road-load loop: every period it reads what the bench
//! measured, integrates the distance driven from the measured speed,
//! computes the load torque the dynamometer must apply for that speed and
//! sends it with the drive's speed reference from the cycle; it watches
//! the link and the readings and, on any fault, ramps the load torque to
//! zero and stops the bench.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use tractive_core::cycle::Cycle;
use tractive_core::util::num::quantile_sorted;
use tractive_io::Scenario;

use crate::link::Link;
use crate::protocol::{Command, Measurement, Sequence, FLAG_REGEN, FLAG_STOP, MAX_DATAGRAM};
use crate::road::{RoadEmulation, SlopeFilter};
use crate::BenchError;

/// How the loop keeps time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Pace {
    /// Each period starts at its wall-clock deadline; the loop uses the
    /// newest measurement it has (a real bench).
    RealTime,
    /// Each period starts when the bench has answered the last command: as
    /// fast as the bench answers, on the loop's own clock (a virtual bench
    /// only; faster than real time).
    Lockstep,
}

impl Pace {
    /// Every pace by its name (as settings and summaries spell it).
    pub const NAMES: [&'static str; 2] = ["real_time", "lockstep"];
}

/// Where the emulated vehicle's inertia torque, `(J_vehicle - J_bench) dw/dt`,
/// takes its acceleration from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InertiaFrom {
    /// The trace's acceleration (seed 004's own way): open loop, stable
    /// whatever the ratio of the vehicle's inertia to the bench's.
    Reference,
    /// The measured speed's, through [`SlopeFilter`]: the shaft then
    /// answers the drive as the vehicle would when it falls off the trace,
    /// but the servo's torque feeds back on the measured acceleration, and
    /// with the loop's delay that feedback is stable only while the
    /// drive's speed loop damps the shaft more than the emulated inertia
    /// excites it: about `K_p > (J_vehicle - J_bench) / window` (docs/bench.md).
    Measured,
}

impl InertiaFrom {
    /// Every source by its name (as settings and summaries spell it).
    pub const NAMES: [&'static str; 2] = ["reference", "measured"];
}

/// A setting's value by one of its [`Pace::NAMES`] or [`InertiaFrom::NAMES`].
pub fn named<T: serde::de::DeserializeOwned>(name: &str) -> Option<T> {
    serde_json::from_value(serde_json::Value::from(name)).ok()
}

/// The loop's settings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoopConfig {
    /// Loop rate, Hz (100 to 1000 for a real bench).
    pub rate_hz: f64,
    /// How it keeps time.
    pub pace: Pace,
    /// Where the inertia torque's acceleration comes from.
    pub inertia_from: InertiaFrom,
    /// The acceleration filter's window, s ([`SlopeFilter`]).
    pub slope_window_s: f64,
    /// No new measurement for this long is a lost link, s (wall clock).
    pub stale_after_s: f64,
    /// A speed reading unchanged this long while the reference moved by
    /// more than [`FROZEN_REFERENCE_CHANGE_RAD_S`] is a frozen sensor, s.
    pub frozen_after_s: f64,
    /// How long the load torque takes to ramp to zero on a fault, s.
    pub ramp_s: f64,
    /// The most load torque the dynamometer may be asked for, and the
    /// torque sensor's range, N m.
    pub max_torque_nm: f64,
    /// The fastest the shaft may turn, rad/s.
    pub max_speed_rad_s: f64,
    /// The shaft's own inertia the load leaves to the motor, kg m^2.
    pub bench_inertia_kg_m2: f64,
}

/// How far the reference must move while the speed reading stands still
/// for the reading to count as frozen, rad/s (about 5 rpm: more than any
/// encoder's resolution, less than half a second of gentle acceleration).
pub const FROZEN_REFERENCE_CHANGE_RAD_S: f64 = 0.5;

impl LoopConfig {
    /// Defaults for the scenario's vehicle: 200 Hz in real time, the
    /// inertia from the reference, a 50 ms
    /// acceleration window, a lost link after 100 ms, a frozen sensor after
    /// 0.5 s, a 0.5 s ramp, limits from the motor (its top speed plus 10 %,
    /// one and a half times its peak torque), a 0.1 kg m^2 shaft.
    pub fn for_scenario(scenario: &Scenario) -> Self {
        let m = &scenario.vehicle.motor;
        LoopConfig {
            rate_hz: DEFAULT_RATE_HZ,
            pace: Pace::RealTime,
            inertia_from: InertiaFrom::Reference,
            slope_window_s: 0.05,
            stale_after_s: 0.1,
            frozen_after_s: 0.5,
            ramp_s: 0.5,
            max_torque_nm: 1.5 * m.peak_torque_nm,
            max_speed_rad_s: 1.1 * m.max_speed_rad_s,
            bench_inertia_kg_m2: 0.1,
        }
    }

    /// Every value in its allowed range.
    pub fn validate(&self) -> Result<(), BenchError> {
        let check = BenchError::in_range;
        check("rate_hz", self.rate_hz, RATE_HZ.0, RATE_HZ.1)?;
        let period = 1.0 / self.rate_hz;
        check("slope_window_s", self.slope_window_s, 2.0 * period, 1.0)?;
        check(
            "stale_after_s",
            self.stale_after_s,
            2.0 * period,
            MAX_STALE_AFTER_S,
        )?;
        check("frozen_after_s", self.frozen_after_s, 2.0 * period, 10.0)?;
        check("ramp_s", self.ramp_s, 0.0, 5.0)?;
        check("max_torque_nm", self.max_torque_nm, 0.1, 1e5)?;
        check(
            "max_speed_rad_s",
            self.max_speed_rad_s,
            MAX_SPEED_RAD_S.0,
            MAX_SPEED_RAD_S.1,
        )?;
        check(
            "bench_inertia_kg_m2",
            self.bench_inertia_kg_m2,
            0.0,
            crate::road::MAX_BENCH_INERTIA_KG_M2,
        )
    }
}

/// The loop rate unless one is given, Hz: what a shared two-core PC holds
/// (docs/bench.md's timing table).
pub const DEFAULT_RATE_HZ: f64 = 200.0;

/// The loop rates allowed, Hz.
pub const RATE_HZ: (f64, f64) = (10.0, 2000.0);

/// The speed limits allowed, rad/s.
pub const MAX_SPEED_RAD_S: (f64, f64) = (0.1, 5e3);

/// The longest a measurement may be awaited before the link counts as
/// lost, s (at least two periods).
pub const MAX_STALE_AFTER_S: f64 = 5.0;

/// Columns of a live run's log, in order.
pub const COLUMNS: [&str; 13] = [
    "time_s",
    "speed_reference_rpm",
    "speed_rpm",
    "acceleration_rad_per_s2",
    "load_torque_nm",
    "friction_torque_nm",
    "torque_nm",
    "current_a",
    "voltage_v",
    "battery_power_w",
    "soc",
    "distance_m",
    "regen_allowed",
];

/// Why a run stopped before the cycle's end.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", content = "message", rename_all = "snake_case")]
pub enum Fault {
    /// No measurement came for longer than `stale_after_s`, or the link failed.
    LostLink(String),
    /// The speed reading stood still while the reference moved.
    FrozenSensor(String),
    /// A reading outside its range.
    OutOfRange(String),
    /// A datagram that is not a valid measurement.
    Malformed(String),
    /// A measurement whose sequence number or time stamp went back.
    Replayed(String),
    /// The load the road asks for is beyond the dynamometer's limit.
    Limit(String),
    /// The user stopped the run.
    Stopped,
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Fault::LostLink(m) => write!(f, "lost link: {m}"),
            Fault::FrozenSensor(m) => write!(f, "frozen sensor: {m}"),
            Fault::OutOfRange(m) => write!(f, "reading out of range: {m}"),
            Fault::Malformed(m) => write!(f, "malformed datagram: {m}"),
            Fault::Replayed(m) => write!(f, "replayed datagram: {m}"),
            Fault::Limit(m) => write!(f, "limit: {m}"),
            Fault::Stopped => write!(f, "stopped by the user"),
        }
    }
}

/// The loop's timing over a real-time run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Timing {
    /// Periods between successive ticks, ms: median, 99th percentile, largest.
    pub period_p50_ms: f64,
    /// See `period_p50_ms`.
    pub period_p99_ms: f64,
    /// See `period_p50_ms`.
    pub period_max_ms: f64,
    /// How late a tick started after its deadline, ms (99th percentile).
    pub late_p99_ms: f64,
    /// Ticks that started a whole period or more after their deadline.
    pub missed_deadlines: usize,
}

/// What a live run measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchSummary {
    /// The vehicle emulated.
    pub vehicle: String,
    /// The cycle driven.
    pub cycle: String,
    /// The loop's settings.
    pub config: LoopConfig,
    /// Whether the cycle ran to its end.
    pub completed: bool,
    /// The fault that stopped it, if any.
    pub fault: Option<Fault>,
    /// Loop time reached, s.
    pub duration_s: f64,
    /// Ticks run.
    pub ticks: usize,
    /// Energy out of the battery, J (from measured current and voltage; None when not measured).
    pub total_energy_j: Option<f64>,
    /// Energy into the battery, J.
    pub recovered_energy_j: Option<f64>,
    /// Out less in, J.
    pub net_energy_j: Option<f64>,
    /// Largest battery power, W (the mean over each measurement's interval).
    pub max_power_w: Option<f64>,
    /// Largest mean battery power over one of the cycle's own steps, W:
    /// what an offline run at the cycle's step reports as its peak.
    pub max_power_per_cycle_step_w: Option<f64>,
    /// Energy the emulated friction brakes took at the shaft, J.
    pub friction_brake_energy_j: f64,
    /// Distance driven (from the measured speed), km.
    pub distance_km: f64,
    /// Last SOC measured (or estimated).
    pub final_soc: f64,
    /// Largest and RMS difference between the reference and the measured speed, rpm.
    pub max_speed_error_rpm: f64,
    /// See `max_speed_error_rpm`.
    pub rms_speed_error_rpm: f64,
    /// The loop's timing (real time only).
    pub timing: Option<Timing>,
    /// What happened, in order: faults, the ramp, the stop.
    pub events: Vec<String>,
}

/// A live run: its log (one row per tick, [`COLUMNS`]) and its summary.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchRun {
    /// The rows.
    pub rows: Vec<[f64; 13]>,
    /// The summary.
    pub summary: BenchSummary,
}

/// The trace at loop time `t`: speed (m/s) and acceleration (m/s^2) of
/// the segment holding `t`, linearly interpolated.
struct Trace<'a> {
    time: &'a [f64],
    speed: &'a [f64],
    cursor: usize,
}

impl Trace<'_> {
    fn at(&mut self, t: f64) -> (f64, f64) {
        let n = self.time.len();
        while self.cursor + 2 < n && self.time[self.cursor + 1] <= t {
            self.cursor += 1;
        }
        let k = self.cursor;
        if n < 2 {
            return (self.speed.first().copied().unwrap_or(0.0), 0.0);
        }
        let (t0, t1) = (self.time[k], self.time[k + 1]);
        let a = (self.speed[k + 1] - self.speed[k]) / (t1 - t0);
        let v = self.speed[k] + a * (t.clamp(t0, t1) - t0);
        (v, if t > t1 { 0.0 } else { a })
    }
}

/// The emulated friction brakes' assist: what the drive's regeneration
/// falls short of while the trace brakes (a machine weaker than the
/// vehicle model says), as a driver pressing the brake pedal harder once
/// the vehicle runs ahead of the trace: proportional to the shaft's speed
/// beyond the reference plus [`ASSIST_DEADBAND_RAD_S`], only while the
/// trace brakes. No integral and the dead band: the drive's own speed loop
/// corrects small errors, and two integrators on one error would fight.
/// The gain, the bench's inertia times a tenth of the loop rate in rad/s,
/// keeps the assist stable with the loop's delay of one to two periods on
/// the bare shaft.
struct BrakeAssist {
    kp: f64,
}

/// The speed the shaft may run ahead of the reference before the emulated
/// brakes assist, rad/s (about 2 rpm: ten times the drive's tracking error
/// on the bench's cases).
pub const ASSIST_DEADBAND_RAD_S: f64 = 0.2;

impl BrakeAssist {
    fn new(bench_inertia: f64, rate_hz: f64) -> Self {
        BrakeAssist {
            kp: bench_inertia.max(1e-3) * 2.0 * std::f64::consts::PI * rate_hz / 10.0,
        }
    }

    fn torque(&self, braking: bool, excess_rad_s: f64) -> f64 {
        if braking {
            self.kp * (excess_rad_s - ASSIST_DEADBAND_RAD_S).max(0.0)
        } else {
            0.0
        }
    }
}

/// Running totals over the accepted measurements.
struct Totals {
    previous: Option<Measurement>,
    distance_m: f64,
    out_j: f64,
    in_j: f64,
    max_power_w: f64,
    power_measured: bool,
    friction_j: f64,
    soc: f64,
    capacity_c: f64,
    /// Energy and time within the present cycle step, and the largest
    /// mean power over a finished one.
    step_j: f64,
    step_s: f64,
    max_step_power_w: f64,
}

impl Totals {
    fn accept(&mut self, m: &Measurement, emulation: &RoadEmulation) {
        let p = m.current_a * m.voltage_v;
        if let Some(prev) = &self.previous {
            let dt = (m.time_us - prev.time_us) as f64 * 1e-6;
            self.distance_m += 0.5
                * dt
                * (emulation.road_speed(prev.speed_rad_s) + emulation.road_speed(m.speed_rad_s));
            let p0 = prev.current_a * prev.voltage_v;
            if p.is_finite() && p0.is_finite() {
                // Out and in separately, each by the trapezoid on its own part.
                self.out_j += 0.5 * dt * (p0.max(0.0) + p.max(0.0));
                self.in_j += 0.5 * dt * ((-p0).max(0.0) + (-p).max(0.0));
                self.step_j += 0.5 * dt * (p0 + p);
                self.step_s += dt;
            } else {
                self.power_measured = false;
            }
            if m.soc.is_nan() && m.current_a.is_finite() && prev.current_a.is_finite() {
                self.soc -= 0.5 * dt * (prev.current_a + m.current_a) / self.capacity_c;
            }
        }
        if p.is_finite() {
            self.max_power_w = self.max_power_w.max(p);
        }
        if m.soc.is_finite() {
            self.soc = m.soc;
        }
        self.previous = Some(*m);
    }

    /// The cycle moved on to its next step: close the present one.
    fn end_cycle_step(&mut self) {
        if self.step_s > 0.0 {
            self.max_step_power_w = self.max_step_power_w.max(self.step_j / self.step_s);
        }
        self.step_j = 0.0;
        self.step_s = 0.0;
    }
}

/// The readings' allowed ranges.
struct Ranges {
    speed: f64,
    torque: f64,
    current: f64,
    voltage: f64,
}

impl Ranges {
    fn check(&self, m: &Measurement) -> Result<(), Fault> {
        let out = |field: &str, v: f64, lo: f64, hi: f64, what: &str| {
            if v.is_nan() || (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(Fault::OutOfRange(format!(
                    "measurement {} (bench time {:.4} s): {field} = {v} is out of range; allowed {lo} to {hi} ({what})",
                    m.seq,
                    m.time_us as f64 * 1e-6
                )))
            }
        };
        out(
            "speed_rad_s",
            m.speed_rad_s,
            -self.speed,
            self.speed,
            "max_speed_rad_s",
        )?;
        out(
            "torque_nm",
            m.torque_nm,
            -self.torque,
            self.torque,
            "max_torque_nm",
        )?;
        out(
            "current_a",
            m.current_a,
            -self.current,
            self.current,
            "twice the pack's current limit",
        )?;
        out(
            "voltage_v",
            m.voltage_v,
            0.0,
            self.voltage,
            "1.5 times the pack's highest voltage",
        )
    }
}

/// Sleep until `deadline` (at once when it has passed).
fn sleep_until(deadline: Instant) {
    let now = Instant::now();
    if deadline > now {
        std::thread::sleep(deadline - now);
    }
}

/// What the loop has done when a period ends, for a live view of the run
/// (the page's HMI): the period's row of the log and the link's health.
#[derive(Debug, Clone, Copy)]
pub struct Tick<'a> {
    /// The period's row, [`COLUMNS`].
    pub row: &'a [f64; 13],
    /// Periods done, and in the whole cycle.
    pub done: usize,
    /// Periods the cycle takes at the loop's rate.
    pub of: usize,
    /// How late this period started, s (0 in lockstep).
    pub late_s: f64,
    /// Periods so far that started a whole period late.
    pub missed_deadlines: usize,
    /// Since the last measurement came, s.
    pub heard_s: f64,
    /// Energy measured out of and into the pack so far, J.
    pub energy_out_j: f64,
    /// See `energy_out_j`.
    pub energy_in_j: f64,
}

/// Run the scenario's cycle on the bench behind `link`. `stop`, when set
/// (Ctrl-C), ends the run as a fault does. The run never panics on what
/// the bench sends; every fault ramps the load to zero and stops the bench.
pub fn run(
    link: &mut dyn Link,
    scenario: &Scenario,
    config: &LoopConfig,
    stop: Option<&AtomicBool>,
) -> Result<BenchRun, BenchError> {
    run_watched(link, scenario, config, stop, &mut |_| {})
}

/// [`run`], calling `watch` at the end of every period.
pub fn run_watched(
    link: &mut dyn Link,
    scenario: &Scenario,
    config: &LoopConfig,
    stop: Option<&AtomicBool>,
    watch: &mut dyn FnMut(&Tick<'_>),
) -> Result<BenchRun, BenchError> {
    config.validate()?;
    let mut emulation = RoadEmulation::new(scenario, config.bench_inertia_kg_m2)?;
    let cycle: &Cycle = &scenario.cycle;
    let period = 1.0 / config.rate_hz;
    let ticks = tractive_core::cycle::axis_samples("the live run", cycle.duration_s(), period)
        .map_err(|m| BenchError::setting("rate_hz", m))?;
    let battery = &scenario.vehicle.battery;
    let ranges = Ranges {
        speed: config.max_speed_rad_s,
        torque: config.max_torque_nm,
        current: 2.0
            * battery
                .max_discharge_current_a
                .unwrap_or(1e4)
                .max(battery.max_charge_current_a.unwrap_or(0.0)),
        voltage: 1.5 * battery.cell_max_voltage_v * battery.cells_in_series as f64,
    };
    let mut trace = Trace {
        time: cycle.time_s(),
        speed: cycle.speed_mps(),
        cursor: 0,
    };
    let mut slope = SlopeFilter::new(
        config.slope_window_s,
        (config.slope_window_s * config.rate_hz).ceil() as usize + 2,
    );
    let assist = BrakeAssist::new(config.bench_inertia_kg_m2, config.rate_hz);
    let mut totals = Totals {
        previous: None,
        distance_m: 0.0,
        out_j: 0.0,
        in_j: 0.0,
        max_power_w: 0.0,
        power_measured: true,
        friction_j: 0.0,
        soc: battery.initial_soc,
        capacity_c: battery.capacity_c(),
        step_j: 0.0,
        step_s: 0.0,
        max_step_power_w: 0.0,
    };
    let mut rows: Vec<[f64; 13]> = Vec::with_capacity(ticks);
    let mut events = Vec::new();
    let mut seq: u32 = 0;
    let mut measurements = Sequence::default();
    let mut buf = [0u8; MAX_DATAGRAM + 1];
    let stale = Duration::from_secs_f64(config.stale_after_s);
    let start = Instant::now();
    let mut last_heard = start;
    let mut last_tick: Option<Instant> = None;
    let (mut periods, mut lateness) = (Vec::new(), Vec::new());
    let mut missed = 0;
    // The speed reading and when (loop time) and at what reference it last changed.
    let mut frozen: Option<(f64, f64, f64)> = None;
    let (mut err_max, mut err_sq) = (0.0f64, 0.0);
    let mut last_command = (0.0, 0.0);
    let mut fault: Option<Fault> = None;
    let mut t = 0.0;
    let mut done = 0;

    let send = |link: &mut dyn Link, seq: &mut u32, t: f64, flags: u16, w_ref: f64, load: f64| {
        *seq += 1;
        let c = Command {
            seq: *seq,
            time_us: (t * 1e6).round() as u64,
            flags,
            speed_reference_rad_s: w_ref,
            load_torque_nm: load,
        };
        link.send(&c.encode())
    };

    'ticks: for k in 0..ticks {
        t = k as f64 * period;
        let mut late = 0.0;
        if config.pace == Pace::RealTime {
            let deadline = start + Duration::from_secs_f64(t);
            sleep_until(deadline);
            let woke = Instant::now();
            late = woke.saturating_duration_since(deadline).as_secs_f64();
            lateness.push(late);
            if late >= period {
                missed += 1;
            }
            if let Some(prev) = last_tick {
                periods.push((woke - prev).as_secs_f64());
            }
            last_tick = Some(woke);
        }
        if stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
            fault = Some(Fault::Stopped);
            break;
        }
        let segment = trace.cursor;
        let (v_ref, a_ref) = trace.at(t);
        let w_ref = emulation.shaft_speed(v_ref);
        // What the bench has sent since the last tick.
        let waiting_for = if config.pace == Pace::Lockstep && seq > 0 {
            Some(seq)
        } else {
            None
        };
        let mut answered = waiting_for.is_none();
        loop {
            let wait = match waiting_for {
                Some(_) => stale.saturating_sub(last_heard.elapsed()),
                None => Duration::ZERO,
            };
            let n = match link.receive(&mut buf, wait) {
                Ok(Some(n)) => n,
                Ok(None) => break,
                Err(e) => {
                    fault = Some(Fault::LostLink(format!("receiving: {e}")));
                    break 'ticks;
                }
            };
            let m = match Measurement::decode(&buf[..n]) {
                Ok(m) => m,
                Err(e) => {
                    fault = Some(Fault::Malformed(e.to_string()));
                    break 'ticks;
                }
            };
            if let Err(e) = measurements.accept(m.seq, m.time_us) {
                fault = Some(Fault::Replayed(e.to_string()));
                break 'ticks;
            }
            if let Err(f) = ranges.check(&m) {
                fault = Some(f);
                break 'ticks;
            }
            totals.accept(&m, &emulation);
            slope.push(m.time_us as f64 * 1e-6, m.speed_rad_s);
            match frozen {
                Some((value, _, _)) if value == m.speed_rad_s => {}
                _ => frozen = Some((m.speed_rad_s, t, w_ref)),
            }
            last_heard = Instant::now();
            if waiting_for.is_some_and(|s| m.command_seq >= s) {
                answered = true;
                break;
            }
        }
        if trace.cursor != segment {
            totals.end_cycle_step();
        }
        if !answered {
            fault = Some(Fault::LostLink(format!(
                "no measurement answered command {seq} within {:.0} ms (stale_after_s) at loop time {t:.3} s",
                config.stale_after_s * 1e3
            )));
            break;
        }
        if last_heard.elapsed() > stale {
            fault = Some(Fault::LostLink(format!(
                "no measurement for {:.0} ms (allowed {:.0} ms, stale_after_s) at loop time {t:.3} s",
                last_heard.elapsed().as_secs_f64() * 1e3,
                config.stale_after_s * 1e3
            )));
            break;
        }
        if let Some((value, since, at_ref)) = frozen {
            if t - since >= config.frozen_after_s
                && (w_ref - at_ref).abs() > FROZEN_REFERENCE_CHANGE_RAD_S
            {
                fault = Some(Fault::FrozenSensor(format!(
                    "the speed reading has stayed {value} rad/s for {:.3} s (allowed {} s, frozen_after_s) while the reference moved from {at_ref:.3} to {w_ref:.3} rad/s",
                    t - since,
                    config.frozen_after_s
                )));
                break;
            }
        }
        let (w, torque, current, voltage) = match &totals.previous {
            Some(m) => (m.speed_rad_s, m.torque_nm, m.current_a, m.voltage_v),
            None => (0.0, 0.0, f64::NAN, f64::NAN),
        };
        let alpha = match config.inertia_from {
            InertiaFrom::Reference => emulation.shaft_speed(a_ref),
            InertiaFrom::Measured => slope.slope(),
        };
        let (friction_ff, regen) =
            emulation.friction_share(v_ref, a_ref, totals.distance_m, totals.soc, w);
        let (load, friction) = if v_ref <= 0.0 && a_ref <= 0.0 {
            // The trace stands still: the vehicle's brakes hold it (on a
            // grade too), and the shaft carries no road.
            (0.0, 0.0)
        } else {
            let road = emulation.load_torque(w, alpha, totals.distance_m);
            let braking = friction_ff > 0.0 || (regen && a_ref < 0.0);
            let friction = friction_ff + assist.torque(braking, w - w_ref);
            (road + friction, friction)
        };
        if load.abs() > config.max_torque_nm {
            fault = Some(Fault::Limit(format!(
                "at loop time {t:.3} s the road asks for {load:.2} N m of load; the dynamometer's limit is {} N m (max_torque_nm)",
                config.max_torque_nm
            )));
            break;
        }
        let flags = if regen { FLAG_REGEN } else { 0 };
        if let Err(e) = send(link, &mut seq, t, flags, w_ref, load) {
            fault = Some(Fault::LostLink(format!("sending: {e}")));
            break;
        }
        last_command = (w_ref, load);
        totals.friction_j += friction * w.max(0.0) * period;
        let err = (w_ref - w) * tractive_core::util::units::RPM_PER_RAD_S;
        err_max = err_max.max(err.abs());
        err_sq += err * err;
        rows.push([
            t,
            w_ref * tractive_core::util::units::RPM_PER_RAD_S,
            w * tractive_core::util::units::RPM_PER_RAD_S,
            alpha,
            load,
            friction,
            torque,
            current,
            voltage,
            current * voltage,
            totals.soc,
            totals.distance_m,
            if regen { 1.0 } else { 0.0 },
        ]);
        done = k + 1;
        if let Some(row) = rows.last() {
            watch(&Tick {
                row,
                done,
                of: ticks,
                late_s: late,
                missed_deadlines: missed,
                heard_s: last_heard.elapsed().as_secs_f64(),
                energy_out_j: totals.out_j,
                energy_in_j: totals.in_j,
            });
        }
    }

    if let Some(f) = &fault {
        events.push(format!("{t:.3} s: {f}"));
        // Ramp the load to zero, holding the last speed reference, then stop.
        let (w_ref, load) = last_command;
        let steps = (config.ramp_s * config.rate_hz).ceil() as usize;
        let ramp_start = Instant::now();
        for j in 1..=steps {
            let tj = t + j as f64 * period;
            if config.pace == Pace::RealTime {
                sleep_until(ramp_start + Duration::from_secs_f64(j as f64 * period));
            }
            let share = 1.0 - j as f64 / steps as f64;
            // A link that cannot send any more ends the ramp; the bench's
            // own watchdog must then take over.
            if send(link, &mut seq, tj, 0, w_ref, load * share).is_err() {
                events.push(format!(
                    "{tj:.3} s: the ramp could not be sent; the bench's own watchdog must stop it"
                ));
                break;
            }
            // Keep the receive queue drained (answers are not used).
            while let Ok(Some(_)) = link.receive(&mut buf, Duration::ZERO) {}
        }
        t += steps as f64 * period;
        events.push(format!(
            "{t:.3} s: load ramped to zero over {} s",
            config.ramp_s
        ));
    }
    let stopped = send(link, &mut seq, t, FLAG_STOP, 0.0, 0.0).is_ok();
    events.push(format!(
        "{t:.3} s: {}",
        if stopped {
            "stop sent"
        } else {
            "the stop could not be sent"
        }
    ));
    // The bench's answer to the stop, when it has one.
    let _ = link.receive(&mut buf, Duration::from_millis(20));

    let timing = (config.pace == Pace::RealTime && !periods.is_empty()).then(|| {
        periods.sort_by(f64::total_cmp);
        lateness.sort_by(f64::total_cmp);
        Timing {
            period_p50_ms: quantile_sorted(&periods, 0.5) * 1e3,
            period_p99_ms: quantile_sorted(&periods, 0.99) * 1e3,
            period_max_ms: periods.last().copied().unwrap_or(0.0) * 1e3,
            late_p99_ms: quantile_sorted(&lateness, 0.99) * 1e3,
            missed_deadlines: missed,
        }
    });
    let measured = totals.power_measured && totals.previous.is_some();
    let energy = |x: f64| measured.then_some(x);
    let summary = BenchSummary {
        vehicle: scenario.vehicle.name.clone(),
        cycle: cycle.name.clone(),
        config: config.clone(),
        completed: fault.is_none(),
        fault,
        duration_s: rows.last().map_or(0.0, |r| r[0]),
        ticks: done,
        total_energy_j: energy(totals.out_j),
        recovered_energy_j: energy(totals.in_j),
        net_energy_j: energy(totals.out_j - totals.in_j),
        max_power_w: energy(totals.max_power_w),
        max_power_per_cycle_step_w: energy({
            totals.end_cycle_step();
            totals.max_step_power_w
        }),
        friction_brake_energy_j: totals.friction_j,
        distance_km: totals.distance_m / 1e3,
        final_soc: totals.soc,
        max_speed_error_rpm: err_max,
        rms_speed_error_rpm: if done > 0 {
            (err_sq / done as f64).sqrt()
        } else {
            0.0
        },
        timing,
        events,
    };
    Ok(BenchRun { rows, summary })
}

/// The log as CSV, columns [`COLUMNS`].
pub fn csv(run: &BenchRun) -> String {
    tractive_io::output::table_csv(&COLUMNS, run.rows.iter())
}
