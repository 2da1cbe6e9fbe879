//! Ambient conditions: air density from temperature and pressure (or altitude), wind.

use serde::{Deserialize, Serialize};

use crate::util::check::{self, Checked, ParamError};
use crate::util::units::{serde_celsius, R_DRY_AIR, ZERO_CELSIUS_K};

/// Standard sea-level pressure, Pa.
pub const SEA_LEVEL_PA: f64 = 101_325.0;

/// The conditions of a run: air, wind, road grade, light (`[environment]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Environment {
    /// Ambient air temperature (file: degrees C; struct: K). Default 20 C.
    #[serde(
        rename = "ambient_temp_c",
        with = "serde_celsius",
        default = "default_temp_k"
    )]
    pub ambient_temp_k: f64,
    /// Static air pressure, Pa. When absent it follows from `altitude_m` by the
    /// ISA barometric formula (sea level 101 325 Pa).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pressure_pa: Option<f64>,
    /// Altitude above sea level, m (used only when `pressure_pa` is absent).
    #[serde(default)]
    pub altitude_m: f64,
    /// Fixed air density, kg/m^3, overriding temperature and pressure (some source
    /// documents quote a fixed 1.2 or 1.225).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub air_density_kg_m3: Option<f64>,
    /// Wind along the road, m/s: positive is a headwind, negative a tailwind.
    #[serde(default)]
    pub headwind_mps: f64,
    /// A constant road grade in percent that replaces the cycle's own grade.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grade_pct: Option<f64>,
    /// Sunlight on the vehicle, W/m^2 (the cabin's solar load). Default 0.
    #[serde(default)]
    pub solar_irradiance_w_m2: f64,
    /// Driving at night (switches on loads with `at_night`). Default false.
    #[serde(default)]
    pub night: bool,
}

fn default_temp_k() -> f64 {
    20.0 + ZERO_CELSIUS_K
}

impl Default for Environment {
    fn default() -> Self {
        Environment {
            ambient_temp_k: default_temp_k(),
            pressure_pa: None,
            altitude_m: 0.0,
            air_density_kg_m3: None,
            headwind_mps: 0.0,
            grade_pct: None,
            solar_irradiance_w_m2: 0.0,
            night: false,
        }
    }
}

impl Environment {
    /// Pressure from altitude by the ISA troposphere formula (valid to 11 km).
    pub fn pressure(&self) -> f64 {
        self.pressure_pa
            .unwrap_or_else(|| SEA_LEVEL_PA * (1.0 - 2.255_77e-5 * self.altitude_m).powf(5.255_88))
    }

    /// Dry-air density from the ideal gas law, unless fixed.
    pub fn air_density(&self) -> f64 {
        self.air_density_kg_m3
            .unwrap_or_else(|| self.pressure() / (R_DRY_AIR * self.ambient_temp_k))
    }

    /// Every value in its allowed range.
    pub fn validate(&self) -> Checked {
        check::in_range(
            "ambient_temp_c",
            self.ambient_temp_k - ZERO_CELSIUS_K,
            -60.0,
            70.0,
        )?;
        if let Some(p) = self.pressure_pa {
            check::in_range("pressure_pa", p, 30_000.0, 120_000.0)?;
        }
        check::in_range("altitude_m", self.altitude_m, -500.0, 9_000.0)?;
        check::in_range(
            "solar_irradiance_w_m2",
            self.solar_irradiance_w_m2,
            0.0,
            1400.0,
        )?;
        if let Some(rho) = self.air_density_kg_m3 {
            check::in_range("air_density_kg_m3", rho, 0.3, 2.0)?;
        }
        check::in_range("headwind_mps", self.headwind_mps, -60.0, 60.0)?;
        if let Some(g) = self.grade_pct {
            check::in_range("grade_pct", g, -50.0, 50.0)?;
        }
        Ok(())
    }

    /// The environment, once checked.
    pub fn validated(self) -> Result<Self, ParamError> {
        self.validate()?;
        Ok(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standard_air() {
        let e = Environment {
            ambient_temp_k: 15.0 + ZERO_CELSIUS_K,
            ..Default::default()
        };
        assert!((e.air_density() - 1.2250).abs() < 5e-4);
        let high = Environment {
            altitude_m: 2000.0,
            ..e.clone()
        };
        // ISA: 79 495 Pa at 2000 m.
        assert!((high.pressure() - 79_495.0).abs() < 10.0);
    }
}
