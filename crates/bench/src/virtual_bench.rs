//! A virtual bench: seed 004's hardware emulated with tractive's models,
//! behind the same datagrams a real bench's controller speaks, so that the
//! road-load loop can be tested here without hardware.
//!
//! On one shaft of inertia `J` (the traction motor's rotor, the servo's,
//! the coupling):
//! - **the drive under test** follows its speed reference with a PI speed
//!   loop (tuned for the bench's own shaft, by default at a fifth of its
//!   current loop's bandwidth), its torque within the machine's
//!   motoring and generating envelope and the battery's power limits; the
//!   asked torque goes to the vehicle's physical machine behind its
//!   converter (`[vehicle.machine]`: for the bench preset, the BLDC hub
//!   motor behind its six-step inverter), stepped as the dynamic mode steps
//!   it ([`MachineDrive`]: its current loop, its currents by RK4, its
//!   copper, drag and converter losses in the power it draws). A vehicle
//!   with a quasi-static motor only reaches its torque through a first-order
//!   current loop (at 1 kHz), its power from the motor's steady losses;
//! - **the servo** applies the commanded load torque through its torque
//!   loop (first order at `servo_loop_hz`), within its rating (twice the
//!   traction motor's peak torque);
//! - **the shaft** integrates `J dw/dt = T_motor - T_servo`;
//! - **the battery** is the vehicle's pack model (the gel blocks of the
//!   bench preset), stepped every millisecond with the drive's mean power;
//! - **the sensors** report speed and torque with optional Gaussian noise
//!   and every value with an optional delay.
//!
//! The drive's speed loop and the servo step at 0.1 ms; the bench advances
//! to each command's time stamp and answers with its measurement there.

use std::collections::VecDeque;

use tractive_core::components::battery::{AnyPack, BatteryState};
use tractive_core::components::machine::MachineDrive;
use tractive_core::components::motor::MotorParams;
use tractive_io::Scenario;

use crate::protocol::{Command, Measurement, FLAG_STOP};
use crate::BenchError;

/// The drive's and the servo's step, s.
pub const STEP_S: f64 = 1e-4;
/// The battery's step, s (ten drive steps).
const BATTERY_STEPS: usize = 10;
/// The most bench time one command advances, s: a time stamp far ahead
/// (a corrupt or hostile datagram) costs at most this much stepping.
pub const MAX_ADVANCE_S: f64 = 1.0;
/// The longest sensor delay, s.
pub const MAX_DELAY_S: f64 = 0.5;
/// The largest speed noise (one standard deviation), rad/s.
pub const MAX_SPEED_NOISE_RAD_S: f64 = 10.0;
/// The largest torque noise (one standard deviation), N m.
pub const MAX_TORQUE_NOISE_NM: f64 = 100.0;

/// How the virtual bench is built.
#[derive(Debug, Clone, PartialEq)]
pub struct VirtualBenchParams {
    /// The shaft's own inertia, kg m^2.
    pub bench_inertia_kg_m2: f64,
    /// The drive's speed-loop bandwidth on the bench's own shaft, Hz
    /// (None: a fifth of the machine's current loop, the usual cascade
    /// rule).
    pub speed_loop_hz: Option<f64>,
    /// The servo's torque-loop bandwidth, Hz.
    pub servo_loop_hz: f64,
    /// Standard deviation of the speed sensor's noise, rad/s.
    pub speed_noise_rad_s: f64,
    /// Standard deviation of the torque sensor's noise, N m.
    pub torque_noise_nm: f64,
    /// How late every sensor reports, s.
    pub delay_s: f64,
    /// The noise's seed.
    pub seed: u64,
}

impl Default for VirtualBenchParams {
    /// A 0.1 kg m^2 shaft (a 2 kW hub motor's rotor and a small servo's),
    /// the speed loop at a fifth of the current loop, a 100 Hz servo torque loop (a servo drive's
    /// torque loop is faster; 100 Hz is conservative), no noise, no delay.
    fn default() -> Self {
        VirtualBenchParams {
            bench_inertia_kg_m2: 0.1,
            speed_loop_hz: None,
            servo_loop_hz: 100.0,
            speed_noise_rad_s: 0.0,
            torque_noise_nm: 0.0,
            delay_s: 0.0,
            seed: 1,
        }
    }
}

