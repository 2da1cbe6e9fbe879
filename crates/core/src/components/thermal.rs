//! Machine and power-electronics temperatures with a coolant loop (seed 002,
//! section 2.4): lumped nodes for the motor, the inverter and the coolant,
//! heated by the losses the engine computes (eqs. 19-20), exchanging heat with
//! the coolant (eq. 17) and with the ambient air by natural convection and
//! radiation (eq. 18); a pump, a radiator whose effectiveness follows the air
//! through it (vehicle speed and fan) and a thermostat. The pump's and fan's
//! electrical power is drawn from the battery.
//!
//! The network is a star: the coolant is the hub, each component a leaf.
//! Each step is integrated implicitly (backward Euler) on the whole network:
//! unconditionally stable at any step, first-order accurate (a node with time
//! constant tau lags the exact response by about dt / (2 tau) of its change),
//! and energy-conserving to rounding: heat generated = heat stored + heat to
//! ambient, step by step.

use serde::{Deserialize, Serialize};

use crate::components::battery::PackThermal;
use crate::util::check::{self, Checked};
use crate::util::num::{fmax, fmin};
use crate::util::units::{serde_celsius, serde_celsius_opt, ZERO_CELSIUS_K};

/// Stefan-Boltzmann constant, W/(m^2 K^4).
pub const STEFAN_BOLTZMANN: f64 = 5.670_374_419e-8;
/// Copper's resistance temperature coefficient near 20 C, 1/K.
pub const COPPER_ALPHA_PER_K: f64 = 0.003_93;
/// Air's specific heat, J/(kg K).
const AIR_CP: f64 = 1005.0;

/// A leaf of a star network: heat capacity (J/K), conductance to the hub and
/// to ambient (W/K).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leaf {
    /// Heat capacity, J/K.
    pub capacity: f64,
    /// Conductance to the hub, W/K.
    pub to_hub: f64,
    /// Conductance to ambient, W/K.
    pub to_ambient: f64,
}

/// The constant part of one implicit (backward Euler) step of a star network
/// of `L` leaves around a hub, for one step length: every node i obeys
/// `C_i (T'_i - T_i) / dt = Q_i - G_amb,i (T'_i - T_amb) - sum_j G_ij (T'_i - T'_j)`.
/// Each leaf's equation gives its T' from the hub's, leaving one equation for
/// the hub, whose conductance to ambient may change every step (a radiator).
/// Computed once per step length, so a step costs one division.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Star<const L: usize> {
    dt: f64,
    hub_c: f64,
    leaves: [Leaf; L],
    /// C_i / dt of each leaf.
    leaf_c: [f64; L],
    inv_a: [f64; L],
    /// The hub's diagonal without its conductance to ambient.
    a_hub: f64,
}

impl<const L: usize> Star<L> {
    /// The network's constants for steps of `dt` seconds: the hub's heat
    /// capacity (J/K) and the leaves.
    pub fn new(hub_capacity: f64, leaves: [Leaf; L], dt: f64) -> Self {
        let inv_dt = 1.0 / dt;
        let mut star = Star {
            dt,
            hub_c: hub_capacity * inv_dt,
            leaves,
            leaf_c: [0.0; L],
            inv_a: [0.0; L],
            a_hub: hub_capacity * inv_dt,
        };
        for (i, l) in leaves.iter().enumerate() {
            star.leaf_c[i] = l.capacity * inv_dt;
            star.inv_a[i] = 1.0 / (star.leaf_c[i] + l.to_ambient + l.to_hub);
            star.a_hub += l.to_hub - l.to_hub * l.to_hub * star.inv_a[i];
        }
        star
    }

    /// The step length these constants are for.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Advance the temperatures `t` (hub first, then the leaves) by one step
    /// with heat inputs `hub_heat` and `leaf_heat` (W) and the hub's
    /// conductance to ambient `hub_to_ambient` (W/K).
    pub fn step(
        &self,
        t: &mut [f64],
        hub_heat: f64,
        hub_to_ambient: f64,
        leaf_heat: [f64; L],
        t_amb: f64,
    ) {
        assert_eq!(t.len(), L + 1, "one temperature per node");
        let mut b = [0.0; L];
        let mut b_hub = self.hub_c * t[0] + hub_heat + hub_to_ambient * t_amb;
        for (i, l) in self.leaves.iter().enumerate() {
            b[i] = self.leaf_c[i] * t[i + 1] + leaf_heat[i] + l.to_ambient * t_amb;
            b_hub += l.to_hub * b[i] * self.inv_a[i];
        }
        t[0] = b_hub / (self.a_hub + hub_to_ambient);
        for (i, l) in self.leaves.iter().enumerate() {
            t[i + 1] = (b[i] + l.to_hub * t[0]) * self.inv_a[i];
        }
    }
}

