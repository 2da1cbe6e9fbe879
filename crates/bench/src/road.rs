//! The road the dynamometer emulates, computed from what the bench
//! measures: the load torque for the shaft's measured speed and
//! acceleration at the distance driven, and the friction brakes' share of
//! the braking the trace asks for (seed 004, Figure 8).
//!
//! At the shaft (the traction motor's, through the vehicle's single ratio
//! G and its driveline losses):
//!
//! `T_load = T_shaft(F_roll + F_aero + F_grade + m_eff a) - J_bench dw/dt`
//!
//! with `v = w r / G` and `a = (dw/dt) r / G`. The bench's own inertia
//! (rotors, coupling) is accelerated by the motor anyway, so the
//! dynamometer leaves out its part, as `tractive dyno` does offline.

use std::collections::VecDeque;

use tractive_core::components::battery::{AnyPack, BatteryState};
use tractive_core::components::driveline::DrivelineFactors;
use tractive_core::components::motor::MotorParams;
use tractive_core::components::regen::RegenParams;
use tractive_core::components::road_load::{slope_of, RoadLoadCoefficients};
use tractive_core::cycle::GradeProfile;
use tractive_core::util::units::G;
use tractive_io::Scenario;

use crate::BenchError;

/// Below this road speed rolling resistance and the driveline's Coulomb
/// friction fade linearly to zero, m/s: a shaft at rest is not pushed
/// backwards, and a speed sensor's noise about zero does not make the
/// load chatter between plus and minus its full rolling value.
pub const ROLLING_FADE_MPS: f64 = 0.05;

/// The largest bench inertia, kg m^2 (as `tractive dyno`).
pub const MAX_BENCH_INERTIA_KG_M2: f64 = tractive_studies::dyno::MAX_BENCH_INERTIA_KG_M2;

/// The emulated vehicle, reduced to what the load torque needs.
#[derive(Debug, Clone)]
pub struct RoadEmulation {
    road: RoadLoadCoefficients,
    headwind_mps: f64,
    mass_kg: f64,
    effective_mass_kg: f64,
    radius_m: f64,
    ratio: f64,
    factors: DrivelineFactors,
    grade: GradeProfile,
    cursor: usize,
    regen: RegenParams,
    bench_inertia_kg_m2: f64,
    /// The vehicle's machine and pack, for the brake blending's limits.
    motor: MotorParams,
    pack: AnyPack,
    battery: BatteryState,
}

/// The share of the machine's generating capacity the emulated brake
/// blending gives it at most; the friction brakes take the rest. Below
/// one so that the drive's speed loop keeps headroom to correct: a drive
/// at its limit no longer damps the shaft, and the inertia emulation from
/// measured acceleration then diverges (docs/bench.md).
pub const BLEND_MARGIN: f64 = 0.9;

/// The road forces at one instant, N (at the wheels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelForces {
    /// Rolling resistance (with the linear term).
    pub rolling_n: f64,
    /// Aerodynamic drag.
    pub aero_n: f64,
    /// The grade's share of the weight.
    pub grade_n: f64,
    /// Effective mass times acceleration.
    pub inertia_n: f64,
}

impl WheelForces {
    /// Their sum, N.
    pub fn total_n(&self) -> f64 {
        self.rolling_n + self.aero_n + self.grade_n + self.inertia_n
    }
}

/// Whether a bench can emulate the scenario's vehicle: one fixed ratio
/// (no gearbox) and rigid wheels (no tyre slip).
pub fn check_emulable(scenario: &Scenario) -> Result<(), BenchError> {
    let v = &scenario.vehicle;
    if v.driveline.gearbox.is_some() {
        return Err(BenchError::setting(
            "vehicle.driveline.gearbox",
            "the bench emulates a single fixed ratio; remove the gearbox (or emulate one gear by its overall ratio)",
        ));
    }
    if v.tyres.is_some() {
        return Err(BenchError::setting(
            "vehicle.tyres",
            "the bench emulates rigid wheels; remove [vehicle.tyres] (the shaft has no tyre to slip)",
        ));
    }
    Ok(())
}

