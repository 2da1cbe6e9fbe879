//! Regenerative braking strategy: how much of a braking request the motor takes.

use serde::{Deserialize, Serialize};

use crate::util::check::{self, Checked, ParamError};
use crate::util::units::serde_kmh;

/// How braking is shared between regeneration and the friction brakes (`[vehicle.regen]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegenParams {
    /// Whether the motor brakes at all. Default true.
    #[serde(default = "yes")]
    pub enabled: bool,
    /// No regeneration while SOC is at or above this (seed 004 uses 0.9). Default 0.95.
    #[serde(default = "default_max_soc")]
    pub max_soc: f64,
    /// Share of the braking request given to the motor at full speed (the
    /// regeneration coefficient), 0..1. Default 1: the motor takes all it can.
    #[serde(default = "one")]
    pub fraction: f64,
    /// Regeneration fades linearly from `fraction` at this speed (file: km/h)...
    #[serde(
        rename = "fade_start_kmh",
        with = "serde_kmh",
        default = "default_fade_start"
    )]
    pub fade_start_mps: f64,
    /// ...to nothing at this speed (file: km/h). Defaults: see `Default`.
    #[serde(
        rename = "fade_end_kmh",
        with = "serde_kmh",
        default = "default_fade_end"
    )]
    pub fade_end_mps: f64,
}

fn yes() -> bool {
    true
}
fn one() -> f64 {
    1.0
}
fn default_max_soc() -> f64 {
    0.95
}
fn default_fade_start() -> f64 {
    10.0 / 3.6
}
fn default_fade_end() -> f64 {
    3.0 / 3.6
}

impl Default for RegenParams {
    /// Regeneration on below SOC 0.95, the full request above 10 km/h fading to
    /// none at 3 km/h (where the machine's back-EMF is too low to charge usefully).
    fn default() -> Self {
        RegenParams {
            enabled: true,
            max_soc: default_max_soc(),
            fraction: 1.0,
            fade_start_mps: default_fade_start(),
            fade_end_mps: default_fade_end(),
        }
    }
}

impl RegenParams {
    /// Whether the SOC gate refuses regeneration at `soc` (regeneration on,
    /// SOC at or above `max_soc`).
    #[inline]
    pub fn gate_closed(&self, soc: f64) -> bool {
        self.enabled && soc >= self.max_soc
    }

    /// Share of the braking request for the motor at speed `v` (m/s) and SOC.
    #[inline]
    pub fn share(&self, v: f64, soc: f64) -> f64 {
        if !self.enabled || soc >= self.max_soc {
            return 0.0;
        }
        let fade = if v >= self.fade_start_mps {
            1.0
        } else if v <= self.fade_end_mps {
            0.0
        } else {
            (v - self.fade_end_mps) / (self.fade_start_mps - self.fade_end_mps)
        };
        self.fraction * fade
    }

    /// Every value in its allowed range.
    pub fn validate(&self) -> Checked {
        check::in_range("max_soc", self.max_soc, 0.0, 1.0)?;
        check::in_range("fraction", self.fraction, 0.0, 1.0)?;
        check::in_range("fade_end_kmh", self.fade_end_mps * 3.6, 0.0, 100.0)?;
        check::in_range("fade_start_kmh", self.fade_start_mps * 3.6, 0.0, 200.0)?;
        if self.fade_start_mps < self.fade_end_mps {
            return Err(ParamError::new(
                "fade_start_kmh",
                format!(
                    "{} is below fade_end_kmh ({}); regeneration fades out from fade_start_kmh down to fade_end_kmh",
                    self.fade_start_mps * 3.6,
                    self.fade_end_mps * 3.6
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn share_fades_with_speed_and_stops_at_high_soc() {
        let r = RegenParams {
            fraction: 0.8,
            ..Default::default()
        };
        assert_eq!(r.share(20.0, 0.5), 0.8);
        assert_eq!(r.share(0.5, 0.5), 0.0);
        let mid = 0.5 * (r.fade_start_mps + r.fade_end_mps);
        assert!((r.share(mid, 0.5) - 0.4).abs() < 1e-12);
        assert_eq!(r.share(20.0, 0.95), 0.0);
        assert_eq!(
            RegenParams {
                enabled: false,
                ..r
            }
            .share(20.0, 0.5),
            0.0
        );
    }
}