/// A lumped component: the motor or the inverter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComponentThermal {
    /// Mass times specific heat, J/K.
    pub heat_capacity_j_per_k: f64,
    /// (hA) to the coolant while it flows, W/K (eq. 17).
    pub to_coolant_w_per_k: f64,
    /// (hA) to the ambient air by natural convection, W/K (eq. 18).
    #[serde(default)]
    pub to_ambient_w_per_k: f64,
    /// Radiating surface, m^2 (eq. 18), with its emissivity.
    #[serde(default)]
    pub radiating_area_m2: f64,
    /// Emissivity of the radiating surface, 0 to 1.
    #[serde(default = "default_emissivity")]
    pub emissivity: f64,
    /// Highest allowed temperature (file: C): time above it is reported, and
    /// the torque is derated to `derate_floor` of the envelope as it is reached.
    #[serde(rename = "max_temp_c", with = "serde_celsius")]
    pub max_temp_k: f64,
    /// Where derating starts (file: C). Default: 10 K below the maximum.
    #[serde(
        rename = "derate_start_c",
        with = "serde_celsius_opt",
        default,
        skip_serializing_if = "Option::is_none"
    )]
    pub derate_start_k: Option<f64>,
    /// Share of the torque envelope left at the maximum temperature.
    #[serde(default = "default_derate_floor")]
    pub derate_floor: f64,
}

fn default_emissivity() -> f64 {
    0.9
}
fn default_derate_floor() -> f64 {
    0.5
}

impl ComponentThermal {
    /// Share of the torque envelope available at temperature `t_k`.
    pub fn derate(&self, t_k: f64) -> f64 {
        DerateLine::of(self).at(t_k)
    }

    fn validate(&self) -> Checked {
        check::positive("heat_capacity_j_per_k", self.heat_capacity_j_per_k)?;
        check::in_range("to_coolant_w_per_k", self.to_coolant_w_per_k, 0.0, 1e5)?;
        check::in_range("to_ambient_w_per_k", self.to_ambient_w_per_k, 0.0, 1e5)?;
        check::in_range("radiating_area_m2", self.radiating_area_m2, 0.0, 100.0)?;
        check::in_range("emissivity", self.emissivity, 0.0, 1.0)?;
        check::in_range("max_temp_c", self.max_temp_k - ZERO_CELSIUS_K, 0.0, 400.0)?;
        if let Some(s) = self.derate_start_k {
            check::in_range(
                "derate_start_c",
                s - ZERO_CELSIUS_K,
                -60.0,
                self.max_temp_k - ZERO_CELSIUS_K - 0.1,
            )?;
        }
        check::in_range("derate_floor", self.derate_floor, 0.0, 1.0)
    }

    /// eps sigma A, W/K^4: the surface radiates eps sigma A (T^4 - Ta^4)
    /// to surroundings at ambient temperature (eq. 18).
    fn radiation(&self) -> f64 {
        self.emissivity * STEFAN_BOLTZMANN * self.radiating_area_m2
    }

    fn leaf(&self) -> Leaf {
        Leaf {
            capacity: self.heat_capacity_j_per_k,
            to_hub: self.to_coolant_w_per_k,
            to_ambient: self.to_ambient_w_per_k,
        }
    }
}

/// The coolant, its pump and the radiator with fan and thermostat.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoolantLoop {
    /// Coolant, hoses and radiator core together, J/K.
    pub heat_capacity_j_per_k: f64,
    /// Pump flow while running, litres per minute.
    pub flow_lpm: f64,
    /// Coolant properties (default: 50 % ethylene glycol near 40 C).
    #[serde(default = "default_coolant_density")]
    pub density_kg_m3: f64,
    /// Coolant specific heat, J/(kg K).
    #[serde(default = "default_coolant_cp")]
    pub specific_heat_j_per_kg_k: f64,
    /// The pump's electrical power while running, W (it runs for the whole trip).
    pub pump_power_w: f64,
    /// The limit the loop must hold (file: C); seed 002 keeps it below 60 C.
    #[serde(rename = "max_temp_c", with = "serde_celsius")]
    pub max_temp_k: f64,
    /// The radiator, its fan and thermostat.
    pub radiator: Radiator,
}

