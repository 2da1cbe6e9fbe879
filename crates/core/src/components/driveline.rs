//! The driveline: a final drive (gear ratio, torque efficiency, a Coulomb
//! friction torque at the motor shaft) and, optionally, a gearbox of two or
//! more gears before it with a shift schedule over speed and torque demand.

use serde::{Deserialize, Serialize};

use crate::util::check::{self, Checked, ParamError};

/// The gearing between the motor and the wheels (`[vehicle.driveline]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Driveline {
    /// Motor speed over wheel speed.
    pub gear_ratio: f64,
    /// Torque efficiency of gears and chain, applied in both directions.
    pub efficiency: f64,
    /// Friction torque at the motor shaft while turning, N m (seed 002 eq. 24). Default 0.
    #[serde(default)]
    pub coulomb_torque_nm: f64,
    /// A multi-speed gearbox between the motor and the final drive (absent:
    /// single speed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gearbox: Option<Gearbox>,
}

/// A gearbox of two or more gears and when it shifts
/// (`[vehicle.driveline.gearbox]`). Gear `i`'s overall ratio is
/// `ratios[i] x gear_ratio` and its efficiency `efficiencies[i] x
/// efficiency`. Shift `i` (from gear `i + 1` to `i + 2`, counting from 1) is
/// made above `upshift_kmh[i]` and undone below `downshift_kmh[i]`, each a
/// pair of vehicle speeds at no torque demand and at the gear's full torque
/// (linear between): a schedule over speed and load, the space between the
/// two lines its hysteresis. The motor's speed limit shifts up whatever the
/// schedule says.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gearbox {
    /// Each gear's ratio (motor over final-drive input), first gear first, decreasing.
    pub ratios: Vec<f64>,
    /// Each gear's torque efficiency, both directions.
    pub efficiencies: Vec<f64>,
    /// Per shift: [speed at no demand, speed at full demand] above which it shifts up, km/h.
    pub upshift_kmh: Vec<[f64; 2]>,
    /// Per shift: the speeds below which it shifts back down, km/h; below the upshift's.
    pub downshift_kmh: Vec<[f64; 2]>,
}

/// One gear's constants in a run: its overall motor-over-wheel ratio, its
/// driveline factors and the vehicle's effective mass with the rotor turning
/// through it ([`crate::VehicleParams::gears`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gear {
    /// Motor speed over wheel speed.
    pub ratio: f64,
    /// The per-step torque factors.
    pub factors: DrivelineFactors,
    /// Effective mass in this gear, kg.
    pub effective_mass_kg: f64,
}

/// The share of the motor's top speed at which a gearbox shifts up whatever
/// its schedule says: 2 % short of the limit, where the vehicle still
/// accelerates in the gear.
const SHIFT_BEFORE_LIMIT: f64 = 0.98;

impl Gearbox {
    /// The gear (0-based) to be in, coming from `from`, at vehicle speed
    /// `speed_mps` with `demand` (0 to 1): the schedule, then up while the
    /// motor would turn within 2 % of its top speed `max_motor_rad_s` (where
    /// its torque falls away), `gears` giving each gear's ratio and
    /// `wheel_radius_m` the wheels' speed.
    pub fn gear_for(
        &self,
        from: usize,
        speed_mps: f64,
        demand: f64,
        gears: &[Gear],
        wheel_radius_m: f64,
        max_motor_rad_s: f64,
    ) -> usize {
        let mut to = self.select(from, speed_mps * crate::util::units::KMH_PER_MPS, demand);
        let wheel = speed_mps / wheel_radius_m;
        while to + 1 < gears.len() && wheel * gears[to].ratio > SHIFT_BEFORE_LIMIT * max_motor_rad_s
        {
            to += 1;
        }
        to
    }

    /// The number of gears.
    pub fn gears(&self) -> usize {
        self.ratios.len()
    }

    /// The gear (0-based) to be in at `speed_kmh` with `demand` (the torque
    /// asked over what the gear gives, 0 to 1), coming from `gear`.
    pub fn select(&self, gear: usize, speed_kmh: f64, demand: f64) -> usize {
        let f = demand.clamp(0.0, 1.0);
        let at = |s: &[f64; 2]| s[0] + (s[1] - s[0]) * f;
        let mut g = gear.min(self.gears() - 1);
        while g + 1 < self.gears() && speed_kmh > at(&self.upshift_kmh[g]) {
            g += 1;
        }
        while g > 0 && speed_kmh < at(&self.downshift_kmh[g - 1]) {
            g -= 1;
        }
        g
    }

