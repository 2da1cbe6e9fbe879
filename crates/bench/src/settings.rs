//! The bench's settings by the names users give them (the CLI's flags
//! without their dashes, the page's query keys, Python's keywords), in
//! their units: one place that checks them, in those units, and turns them
//! into the loop's and the virtual bench's parameters. Unset ones take the
//! defaults of [`LoopConfig::for_scenario`] and [`VirtualBenchParams`].

use serde::Deserialize;
use tractive_core::util::units::RPM_PER_RAD_S;
use tractive_io::Scenario;

use crate::control::{InertiaFrom, LoopConfig, Pace, MAX_SPEED_RAD_S, MAX_STALE_AFTER_S, RATE_HZ};
use crate::road::MAX_BENCH_INERTIA_KG_M2;
use crate::virtual_bench::{
    VirtualBenchParams, MAX_DELAY_S, MAX_SPEED_NOISE_RAD_S, MAX_TORQUE_NOISE_NM,
};
use crate::BenchError;

/// The settings a user gives.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BenchSettings {
    /// Loop rate, Hz.
    pub rate_hz: Option<f64>,
    /// `real_time` or `lockstep` (a virtual bench only).
    pub pace: Option<Pace>,
    /// `reference` or `measured`.
    pub inertia: Option<InertiaFrom>,
    /// Inertia physically on the bench's shaft, kg m^2.
    pub bench_inertia_kgm2: Option<f64>,
    /// The dynamometer's torque limit, N m.
    pub max_torque_nm: Option<f64>,
    /// The shaft's speed limit, rpm.
    pub max_speed_rpm: Option<f64>,
    /// No measurement for this long is a lost link, ms.
    pub stale_ms: Option<f64>,
    /// The virtual bench's speed noise (one standard deviation), rpm.
    pub speed_noise_rpm: Option<f64>,
    /// The virtual bench's torque noise (one standard deviation), N m.
    pub torque_noise_nm: Option<f64>,
    /// The virtual bench's sensor delay, ms.
    pub delay_ms: Option<f64>,
    /// The virtual bench's noise seed.
    pub seed: Option<u64>,
}

impl BenchSettings {
    /// Every setting's name.
    pub const KEYS: [&'static str; 11] = [
        "rate_hz",
        "pace",
        "inertia",
        "bench_inertia_kgm2",
        "max_torque_nm",
        "max_speed_rpm",
        "stale_ms",
        "speed_noise_rpm",
        "torque_noise_nm",
        "delay_ms",
        "seed",
    ];

    /// The loop's parameters for `scenario`, each setting checked in its unit.
    pub fn loop_config(&self, scenario: &Scenario) -> Result<LoopConfig, BenchError> {
        let check = BenchError::in_range;
        let mut c = LoopConfig::for_scenario(scenario);
        if let Some(r) = self.rate_hz {
            check("rate_hz", r, RATE_HZ.0, RATE_HZ.1)?;
            c.rate_hz = r;
        }
        c.pace = self.pace.unwrap_or(c.pace);
        c.inertia_from = self.inertia.unwrap_or(c.inertia_from);
        if let Some(j) = self.bench_inertia_kgm2 {
            check("bench_inertia_kgm2", j, 0.0, MAX_BENCH_INERTIA_KG_M2)?;
            c.bench_inertia_kg_m2 = j;
        }
        // Same name, same unit: LoopConfig::validate checks it.
        c.max_torque_nm = self.max_torque_nm.unwrap_or(c.max_torque_nm);
        if let Some(rpm) = self.max_speed_rpm {
            check(
                "max_speed_rpm",
                rpm,
                MAX_SPEED_RAD_S.0 * RPM_PER_RAD_S,
                MAX_SPEED_RAD_S.1 * RPM_PER_RAD_S,
            )?;
            c.max_speed_rad_s = rpm / RPM_PER_RAD_S;
        }
        if let Some(ms) = self.stale_ms {
            check("stale_ms", ms, 2e3 / c.rate_hz, MAX_STALE_AFTER_S * 1e3)?;
            c.stale_after_s = ms / 1e3;
        }
        c.validate()?;
        Ok(c)
    }

