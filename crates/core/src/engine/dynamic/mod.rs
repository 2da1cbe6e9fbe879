//! The dynamic (forward-facing) engine: a driver turns the speed error into
//! throttle and brake, the machine's controller turns the torque asked for
//! into voltages, the machine's electrical states are integrated at a fixed
//! inner step (classical RK4, voltages held over the step), and every
//! driver step (1 ms, an integer number of inner steps) the vehicle's speed
//! advances under the mean electromagnetic torque against road load. The
//! battery is stepped at the record step with the mean of the inner steps'
//! currents; within a record step the bus voltage follows the pack's line
//! (e - r i) at every inner step.
//!
//! Energy is counted by the trapezoid rule on the states at both ends of
//! each step (electrical at the inner step, mechanical at the driver step),
//! so the balance (battery = losses + road work + kinetic and potential
//! energy + energy in the inductances) closes to the integration error.

pub mod driver;

use crate::components::driveline::Gear;
use crate::components::environment::Environment;
use crate::components::machine::{bldc, dc_drive, pmsm, Budget, Drive, MachineParams};
use crate::components::suspension::BodyPitch;
use crate::components::tyre::Tyres;
use crate::components::vehicle::VehicleParams;
use crate::cycle::Cycle;
use crate::engine::accounting::StepRecord;
use crate::engine::chassis::{Chassis, EngineEnd, Road, Setup};
use crate::engine::options::{DriverParams, SimError, SimOptions};
use crate::engine::results::{DynamicSummary, GearboxSummary, Limit, SimResult};
use crate::util::check::ParamError;
use crate::util::num::{fmax, fmin, rk4};
use crate::util::units::{mps_to_kmh, G, J_PER_KWH};

/// Extra columns of a dynamic run, after the machine's six.
pub const DRIVER_COLUMNS: [&str; 3] = ["throttle", "brake", "torque_reference_nm"];

/// Every extra column a dynamic run may have (any machine's and the driver's).
pub fn column_names() -> Vec<&'static str> {
    let mut v: Vec<&'static str> = Vec::new();
    v.extend(<dc_drive::DcDrive as Drive>::COLUMNS);
    v.extend(<pmsm::PmsmDrive as Drive>::COLUMNS);
    v.extend(<bldc::BldcDrive as Drive>::COLUMNS);
    v.extend(DRIVER_COLUMNS);
    v
}

/// Run in dynamic mode (`options.mode = "dynamic"`).
pub fn simulate_dynamic(
    v: &VehicleParams,
    env: &Environment,
    cycle: &Cycle,
    opts: &SimOptions,
    watch: crate::engine::Watch<'_>,
) -> Result<SimResult, SimError> {
    let machine = v.machine.as_ref().ok_or_else(|| {
        ParamError::new(
            "machine",
            "dynamic mode needs a physical machine with its controller, [vehicle.machine] \
             (e.g. kind = \"separately_excited_dc\", as the bradley_muev preset has; see docs/dynamic.md)",
        )
        .within("vehicle")
    })?;
    let h_max = machine.max_inner_step_s();
    let h = match opts.inner_step_s {
        Some(h) if h > h_max => {
            return Err(ParamError::new(
                "inner_step_ms",
                format!(
                    "{} ms is too long for this machine: allowed up to {:.4} ms (half its fastest electrical time constant, and half a radian of its current loop's bandwidth per step)",
                    h * 1e3,
                    h_max * 1e3
                ),
            )
            .within("options")
            .into())
        }
        Some(h) => h,
        None => machine.default_inner_step_s().min(h_max),
    };
    let supply = v.battery.ocv_at(v.battery.initial_soc);
    let (rotor, max_w) = (machine.inertia_kg_m2(), v.motor.max_speed_rad_s);
    // One engine, monomorphised per machine.
    macro_rules! run_with {
        ($drive:expr) => {
            run($drive, rotor, v, env, cycle, opts, h, watch)
        };
    }
    match machine {
        MachineParams::SeparatelyExcitedDc { dc, chopper } => {
            run_with!(dc_drive::DcDrive::new(dc, chopper, supply, max_w))
        }
        MachineParams::Pmsm { pmsm, inverter } => {
            run_with!(pmsm::PmsmDrive::new(pmsm, inverter, supply, max_w))
        }
        MachineParams::Bldc { bldc, inverter } => {
            run_with!(bldc::BldcDrive::new(bldc, inverter, supply, max_w))
        }
    }
}

/// The vehicle's constants for the inner loop.
struct Body {
    m_eff: f64,
    mass: f64,
    radius: f64,
    ratio: f64,
    driveline: crate::components::driveline::DrivelineFactors,
    road: crate::components::road_load::RoadLoadCoefficients,
    headwind: f64,
    tyres: Option<Tyres>,
    /// The body's pitch on its suspension, with tyres.
    pitch: Option<BodyPitch>,
}