impl VirtualBenchParams {
    /// Every value in its allowed range.
    pub fn validate(&self) -> Result<(), BenchError> {
        let check = BenchError::in_range;
        check(
            "bench_inertia_kg_m2",
            self.bench_inertia_kg_m2,
            1e-3,
            crate::road::MAX_BENCH_INERTIA_KG_M2,
        )?;
        if let Some(hz) = self.speed_loop_hz {
            check("speed_loop_hz", hz, 0.1, 2000.0)?;
        }
        check("servo_loop_hz", self.servo_loop_hz, 1.0, 2000.0)?;
        check(
            "speed_noise_rad_s",
            self.speed_noise_rad_s,
            0.0,
            MAX_SPEED_NOISE_RAD_S,
        )?;
        check(
            "torque_noise_nm",
            self.torque_noise_nm,
            0.0,
            MAX_TORQUE_NOISE_NM,
        )?;
        check("delay_s", self.delay_s, 0.0, MAX_DELAY_S)
    }
}

/// What the sensors saw at one battery step: the instant's values and the
/// running integrals over time of torque, current and voltage (the
/// sensors report each value's mean since their last report, as a power
/// analyser's averaging interval does: no aliasing at the loop's rate).
#[derive(Debug, Clone, Copy)]
struct Sample {
    time_s: f64,
    speed_rad_s: f64,
    torque_nm: f64,
    current_a: f64,
    voltage_v: f64,
    soc: f64,
    /// Integrals from the start, N m s, A s, V s.
    torque_int: f64,
    current_int: f64,
    voltage_int: f64,
}

/// The speed reference the drive follows: each new setpoint is reached
/// by a ramp over the last interval between setpoints (as a drive's
/// interpolated setpoint mode does), not a step every loop period.
#[derive(Debug, Clone, Copy, Default)]
struct Setpoint {
    from: f64,
    to: f64,
    start_s: f64,
    span_s: f64,
}

impl Setpoint {
    fn at(&self, t: f64) -> f64 {
        if self.span_s <= 0.0 {
            return self.to;
        }
        let x = ((t - self.start_s) / self.span_s).clamp(0.0, 1.0);
        self.from + (self.to - self.from) * x
    }
}

/// The bench's hardware, emulated.
pub struct VirtualBench {
    motor: MotorParams,
    pack: AnyPack,
    battery: BatteryState,
    inertia: f64,
    kp: f64,
    ki: f64,
    current_lag: f64,
    servo_lag: f64,
    /// State: time, shaft speed, motor and servo torque, speed integrator.
    time_s: f64,
    speed: f64,
    motor_torque: f64,
    servo_torque: f64,
    integral: f64,
    /// The servo's torque rating and the drive's fastest reference.
    servo_max_torque: f64,
    max_reference: f64,
    /// The command in force.
    setpoint: Setpoint,
    last_command_s: f64,
    load_torque: f64,
    last_command: u32,
    /// The drive's torque limits for the present battery step (motoring >= 0, generating <= 0).
    limits: (f64, f64),
    /// The pack's power limits for the present battery step: drawn, fed back, W.
    budget: (f64, f64),
    /// The vehicle's physical machine behind its converter, as the dynamic
    /// mode steps it, in `substeps` steps of each drive step; without one
    /// (a vehicle with a quasi-static motor only) the motor's steady losses
    /// behind a first-order current loop.
    machine: Option<MachineDrive>,
    substeps: usize,
    /// Battery step accumulation: steps taken and the sum of DC power.
    steps: usize,
    dc_power_sum: f64,
    current_a: f64,
    voltage_v: f64,
    torque_int: f64,
    current_int: f64,
    voltage_int: f64,
    history: VecDeque<Sample>,
    /// The sample the last report ended at.
    reported: Option<Sample>,
    delay_s: f64,
    speed_noise: f64,
    torque_noise: f64,
    noise: Box<dyn FnMut() -> f64 + Send>,
    seq: u32,
}

