//! The inertia compensation on a constant-acceleration ramp is exact: the
//! load the loop commands is the road-load equations by hand, with the
//! vehicle's inertia less the bench's, whether the acceleration comes from
//! the trace or from the measured speed.

use std::collections::VecDeque;
use std::io;
use std::time::Duration;

use tractive_bench::control::{self, InertiaFrom, LoopConfig, Pace};
use tractive_bench::link::Link;
use tractive_bench::protocol::{Command, Measurement, FLAG_STOP};
use tractive_core::cycle::Cycle;

/// A bench whose shaft follows `alpha t` exactly, and the commands it got.
struct Ramp {
    alpha: f64,
    seq: u32,
    pending: VecDeque<Vec<u8>>,
    commands: Vec<(f64, f64)>,
}

impl Link for Ramp {
    fn send(&mut self, datagram: &[u8]) -> io::Result<()> {
        let c = Command::decode(datagram).unwrap();
        if c.flags & FLAG_STOP == 0 {
            self.commands
                .push((c.time_us as f64 * 1e-6, c.load_torque_nm));
        }
        self.seq += 1;
        let t = c.time_us as f64 * 1e-6;
        let m = Measurement {
            seq: self.seq,
            time_us: c.time_us,
            flags: 0,
            command_seq: c.seq,
            speed_rad_s: self.alpha * t,
            torque_nm: 0.0,
            current_a: 0.0,
            voltage_v: 72.0,
            soc: 0.5,
        };
        self.pending.push_back(m.encode().to_vec());
        Ok(())
    }

    fn receive(&mut self, buf: &mut [u8], _wait: Duration) -> io::Result<Option<usize>> {
        Ok(self.pending.pop_front().map(|d| {
            buf[..d.len()].copy_from_slice(&d);
            d.len()
        }))
    }
}

fn exact_on_a_ramp(from: InertiaFrom) {
    // Seed 004's light EV (200 kg, r 0.278 m, direct drive, Cd 0.3, A 0.9,
    // Crr 0.01, rho 1.2) accelerating at 1 m/s^2 for 10 s.
    let mut sc = tractive_studies::cases::load_example("bench")
        .unwrap()
        .cases[1]
        .1
        .clone();
    sc.cycle = Cycle::new("ramp", vec![0.0, 10.0], vec![0.0, 10.0]).unwrap();
    let (m, r, g, jb) = (200.0, 0.278, 9.80665, 0.4);
    let alpha = 1.0 / r;
    let cfg = LoopConfig {
        pace: Pace::Lockstep,
        inertia_from: from,
        bench_inertia_kg_m2: jb,
        ..LoopConfig::for_scenario(&sc)
    };
    let mut link = Ramp {
        alpha,
        seq: 0,
        pending: VecDeque::new(),
        commands: Vec::new(),
    };
    let run = control::run(&mut link, &sc, &cfg, None).unwrap();
    assert!(run.summary.completed, "{:?}", run.summary.fault);
    let period = 1.0 / cfg.rate_hz;
    let mut checked = 0;
    for &(t, load) in &link.commands {
        // Once the slope filter's window is full, and past the 5 cm/s
        // over which rolling resistance fades in.
        if t < 0.2 {
            continue;
        }
        // The speed the loop had: the bench's answer to the last command.
        let v = alpha * (t - period) * r;
        let by_hand =
            r * (0.01 * m * g + 0.5 * 1.2 * 0.3 * 0.9 * v * v + m * alpha * r) - jb * alpha;
        assert!(
            (load - by_hand).abs() < 1e-9 * by_hand,
            "t {t}: {load} vs {by_hand}"
        );
        checked += 1;
    }
    assert!(checked > 1900, "{checked}");
}

#[test]
fn inertia_from_the_reference_is_exact_on_a_ramp() {
    exact_on_a_ramp(InertiaFrom::Reference);
}

#[test]
fn inertia_from_the_measured_speed_is_exact_on_a_ramp() {
    exact_on_a_ramp(InertiaFrom::Measured);
}
