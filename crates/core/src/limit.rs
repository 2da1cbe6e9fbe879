//! What held a step back: the code every engine, the time series and the
//! summaries share.

use serde::Serialize;

/// Why the powertrain could not give what the trace asked for in a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
#[repr(u8)]
pub enum Limit {
    /// The powertrain gave what was asked.
    #[default]
    None = 0,
    /// The motor's torque envelope.
    MotorTorque = 1,
    /// The motor's power envelope.
    MotorPower = 2,
    /// The motor's top speed.
    MotorSpeed = 3,
    /// The battery's discharge limits (power, current, voltage or SOC window).
    BatteryDischarge = 4,
    /// Regeneration capped by the motor's generating envelope.
    RegenMotor = 5,
    /// Regeneration capped by the battery's charge current, voltage or power limit.
    RegenBattery = 6,
    /// The driven tyres' grip: no more force than their peak, driving or
    /// regenerating.
    Traction = 7,
    /// Regeneration refused by the SOC gate (`regen.max_soc`): the friction
    /// brakes take the whole braking.
    RegenSoc = 8,
}

impl Limit {
    /// Every limit, indexed by its code.
    pub const ALL: [Limit; 9] = [
        Limit::None,
        Limit::MotorTorque,
        Limit::MotorPower,
        Limit::MotorSpeed,
        Limit::BatteryDischarge,
        Limit::RegenMotor,
        Limit::RegenBattery,
        Limit::Traction,
        Limit::RegenSoc,
    ];
}