fn default_coolant_density() -> f64 {
    1070.0
}
fn default_coolant_cp() -> f64 {
    3300.0
}

/// The coolant loop's radiator (seed 002's heat exchanger), fan and thermostat.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Radiator {
    /// Overall conductance of the core, W/K.
    pub ua_w_per_k: f64,
    /// Frontal area of the core, m^2.
    pub face_area_m2: f64,
    /// Share of the vehicle speed reaching the core as air speed (ram air).
    #[serde(default = "default_ram_share")]
    pub ram_air_share: f64,
    /// Air speed through the core with the fan on, m/s, and the fan's power, W.
    pub fan_air_speed_mps: f64,
    /// The fan's electrical power while on, W.
    pub fan_power_w: f64,
    /// The fan switches on above `fan_on_c` and off below `fan_off_c` (file: C).
    #[serde(rename = "fan_on_c", with = "serde_celsius")]
    pub fan_on_k: f64,
    /// The fan's switch-off temperature (below `fan_on_k`).
    #[serde(rename = "fan_off_c", with = "serde_celsius")]
    pub fan_off_k: f64,
    /// The thermostat starts opening the radiator path at `thermostat_open_c`
    /// and is fully open 5 K above it (file: C); below, coolant bypasses the
    /// radiator.
    #[serde(rename = "thermostat_open_c", with = "serde_celsius")]
    pub thermostat_open_k: f64,
}

fn default_ram_share() -> f64 {
    0.3
}

/// Thermostat travel from closed to fully open, K.
const THERMOSTAT_BAND_K: f64 = 5.0;

impl Radiator {
    /// Effective conductance from coolant to ambient, W/K: the effectiveness
    /// of a cross-flow exchanger with the air unmixed (between fins) and the
    /// coolant mixed, exact in closed form, times the smaller capacity rate,
    /// for coolant capacity rate `c_cool` (W/K) and air speed `v_air`.
    /// Out of line: it runs only when its inputs change, and keeps the
    /// step's own code free of the calls to `exp`.
    #[inline(never)]
    pub fn conductance(&self, c_cool: f64, v_air: f64, air_density: f64) -> f64 {
        let c_air = air_density * self.face_area_m2 * v_air.max(0.0) * AIR_CP;
        let (c_min, c_max) = (c_cool.min(c_air), c_cool.max(c_air));
        if c_min <= 0.0 {
            return 0.0;
        }
        let ntu = self.ua_w_per_k / c_min;
        let cr = c_min / c_max;
        let eff = if c_air <= c_cool {
            // Unmixed air is the smaller stream.
            (1.0 - (-cr * (1.0 - (-ntu).exp())).exp()) / cr
        } else {
            1.0 - (-(1.0 - (-cr * ntu).exp()) / cr).exp()
        };
        eff.clamp(0.0, 1.0) * c_min
    }

    fn validate(&self) -> Checked {
        check::in_range("ua_w_per_k", self.ua_w_per_k, 0.0, 1e5)?;
        check::in_range("face_area_m2", self.face_area_m2, 0.0, 10.0)?;
        check::in_range("ram_air_share", self.ram_air_share, 0.0, 1.0)?;
        check::in_range("fan_air_speed_mps", self.fan_air_speed_mps, 0.0, 50.0)?;
        check::in_range("fan_power_w", self.fan_power_w, 0.0, 10_000.0)?;
        check::in_range(
            "fan_off_c",
            self.fan_off_k - ZERO_CELSIUS_K,
            -60.0,
            self.fan_on_k - ZERO_CELSIUS_K,
        )?;
        check::in_range(
            "thermostat_open_c",
            self.thermostat_open_k - ZERO_CELSIUS_K,
            -60.0,
            200.0,
        )
    }
}

impl CoolantLoop {
    /// Capacity rate of the flowing coolant, W/K.
    fn capacity_rate(&self) -> f64 {
        self.flow_lpm * (1.0 / 60_000.0) * self.density_kg_m3 * self.specific_heat_j_per_kg_k
    }

