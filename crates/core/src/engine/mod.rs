//! The simulation engines and what they report. The front door is here:
//! [`simulate`] validates a run's parameters and hands it to the engine its
//! mode names. The quasi-static and the dynamic engines are siblings; what
//! both share (set-up, per-step record, totals, time-series row, close)
//! lives in `chassis` and `accounting`.

pub mod accounting;
pub(crate) mod chassis;
pub mod dynamic;
pub mod options;
pub mod quasi_static;
pub mod results;

use crate::components::environment::Environment;
use crate::components::vehicle::VehicleParams;
use crate::cycle::Cycle;
pub use options::{DriverParams, Mode, PedalLog, SimError, SimOptions, Watch};
use results::SimResult;

/// Run `vehicle` over `cycle`. Parameters are validated first; a limit reached
/// during the run never makes it fail.
pub fn simulate(
    vehicle: &VehicleParams,
    environment: &Environment,
    cycle: &Cycle,
    options: &SimOptions,
) -> Result<SimResult, SimError> {
    simulate_watched(vehicle, environment, cycle, options, &mut |_, _| true)
}

/// [`simulate`], with `watch` told the progress (see [`Watch`]).
pub fn simulate_watched(
    vehicle: &VehicleParams,
    environment: &Environment,
    cycle: &Cycle,
    options: &SimOptions,
    watch: Watch<'_>,
) -> Result<SimResult, SimError> {
    vehicle.validate().map_err(|e| e.within("vehicle"))?;
    environment
        .validate()
        .map_err(|e| e.within("environment"))?;
    options.validate().map_err(|e| e.within("options"))?;
    match options.mode {
        Mode::Dynamic => dynamic::simulate_dynamic(vehicle, environment, cycle, options, watch),
        Mode::QuasiStatic => {
            let result = quasi_static::simulate_quasi_static(vehicle, environment, cycle, options)?;
            let end = cycle.time_s().last().copied().unwrap_or(0.0);
            if !watch(end, result.timeseries.as_ref()) {
                return Err(SimError::Stopped { at_s: end });
            }
            Ok(result)
        }
    }
}