    /// Every value in its allowed range: 2 to 8 gears, ratios decreasing,
    /// one upshift and one downshift line per shift, each downshift below
    /// its upshift.
    pub fn validate(&self) -> Checked {
        let n = self.ratios.len();
        if !(2..=8).contains(&n) {
            return Err(ParamError::new(
                "gearbox.ratios",
                format!("{n} gears; allowed 2 to 8"),
            ));
        }
        for (i, r) in self.ratios.iter().enumerate() {
            check::in_range(&format!("gearbox.ratios[{i}]"), *r, 0.1, 20.0)?;
            if i > 0 && *r >= self.ratios[i - 1] {
                return Err(ParamError::new(
                    "gearbox.ratios",
                    "must decrease from first gear to the last",
                ));
            }
        }
        if self.efficiencies.len() != n {
            return Err(ParamError::new(
                "gearbox.efficiencies",
                format!(
                    "{} values for {n} gears; one per gear",
                    self.efficiencies.len()
                ),
            ));
        }
        for (i, e) in self.efficiencies.iter().enumerate() {
            check::efficiency(&format!("gearbox.efficiencies[{i}]"), *e)?;
        }
        for (name, lines) in [
            ("gearbox.upshift_kmh", &self.upshift_kmh),
            ("gearbox.downshift_kmh", &self.downshift_kmh),
        ] {
            if lines.len() != n - 1 {
                return Err(ParamError::new(
                    name,
                    format!(
                        "{} shifts for {n} gears; one per shift ({})",
                        lines.len(),
                        n - 1
                    ),
                ));
            }
            for (i, pair) in lines.iter().enumerate() {
                for (j, v) in pair.iter().enumerate() {
                    check::in_range(&format!("{name}[{i}][{j}]"), *v, 0.0, 500.0)?;
                }
            }
        }
        for i in 0..n - 1 {
            for j in 0..2 {
                if self.downshift_kmh[i][j] >= self.upshift_kmh[i][j] {
                    return Err(ParamError::new(
                        format!("gearbox.downshift_kmh[{i}][{j}]"),
                        format!(
                            "{} is not below the upshift's {}: the schedule needs hysteresis",
                            self.downshift_kmh[i][j], self.upshift_kmh[i][j]
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The driveline's torque factors, computed once so a step multiplies instead of dividing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrivelineFactors {
    /// Wheel to motor torque: 1 / (N eta) while driving, eta / N while the wheels drive the motor.
    to_motor_driving: f64,
    to_motor_braking: f64,
    /// Motor to wheel torque: N eta and N / eta.
    to_wheel_driving: f64,
    to_wheel_braking: f64,
    coulomb_nm: f64,
}

impl DrivelineFactors {
    /// Motor torque needed for a wheel torque while the wheels turn.
    /// Motoring loses (1 - eta) on the way out; the wheel driving the motor loses it on the way in.
    #[inline]
    pub fn motor_torque_for(&self, wheel_torque: f64) -> f64 {
        let k = if wheel_torque >= 0.0 {
            self.to_motor_driving
        } else {
            self.to_motor_braking
        };
        wheel_torque * k + self.coulomb_nm
    }

    /// The driveline's Coulomb friction at the motor shaft, N m.
    #[inline]
    pub fn coulomb_nm(&self) -> f64 {
        self.coulomb_nm
    }

    /// Wheel torque delivered by a motor torque while the wheels turn (inverse of
    /// [`DrivelineFactors::motor_torque_for`]).
    #[inline]
    pub fn wheel_torque_from(&self, motor_torque: f64) -> f64 {
        let net = motor_torque - self.coulomb_nm;
        net * if net >= 0.0 {
            self.to_wheel_driving
        } else {
            self.to_wheel_braking
        }
    }
}

impl Driveline {
    /// The gear ratio and efficiency as the engines' per-step factors (the
    /// final drive alone; with a gearbox see [`Driveline::gear_factors`]).
    pub fn factors(&self) -> DrivelineFactors {
        self.factors_of(self.gear_ratio, self.efficiency)
    }

    /// Each gear's overall ratio and factors, first gear first (one entry,
    /// the final drive's, without a gearbox).
    pub fn gear_factors(&self) -> Vec<(f64, DrivelineFactors)> {
        match &self.gearbox {
            None => vec![(self.gear_ratio, self.factors())],
            Some(g) => g
                .ratios
                .iter()
                .zip(&g.efficiencies)
                .map(|(r, e)| {
                    let (n, eta) = (r * self.gear_ratio, e * self.efficiency);
                    (n, self.factors_of(n, eta))
                })
                .collect(),
        }
    }

    fn factors_of(&self, n: f64, eta: f64) -> DrivelineFactors {
        DrivelineFactors {
            to_motor_driving: 1.0 / (n * eta),
            to_motor_braking: eta / n,
            to_wheel_driving: n * eta,
            to_wheel_braking: n / eta,
            coulomb_nm: self.coulomb_torque_nm,
        }
    }

    /// See [`DrivelineFactors::motor_torque_for`].
    pub fn motor_torque_for(&self, wheel_torque: f64) -> f64 {
        self.factors().motor_torque_for(wheel_torque)
    }

    /// See [`DrivelineFactors::wheel_torque_from`].
    pub fn wheel_torque_from(&self, motor_torque: f64) -> f64 {
        self.factors().wheel_torque_from(motor_torque)
    }

    /// Every value in its allowed range.
    pub fn validate(&self) -> Checked {
        check::in_range("gear_ratio", self.gear_ratio, 0.1, 50.0)?;
        check::efficiency("efficiency", self.efficiency)?;
        check::in_range("coulomb_torque_nm", self.coulomb_torque_nm, 0.0, 100.0)?;
        match &self.gearbox {
            Some(g) => g.validate(),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wheel_and_motor_torque_invert_each_other() {
        let d = Driveline {
            gear_ratio: 9.0,
            efficiency: 0.95,
            coulomb_torque_nm: 0.7,
            gearbox: None,
        };
        for tw in [-900.0, -10.0, -0.1, 0.0, 0.3, 50.0, 2000.0] {
            let tm = d.motor_torque_for(tw);
            assert!((d.wheel_torque_from(tm) - tw).abs() < 1e-9, "{tw}");
        }
    }
}
