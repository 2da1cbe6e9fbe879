//! A live run beside the offline simulation of the same case, figure by
//! figure, as seed 004's Table 5 sets them side by side: energy drawn and
//! recovered, net energy, peak power; then the friction brakes' energy,
//! the final state of charge and the distance.

use serde::Serialize;
use tractive_core::Summary;
use tractive_io::Scenario;

use crate::control::BenchSummary;
use crate::BenchError;

/// One figure, live and offline.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Figure {
    /// The figure's key, with its unit (`total_energy_j`).
    pub key: &'static str,
    /// In words.
    pub label: &'static str,
    /// Measured on the bench; None when the bench measured no power.
    pub live: Option<f64>,
    /// The offline run's.
    pub offline: f64,
    /// `live - offline` relative to `basis`, %.
    pub difference_pct: Option<f64>,
    /// What the difference is relative to: the offline figure itself, or
    /// for the net energy (a small difference of two large ones on a
    /// downhill case) the offline energy out.
    pub basis: f64,
}

/// The offline run of the live run's scenario (its own mode and options),
/// as `tractive run` and `tractive cases` compute it.
pub fn offline(scenario: &Scenario) -> Result<Summary, BenchError> {
    scenario
        .run()
        .map(|r| r.summary)
        .map_err(|e| BenchError::setting("scenario", format!("the offline run failed: {e}")))
}

/// The live summary's figures beside the offline run's.
pub fn compare(live: &BenchSummary, offline: &Summary) -> Vec<Figure> {
    let j = |kwh: f64| kwh * 3.6e6;
    let out = j(offline.battery_energy_out_kwh);
    let figure = |key, label, live: Option<f64>, offline: f64, basis: f64| Figure {
        key,
        label,
        live,
        offline,
        difference_pct: live
            .filter(|_| basis != 0.0)
            .map(|l| 100.0 * (l - offline) / basis.abs()),
        basis,
    };
    let own = |key, label, live, offline| figure(key, label, live, offline, offline);
    vec![
        own(
            "total_energy_j",
            "energy drawn from the pack",
            live.total_energy_j,
            out,
        ),
        own(
            "recovered_energy_j",
            "energy recovered into the pack",
            live.recovered_energy_j,
            j(offline.battery_energy_in_kwh),
        ),
        figure(
            "net_energy_j",
            "net energy (difference relative to the energy drawn)",
            live.net_energy_j,
            j(offline.battery_net_energy_kwh),
            out,
        ),
        own(
            "max_power_w",
            "peak pack power (mean over a cycle step)",
            live.max_power_per_cycle_step_w,
            offline.max_battery_power_kw * 1e3,
        ),
        own(
            "friction_brake_energy_j",
            "energy of the friction brakes",
            Some(live.friction_brake_energy_j),
            j(offline.friction_brake_energy_kwh),
        ),
        own(
            "final_soc",
            "state of charge at the end",
            Some(live.final_soc),
            offline.final_soc,
        ),
        own(
            "distance_km",
            "distance",
            Some(live.distance_km),
            offline.distance_km,
        ),
    ]
}
