//! Single-speed driveline: gear ratio, torque efficiency and a Coulomb friction
//! torque at the motor shaft.

use serde::{Deserialize, Serialize};

use crate::util::check::{self, Checked};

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
    /// The gear ratio and efficiency as the engines' per-step factors.
    pub fn factors(&self) -> DrivelineFactors {
        let (n, eta) = (self.gear_ratio, self.efficiency);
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
        check::in_range("coulomb_torque_nm", self.coulomb_torque_nm, 0.0, 100.0)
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
        };
        for tw in [-900.0, -10.0, -0.1, 0.0, 0.3, 50.0, 2000.0] {
            let tm = d.motor_torque_for(tw);
            assert!((d.wheel_torque_from(tm) - tw).abs() < 1e-9, "{tw}");
        }
    }
}