impl RoadEmulation {
    /// The scenario's vehicle and environment on a bench whose shaft has
    /// `bench_inertia_kg_m2` of its own. A vehicle with a gearbox or tyre
    /// slip is refused: the bench emulates one fixed ratio and rigid wheels.
    pub fn new(scenario: &Scenario, bench_inertia_kg_m2: f64) -> Result<Self, BenchError> {
        BenchError::in_range(
            "bench_inertia_kg_m2",
            bench_inertia_kg_m2,
            0.0,
            MAX_BENCH_INERTIA_KG_M2,
        )?;
        check_emulable(scenario)?;
        let v = &scenario.vehicle;
        let mass = v.total_mass_kg();
        let env = &scenario.environment;
        let grade = match env.grade_pct {
            Some(g) => GradeProfile::Constant(g / 100.0),
            None => scenario.cycle.grade().clone(),
        };
        Ok(RoadEmulation {
            road: v.road_load.coefficients(mass, env.air_density()),
            headwind_mps: env.headwind_mps,
            mass_kg: mass,
            effective_mass_kg: v.effective_mass_with_rotor_kg(v.motor.inertia_kg_m2),
            radius_m: v.wheel_radius_m,
            ratio: v.driveline.gear_ratio,
            factors: v.driveline.factors(),
            grade,
            cursor: 0,
            regen: v.regen.clone(),
            bench_inertia_kg_m2,
            motor: v.motor.clone(),
            pack: v
                .battery
                .pack(env.ambient_temp_k)
                .map_err(|e| BenchError::setting("vehicle.battery", e.to_string()))?,
            battery: v.battery.initial_state(env.ambient_temp_k),
        })
    }

    /// The shaft's inertia the bench has of its own, kg m^2.
    pub fn bench_inertia_kg_m2(&self) -> f64 {
        self.bench_inertia_kg_m2
    }

    /// The vehicle's effective inertia at the shaft, kg m^2.
    pub fn vehicle_inertia_kg_m2(&self) -> f64 {
        self.effective_mass_kg * (self.radius_m / self.ratio).powi(2)
    }

    /// Road speed at shaft speed `w`, m/s.
    pub fn road_speed(&self, w: f64) -> f64 {
        w * self.radius_m / self.ratio
    }

    /// Shaft speed at road speed `v`, rad/s.
    pub fn shaft_speed(&self, v: f64) -> f64 {
        v * self.ratio / self.radius_m
    }

    /// The road's forces at speed `v` (m/s), acceleration `a` (m/s^2) and
    /// distance `distance_m` driven.
    pub fn wheel_forces(&mut self, v: f64, a: f64, distance_m: f64) -> WheelForces {
        let (cos, sin) = slope_of(self.grade.at(distance_m, &mut self.cursor));
        let fade = (v / ROLLING_FADE_MPS).clamp(-1.0, 1.0);
        WheelForces {
            rolling_n: self.road.rolling_n(v.abs(), cos) * fade,
            aero_n: self.road.aero_n(v + self.headwind_mps),
            grade_n: self.mass_kg * G * sin,
            inertia_n: self.effective_mass_kg * a,
        }
    }

    /// The shaft torque the vehicle would need at wheel torque
    /// `wheel_torque` and road speed `v`, N m: the driveline's losses and
    /// its Coulomb friction (faded at rest as rolling resistance is).
    fn shaft_torque(&self, wheel_torque: f64, v: f64) -> f64 {
        let fade = (v / ROLLING_FADE_MPS).clamp(-1.0, 1.0);
        self.factors.motor_torque_for(wheel_torque) + self.factors.coulomb_nm() * (fade - 1.0)
    }

    /// What the dynamometer applies against the shaft at measured speed
    /// `w` (rad/s) and acceleration `alpha` (rad/s^2) at `distance_m`,
    /// N m (positive brakes a forward-turning shaft).
    pub fn load_torque(&mut self, w: f64, alpha: f64, distance_m: f64) -> f64 {
        let v = self.road_speed(w);
        let a = self.road_speed(alpha);
        let wheel = self.wheel_forces(v, a, distance_m).total_n() * self.radius_m;
        self.shaft_torque(wheel, v) - self.bench_inertia_kg_m2 * alpha
    }

    /// The most braking torque the machine can take at shaft speed `w`
    /// with the pack at `soc`, N m (>= 0): its generating envelope,
    /// narrowed to the pack's charge limit there.
    pub fn generating_capacity(&mut self, w: f64, soc: f64) -> f64 {
        let w = w.max(0.0);
        self.battery.soc = soc.clamp(0.0, 1.0);
        let now = self.pack.now(&self.battery, 1e-2);
        let lim = self.pack.limits(&now);
        -self.motor.torque_within_dc_power(
            -self.motor.max_regen_torque(w),
            w,
            lim.discharge_w,
            lim.charge_w,
        )
    }