/// How the driven tyres stand in a driver step (quasi-steady slip, taken
/// from the last driver step's force and acceleration, a millisecond old):
/// the wheels turn at `spin` = 1 + slip times the road's speed and carry at
/// most `grip_n`. Rigid wheels: spin 1, unlimited grip.
#[derive(Debug, Clone, Copy)]
struct Contact {
    slip: f64,
    spin: f64,
    load_n: f64,
    grip_n: f64,
}

impl Contact {
    const RIGID: Contact = Contact {
        slip: 0.0,
        spin: 1.0,
        load_n: 0.0,
        grip_n: f64::INFINITY,
    };

    /// The contact after a driver step of `dt` s that ended at speed `v`
    /// having accelerated at `accel` on a grade with (cos, sin), the motor's
    /// wheel force `force_n` at its end; the pitching body (if any) advanced
    /// over it. (Out of line: the inner loop of a run on rigid wheels keeps
    /// its size.)
    #[inline(never)]
    fn after(body: &mut Body, force_n: f64, [accel, v, cos, sin, dt]: [f64; 5]) -> Self {
        let Some(t) = body.tyres else {
            return Contact::RIGID;
        };
        let (_, drag, _) = body.resistance(v, cos, sin);
        let load_n = match body.pitch.as_mut() {
            None => t.driven_load_n(body.mass, accel, cos, sin, drag),
            Some(p) => {
                let force = Tyres::force_at_cg_n(body.mass, accel, sin, drag);
                t.driven_load_given(body.mass, cos, p.advance(dt, force))
            }
        };
        Contact::of(&t, force_n, load_n)
    }

    /// The tyres carrying the motor's wheel force `force_n` under the
    /// driven axle's load `load_n`.
    fn of(t: &Tyres, force_n: f64, load_n: f64) -> Self {
        let slip = t.slip_held(force_n, load_n);
        Contact {
            slip,
            spin: 1.0 + slip,
            load_n,
            grip_n: t.grip_n(load_n),
        }
    }
}

/// Road forces at speed `v` on a grade with (cos, sin): rolling (only
/// while moving), aerodynamic, grade; N.
impl Body {
    #[inline]
    fn resistance(&self, v: f64, cos: f64, sin: f64) -> (f64, f64, f64) {
        let rolling = if v > 0.0 {
            self.road.rolling_n(v, cos)
        } else {
            0.0
        };
        (
            rolling,
            self.road.aero_n(v + self.headwind),
            self.mass * G * sin,
        )
    }
}

/// The mechanical powers at one speed of a driver step under a held
/// electromagnetic torque, W.
#[derive(Debug, Clone, Copy, Default)]
struct Powers {
    /// The torque they were computed for, N m.
    torque: f64,
    drag: f64,
    shaft: f64,
    wheel: f64,
    rolling: f64,
    aero: f64,
    grade: f64,
    /// Spent by the tyres' slip: the driven wheels' power at their own speed
    /// minus the contact's at the road's (0 on rigid wheels).
    slip: f64,
    /// The motor path's force at the road before the tyres' grip, N, and
    /// whether the grip held it back.
    force: f64,
    beyond_grip: bool,
    w: f64,
}

/// The force the tyres pass on of the motor path's (at most their grip), N,
/// at speed `vel`.
#[inline(always)]
fn passed_force<D: Drive>(drive: &D, body: &Body, t_em: f64, vel: f64, c: &Contact) -> f64 {
    let w = vel * body.ratio / body.radius * c.spin;
    let t_sh = t_em - drive.drag_torque(w);
    let force = body.driveline.wheel_torque_from(t_sh) / body.radius;
    // (fmin/fmax: no NaN handling or bounds assertion in the hot path.)
    fmin(fmax(force, -c.grip_n), c.grip_n)
}

#[inline]
fn mech_powers<D: Drive>(
    drive: &D,
    body: &Body,
    t_em: f64,
    vel: f64,
    cos: f64,
    sin: f64,
    c: &Contact,
) -> Powers {
    let w = vel * body.ratio / body.radius * c.spin;
    let drag = drive.drag_torque(w);
    let t_sh = t_em - drag;
    let t_wheel = body.driveline.wheel_torque_from(t_sh);
    let (r, a, gr) = body.resistance(vel, cos, sin);
    // The driven wheels' power at their own speed, and what reaches the road
    // (written so that rigid wheels give exactly the products they always did).
    let spinning = t_wheel * vel * c.spin / body.radius;
    let beyond_grip = t_wheel.abs() > c.grip_n * body.radius;
    let wheel = if beyond_grip {
        c.grip_n.copysign(t_wheel) * vel
    } else {
        t_wheel * vel / body.radius
    };
    Powers {
        torque: t_em,
        drag: drag * w,
        shaft: t_sh * w,
        wheel,
        rolling: r * vel,
        aero: a * vel,
        grade: gr * vel,
        slip: spinning - wheel,
        force: t_wheel / body.radius,
        beyond_grip,
        w,
    }
}