impl VirtualBench {
    /// The bench for the scenario's vehicle (its motor, machine and pack).
    pub fn new(scenario: &Scenario, p: &VirtualBenchParams) -> Result<Self, BenchError> {
        p.validate()?;
        let v = &scenario.vehicle;
        crate::road::check_emulable(scenario)?;
        let ambient = scenario.environment.ambient_temp_k;
        let pack = v
            .battery
            .pack(ambient)
            .map_err(|e| BenchError::setting("vehicle.battery", e.to_string()))?;
        let battery = v.battery.initial_state(ambient);
        let current_loop_hz = match &v.machine {
            Some(m) => m.current_loop_hz(),
            // A quasi-static motor only: a drive's current loop is about 1 kHz.
            None => 1000.0,
        };
        let wc = 2.0 * std::f64::consts::PI * p.speed_loop_hz.unwrap_or(current_loop_hz / 5.0);
        let kp = p.bench_inertia_kg_m2 * wc;
        let lag = |hz: f64| 1.0 - (-STEP_S * 2.0 * std::f64::consts::PI * hz).exp();
        let ocv = v.battery.ocv_at(battery.soc);
        let mut bench = VirtualBench {
            motor: v.motor.clone(),
            pack,
            battery,
            inertia: p.bench_inertia_kg_m2,
            kp,
            // The integral's corner a quarter of the crossover: 14 degrees
            // of phase given up for zero steady error.
            ki: kp * wc / 4.0,
            current_lag: lag(current_loop_hz),
            servo_lag: lag(p.servo_loop_hz),
            time_s: 0.0,
            speed: 0.0,
            motor_torque: 0.0,
            servo_torque: 0.0,
            integral: 0.0,
            // A servo sized for the bench: twice the traction motor's peak
            // torque; references up to the motor's top speed plus 20 %.
            servo_max_torque: 2.0 * v.motor.peak_torque_nm,
            max_reference: 1.2 * v.motor.max_speed_rad_s,
            setpoint: Setpoint::default(),
            last_command_s: 0.0,
            load_torque: 0.0,
            last_command: 0,
            limits: (0.0, 0.0),
            budget: (0.0, 0.0),
            machine: v.machine.as_ref().map(|m| {
                MachineDrive::new(
                    m,
                    v.battery.ocv_at(v.battery.initial_soc),
                    v.motor.max_speed_rad_s,
                )
            }),
            // The machine's own inner step where it is shorter than the bench's.
            substeps: v.machine.as_ref().map_or(1, |m| {
                (STEP_S / m.max_inner_step_s()).ceil().max(1.0) as usize
            }),
            steps: 0,
            dc_power_sum: 0.0,
            current_a: 0.0,
            voltage_v: ocv,
            torque_int: 0.0,
            current_int: 0.0,
            voltage_int: 0.0,
            reported: None,
            history: VecDeque::with_capacity(
                (MAX_DELAY_S / (STEP_S * BATTERY_STEPS as f64)) as usize + 2,
            ),
            delay_s: p.delay_s,
            speed_noise: p.speed_noise_rad_s,
            torque_noise: p.torque_noise_nm,
            noise: Box::new(tractive_studies::coastdown::gaussian(p.seed)),
            seq: 0,
        };
        (bench.limits, bench.budget) = bench.torque_limits();
        bench.record();
        Ok(bench)
    }

    /// The bench's clock, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Shaft speed now (no noise, no delay), rad/s.
    pub fn speed_rad_s(&self) -> f64 {
        self.speed
    }

    /// Battery state of charge now.
    pub fn soc(&self) -> f64 {
        self.battery.soc
    }

    /// DC power at motor torque `t` and speed `w`, W.
    fn dc_power(&self, t: f64, w: f64) -> f64 {
        self.motor.dc_power(self.motor.electrical_power(t, w))
    }