    /// The friction brakes' share of the braking the trace asks for, as a
    /// torque the dynamometer adds at the shaft, N m (>= 0), and whether
    /// the machine may regenerate: the vehicle's brake blending. The
    /// trace's wheel torque at speed `v_ref` and acceleration `a_ref` (at
    /// `distance_m`); when it brakes, the machine takes the share
    /// `regen.share(v, soc)` (none when regeneration is off or SOC is at
    /// `max_soc`, seed 004's 90 %), at most [`BLEND_MARGIN`] of its
    /// generating capacity at the measured shaft speed `w`, and the
    /// friction brakes the rest.
    pub fn friction_share(
        &mut self,
        v_ref: f64,
        a_ref: f64,
        distance_m: f64,
        soc: f64,
        w: f64,
    ) -> (f64, bool) {
        let share = self.regen.share(v_ref, soc);
        let wheel = self.wheel_forces(v_ref, a_ref, distance_m).total_n() * self.radius_m;
        if wheel >= 0.0 {
            return (0.0, share > 0.0);
        }
        let asked = share * self.factors.motor_torque_for(wheel);
        let machine = if share > 0.0 {
            asked.max(-BLEND_MARGIN * self.generating_capacity(w, soc))
        } else {
            0.0
        };
        let friction_at_wheel = (self.factors.wheel_torque_from(machine) - wheel).max(0.0);
        (friction_at_wheel / self.ratio, share > 0.0)
    }
}

/// The shaft's acceleration from its measured speed: the slope of a
/// least-squares line through the samples of the last `window_s` seconds
/// (a first-derivative Savitzky-Golay filter). Exact on a constant
/// acceleration; on anything else it gives the slope at the window's
/// middle, `window_s / 2` late. Noise of standard deviation s on n evenly
/// spaced samples gives the slope an error of about
/// s sqrt(12 / n) / window_s.
#[derive(Debug, Clone)]
pub struct SlopeFilter {
    window_s: f64,
    samples: VecDeque<(f64, f64)>,
    capacity: usize,
}

impl SlopeFilter {
    /// A filter over `window_s` seconds holding at most `capacity` samples
    /// (the loop's rate times the window, checked by the caller).
    pub fn new(window_s: f64, capacity: usize) -> Self {
        SlopeFilter {
            window_s,
            samples: VecDeque::with_capacity(capacity),
            capacity: capacity.max(2),
        }
    }

    /// Add the sample `x` at time `t` (s, increasing).
    pub fn push(&mut self, t: f64, x: f64) {
        while self
            .samples
            .front()
            .is_some_and(|&(t0, _)| t - t0 > self.window_s * (1.0 + 1e-9))
            || self.samples.len() >= self.capacity
        {
            self.samples.pop_front();
        }
        self.samples.push_back((t, x));
    }