    fn validate(&self) -> Checked {
        check::positive("heat_capacity_j_per_k", self.heat_capacity_j_per_k)?;
        check::in_range("flow_lpm", self.flow_lpm, 0.0, 1000.0)?;
        check::in_range("density_kg_m3", self.density_kg_m3, 500.0, 2000.0)?;
        check::in_range(
            "specific_heat_j_per_kg_k",
            self.specific_heat_j_per_kg_k,
            500.0,
            10_000.0,
        )?;
        check::in_range("pump_power_w", self.pump_power_w, 0.0, 10_000.0)?;
        check::in_range("max_temp_c", self.max_temp_k - ZERO_CELSIUS_K, 0.0, 200.0)?;
        self.radiator.validate().map_err(|e| e.within("radiator"))
    }
}

/// The vehicle's thermal model: `[vehicle.thermal]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThermalParams {
    /// The motor's node.
    pub motor: ComponentThermal,
    /// The inverter's node.
    pub inverter: ComponentThermal,
    /// The coolant loop, the network's hub.
    pub coolant: CoolantLoop,
    /// Every node's temperature at the start (file: C). Default: ambient.
    #[serde(
        rename = "initial_temp_c",
        with = "serde_celsius_opt",
        default,
        skip_serializing_if = "Option::is_none"
    )]
    pub initial_temp_k: Option<f64>,
    /// Where the machine's loss description holds (file: C, default 20 C):
    /// its copper (the loss polynomial's kc T^2 term) scales with
    /// 1 + 0.00393 (T - T_ref).
    #[serde(
        rename = "losses_reference_temp_c",
        with = "serde_celsius",
        default = "default_losses_reference"
    )]
    pub losses_reference_temp_k: f64,
    /// Couples the battery pack to the loop through a cooling plate, W/K:
    /// the pack's lumped temperature (`[vehicle.battery.thermal]`, required)
    /// becomes a node of this network, its cell losses heating it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub battery_to_coolant_w_per_k: Option<f64>,
}

fn default_losses_reference() -> f64 {
    20.0 + ZERO_CELSIUS_K
}

impl ThermalParams {
    /// Every node's constants in their allowed range.
    pub fn validate(&self) -> Checked {
        self.motor.validate().map_err(|e| e.within("motor"))?;
        self.inverter.validate().map_err(|e| e.within("inverter"))?;
        self.coolant.validate().map_err(|e| e.within("coolant"))?;
        if let Some(t) = self.initial_temp_k {
            check::in_range("initial_temp_c", t - ZERO_CELSIUS_K, -60.0, 200.0)?;
        }
        if let Some(g) = self.battery_to_coolant_w_per_k {
            check::in_range("battery_to_coolant_w_per_k", g, 1e-6, 1e5)?;
        }
        check::in_range(
            "losses_reference_temp_c",
            self.losses_reference_temp_k - ZERO_CELSIUS_K,
            -60.0,
            200.0,
        )
    }

    /// The state at the start of a run at ambient `t_amb_k`.
    /// The state at the start of a run at ambient `t_amb_k`; `pack` is the
    /// battery's lumped thermal model and starting temperature, for coupling
    /// it to the loop (see `battery_to_coolant_w_per_k`).
    pub fn initial_state(&self, t_amb_k: f64, pack: Option<(&PackThermal, f64)>) -> ThermalState {
        let t = self.initial_temp_k.unwrap_or(t_amb_k);
        let (battery, t_battery) = match (self.battery_to_coolant_w_per_k, pack) {
            (Some(g), Some((p, t_pack))) => (
                Leaf {
                    capacity: p.heat_capacity_j_per_k,
                    to_hub: g,
                    to_ambient: p.conductance_w_per_k,
                },
                t_pack,
            ),
            _ => (
                Leaf {
                    capacity: 1.0,
                    to_hub: 0.0,
                    to_ambient: 0.0,
                },
                t,
            ),
        };
        let mut temp_k = [t; NODES];
        temp_k[BATTERY] = t_battery;
        ThermalState {
            temp_k,
            fan_on: t >= self.coolant.radiator.fan_on_k,
            battery,
            // Built on the first step (dt NaN matches no step).
            star: self.star(battery, f64::NAN),
            radiator: (0.0, 0.0, 0.0),
            k: Derived {
                radiation: [self.motor.radiation(), self.inverter.radiation()],
                derate: [DerateLine::of(&self.motor), DerateLine::of(&self.inverter)],
                coolant_rate: self.coolant.capacity_rate(),
            },
        }
    }