    /// The drive's torque limits at the present speed and battery state
    /// (the machine's envelope, narrowed where the battery's power limits
    /// bind), and those power limits (drawn, fed back).
    fn torque_limits(&self) -> ((f64, f64), (f64, f64)) {
        let w = self.speed.max(0.0);
        let now = self.pack.now(&self.battery, STEP_S * BATTERY_STEPS as f64);
        let lim = self.pack.limits(&now);
        let m = &self.motor;
        (
            (
                m.torque_within_dc_power(m.max_torque(w), w, lim.discharge_w, lim.charge_w),
                m.torque_within_dc_power(-m.max_regen_torque(w), w, lim.discharge_w, lim.charge_w),
            ),
            (lim.discharge_w, lim.charge_w),
        )
    }

    /// One drive step of `STEP_S`.
    fn step(&mut self) {
        let h = STEP_S;
        let error = self.setpoint.at(self.time_s) - self.speed;
        let asked = self.kp * error + self.integral;
        let (hi, lo) = self.limits;
        let torque = asked.clamp(lo, hi);
        // Anti-windup: the integrator holds while the drive is at a limit
        // and the error would push it further.
        if torque == asked || (asked > hi && error < 0.0) || (asked < lo && error > 0.0) {
            self.integral += self.ki * error * h;
        }
        let w = self.speed;
        let dc_power = match &mut self.machine {
            Some(drive) => {
                let n = self.substeps;
                let (mut t, mut p) = (0.0, 0.0);
                for _ in 0..n {
                    let s = drive.step(
                        torque,
                        w,
                        self.voltage_v,
                        self.budget.0,
                        self.budget.1,
                        h / n as f64,
                    );
                    t += s.shaft_torque_nm;
                    p += s.dc_power_w;
                }
                self.motor_torque = t / n as f64;
                p / n as f64
            }
            None => {
                self.motor_torque += (torque - self.motor_torque) * self.current_lag;
                self.dc_power(self.motor_torque, w.max(0.0))
            }
        };
        self.servo_torque += (self.load_torque - self.servo_torque) * self.servo_lag;
        self.speed += (self.motor_torque - self.servo_torque) * h / self.inertia;
        self.torque_int += self.motor_torque * h;
        self.dc_power_sum += dc_power;
        self.time_s += h;
        self.steps += 1;
        if self.steps == BATTERY_STEPS {
            self.battery_step();
        }
    }

    /// The battery over the last `BATTERY_STEPS` drive steps.
    fn battery_step(&mut self) {
        let dt = STEP_S * BATTERY_STEPS as f64;
        let p = self.dc_power_sum / self.steps as f64;
        let now = self.pack.now(&self.battery, dt);
        let mut op = self.pack.operate(&now, p);
        self.pack.update(&mut self.battery, &now, &mut op, dt);
        self.current_a = op.current_a;
        self.voltage_v = op.terminal_v;
        self.current_int += op.current_a * dt;
        self.voltage_int += op.terminal_v * dt;
        self.steps = 0;
        self.dc_power_sum = 0.0;
        (self.limits, self.budget) = self.torque_limits();
        self.record();
    }

    fn record(&mut self) {
        let noise_speed = if self.speed_noise > 0.0 {
            self.speed_noise * (self.noise)()
        } else {
            0.0
        };
        let noise_torque = if self.torque_noise > 0.0 {
            self.torque_noise * (self.noise)()
        } else {
            0.0
        };
        let sample = Sample {
            time_s: self.time_s,
            speed_rad_s: self.speed + noise_speed,
            torque_nm: self.motor_torque + noise_torque,
            current_a: self.current_a,
            voltage_v: self.voltage_v,
            soc: self.battery.soc.clamp(0.0, 1.0),
            torque_int: self.torque_int + noise_torque * STEP_S * BATTERY_STEPS as f64,
            current_int: self.current_int,
            voltage_int: self.voltage_int,
        };
        // Keep what the delay needs and one sample older.
        while self.history.len() >= 2 && self.history[1].time_s <= self.time_s - self.delay_s {
            self.history.pop_front();
        }
        self.history.push_back(sample);
    }