#[allow(clippy::too_many_arguments)]
// Inlined into each machine's arm, with the drive's construction: its
// constants then reach the inner loop. Measured on the e-Crafter's ECE-15
// (callgrind, whole command): the engine as it was before the gearbox,
// kept out of line, 1046.9 M against 1004.4 M inlined; with the gearbox
// code, forced inline 1040.1 M, left to the compiler 1065.6 M.
#[inline(always)]
fn run<D: Drive>(
    mut drive: D,
    rotor_inertia: f64,
    v: &VehicleParams,
    env: &Environment,
    cycle: &Cycle,
    opts: &SimOptions,
    h_target: f64,
    watch: crate::engine::Watch<'_>,
) -> Result<SimResult, SimError> {
    let mass = v.total_mass_kg();
    // The gearbox with this machine's rotor, when there is one.
    let mut gears = v
        .driveline
        .gearbox
        .as_ref()
        .map(|gb| Gears::new(gb, v, rotor_inertia));
    let (ratio0, factors0, m_eff0) = match &gears {
        Some(g) => (
            g.list[0].ratio,
            g.list[0].factors,
            g.list[0].effective_mass_kg,
        ),
        None => (
            v.driveline.gear_ratio,
            v.driveline.factors(),
            v.effective_mass_with_rotor_kg(rotor_inertia),
        ),
    };
    // The driver's last throttle: the gearbox's load for its schedule.
    let mut last_throttle = 0.0f64;
    let road = Road::new(env, cycle);
    let grade_profile = road.grade();
    // The road's first grade, where the vehicle stands at the start.
    let g0 = grade_profile.at(0.0, &mut 0);
    let (cos0, sin0) = {
        let cos = 1.0 / (1.0 + g0 * g0).sqrt();
        (cos, g0 * cos)
    };
    let mut body = Body {
        m_eff: m_eff0,
        mass,
        radius: v.wheel_radius_m,
        ratio: ratio0,
        driveline: factors0,
        road: v.road_load.coefficients(mass, env.air_density()),
        headwind: env.headwind_mps,
        tyres: v.tyres.as_ref().map(|t| t.model()),
        // The body settled on its suspension at rest on the first grade.
        pitch: v
            .tyres
            .as_ref()
            .and_then(|t| t.pitch(mass))
            .map(|p| BodyPitch::at_rest(p, mass, sin0)),
    };
    let driver_p = &opts.driver;
    let brake_max_n = driver_p.max_brake_decel_mps2 * mass;
    let mut pack = v
        .battery
        .pack(env.ambient_temp_k)
        .map_err(|e| e.within("battery").within("vehicle"))?;
    // A pack on the cooling loop is one of the loop's nodes.
    if v.pack_on_cooling_loop() {
        pack = pack.with_temperature_outside();
    }
    let aux_w = v.active_aux_power_w(env);
    let (time, trace) = (cycle.time_s(), cycle.speed_mps());
    let n = time.len();
    let record = opts.record_interval_s;
    let rows = match record {
        Some(r) if opts.record_timeseries => {
            crate::cycle::axis_samples("the recorded time series", cycle.duration_s(), r)
                .map_err(|m| SimError::Param(ParamError::new("options.record_interval_s", m)))?
                + n
        }
        _ => n,
    };
    let mut engine_columns: Vec<&'static str> = D::COLUMNS.to_vec();
    engine_columns.extend(DRIVER_COLUMNS);
    if gears.is_some() {
        engine_columns.extend(crate::engine::quasi_static::GEARBOX_COLUMNS);
    }
    // The thermal network, stepped once per record step with the step's
    // mean losses; its temperatures at a step's start set the copper's
    // resistance, the torque derating and the pump and fan load.
    let (mut ch, mut log, mut state) = Chassis::<true>::new(
        v,
        env,
        cycle,
        opts,
        Setup {
            thermal: v.thermal.as_ref(),
            tyres: body.tyres.is_some(),
            pitch: body.pitch.is_some(),
            engine_columns: &engine_columns,
            rows,
            radius_m: body.radius,
            gear_ratio: body.ratio,
        },
    );
    let mut grade_cursor = 0usize;
    // The driven tyres (rigid wheels without `vehicle.tyres`), from rest.
    let mut contact = match &body.tyres {
        Some(t) => Contact::of(t, 0.0, t.driven_load_n(body.mass, 0.0, cos0, sin0, 0.0)),
        None => Contact::RIGID,
    };
    let mut first_row = vec![0.0; engine_columns.len()];
    if gears.is_some() {
        let at = first_row.len() - 2;
        first_row[at..].copy_from_slice(&[1.0, body.ratio]);
    }
    ch.record_initial(
        &mut log,
        &state,
        g0,
        &first_row,
        body.tyres
            .as_ref()
            .map(|_| (contact.load_n, body.pitch.map(|p| p.state))),
    );
    let first_ocv = ch.first_ocv_v;
    let mut driver = driver::Driver::default();
    // The driver (and the torque it asks for) updates every millisecond, or
    // every inner step when that is longer: an integer number of inner steps.
    let driver_every = ((DRIVER_STEP_S / h_target).round() as usize).max(1);
    // The vehicle's acceleration over the last driver step, m/s^2: it
    // predicts the speed the currents see through the next one.
    let mut accel = 0.0;
    let mut indices = driver::Indices::default();
    let mut x = [0.0f64; 2];
    let mut speed = trace[0];
    let mut distance = 0.0;
    let mut trace_distance = 0.0;
    let mut v_bus = first_ocv;
    let mut inner_steps = 0u64;
    let mut limited_s = 0.0;
    let mut max_current = 0.0f64;
    let initial_stored = drive.stored_energy(x);
    let initial_ke = 0.5 * body.m_eff * speed * speed;

    for k in 1..n {
        let dt_cycle = time[k] - time[k - 1];
        let accel_trace = (trace[k] - trace[k - 1]) / dt_cycle;
        trace_distance += 0.5 * (trace[k - 1] + trace[k]) * dt_cycle;
        let parts = record.map_or(1, |r| ((dt_cycle / r).round() as usize).max(1));
        let dt = dt_cycle / parts as f64;
        let inner = ((dt / h_target).round() as usize).max(1);
        let h = dt / inner as f64;
        for part in 0..parts {
            let t0 = time[k - 1] + part as f64 * dt;
            let g = grade_profile.at(distance, &mut grade_cursor);
            let (cos, sin) = crate::components::road_load::slope_of(g);
            let now = pack.now(&state, dt);
            let limits = pack.limits(&now);
            let (mut aux_w, mut derate) = (aux_w, 1.0);
            if let Some((copper, derating, load)) = ch.coupling() {
                drive.set_copper_factor(copper);
                derate = derating;
                aux_w += load;
            }
            let cabin_row = ch.loads.step(&mut aux_w, t0, t0 + dt, dt, env);
            // An empty pack gives the loads what it can; they stop rather
            // than take the SOC below its window.
            let aux_unmet_w = fmax(aux_w - limits.discharge_w, 0.0);
            aux_w -= aux_unmet_w;
            log.acc.aux_unmet_j += aux_unmet_w * dt;
            let budget = Budget {
                discharge_w: (limits.discharge_w - aux_w).max(0.0),
                charge_w: limits.charge_w + aux_w,
            };
            let eta = drive.converter_efficiency();
            let mut s = StepSums::default();
            let mut last_powers: Option<Powers> = None;
            let mut limit = Limit::None;
            let start_distance = distance;
            // Driver steps of `driver_every` inner steps: the driver, the
            // references and the vehicle's speed advance once per driver
            // step, the machine's currents at every inner step within it,
            // at the speed predicted for the driver step's middle.
            let mut j = 0;
            while j < inner {
                let steps = driver_every.min(inner - j);
                let big = h * steps as f64;
                if let Some(g) = gears.as_mut() {
                    g.shift(
                        &mut body,
                        &mut speed,
                        last_throttle,
                        big,
                        v.motor.max_speed_rad_s,
                    );
                }
                let t_mid = t0 + (j as f64 + 0.5 * steps as f64) * h;
                let target = trace[k - 1] + accel_trace * (t_mid - time[k - 1]);
                let input = DriverInput {
                    target,
                    accel_trace,
                    speed,
                    soc: state.soc,
                    cos,
                    sin,
                    brake_max_n,
                    derate,
                    contact,
                    grip_torque: grip_torques(&body, &contact),
                };
                let command = match &opts.pedals {
                    // A pedal log replayed: throttle minus brake.
                    Some(log) => {
                        let (throttle, brake) = log.at(t_mid);
                        throttle - brake
                    }
                    None => driver_command(&mut driver, driver_p, &drive, &body, &input, big),
                };
                let pedals = pedals_for(command, &drive, &body, &v.regen, &input);
                let Pedals {
                    throttle,
                    brake,
                    brake_total,
                    torque_ref,
                    full_throttle_limit,
                } = pedals;
                last_throttle = throttle;
                let v_mid = (speed + 0.5 * accel * big).max(0.0);
                let w = v_mid * body.ratio / body.radius * contact.spin;
                let refs = drive.reference(x, w, torque_ref, v_bus, &budget);
                let brake_force = if brake > 0.0 {
                    let f_regen = if speed > 0.0 && torque_ref < 0.0 {
                        -body.driveline.wheel_torque_from(refs.torque_nm.min(0.0)) / body.radius
                    } else {
                        0.0
                    };
                    (brake_total - f_regen.max(0.0)).max(0.0)
                } else {
                    0.0
                };
                if refs.limit != Limit::None {
                    limit = refs.limit;
                } else if throttle >= 1.0 {
                    limit = full_throttle_limit;
                } else if brake > 0.0 && speed > 0.0 && v.regen.gate_closed(state.soc) {
                    limit = Limit::RegenSoc;
                }
                let mean = |a: f64, b: f64| 0.5 * (a + b) * h;
                let mut impulse = 0.0;
                // State-only quantities at a step's start are the last step's end.
                let (mut t_em0, mut copper0) = (drive.torque(x), drive.copper_loss(x));
                for _ in 0..steps {
                    let ctrl = drive.regulate(x, &refs, w, v_bus, h);
                    if ctrl.limit != Limit::None {
                        limit = ctrl.limit;
                    }
                    if ctrl.limit != Limit::None || refs.limit != Limit::None {
                        s.limited += h;
                    }
                    let x1 = rk4(|x| drive.current_derivatives(x, ctrl.u, w), x, h);
                    let (t_em1, copper1) = (drive.torque(x1), drive.copper_loss(x1));
                    impulse += mean(t_em0, t_em1);
                    let terminal_j = mean(
                        drive.terminal_power(x, ctrl.u),
                        drive.terminal_power(x1, ctrl.u),
                    );
                    let dc_j = if terminal_j >= 0.0 {
                        terminal_j / eta
                    } else {
                        terminal_j * eta
                    };
                    let bus_w = dc_j / h + aux_w;
                    // The pack's line for this direction: v = e - r i with v i = P.
                    let line = if bus_w >= 0.0 {
                        now.discharge
                    } else {
                        now.charge
                    };
                    let (i_bus, _) = line.current_for_power(bus_w);
                    let v_now = line.voltage_at(i_bus);
                    s.current += i_bus * h;
                    s.current_sq += i_bus * i_bus * h;
                    s.voltage += v_now * h;
                    s.bus_j += bus_w * h;
                    s.dc_j += dc_j;
                    s.terminal_j += terminal_j;
                    s.copper_j += mean(copper0, copper1);
                    for i in 0..2 {
                        s.x[i] += mean(x[i], x1[i]);
                        s.u[i] += ctrl.u[i] * h;
                        s.duty[i] += ctrl.duty[i] * h;
                    }
                    drive.after_step(x1, h);
                    max_current = max_current.max(drive.current_amplitude(x1));
                    x = x1;
                    (t_em0, copper0) = (t_em1, copper1);
                    v_bus = v_now;
                    inner_steps += 1;
                }
                // The vehicle over the driver step under the mean
                // electromagnetic torque of its inner steps.
                let t_em = impulse / big;
                let force_at = |vel: f64| {
                    // What the tyres pass on of the motor path's force.
                    let passed = passed_force(&drive, &body, t_em, vel, &contact);
                    let (r, a, gr) = body.resistance(vel, cos, sin);
                    let force = passed - brake_force - r - a - gr;
                    // At rest the brakes and the tyres hold the vehicle
                    // against anything that would roll it backwards.
                    if vel <= 0.0 && force <= body.road.f0_n * cos {
                        0.0
                    } else {
                        force
                    }
                };
                let [v1] = rk4(
                    |y: [f64; 1]| [force_at(y[0].max(0.0)) / body.m_eff],
                    [speed],
                    big,
                );
                let v1 = v1.max(0.0);
                // The powers at the step's start are the last step's end
                // when the torque is the same (it is while standing still).
                // (With tyres the contact changes every driver step: no reuse.)
                let p0 = last_powers
                    .take()
                    .filter(|p| p.torque == t_em && body.tyres.is_none())
                    .unwrap_or_else(|| mech_powers(&drive, &body, t_em, speed, cos, sin, &contact));
                let p1 = mech_powers(&drive, &body, t_em, v1, cos, sin, &contact);
                let mean_big = |a: f64, b: f64| 0.5 * (a + b) * big;
                s.drag_j += mean_big(p0.drag, p1.drag);
                s.shaft_j += mean_big(p0.shaft, p1.shaft);
                s.wheel_j += mean_big(p0.wheel, p1.wheel);
                s.rolling_j += mean_big(p0.rolling, p1.rolling);
                s.aero_j += mean_big(p0.aero, p1.aero);
                s.grade_j += mean_big(p0.grade, p1.grade);
                s.slip_j += mean_big(p0.slip, p1.slip);
                s.brake_j += brake_force * mean_big(speed, v1);
                s.w += mean_big(p0.w, p1.w);
                s.distance += mean_big(speed, v1);
                s.torque_ref += torque_ref * big;
                s.throttle += throttle * big;
                s.brake += brake * big;
                indices.add(t_mid - time[0], target - 0.5 * (speed + v1), big);
                accel = (v1 - speed) / big;
                if body.tyres.is_some() {
                    // The contact for the next driver step, from this one's end.
                    if p1.beyond_grip {
                        limit = Limit::Traction;
                    }
                    contact = Contact::after(&mut body, p1.force, [accel, v1, cos, sin, big]);
                    ch.tyre_totals.add(contact.slip, 0.0);
                }
                last_powers = Some(p1);
                speed = v1;
                distance = start_distance + s.distance;
                j += steps;
            }
            limited_s += s.limited;
            // The pack over the record step at the mean current; the ohmic
            // heat of the current's ripple about its mean is added to its loss.
            let inv_dt = 1.0 / dt;
            let i_mean = s.current * inv_dt;
            let mut op = pack.operate_current(&now, i_mean);
            let r = if i_mean >= 0.0 {
                now.discharge.r_ohm
            } else {
                now.charge.r_ohm
            };
            op.loss_w += r * (s.current_sq * inv_dt - i_mean * i_mean).max(0.0);
            pack.update(&mut state, &now, &mut op, dt);
            let thermal_row = ch.thermal_step(
                &mut state,
                (s.copper_j + s.drag_j) * inv_dt,
                (s.dc_j - s.terminal_j) * inv_dt,
                op.loss_w,
                s.distance * inv_dt,
                derate,
                dt,
            );
            let t_end = t0 + dt;
            let target_end = trace[k - 1] + accel_trace * (t_end - time[k - 1]);
            let ke_j = s.wheel_j - s.rolling_j - s.aero_j - s.grade_j - s.brake_j;
            let per_m = |j: f64| {
                if s.distance > 0.0 {
                    j / s.distance
                } else {
                    0.0
                }
            };
            let w_mean = s.w * inv_dt;
            log.record::<true>(
                &StepRecord {
                    time_s: t_end,
                    dt,
                    target_mps: target_end,
                    speed_mps: speed,
                    distance_m: distance,
                    grade: g,
                    inertia_n: per_m(ke_j),
                    rolling_n: per_m(s.rolling_j),
                    aero_n: per_m(s.aero_j),
                    grade_n: per_m(s.grade_j),
                    wheel_speed_rad_s: w_mean / body.ratio,
                    // The torque whose product with the mean speed is the mean shaft power.
                    motor_torque_nm: if w_mean > 0.0 {
                        s.shaft_j * inv_dt / w_mean
                    } else {
                        0.0
                    },
                    motor_elec_w: s.terminal_j * inv_dt,
                    motor_dc_w: s.dc_j * inv_dt,
                    motor_mech_w: s.shaft_j * inv_dt,
                    wheel_motor_w: s.wheel_j * inv_dt,
                    inverter_loss_w: (s.dc_j - s.terminal_j) * inv_dt,
                    driveline_loss_w: (s.shaft_j - s.wheel_j - s.slip_j) * inv_dt,
                    friction_brake_w: s.brake_j * inv_dt,
                    friction_brake_j: s.brake_j,
                    rolling_j: s.rolling_j,
                    aero_j: s.aero_j,
                    potential_j: s.grade_j,
                    motor_loss_j: s.copper_j + s.drag_j,
                    inverter_loss_j: s.dc_j - s.terminal_j,
                    driveline_loss_j: s.shaft_j - s.wheel_j - s.slip_j,
                    bus_w: s.bus_j * inv_dt,
                    current_a: i_mean,
                    terminal_v: s.voltage * inv_dt,
                    ocv_v: op.ocv_v,
                    battery_loss_w: op.loss_w,
                    battery_stored_w: op.stored_w,
                    battery_temp_k: state.temperature_k,
                    soc: state.soc,
                    saturated: op.saturated,
                    limit,
                    deficit_mps: target_end - speed,
                },
                &[
                    s.x[0] * inv_dt,
                    s.x[1] * inv_dt,
                    s.u[0] * inv_dt,
                    s.u[1] * inv_dt,
                    s.duty[0] * inv_dt,
                    s.duty[1] * inv_dt,
                    s.throttle * inv_dt,
                    s.brake * inv_dt,
                    s.torque_ref * inv_dt,
                    gears.as_ref().map_or(1, |g| g.gear + 1) as f64,
                    body.ratio,
                ][..engine_columns.len()],
                thermal_row.as_ref(),
                cabin_row.as_ref(),
            );
            if body.tyres.is_some() {
                log.record_tyres(
                    contact.slip,
                    contact.load_n,
                    s.slip_j * inv_dt,
                    body.pitch.map(|p| p.state),
                );
                ch.tyre_totals.slip_loss_j += s.slip_j;
            }
        }
        if !watch(time[k], log.ts.as_ref()) {
            return Err(SimError::Stopped { at_s: time[k] });
        }
    }

    let followed_trace = opts.pedals.as_ref().is_none_or(|p| p.has_trace);
    let stored_j = drive.stored_energy(x) - initial_stored;
    let (mut summary, timeseries) = ch.close(
        log,
        &state,
        EngineEnd {
            distance_m: distance,
            trace_distance_m: trace_distance,
            followed_trace,
            kinetic_j: 0.5 * body.m_eff * speed * speed - initial_ke,
            constant_aux_w: aux_w,
            other_stored_j: stored_j,
            tyres: body.tyres.is_some(),
        },
    );
    summary.gearbox = gears.map(|g| g.summary);
    summary.dynamic = Some(DynamicSummary {
        machine: D::NAME.to_string(),
        inner_step_s: h_target,
        inner_steps,
        iae_m: followed_trace.then_some(indices.iae),
        ise_m2_per_s: followed_trace.then_some(indices.ise),
        itae_m_s: followed_trace.then_some(indices.itae),
        itse_m2: followed_trace.then_some(indices.itse),
        max_tracking_error_kmh: followed_trace.then(|| mps_to_kmh(indices.max_abs)),
        machine_stored_energy_change_kwh: stored_j / J_PER_KWH,
        max_machine_current_a: max_current,
        time_controller_limited_s: limited_s,
    });
    Ok(SimResult {
        summary,
        timeseries,
    })
}

