//! Reference components for tests, benchmarks and examples, each written
//! once: the engines are tested and benchmarked in core against them, and
//! the bundled data files that describe the same parts are checked against
//! them (so the two cannot drift apart).

use crate::components::machine::dc_machine::{
    ArmatureResistance, DcMachineParams, MachineConstant,
};

/// The Bradley car's D&D ES-10E-33 separately-excited DC machine, as
/// `data/machines/dd_es10e33.toml` bundles it: seed 000's machine constant
/// K_m(i_f) = 0.0455 - 0.00396 i_f + 1.16e-4 i_f^2 and seed 001's 3000 rpm;
/// the resistances, inductances and rotor values assumed typical of a 17 HP
/// brushed machine (the seeds give none).
pub fn es10e33() -> DcMachineParams {
    DcMachineParams {
        armature_resistance_ohm: ArmatureResistance::Constant(0.012),
        armature_inductance_h: 60e-6,
        field_resistance_ohm: 1.2,
        field_inductance_h: 0.15,
        machine_constant: MachineConstant::Polynomial {
            c0: 0.0455,
            c1: -0.00396,
            c2: 1.16e-4,
        },
        inertia_kg_m2: 0.04,
        max_speed_rad_s: Some(3000.0 * std::f64::consts::PI / 30.0),
        viscous_nm_per_rad_s: 0.002,
        coulomb_nm: 0.3,
    }
}