    fn star(&self, battery: Leaf, dt: f64) -> Star<3> {
        Star::new(
            self.coolant.heat_capacity_j_per_k,
            [self.motor.leaf(), self.inverter.leaf(), battery],
            dt,
        )
    }

    /// What the temperatures at the start of a step do to it: the machine's
    /// copper resistance factor, the share of the torque envelope left, and the
    /// pump and fan power, W.
    #[inline]
    pub fn coupling(&self, s: &ThermalState) -> (f64, f64, f64) {
        (
            self.copper_factor(s.temp_k[MOTOR]),
            self.derate(s),
            self.electrical_load(s),
        )
    }

    /// Copper resistance factor of the machine at temperature `t_k`.
    pub fn copper_factor(&self, t_k: f64) -> f64 {
        (1.0 + COPPER_ALPHA_PER_K * (t_k - self.losses_reference_temp_k)).max(0.1)
    }

    /// Advance `s` by `dt` with the motor and inverter losses `q_w` (means
    /// over the step) in the surrounding `air`; the step's heat flows and
    /// electrical loads.
    #[inline]
    pub fn step(&self, s: &mut ThermalState, q_w: [f64; 3], air: Air, dt: f64) -> ThermalStep {
        let [q_motor_w, q_inverter_w, q_battery_w] = q_w;
        let Air {
            speed_mps: v_mps,
            temp_k: t_amb_k,
            density: rho,
        } = air;
        let loop_ = &self.coolant;
        let r = &loop_.radiator;
        let t_cool = s.temp_k[COOLANT];
        // Thermostat opening by the coolant's temperature at the start of the
        // step; the fan as switched at the end of the last one.
        let opening = fmin(
            fmax(
                (t_cool - r.thermostat_open_k) * (1.0 / THERMOSTAT_BAND_K),
                0.0,
            ),
            1.0,
        );
        let fan_air = if s.fan_on { r.fan_air_speed_mps } else { 0.0 };
        let v_air = (r.ram_air_share * v_mps).max(fan_air);
        let c_cool = s.k.coolant_rate * opening;
        if (c_cool, v_air) != (s.radiator.0, s.radiator.1) {
            // No flow on either side (thermostat shut, or standing without
            // the fan) rejects nothing: no need to evaluate the exchanger.
            let g = if c_cool > 0.0 && v_air > 0.0 {
                r.conductance(c_cool, v_air, rho)
            } else {
                0.0
            };
            s.radiator = (c_cool, v_air, g);
        }
        let g_radiator = s.radiator.2;
        if s.star.dt() != dt {
            s.star = self.star(s.battery, dt);
        }
        let star = &s.star;
        let before = s.temp_k;
        // Radiation at the start of the step (explicit): its conductance,
        // 4 eps sigma A T^3, is a few W/K against the node's capacity of
        // thousands of J/K, so this is stable at any vehicle step.
        let a2 = t_amb_k * t_amb_k;
        let radiation_w = |coefficient: f64, t: f64| coefficient * (t * t * (t * t) - a2 * a2);
        let radiated = [
            radiation_w(s.k.radiation[0], before[MOTOR]),
            radiation_w(s.k.radiation[1], before[INVERTER]),
        ];
        star.step(
            &mut s.temp_k,
            0.0,
            g_radiator,
            [
                q_motor_w - radiated[0],
                q_inverter_w - radiated[1],
                q_battery_w,
            ],
            t_amb_k,
        );
        let t = &s.temp_k;
        let radiator_w = g_radiator * (t[COOLANT] - t_amb_k);
        let to_ambient_w = radiator_w
            + radiated[0]
            + radiated[1]
            + self.motor.to_ambient_w_per_k * (t[MOTOR] - t_amb_k)
            + self.inverter.to_ambient_w_per_k * (t[INVERTER] - t_amb_k)
            + s.battery.to_ambient * (t[BATTERY] - t_amb_k);
        let fan_w = if s.fan_on { r.fan_power_w } else { 0.0 };
        // Fan with hysteresis, for the next step.
        if s.temp_k[COOLANT] >= r.fan_on_k {
            s.fan_on = true;
        } else if s.temp_k[COOLANT] <= r.fan_off_k {
            s.fan_on = false;
        }
        ThermalStep {
            radiator_w,
            to_ambient_w,
            pump_w: loop_.pump_power_w,
            fan_w,
        }
    }