/// A gearbox in the loop: each gear's (ratio, driveline factors, effective
/// mass with the machine's rotor), the gear in use and what it has done.
struct Gears<'a> {
    gearbox: &'a crate::components::driveline::Gearbox,
    list: Vec<Gear>,
    gear: usize,
    /// The effective mass without the rotor (the same in every gear).
    without_rotor: f64,
    summary: GearboxSummary,
}

impl<'a> Gears<'a> {
    fn new(
        gearbox: &'a crate::components::driveline::Gearbox,
        v: &VehicleParams,
        rotor_inertia: f64,
    ) -> Self {
        let list = v.gears(rotor_inertia);
        Gears {
            gearbox,
            without_rotor: v.effective_mass_through_kg(0.0, list[0].ratio),
            summary: GearboxSummary {
                time_in_gear_s: vec![0.0; list.len()],
                ..GearboxSummary::default()
            },
            list,
            gear: 0,
        }
    }

    /// The gear for the driver step about to be taken (of `big` s): the
    /// schedule at `speed` and the driver's last `throttle`, then up 2 %
    /// short of the motor's top speed `max_w`. A shift keeps the kinetic
    /// energy without loss (the rotor takes its new speed from the vehicle
    /// or gives it its energy): the speed moves. Out of line: a run without
    /// a gearbox keeps its loop as it was.
    #[inline(never)]
    fn shift(&mut self, body: &mut Body, speed: &mut f64, throttle: f64, big: f64, max_w: f64) {
        let to = self
            .gearbox
            .gear_for(self.gear, *speed, throttle, &self.list, body.radius, max_w);
        if to != self.gear {
            let Gear {
                ratio,
                factors,
                effective_mass_kg: m_eff,
            } = self.list[to];
            let before = *speed;
            *speed *= (body.m_eff / m_eff).sqrt();
            // What the rotor gained is what the rest lost.
            self.summary.shift_rotor_energy_kwh +=
                0.5 * self.without_rotor * (before * before - *speed * *speed) / J_PER_KWH;
            body.ratio = ratio;
            body.driveline = factors;
            body.m_eff = m_eff;
            self.gear = to;
            self.summary.gear_shifts += 1;
        }
        self.summary.time_in_gear_s[self.gear] += big;
    }
}

