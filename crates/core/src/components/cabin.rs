//! The cabin and its heating and air conditioning: one lumped node (air and
//! interior) exchanging heat with the outside through the body and glazing,
//! warmed by the sun through the glass, and an HVAC system that holds a
//! set-point within its capacity. Heating by resistance (COP 1) or a heat
//! pump, cooling by a compressor, each with a coefficient of performance; the
//! electrical power is drawn from the battery.
//!
//! Control is ideal within capacity: each step the HVAC delivers the heat that
//! brings the cabin to its set-point by the end of the step (found from the
//! same implicit step the cabin follows), clipped to what it can deliver.
//! With the HVAC off (or saturated) the cabin follows
//! `C dT/dt = Q_hvac + Q_sun - UA (T - T_amb)`, integrated implicitly.

use serde::{Deserialize, Serialize};

use crate::util::check::{self, Checked};
use crate::util::units::{serde_celsius, serde_celsius_opt, ZERO_CELSIUS_K};

/// The cabin as one thermal mass held at a set-point by the HVAC (`[vehicle.cabin]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CabinParams {
    /// Air, seats and trim together, J/K.
    pub heat_capacity_j_per_k: f64,
    /// Body, glazing and ventilation to the outside, W/K.
    pub ua_w_per_k: f64,
    /// Glazing area and the share of sunlight it lets in (solar load with
    /// `environment.solar_irradiance_w_m2`).
    #[serde(default)]
    pub glazing_area_m2: f64,
    /// Share of sunlight the glazing lets in, 0 to 1. Default 0.6.
    #[serde(default = "default_transmittance")]
    pub solar_transmittance: f64,
    /// Set-point (file: C).
    #[serde(
        rename = "set_point_c",
        with = "serde_celsius",
        default = "default_set_point"
    )]
    pub set_point_k: f64,
    /// Cabin temperature at the start (file: C). Default: ambient (a soaked car).
    #[serde(
        rename = "initial_temp_c",
        with = "serde_celsius_opt",
        default,
        skip_serializing_if = "Option::is_none"
    )]
    pub initial_temp_k: Option<f64>,
    /// The heater.
    pub heating: Hvac,
    /// The air conditioning.
    pub cooling: Hvac,
}

/// One direction of the HVAC: its largest electrical power and its COP (heat
/// moved per unit of electricity; 1 for a resistance heater), constant or
/// over the ambient temperature (a heat pump's falls in the cold).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hvac {
    /// Largest electrical power, W.
    pub max_power_w: f64,
    /// Heat moved per unit of electricity (1 for a resistance heater).
    pub cop: f64,
    /// COP over ambient temperature instead of `cop`: linear between the
    /// points, held beyond them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cop_by_ambient: Option<CopCurve>,
}

/// A COP over ambient temperature.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CopCurve {
    /// Ambient temperatures, degC, increasing.
    pub ambient_c: Vec<f64>,
    /// The COP at each.
    pub cop: Vec<f64>,
}

impl Hvac {
    /// The COP at ambient `t_amb_k`.
    pub fn cop_at(&self, t_amb_k: f64) -> f64 {
        match &self.cop_by_ambient {
            Some(c) => {
                crate::util::interp::lerp_table(&c.ambient_c, &c.cop, t_amb_k - ZERO_CELSIUS_K)
            }
            None => self.cop,
        }
    }

    fn validate(&self) -> Checked {
        check::in_range("max_power_w", self.max_power_w, 0.0, 50_000.0)?;
        check::in_range("cop", self.cop, 0.1, 10.0)?;
        if let Some(c) = &self.cop_by_ambient {
            let within = |e: crate::util::check::ParamError| e.within("cop_by_ambient");
            check::breakpoints("ambient_c", &c.ambient_c, 1).map_err(within)?;
            check::same_len("cop", c.cop.len(), c.ambient_c.len(), "ambient_c").map_err(within)?;
            check::all_in_range("cop", &c.cop, 0.1, 10.0).map_err(within)?;
        }
        Ok(())
    }
}

fn default_transmittance() -> f64 {
    0.6
}
fn default_set_point() -> f64 {
    21.0 + ZERO_CELSIUS_K
}

/// The cabin's state: its temperature, K.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CabinState {
    /// Cabin air temperature, K.
    pub temp_k: f64,
}

/// One step of the cabin, W (means over the step).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CabinStep {
    /// Heat the HVAC put in (negative: took out).
    pub hvac_heat_w: f64,
    /// Electrical power of heating and of cooling.
    pub heating_w: f64,
    /// Electrical power of cooling.
    pub cooling_w: f64,
    /// Solar heat through the glazing.
    pub solar_w: f64,
}

impl CabinParams {
    /// Every value in its allowed range.
    pub fn validate(&self) -> Checked {
        check::positive("heat_capacity_j_per_k", self.heat_capacity_j_per_k)?;
        check::in_range("ua_w_per_k", self.ua_w_per_k, 0.0, 10_000.0)?;
        check::in_range("glazing_area_m2", self.glazing_area_m2, 0.0, 20.0)?;
        check::in_range("solar_transmittance", self.solar_transmittance, 0.0, 1.0)?;
        check::in_range("set_point_c", self.set_point_k - ZERO_CELSIUS_K, 5.0, 35.0)?;
        if let Some(t) = self.initial_temp_k {
            check::in_range("initial_temp_c", t - ZERO_CELSIUS_K, -60.0, 90.0)?;
        }
        for (name, h) in [("heating", &self.heating), ("cooling", &self.cooling)] {
            h.validate().map_err(|e| e.within(name))?;
        }
        Ok(())
    }