    /// Electrical power the pump and fan draw in the step about to start, W.
    pub fn electrical_load(&self, s: &ThermalState) -> f64 {
        let r = &self.coolant.radiator;
        self.coolant.pump_power_w + if s.fan_on { r.fan_power_w } else { 0.0 }
    }

    /// Heat held in the nodes above 0 K, J: its change over a run is the heat stored.
    pub fn heat_content_j(&self, s: &ThermalState) -> f64 {
        self.coolant.heat_capacity_j_per_k * s.temp_k[COOLANT]
            + self.motor.heat_capacity_j_per_k * s.temp_k[MOTOR]
            + self.inverter.heat_capacity_j_per_k * s.temp_k[INVERTER]
            + s.battery.capacity * s.temp_k[BATTERY]
    }

    /// Share of the motor's torque envelope left at the present temperatures
    /// (the lower of the motor's and the inverter's derating).
    pub fn derate(&self, s: &ThermalState) -> f64 {
        fmin(
            s.k.derate[0].at(s.temp_k[MOTOR]),
            s.k.derate[1].at(s.temp_k[INVERTER]),
        )
    }
}

/// Node order in [`ThermalState::temp_k`]: the hub of the star first.
pub const COOLANT: usize = 0;
/// The motor's node.
pub const MOTOR: usize = 1;
/// The inverter's node.
pub const INVERTER: usize = 2;
/// The pack, a leaf when `battery_to_coolant_w_per_k` couples it to the loop;
/// otherwise an inert node (no conductance, no heat) the run ignores.
pub const BATTERY: usize = 3;
/// The number of nodes.
pub const NODES: usize = 4;

/// The thermal network's state: node temperatures and the fan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThermalState {
    /// Coolant, motor, inverter, K.
    pub temp_k: [f64; NODES],
    /// Whether the radiator fan is running (it switches with hysteresis).
    pub fan_on: bool,
    /// The pack as a leaf (inert unless coupled).
    battery: Leaf,
    /// The network's constants for the last step length (a cache only).
    star: Star<3>,
    /// The radiator's conductance for the last (coolant flow, air speed) (a cache only).
    radiator: (f64, f64, f64),
    /// Constants of the parameters, derived once per run.
    k: Derived,
}

/// What a step needs of the parameters, combined once per run so the step
/// does not redo it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Derived {
    /// eps sigma A of the motor and the inverter, W/K^4.
    radiation: [f64; 2],
    /// Derating of the motor and the inverter.
    derate: [DerateLine; 2],
    /// Capacity rate of the coolant with the thermostat open, W/K.
    coolant_rate: f64,
}

/// Share of the envelope left: 1 up to `start_k`, falling linearly to
/// `floor` at `max_k`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct DerateLine {
    start_k: f64,
    max_k: f64,
    floor: f64,
    /// (1 - floor) / (max - start), 1/K.
    slope: f64,
}

impl DerateLine {
    fn of(c: &ComponentThermal) -> Self {
        let start_k = c.derate_start_k.unwrap_or(c.max_temp_k - 10.0);
        DerateLine {
            start_k,
            max_k: c.max_temp_k,
            floor: c.derate_floor,
            slope: (1.0 - c.derate_floor) / (c.max_temp_k - start_k),
        }
    }

    #[inline]
    fn at(&self, t_k: f64) -> f64 {
        if t_k <= self.start_k {
            1.0
        } else if t_k >= self.max_k {
            self.floor
        } else {
            1.0 - self.slope * (t_k - self.start_k)
        }
    }
}

/// The air around the vehicle in a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Air {
    /// The vehicle's mean speed through it (ram air), m/s.
    pub speed_mps: f64,
    /// Its temperature, K.
    pub temp_k: f64,
    /// Its density, kg/m^3.
    pub density: f64,
}