/// The driver's update period, s.
const DRIVER_STEP_S: f64 = 1e-3;

/// The driver's output for one driver step.
#[derive(Debug, Clone, Copy)]
struct Pedals {
    throttle: f64,
    brake: f64,
    /// The brakes' whole force the brake pedal asks for, N.
    brake_total: f64,
    /// The shaft torque asked of the machine, N m.
    torque_ref: f64,
    /// What a full throttle is held by: the machine's envelope, or the
    /// tyres' grip when that is the lower.
    full_throttle_limit: Limit,
}

/// What the driver sees.
struct DriverInput {
    target: f64,
    accel_trace: f64,
    speed: f64,
    soc: f64,
    cos: f64,
    sin: f64,
    brake_max_n: f64,
    /// Share of the machine's torque envelope the thermal derating leaves.
    derate: f64,
    /// The driven tyres, and the motoring and generating shaft torques their
    /// grip passes (infinite on rigid wheels): traction control.
    contact: Contact,
    grip_torque: (f64, f64),
}

impl DriverInput {
    /// The motoring and generating torque the driver can ask for at `w`:
    /// the machine's envelope as derated, within the tyres' grip.
    fn envelope<D: Drive>(&self, drive: &D, w: f64) -> (f64, f64) {
        let (t_mot, t_gen) = drive.envelope(w);
        (
            (self.derate * t_mot).min(self.grip_torque.0),
            (self.derate * t_gen).min(self.grip_torque.1),
        )
    }