    /// The state at the start: `initial_temp_k`, else the ambient `t_amb_k`.
    pub fn initial_state(&self, t_amb_k: f64) -> CabinState {
        CabinState {
            temp_k: self.initial_temp_k.unwrap_or(t_amb_k),
        }
    }

    /// Advance the cabin by `dt` at ambient `t_amb_k` under sunlight
    /// `irradiance_w_m2`; what the HVAC did and drew.
    pub fn step(
        &self,
        s: &mut CabinState,
        t_amb_k: f64,
        irradiance_w_m2: f64,
        dt: f64,
    ) -> CabinStep {
        let c = self.heat_capacity_j_per_k / dt;
        let solar_w = irradiance_w_m2 * self.glazing_area_m2 * self.solar_transmittance;
        // Implicit step: (c + UA) T' = c T + Q + Q_sun + UA T_amb.
        let free = c * s.temp_k + solar_w + self.ua_w_per_k * t_amb_k;
        let diag = c + self.ua_w_per_k;
        let needed = diag * self.set_point_k - free;
        let (cop_heat, cop_cool) = (self.heating.cop_at(t_amb_k), self.cooling.cop_at(t_amb_k));
        let q = needed.clamp(
            -self.cooling.max_power_w * cop_cool,
            self.heating.max_power_w * cop_heat,
        );
        s.temp_k = (free + q) / diag;
        CabinStep {
            hvac_heat_w: q,
            heating_w: if q > 0.0 { q / cop_heat } else { 0.0 },
            cooling_w: if q < 0.0 { -q / cop_cool } else { 0.0 },
            solar_w,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cabin(heat_w: f64, cool_w: f64) -> CabinParams {
        CabinParams {
            heat_capacity_j_per_k: 60_000.0,
            ua_w_per_k: 40.0,
            glazing_area_m2: 2.0,
            solar_transmittance: 0.5,
            set_point_k: 21.0 + ZERO_CELSIUS_K,
            initial_temp_k: None,
            heating: Hvac {
                max_power_w: heat_w,
                cop: 2.5,
                cop_by_ambient: None,
            },
            cooling: Hvac {
                max_power_w: cool_w,
                cop: 2.0,
                cop_by_ambient: None,
            },
        }
    }

    #[test]
    fn without_hvac_the_cabin_settles_at_ambient_plus_sun_over_ua() {
        // tau = C / UA = 1500 s; the sun adds 800 x 2 x 0.5 / 40 = 20 K.
        let p = cabin(0.0, 0.0);
        let amb = 30.0 + ZERO_CELSIUS_K;
        let mut s = p.initial_state(amb);
        let dt = 1.0;
        let h = dt * p.ua_w_per_k / p.heat_capacity_j_per_k;
        for n in 1..=30_000 {
            let st = p.step(&mut s, amb, 800.0, dt);
            assert_eq!((st.heating_w, st.cooling_w), (0.0, 0.0));
            // Backward Euler's own closed form, to rounding.
            let rise = 20.0 * (1.0 - (1.0 + h).powi(-n));
            assert!((s.temp_k - amb - rise).abs() < 1e-9, "step {n}");
        }
        assert!((s.temp_k - amb - 20.0).abs() < 1e-6);
    }

    #[test]
    fn a_heat_pump_cop_follows_the_ambient() {
        let mut p = cabin(6000.0, 5000.0);
        p.heating.cop_by_ambient = Some(CopCurve {
            ambient_c: vec![-20.0, 0.0, 10.0],
            cop: vec![1.2, 2.0, 3.0],
        });
        p.validate().unwrap();
        let at = |c: f64| p.heating.cop_at(c + ZERO_CELSIUS_K);
        assert!((at(-10.0) - 1.6).abs() < 1e-12 && at(-30.0) == 1.2 && at(20.0) == 3.0);
        // Holding 21 C at -10 C: UA dT / COP(-10 C).
        let amb = -10.0 + ZERO_CELSIUS_K;
        let mut s = CabinState {
            temp_k: p.set_point_k,
        };
        let st = p.step(&mut s, amb, 0.0, 1.0);
        assert!((st.heating_w - 40.0 * 31.0 / 1.6).abs() < 1e-6, "{st:?}");
    }

    #[test]
    fn hvac_holds_the_set_point_when_it_can_and_draws_heat_over_cop() {
        let p = cabin(6000.0, 5000.0);
        // Winter, cold-soaked: the heater runs flat out, then holds 21 C,
        // drawing UA (T_set - T_amb) / COP once there.
        let amb = -10.0 + ZERO_CELSIUS_K;
        let mut s = p.initial_state(amb);
        let first = p.step(&mut s, amb, 0.0, 1.0);
        assert_eq!(first.heating_w, 6000.0);
        assert!((first.hvac_heat_w - 6000.0 * 2.5).abs() < 1e-9);
        for _ in 0..3600 {
            p.step(&mut s, amb, 0.0, 1.0);
        }
        assert!((s.temp_k - p.set_point_k).abs() < 1e-9);
        let hold = p.step(&mut s, amb, 0.0, 1.0);
        assert!(
            (hold.heating_w - 40.0 * 31.0 / 2.5).abs() < 1e-6,
            "{hold:?}"
        );
        // Summer sun: the A/C takes out UA (T_amb - T_set) + sun, over its COP.
        let amb = 35.0 + ZERO_CELSIUS_K;
        let mut s = CabinState {
            temp_k: p.set_point_k,
        };
        let st = p.step(&mut s, amb, 800.0, 1.0);
        let load = 40.0 * 14.0 + 800.0;
        assert!(
            (st.cooling_w - load / 2.0).abs() < 1e-6 && st.heating_w == 0.0,
            "{st:?}"
        );
        assert!((s.temp_k - p.set_point_k).abs() < 1e-9);
    }
}