/// Mean heat flows and loads of one step, W.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ThermalStep {
    /// Heat the radiator rejected.
    pub radiator_w: f64,
    /// All heat to the ambient air (radiator, convection, radiation).
    pub to_ambient_w: f64,
    /// The coolant pump's electrical power, W.
    pub pump_w: f64,
    /// The radiator fan's electrical power, W.
    pub fan_w: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_node_approaches_q_over_g_with_time_constant_c_over_g() {
        // C = 1000 J/K, G = 10 W/K: tau = 100 s; Q = 500 W: rise 50 K.
        let (c, g, q, dt) = (1000.0, 10.0, 500.0, 1.0);
        let tau = c / g;
        let star = Star::<0>::new(c, [], dt);
        let mut t = [0.0];
        for n in 1..=2000 {
            star.step(&mut t, q, g, [], 0.0);
            // Backward Euler's own closed form: T_n = Q/G (1 - (1 + dt/tau)^-n), to rounding.
            let exact_be = q / g * (1.0 - (1.0 + dt / tau).powi(-n));
            assert!((t[0] - exact_be).abs() < 1e-9, "step {n}");
            // Against the continuous response Q/G (1 - e^(-t/tau)): the lag of
            // (1 + h)^-n behind e^(-nh) peaks at h / (2e) of the rise to first
            // order in h = dt/tau (0.092 K here; 0.0916 K computed).
            let exact = q / g * (1.0 - (-(n as f64) * dt / tau).exp());
            let bound = dt / tau / (2.0 * std::f64::consts::E) * q / g;
            assert!((t[0] - exact).abs() <= bound, "step {n}");
        }
        // Steady state Q/G after 20 time constants.
        assert!((t[0] - q / g).abs() < 1e-3);
    }

    #[test]
    fn two_node_exchange_conserves_energy_and_equalises() {
        let (c_hub, c_leaf) = (2000.0, 500.0);
        let leaf = Leaf {
            capacity: c_leaf,
            to_hub: 20.0,
            to_ambient: 0.0,
        };
        let star = Star::new(c_hub, [leaf], 1.0);
        let mut t = [100.0, 0.0];
        let energy = |t: &[f64; 2]| c_hub * t[0] + c_leaf * t[1];
        let e0 = energy(&t);
        for _ in 0..5000 {
            star.step(&mut t, 0.0, 0.0, [0.0], 0.0);
            assert!((energy(&t) - e0).abs() < 1e-9 * e0);
        }
        // Both at the capacity-weighted mean, 80 C.
        assert!(
            (t[0] - 80.0).abs() < 1e-6 && (t[1] - 80.0).abs() < 1e-6,
            "{t:?}"
        );
    }

    #[test]
    fn the_star_solution_satisfies_every_node_equation() {
        let leaves = [
            Leaf {
                capacity: 800.0,
                to_hub: 30.0,
                to_ambient: 2.0,
            },
            Leaf {
                capacity: 200.0,
                to_hub: 15.0,
                to_ambient: 0.5,
            },
        ];
        let (hub_c, hub_q, hub_g) = (3000.0, 50.0, 7.0);
        let heat = [400.0, 90.0];
        let before = [40.0, 70.0, 55.0];
        let mut t = before;
        let (t_amb, dt) = (25.0, 2.0);
        Star::new(hub_c, leaves, dt).step(&mut t, hub_q, hub_g, heat, t_amb);
        let hub_residual = hub_c * (t[0] - before[0]) / dt
            - (hub_q - hub_g * (t[0] - t_amb)
                + leaves[0].to_hub * (t[1] - t[0])
                + leaves[1].to_hub * (t[2] - t[0]));
        assert!(hub_residual.abs() < 1e-9, "{hub_residual}");
        for (i, l) in leaves.iter().enumerate() {
            let r = l.capacity * (t[i + 1] - before[i + 1]) / dt
                - (heat[i] - l.to_ambient * (t[i + 1] - t_amb) - l.to_hub * (t[i + 1] - t[0]));
            assert!(r.abs() < 1e-9, "leaf {i}: {r}");
        }
    }

    fn params() -> ThermalParams {
        let component = |c, g_cool, max_c| ComponentThermal {
            heat_capacity_j_per_k: c,
            to_coolant_w_per_k: g_cool,
            to_ambient_w_per_k: 2.0,
            radiating_area_m2: 0.2,
            emissivity: 0.9,
            max_temp_k: max_c + ZERO_CELSIUS_K,
            derate_start_k: None,
            derate_floor: 0.5,
        };
        ThermalParams {
            motor: component(20_000.0, 100.0, 150.0),
            inverter: component(5_000.0, 60.0, 110.0),
            coolant: CoolantLoop {
                heat_capacity_j_per_k: 25_000.0,
                flow_lpm: 12.0,
                density_kg_m3: 1070.0,
                specific_heat_j_per_kg_k: 3300.0,
                pump_power_w: 50.0,
                max_temp_k: 60.0 + ZERO_CELSIUS_K,
                radiator: Radiator {
                    ua_w_per_k: 400.0,
                    face_area_m2: 0.25,
                    ram_air_share: 0.3,
                    fan_air_speed_mps: 3.0,
                    fan_power_w: 120.0,
                    fan_on_k: 50.0 + ZERO_CELSIUS_K,
                    fan_off_k: 45.0 + ZERO_CELSIUS_K,
                    thermostat_open_k: 35.0 + ZERO_CELSIUS_K,
                },
            },
            initial_temp_k: None,
            losses_reference_temp_k: 20.0 + ZERO_CELSIUS_K,
            battery_to_coolant_w_per_k: None,
        }
    }

    #[test]
    fn heat_generated_is_heat_stored_plus_heat_to_ambient_every_step() {
        let p = params();
        p.validate().unwrap();
        let amb = 27.0 + ZERO_CELSIUS_K;
        let mut s = p.initial_state(amb, None);
        let (mut generated, mut stored, mut lost) = (0.0, 0.0, 0.0);
        for k in 0..3600 {
            let q_m = 1500.0 * (1.0 + (k as f64 / 60.0).sin());
            let q_i = 300.0;
            let v = 15.0 * (k as f64 / 300.0).sin().abs();
            let held = p.heat_content_j(&s);
            let air = Air {
                speed_mps: v,
                temp_k: amb,
                density: 1.17,
            };
            let st = p.step(&mut s, [q_m, q_i, 0.0], air, 1.0);
            let stored_w = p.heat_content_j(&s) - held;
            // Relative to the heat content (~2e7 J), rounding is ~1e-8 J.
            let residual = q_m + q_i - stored_w - st.to_ambient_w;
            assert!(residual.abs() < 1e-5, "step {k}: {residual} W");
            generated += q_m + q_i;
            stored += stored_w;
            lost += st.to_ambient_w;
        }
        assert!((generated - stored - lost).abs() < 1e-6 * generated);
        // The loop warms up, opens the thermostat and rejects heat.
        assert!(s.temp_k[COOLANT] > p.coolant.radiator.thermostat_open_k);
        assert!(s.temp_k[MOTOR] > s.temp_k[COOLANT]);
    }

    #[test]
    fn radiator_rejects_more_with_more_air_and_never_more_than_the_smaller_stream() {
        let r = params().coolant.radiator;
        let c_cool = 700.0;
        let g = |v| r.conductance(c_cool, v, 1.2);
        assert_eq!(g(0.0), 0.0);
        assert!(g(1.0) < g(3.0) && g(3.0) < g(10.0));
        for v in [0.5, 1.0, 3.0, 10.0, 30.0] {
            let c_air = 1.2 * r.face_area_m2 * v * AIR_CP;
            assert!(g(v) <= c_cool.min(c_air) + 1e-9);
        }
    }

    #[test]
    fn derating_falls_linearly_to_the_floor_at_the_limit() {
        let m = params().motor;
        let max = m.max_temp_k;
        assert_eq!(m.derate(max - 10.0), 1.0);
        assert!((m.derate(max - 5.0) - 0.75).abs() < 1e-12);
        assert_eq!(m.derate(max + 1.0), 0.5);
        // The network's derating, from the constants it derived at the start
        // of the run: the lower of the motor's and the inverter's.
        let p = params();
        let mut s = p.initial_state(300.0, None);
        s.temp_k[MOTOR] = p.motor.max_temp_k - 4.0;
        s.temp_k[INVERTER] = p.inverter.max_temp_k - 8.0;
        let expected = p.motor.derate(s.temp_k[MOTOR]);
        assert!((expected - 0.7).abs() < 1e-12);
        assert_eq!(
            p.derate(&s),
            expected.min(p.inverter.derate(s.temp_k[INVERTER]))
        );
        s.temp_k[INVERTER] = p.inverter.max_temp_k + 1.0;
        assert_eq!(p.derate(&s), 0.5);
    }
}