    /// The virtual bench's parameters for a shaft of `bench_inertia_kg_m2`
    /// (the loop's), each setting checked in its unit.
    pub fn virtual_bench(
        &self,
        bench_inertia_kg_m2: f64,
    ) -> Result<VirtualBenchParams, BenchError> {
        let check = BenchError::in_range;
        let d = VirtualBenchParams::default();
        let speed_noise_rpm = self.speed_noise_rpm.unwrap_or(0.0);
        check(
            "speed_noise_rpm",
            speed_noise_rpm,
            0.0,
            MAX_SPEED_NOISE_RAD_S * RPM_PER_RAD_S,
        )?;
        let torque_noise_nm = self.torque_noise_nm.unwrap_or(0.0);
        check("torque_noise_nm", torque_noise_nm, 0.0, MAX_TORQUE_NOISE_NM)?;
        let delay_ms = self.delay_ms.unwrap_or(0.0);
        check("delay_ms", delay_ms, 0.0, MAX_DELAY_S * 1e3)?;
        let p = VirtualBenchParams {
            bench_inertia_kg_m2,
            speed_noise_rad_s: speed_noise_rpm / RPM_PER_RAD_S,
            torque_noise_nm,
            delay_s: delay_ms / 1e3,
            seed: self.seed.unwrap_or(d.seed),
            ..d
        };
        p.validate()
            .map_err(|e| match e.key.as_str() {
                "bench_inertia_kg_m2" => BenchError::setting(
                    "bench_inertia_kgm2",
                    format!(
                        "{bench_inertia_kg_m2} kg m^2: a virtual bench needs at least 0.001 kg m^2 on its shaft to integrate"
                    ),
                ),
                _ => e,
            })?;
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario() -> Scenario {
        tractive_io::load_str(
            "<test>",
            "cycle = \"ece15\"\nvehicle = \"bench_light_ev\"\n",
            std::path::Path::new("."),
            &Default::default(),
        )
        .unwrap()
    }

    #[test]
    fn settings_in_their_units_become_the_parameters_in_si() {
        let sc = scenario();
        let s = BenchSettings {
            rate_hz: Some(500.0),
            pace: Some(Pace::Lockstep),
            inertia: Some(InertiaFrom::Measured),
            bench_inertia_kgm2: Some(5.0),
            max_torque_nm: Some(80.0),
            max_speed_rpm: Some(600.0),
            stale_ms: Some(250.0),
            speed_noise_rpm: Some(0.5),
            torque_noise_nm: Some(0.25),
            delay_ms: Some(5.0),
            seed: Some(7),
        };
        let c = s.loop_config(&sc).unwrap();
        assert_eq!(c.rate_hz, 500.0);
        assert_eq!(c.pace, Pace::Lockstep);
        assert_eq!(c.inertia_from, InertiaFrom::Measured);
        assert_eq!(c.bench_inertia_kg_m2, 5.0);
        assert_eq!(c.max_torque_nm, 80.0);
        assert_eq!(c.max_speed_rad_s, 600.0 / RPM_PER_RAD_S);
        assert_eq!(c.stale_after_s, 0.25);
        let v = s.virtual_bench(c.bench_inertia_kg_m2).unwrap();
        assert_eq!(v.bench_inertia_kg_m2, 5.0);
        assert_eq!(v.speed_noise_rad_s, 0.5 / RPM_PER_RAD_S);
        assert_eq!(v.torque_noise_nm, 0.25);
        assert_eq!(v.delay_s, 0.005);
        assert_eq!(v.seed, 7);
        // Unset: the defaults.
        let d = BenchSettings::default();
        assert_eq!(d.loop_config(&sc).unwrap(), LoopConfig::for_scenario(&sc));
        let base = LoopConfig::for_scenario(&sc);
        assert_eq!(
            d.virtual_bench(base.bench_inertia_kg_m2).unwrap(),
            VirtualBenchParams::default()
        );
    }

    #[test]
    fn paces_and_inertia_sources_go_by_the_names_settings_give() {
        use crate::control::named;
        let paces: Vec<Pace> = Pace::NAMES.iter().map(|n| named(n).unwrap()).collect();
        assert_eq!(paces, [Pace::RealTime, Pace::Lockstep]);
        let sources: Vec<InertiaFrom> = InertiaFrom::NAMES
            .iter()
            .map(|n| named(n).unwrap())
            .collect();
        assert_eq!(sources, [InertiaFrom::Reference, InertiaFrom::Measured]);
        assert_eq!(named::<Pace>("fast"), None);
    }

    #[test]
    fn a_setting_out_of_range_is_named_in_its_own_unit() {
        let sc = scenario();
        let base = LoopConfig::for_scenario(&sc);
        for (s, message) in [
            (
                BenchSettings {
                    rate_hz: Some(5000.0),
                    ..Default::default()
                },
                "rate_hz: 5000 is out of range; allowed 10 to 2000",
            ),
            (
                BenchSettings {
                    stale_ms: Some(1.0),
                    ..Default::default()
                },
                "stale_ms: 1 is out of range; allowed 10 to 5000",
            ),
            (
                BenchSettings {
                    bench_inertia_kgm2: Some(-1.0),
                    ..Default::default()
                },
                "bench_inertia_kgm2: -1 is out of range",
            ),
        ] {
            assert!(
                s.loop_config(&sc)
                    .unwrap_err()
                    .to_string()
                    .starts_with(message),
                "{message}"
            );
        }
        for (s, message) in [
            (
                BenchSettings {
                    delay_ms: Some(900.0),
                    ..Default::default()
                },
                "delay_ms: 900 is out of range; allowed 0 to 500",
            ),
            (
                BenchSettings {
                    speed_noise_rpm: Some(-1.0),
                    ..Default::default()
                },
                "speed_noise_rpm: -1 is out of range",
            ),
        ] {
            assert!(
                s.virtual_bench(base.bench_inertia_kg_m2)
                    .unwrap_err()
                    .to_string()
                    .starts_with(message),
                "{message}"
            );
        }
        let e = BenchSettings::default().virtual_bench(0.0).unwrap_err();
        assert_eq!(e.key, "bench_inertia_kgm2");
        let e = BenchSettings {
            max_torque_nm: Some(0.0),
            ..Default::default()
        }
        .loop_config(&sc)
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "max_torque_nm: 0 is out of range; allowed 0.1 to 100000"
        );
        // Unknown keys are refused by name.
        let e = serde_json::from_str::<BenchSettings>(r#"{"rate":100}"#).unwrap_err();
        assert!(e.to_string().contains("unknown field `rate`"), "{e}");
    }
}