    /// The slope, units of x per second (0 until two samples).
    pub fn slope(&self) -> f64 {
        let n = self.samples.len();
        if n < 2 {
            return 0.0;
        }
        // About the newest sample's time: no cancellation at large t.
        let t_ref = self.samples[n - 1].0;
        let (mut st, mut sx, mut stt, mut stx) = (0.0, 0.0, 0.0, 0.0);
        for &(t, x) in &self.samples {
            let t = t - t_ref;
            st += t;
            sx += x;
            stt += t * t;
            stx += t * x;
        }
        let nf = n as f64;
        let den = nf * stt - st * st;
        if den <= 0.0 {
            return 0.0;
        }
        (nf * stx - st * sx) / den
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;
    use tractive_io::{load_str, Overrides};

    fn bench_vehicle(extra: &str) -> Scenario {
        let text = format!(
            "cycle = \"ece15\"\nvehicle = {{ preset = \"bench_light_ev\" }}\n\
             [environment]\nair_density_kg_m3 = 1.2\n{extra}"
        );
        load_str("<test>", &text, Path::new("."), &Overrides::default()).unwrap()
    }

    #[test]
    fn the_load_is_the_road_load_equations_by_hand() {
        // Seed 004, Table 2: 200 kg, r 0.278 m, A 0.9 m^2, Crr 0.01, rho 1.2,
        // Cd 0.3; a direct drive (G = 1, efficiency 1, no rotating-mass term).
        let mut e = RoadEmulation::new(&bench_vehicle("grade_pct = 3.0\n"), 0.2).unwrap();
        let (m, r, g) = (200.0, 0.278, 9.80665);
        let v = 10.0;
        let w = v / r;
        let alpha = 2.0;
        let a = alpha * r;
        let angle = (0.03f64).atan();
        let by_hand = r
            * (0.01 * m * g * angle.cos()
                + 0.5 * 1.2 * 0.3 * 0.9 * v * v
                + m * g * angle.sin()
                + m * a)
            - 0.2 * alpha;
        let got = e.load_torque(w, alpha, 100.0);
        assert!(
            (got - by_hand).abs() < 1e-9 * by_hand.abs(),
            "{got} vs {by_hand}"
        );
        assert!((e.vehicle_inertia_kg_m2() - m * r * r).abs() < 1e-12);
    }

    #[test]
    fn a_headwind_and_a_shaft_at_rest() {
        let mut e = RoadEmulation::new(&bench_vehicle("headwind_mps = 5.0\n"), 0.0).unwrap();
        // At rest only the wind pushes: 1/2 rho Cd A w^2 r.
        let at_rest = e.load_torque(0.0, 0.0, 0.0);
        let wind = 0.5 * 1.2 * 0.3 * 0.9 * 25.0 * 0.278;
        assert!((at_rest - wind).abs() < 1e-12, "{at_rest} vs {wind}");
        // Rolling resistance fades in over the first 5 cm/s.
        let half = e.load_torque(e.shaft_speed(0.5 * ROLLING_FADE_MPS), 0.0, 0.0);
        let rolling_half = 0.5 * 0.01 * 200.0 * 9.80665 * 0.278;
        let aero = 0.5 * 1.2 * 0.3 * 0.9 * (5.0 + 0.025f64).powi(2) * 0.278;
        assert!((half - rolling_half - aero).abs() < 1e-9);
    }

    #[test]
    fn the_friction_brakes_take_what_regeneration_does_not() {
        let mut e = RoadEmulation::new(&bench_vehicle(""), 0.0).unwrap();
        // Braking at 1 m/s^2 from 10 m/s, SOC 0.5: the machine takes it all
        // (the bench preset regenerates the full request above 10 km/h).
        let (friction, regen) = e.friction_share(5.0, -0.5, 0.0, 0.5, 5.0 / 0.278);
        assert_eq!((friction, regen), (0.0, true));
        // Braking harder than the pack's 18 A charge limit lets the machine
        // take: the machine takes BLEND_MARGIN of its capacity, the
        // friction brakes the rest.
        let w = 12.0 / 0.278;
        let capacity = e.generating_capacity(w, 0.5);
        let wheel = 0.278 * (0.01 * 200.0 * 9.80665 + 0.5 * 1.2 * 0.3 * 0.9 * 144.0 - 300.0);
        assert!(capacity > 0.0 && capacity < -wheel, "{capacity}");
        let (friction, _) = e.friction_share(12.0, -1.5, 0.0, 0.5, w);
        assert!(
            (friction - (-wheel - BLEND_MARGIN * capacity)).abs() < 1e-9,
            "{friction}"
        );
        // Below 10 km/h regeneration fades (to none at 3 km/h): at 2 m/s
        // (7.2 km/h) the machine takes 60 % of the request.
        let wheel = 0.278 * (0.01 * 200.0 * 9.80665 + 0.5 * 1.2 * 0.3 * 0.9 * 4.0 - 40.0);
        let (friction, _) = e.friction_share(2.0, -0.2, 0.0, 0.5, 2.0 / 0.278);
        assert!((friction + 0.4 * wheel).abs() < 1e-9, "{friction}");
        // At SOC 0.9 (seed 004's gate) the friction brakes take it all.
        let (friction, regen) = e.friction_share(10.0, -1.0, 0.0, 0.9, 10.0 / 0.278);
        let wheel = 0.278 * (0.01 * 200.0 * 9.80665 + 0.5 * 1.2 * 0.3 * 0.9 * 100.0 - 200.0);
        assert!(!regen);
        assert!((friction + wheel).abs() < 1e-9, "{friction} vs {}", -wheel);
        // Accelerating: no friction.
        assert_eq!(e.friction_share(10.0, 1.0, 0.0, 0.9, 36.0).0, 0.0);
    }

    #[test]
    fn refuses_what_a_bench_cannot_emulate() {
        let sc = bench_vehicle("");
        assert!(RoadEmulation::new(&sc, -1.0).is_err());
        assert!(RoadEmulation::new(&sc, 1e3).is_err());
    }

    #[test]
    fn the_slope_filter_is_exact_on_a_constant_acceleration() {
        let mut f = SlopeFilter::new(0.05, 100);
        let (w0, alpha) = (3.0, 7.25);
        for k in 0..400 {
            let t = 1000.0 + k as f64 * 0.005;
            f.push(t, w0 + alpha * (t - 1000.0));
            if k >= 1 {
                assert!((f.slope() - alpha).abs() < 1e-9, "k {k}: {}", f.slope());
            }
        }
        // The window holds 50 ms: 11 samples at 200 Hz.
        assert_eq!(f.samples.len(), 11);
    }
}