    /// Apply `command`: advance to its time stamp (at most
    /// [`MAX_ADVANCE_S`]; a time stamp in the past advances nothing),
    /// adopt it, and answer with what the sensors report.
    pub fn apply(&mut self, command: &Command) -> Measurement {
        let target = (command.time_us as f64 * 1e-6).min(self.time_s + MAX_ADVANCE_S);
        while self.time_s + 0.5 * STEP_S < target {
            self.step();
        }
        let reference = if command.flags & FLAG_STOP != 0 {
            self.load_torque = 0.0;
            0.0
        } else {
            // The servo's and the drive's ratings bound what a command can
            // ask (whatever a hostile datagram holds).
            self.load_torque = command
                .load_torque_nm
                .clamp(-self.servo_max_torque, self.servo_max_torque);
            command
                .speed_reference_rad_s
                .clamp(-self.max_reference, self.max_reference)
        };
        self.setpoint = Setpoint {
            from: self.setpoint.at(self.time_s),
            to: reference,
            start_s: self.time_s,
            span_s: if self.last_command == 0 {
                0.0
            } else {
                self.time_s - self.last_command_s
            },
        };
        self.last_command_s = self.time_s;
        self.last_command = command.seq;
        self.measurement()
    }

    /// What the sensors report now (as old as the delay): speed and SOC
    /// at the instant, torque, current and voltage as their means since
    /// the last report.
    pub fn measurement(&mut self) -> Measurement {
        let due = self.time_s - self.delay_s;
        let s = self
            .history
            .iter()
            .rev()
            .find(|s| s.time_s <= due + 1e-12)
            .or(self.history.front())
            .copied()
            .expect("the history always holds a sample");
        let (torque, current, voltage) = match self.reported {
            Some(p) if s.time_s > p.time_s + 1e-12 => {
                let span = s.time_s - p.time_s;
                (
                    (s.torque_int - p.torque_int) / span,
                    (s.current_int - p.current_int) / span,
                    (s.voltage_int - p.voltage_int) / span,
                )
            }
            _ => (s.torque_nm, s.current_a, s.voltage_v),
        };
        self.reported = Some(s);
        self.seq += 1;
        Measurement {
            seq: self.seq,
            time_us: (s.time_s * 1e6).round() as u64,
            flags: 0,
            command_seq: self.last_command,
            speed_rad_s: s.speed_rad_s,
            torque_nm: torque,
            current_a: current,
            voltage_v: voltage,
            soc: s.soc,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;
    use tractive_io::{load_str, Overrides};

    fn bench_scenario() -> Scenario {
        let text = "cycle = \"ece15\"\nvehicle = { preset = \"bench_light_ev\" }\n";
        load_str("<test>", text, Path::new("."), &Overrides::default()).unwrap()
    }

    #[test]
    fn the_shaft_obeys_its_inertia_between_motor_and_servo() {
        let sc = bench_scenario();
        let p = VirtualBenchParams::default();
        let mut b = VirtualBench::new(&sc, &p).unwrap();
        // A ramp of 4 rad/s^2 against 30 N m of load, commanded every 5 ms.
        let (alpha, load) = (4.0, 30.0);
        let mut sum_t = 0.0;
        let mut n = 0.0;
        let mut w_start = 0.0;
        for k in 1..=800u32 {
            let t = k as f64 * 5e-3;
            let m = b.apply(&Command {
                seq: k,
                time_us: (t * 1e6).round() as u64,
                flags: 0,
                speed_reference_rad_s: alpha * t,
                load_torque_nm: load,
            });
            if k == 400 {
                w_start = m.speed_rad_s;
            }
            if k > 400 {
                sum_t += m.torque_nm;
                n += 1.0;
            }
        }
        let got_alpha = (b.speed_rad_s() - w_start) / 2.0;
        assert!((got_alpha - alpha).abs() < 1e-3 * alpha, "{got_alpha}");
        let expected = load + p.bench_inertia_kg_m2 * alpha;
        assert!(
            (sum_t / n - expected).abs() < 1e-3 * expected,
            "{} vs {expected}",
            sum_t / n
        );
    }
}
