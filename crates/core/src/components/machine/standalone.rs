//! A machine and its converter stepped on their own, outside a vehicle: the
//! drive of a virtual test bench. Each step does what the dynamic engine
//! does in an inner step: the references for a shaft torque within the
//! battery's budget, the current loops' voltages, the currents by RK4 at
//! the speed held over the step; the caller moves the shaft.

use super::bldc::BldcDrive;
use super::dc_drive::DcDrive;
use super::pmsm::PmsmDrive;
use super::{Budget, Drive, MachineParams};
use crate::util::num::rk4;

/// The drive's outcome over one step (means over the step).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveStep {
    /// Torque on the shaft: electromagnetic less the machine's drag, N m.
    pub shaft_torque_nm: f64,
    /// Power drawn from the DC bus (negative: fed back), W.
    pub dc_power_w: f64,
    /// Whether a limit (the envelope, the budget, the supply) held the torque.
    pub limited: bool,
}

/// One of the machines' drives, with its currents.
enum AnyDrive {
    Dc(DcDrive),
    Pmsm(PmsmDrive),
    Bldc(BldcDrive),
}

/// A machine behind its converter, on its own.
pub struct MachineDrive {
    drive: AnyDrive,
    x: [f64; 2],
}

impl MachineDrive {
    /// The drive of `machine`, calibrated (as the dynamic engine's) for a
    /// supply of `supply_v` volts up to `max_speed_rad_s`; its currents at rest.
    pub fn new(machine: &MachineParams, supply_v: f64, max_speed_rad_s: f64) -> Self {
        let drive = match machine {
            MachineParams::SeparatelyExcitedDc { dc, chopper } => {
                AnyDrive::Dc(DcDrive::new(dc, chopper, supply_v, max_speed_rad_s))
            }
            MachineParams::Pmsm { pmsm, inverter } => {
                AnyDrive::Pmsm(PmsmDrive::new(pmsm, inverter, supply_v, max_speed_rad_s))
            }
            MachineParams::Bldc { bldc, inverter } => {
                AnyDrive::Bldc(BldcDrive::new(bldc, inverter, supply_v, max_speed_rad_s))
            }
        };
        MachineDrive { drive, x: [0.0; 2] }
    }

    /// Advance `h` seconds toward shaft torque `torque_ref` at shaft speed
    /// `w` from a bus of `v_bus` volts, the DC power within `discharge_w`
    /// drawn and `charge_w` fed back.
    pub fn step(
        &mut self,
        torque_ref: f64,
        w: f64,
        v_bus: f64,
        discharge_w: f64,
        charge_w: f64,
        h: f64,
    ) -> DriveStep {
        let budget = Budget {
            discharge_w,
            charge_w,
        };
        let x = &mut self.x;
        match &mut self.drive {
            AnyDrive::Dc(d) => step_with(d, x, torque_ref, w, v_bus, &budget, h),
            AnyDrive::Pmsm(d) => step_with(d, x, torque_ref, w, v_bus, &budget, h),
            AnyDrive::Bldc(d) => step_with(d, x, torque_ref, w, v_bus, &budget, h),
        }
    }
}

/// One inner step of the dynamic engine's, for drive `d` with currents `x`.
fn step_with<D: Drive>(
    d: &mut D,
    x: &mut [f64; 2],
    torque_ref: f64,
    w: f64,
    v_bus: f64,
    budget: &Budget,
    h: f64,
) -> DriveStep {
    let refs = d.reference(*x, w, torque_ref, v_bus, budget);
    let ctrl = d.regulate(*x, &refs, w, v_bus, h);
    let x1 = rk4(|x| d.current_derivatives(x, ctrl.u, w), *x, h);
    let terminal_w = 0.5 * (d.terminal_power(*x, ctrl.u) + d.terminal_power(x1, ctrl.u));
    let eta = d.converter_efficiency();
    let dc_power_w = if terminal_w >= 0.0 {
        terminal_w / eta
    } else {
        terminal_w * eta
    };
    let shaft_torque_nm = 0.5 * (d.torque(*x) + d.torque(x1)) - d.drag_torque(w);
    d.after_step(x1, h);
    *x = x1;
    DriveStep {
        shaft_torque_nm,
        dc_power_w,
        limited: refs.limit != crate::limit::Limit::None || ctrl.limit != crate::limit::Limit::None,
    }
}

#[cfg(test)]
mod tests {
    use super::super::{BldcParams, SixStepParams};
    use super::*;

    /// Seed 004's hub motor with a drag.
    fn hub() -> MachineParams {
        MachineParams::Bldc {
            bldc: BldcParams {
                viscous_nm_per_rad_s: 0.01,
                coulomb_nm: 0.2,
                ..super::super::bldc::test_hub()
            },
            inverter: SixStepParams {
                max_current_a: 130.0,
                efficiency: 0.96,
                current_loop_hz: 200.0,
            },
        }
    }

    #[test]
    fn a_drive_held_at_speed_settles_on_its_torque_reference_with_its_losses() {
        let machine = hub();
        let MachineParams::Bldc { bldc, inverter } = &machine else {
            unreachable!()
        };
        let (v, w, t) = (75.0, 30.0, 20.0);
        let mut d = MachineDrive::new(&machine, v, 100.0);
        let mut step = |t_ref: f64| {
            // 50 ms: ten of the current loop's time constants (200 Hz).
            let mut last = None;
            for _ in 0..500 {
                last = Some(d.step(t_ref, w, v, 1e5, 1e5, 1e-4));
            }
            last.unwrap()
        };
        let s = step(t);
        assert!((s.shaft_torque_nm - t).abs() < 1e-6 * t, "{s:?}");
        // The DC power is the shaft's plus the drag's and the copper loss,
        // through the converter (eq. 5: T = 2 E_m I / w).
        let em = t + bldc.drag(w);
        let i = em / (2.0 * bldc.back_emf_v_s_per_rad);
        let terminal = em * w + 2.0 * bldc.phase_resistance_ohm * i * i;
        let dc = terminal / inverter.efficiency;
        assert!(
            (s.dc_power_w - dc).abs() < 1e-6 * dc,
            "{} against {dc}",
            s.dc_power_w
        );
        assert!(!s.limited);
        // Generating: the converter's losses come off what reaches the bus.
        let s = step(-t);
        let em = -t + bldc.drag(w);
        let i = em / (2.0 * bldc.back_emf_v_s_per_rad);
        let terminal = em * w + 2.0 * bldc.phase_resistance_ohm * i * i;
        assert!((s.dc_power_w - terminal * inverter.efficiency).abs() < 1e-6 * terminal.abs());
        // The budget holds it to 200 W drawn, copper losses aside (as the
        // engine's budget is: a few watts here).
        let s = step(t);
        let mut held = d.step(t, w, v, 200.0, 1e5, 1e-4);
        for _ in 0..500 {
            held = d.step(t, w, v, 200.0, 1e5, 1e-4);
        }
        let copper = 2.0
            * bldc.phase_resistance_ohm
            * (held.shaft_torque_nm / (2.0 * bldc.back_emf_v_s_per_rad)).powi(2);
        assert!(held.limited && s.dc_power_w > 400.0, "{held:?}");
        assert!(
            held.dc_power_w < 200.0 + 2.0 * copper,
            "{held:?}, copper {copper} W"
        );
    }
}