    /// The machine's speed at the vehicle's (the wheels slip by the contact's ratio).
    fn machine_speed(&self, body: &Body) -> f64 {
        self.speed * body.ratio / body.radius * self.contact.spin
    }
}

/// The shaft torques, motoring and generating (magnitudes), whose wheel
/// force is the tyres' grip.
fn grip_torques(body: &Body, c: &Contact) -> (f64, f64) {
    if c.grip_n.is_infinite() {
        return (f64::INFINITY, f64::INFINITY);
    }
    let wheel = c.grip_n * body.radius;
    (
        body.driveline.motor_torque_for(wheel),
        -body.driveline.motor_torque_for(-wheel),
    )
}

/// One driver update: the command in [-1, 1] from the speed error, with
/// feed-forward of the force the trace needs.
fn driver_command<D: Drive>(
    driver: &mut driver::Driver,
    p: &DriverParams,
    drive: &D,
    body: &Body,
    i: &DriverInput,
    h: f64,
) -> f64 {
    let w = i.machine_speed(body);
    let feedforward = if p.feedforward {
        let (r, a, gr) = body.resistance(i.target, i.cos, i.sin);
        let force = body.m_eff * i.accel_trace + r + a + gr;
        if force >= 0.0 {
            let f_max = body.driveline.wheel_torque_from(i.envelope(drive, w).0) / body.radius;
            if f_max > 0.0 {
                force / f_max
            } else {
                1.0
            }
        } else {
            force / i.brake_max_n
        }
    } else {
        0.0
    };
    driver.command(p, i.target - i.speed, feedforward, h)
}

