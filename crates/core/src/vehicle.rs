//! The whole vehicle: body, road load, rotating inertia, driveline, motor,
//! battery, regenerative braking and auxiliary loads.

use serde::{Deserialize, Serialize};

use crate::battery::BatteryParams;
use crate::cabin::CabinParams;
use crate::check::{self, Checked, ParamError};
use crate::driveline::Driveline;
use crate::motor::MotorParams;
use crate::regen::RegenParams;
use crate::road_load::RoadLoad;
use crate::thermal::ThermalParams;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleParams {
    /// Short identifier, e.g. "tesla_model3_rwd".
    #[serde(default)]
    pub name: String,
    /// What the vehicle is and where its numbers come from.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub description: String,
    /// Mass of the vehicle ready to drive, kg (everything but the payload).
    pub mass_kg: f64,
    /// Passengers and cargo, kg. Default 0.
    #[serde(default)]
    pub payload_kg: f64,
    /// Dynamic rolling radius of the driven wheels, m.
    pub wheel_radius_m: f64,
    pub rotating_inertia: RotatingInertia,
    pub road_load: RoadLoad,
    pub driveline: Driveline,
    pub motor: MotorParams,
    pub battery: BatteryParams,
    #[serde(default)]
    pub regen: RegenParams,
    /// Named constant electrical loads on the traction bus.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub aux_loads: Vec<AuxLoad>,
    /// Motor, inverter and coolant-loop temperatures (absent: not modelled).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thermal: Option<ThermalParams>,
    /// Cabin and HVAC (absent: no cabin loads).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cabin: Option<CabinParams>,
}

/// Inertia of wheels, axles and motor, as an equivalent mass.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum RotatingInertia {
    /// Effective mass = factor x (mass + payload); 1.04 in seed 003 eq. 5.
    MassFactor { factor: f64 },
    /// Effective mass = mass + payload + (J_motor N^2 + J_wheels) / r^2 (seed 001
    /// slide 52), with J_motor from `motor.inertia_kg_m2`.
    Components {
        /// All wheels, axles and brake discs together, kg m^2.
        wheels_kg_m2: f64,
    },
}

/// A named constant electrical load (lights, radio, A/C, heater, data logger).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AuxLoad {
    pub name: String,
    pub power_w: f64,
}

impl VehicleParams {
    /// Mass carried, kg.
    pub fn total_mass_kg(&self) -> f64 {
        self.mass_kg + self.payload_kg
    }

    /// Translational mass plus the rotating parts' equivalent mass, kg.
    pub fn effective_mass_kg(&self) -> f64 {
        let m = self.total_mass_kg();
        match self.rotating_inertia {
            RotatingInertia::MassFactor { factor } => factor * m,
            RotatingInertia::Components { wheels_kg_m2 } => {
                let n = self.driveline.gear_ratio;
                m + (self.motor.inertia_kg_m2 * n * n + wheels_kg_m2)
                    / (self.wheel_radius_m * self.wheel_radius_m)
            }
        }
    }

    pub fn aux_power_w(&self) -> f64 {
        self.aux_loads.iter().map(|a| a.power_w).sum()
    }

    /// Check every parameter; the error names the offending key's path.
    pub fn validate(&self) -> Checked {
        check::in_range("mass_kg", self.mass_kg, 1.0, 100_000.0)?;
        check::in_range("payload_kg", self.payload_kg, 0.0, 50_000.0)?;
        check::in_range("wheel_radius_m", self.wheel_radius_m, 0.05, 2.0)?;
        match self.rotating_inertia {
            RotatingInertia::MassFactor { factor } => check::in_range("factor", factor, 1.0, 2.0),
            RotatingInertia::Components { wheels_kg_m2 } => {
                check::in_range("wheels_kg_m2", wheels_kg_m2, 0.0, 1000.0)
            }
        }
        .map_err(|e| e.within("rotating_inertia"))?;
        self.road_load
            .validate()
            .map_err(|e| e.within("road_load"))?;
        self.driveline
            .validate()
            .map_err(|e| e.within("driveline"))?;
        self.motor.validate().map_err(|e| e.within("motor"))?;
        self.battery.validate().map_err(|e| e.within("battery"))?;
        self.regen.validate().map_err(|e| e.within("regen"))?;
        if let Some(t) = &self.thermal {
            t.validate().map_err(|e| e.within("thermal"))?;
        }
        if let Some(c) = &self.cabin {
            c.validate().map_err(|e| e.within("cabin"))?;
        }
        for (i, a) in self.aux_loads.iter().enumerate() {
            let at = |e: ParamError| e.within(&format!("aux_loads[{i}]"));
            check::in_range("power_w", a.power_w, 0.0, 100_000.0).map_err(at)?;
            if a.name.trim().is_empty() {
                return Err(at(ParamError::new("name", "must not be empty")));
            }
        }
        Ok(())
    }
}
