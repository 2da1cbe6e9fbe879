//! The range test at several ambient temperatures, in parallel: how far the
//! vehicle goes as the cold (or heat) raises its HVAC load and its pack's
//! resistance.

use rayon::prelude::*;
use serde::Serialize;
use tractive_core::procedures::range::{range_test, RangeResult};
use tractive_core::util::check::{self, Checked};
use tractive_core::util::units::ZERO_CELSIUS_K;
use tractive_core::{Cycle, Environment};
use tractive_io::Scenario;

use crate::error::StudyError;

/// The ambient temperature the comparison is made against, degC.
pub const REFERENCE_AMBIENT_C: f64 = 20.0;

/// One ambient temperature's range test.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AmbientRange {
    /// The ambient temperature, degC.
    pub ambient_c: f64,
    /// The range test at it.
    pub range: RangeResult,
    /// The HVAC's share of the energy used, %.
    pub hvac_share_pct: f64,
    /// The range against the range at [`REFERENCE_AMBIENT_C`], % (none
    /// when that temperature is not among those run).
    pub range_change_pct: Option<f64>,
}

/// An ambient temperature in the range the models hold for: -60 to 70 degC.
pub fn check_ambient(ambient_c: f64) -> Checked {
    check::in_range("ambient_c", ambient_c, -60.0, 70.0)
}

/// The scenario's range test (its vehicle, environment and options, on
/// `sequence`) at each of `ambient_c`, on all cores; rows in the order given.
pub fn by_ambient(
    sc: &Scenario,
    sequence: &[&Cycle],
    trace_miss_kmh: f64,
    ambient_c: &[f64],
) -> Result<Vec<AmbientRange>, StudyError> {
    for &c in ambient_c {
        check_ambient(c)?;
    }
    let results: Vec<(f64, RangeResult)> = ambient_c
        .par_iter()
        .map(|&c| {
            let env = Environment {
                ambient_temp_k: c + ZERO_CELSIUS_K,
                ..sc.environment.clone()
            };
            range_test(&sc.vehicle, &env, sequence, trace_miss_kmh, &sc.options)
                .map(|r| (c, r))
                .map_err(|e| StudyError::run(format!("at {c} C"), e))
        })
        .collect::<Result<_, _>>()?;
    let reference = results
        .iter()
        .find(|(c, _)| *c == REFERENCE_AMBIENT_C)
        .map(|(_, r)| r.range_km);
    Ok(results
        .into_iter()
        .map(|(ambient_c, range)| AmbientRange {
            ambient_c,
            hvac_share_pct: if range.energy_used_kwh > 0.0 {
                100.0 * range.hvac_energy_kwh / range.energy_used_kwh
            } else {
                0.0
            },
            range_change_pct: reference.map(|r| 100.0 * (range.range_km / r - 1.0)),
            range,
        })
        .collect())
}