/// A command in [-1, 1] as pedals: throttle asks for a share of the
/// motoring envelope, the brake pedal for a share of the brakes' force, of
/// which the regenerative share goes to the machine as far as its
/// generating envelope allows (the friction brakes take the rest).
fn pedals_for<D: Drive>(
    command: f64,
    drive: &D,
    body: &Body,
    regen: &crate::components::regen::RegenParams,
    i: &DriverInput,
) -> Pedals {
    let w = i.machine_speed(body);
    let (t_mot, t_gen) = i.envelope(drive, w);
    let (throttle, brake) = (command.max(0.0), (-command).max(0.0));
    let brake_total = brake * i.brake_max_n;
    let torque_ref = if throttle > 0.0 {
        throttle * t_mot
    } else if brake > 0.0 && i.speed > 0.0 {
        let share = regen.share(i.speed, i.soc);
        body.driveline
            .motor_torque_for(-share * brake_total * body.radius)
            .max(-t_gen)
            .min(0.0)
    } else {
        0.0
    };
    Pedals {
        throttle,
        brake,
        brake_total,
        torque_ref,
        // `envelope` took the grip's torque when it was the lower.
        full_throttle_limit: if t_mot == i.grip_torque.0 {
            Limit::Traction
        } else {
            Limit::MotorTorque
        },
    }
}

/// Sums over a record step's inner steps (J, A s, V s, m, ...).
#[derive(Debug, Default)]
struct StepSums {
    current: f64,
    current_sq: f64,
    voltage: f64,
    bus_j: f64,
    dc_j: f64,
    terminal_j: f64,
    copper_j: f64,
    drag_j: f64,
    shaft_j: f64,
    wheel_j: f64,
    rolling_j: f64,
    aero_j: f64,
    grade_j: f64,
    brake_j: f64,
    slip_j: f64,
    w: f64,
    distance: f64,
    torque_ref: f64,
    throttle: f64,
    brake: f64,
    limited: f64,
    x: [f64; 2],
    u: [f64; 2],
    duty: [f64; 2],
}
