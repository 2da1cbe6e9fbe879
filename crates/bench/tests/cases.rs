//! Seed 004's five cases live: each runs on the virtual bench over UDP on
//! the loopback, against the offline `tractive cases --example bench`.

use std::net::UdpSocket;
use std::time::Duration;

use tractive_bench::control::{self, BenchSummary, InertiaFrom, LoopConfig, Pace};
use tractive_bench::link::{serve_udp, LocalLink, UdpLink};
use tractive_bench::virtual_bench::{VirtualBench, VirtualBenchParams};
use tractive_io::Scenario;
use tractive_studies::cases::CaseRow;

/// One case on a virtual bench served on the loopback, the loop in lockstep.
fn live_over_udp(sc: &Scenario, bench: &VirtualBenchParams, cfg: &LoopConfig) -> BenchSummary {
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = socket.local_addr().unwrap();
    let virtual_bench = VirtualBench::new(sc, bench).unwrap();
    let server = std::thread::spawn(move || {
        serve_udp(&socket, virtual_bench, Duration::from_secs(5)).unwrap()
    });
    let mut link = UdpLink::connect(addr).unwrap();
    let run = control::run(&mut link, sc, cfg, None).unwrap();
    let report = server.join().unwrap();
    assert_eq!(report.ended, "stopped by the controller");
    assert_eq!(report.dropped, 0);
    assert_eq!(report.commands as usize, run.summary.ticks + 1);
    run.summary
}

fn lockstep(sc: &Scenario) -> LoopConfig {
    LoopConfig {
        pace: Pace::Lockstep,
        // A loopback answer is quick, but a loaded CI machine may pause a
        // thread for a while: a lost link here would be a false alarm.
        stale_after_s: 2.0,
        ..LoopConfig::for_scenario(sc)
    }
}

/// Each figure of `live` against `offline`: relative differences.
fn differences(live: &BenchSummary, offline: &CaseRow) -> [(&'static str, f64, f64); 4] {
    [
        (
            "energy out",
            live.total_energy_j.unwrap(),
            offline.total_energy_j,
        ),
        (
            "energy recovered",
            live.recovered_energy_j.unwrap(),
            offline.recovered_energy_j,
        ),
        (
            "net energy",
            live.net_energy_j.unwrap(),
            offline.net_energy_j,
        ),
        (
            "peak power",
            live.max_power_per_cycle_step_w.unwrap(),
            offline.max_power_w,
        ),
    ]
}

fn check(name: &str, live: &BenchSummary, offline: &CaseRow, band: f64) {
    assert!(live.completed, "{name}: {:?}", live.fault);
    for (what, got, want) in differences(live, offline) {
        // Case 1 recovers nothing offline (live its drive's speed loop
        // takes back a joule or two), and case 4's net energy is the small
        // difference of two large ones (732 J of 32 kJ out): those are
        // judged against the energy out.
        let scale = if what == "net energy" {
            offline.total_energy_j
        } else {
            want.abs().max(0.01 * offline.total_energy_j)
        };
        let rel = (got - want) / scale;
        println!(
            "{name}: {what}: live {got:.0}, offline {want:.0} ({:+.2} %)",
            100.0 * rel
        );
        assert!(
            rel.abs() < band,
            "{name}: {what}: live {got} vs offline {want}"
        );
    }
}

#[test]
fn the_five_cases_live_agree_with_the_offline_cases_within_two_percent() {
    let study = tractive_studies::cases::load_example("bench").unwrap();
    let offline = tractive_studies::cases::run(&study).unwrap();
    for ((name, sc), row) in study.cases.iter().zip(&offline) {
        let live = live_over_udp(sc, &VirtualBenchParams::default(), &lockstep(sc));
        check(name, &live, row, 0.02);
        // Tracking: the drive follows the trace to a few rpm (the worst
        // when a step of the trace's acceleration starts a ramp). While
        // braking, the shaft may run ahead by the brake assist's dead band
        // before the emulated friction brakes act: the RMS stays within it.
        let dead_band_rpm = tractive_bench::control::ASSIST_DEADBAND_RAD_S
            * tractive_core::util::units::RPM_PER_RAD_S;
        assert!(
            live.rms_speed_error_rpm < dead_band_rpm,
            "{name}: {}",
            live.rms_speed_error_rpm
        );
        assert!(
            live.max_speed_error_rpm < 30.0,
            "{name}: {}",
            live.max_speed_error_rpm
        );
    }
}

#[test]
fn with_sensor_noise_and_delay_the_cases_hold_within_the_stated_band() {
    // A speed encoder's noise of 0.05 rad/s (0.5 rpm), the torque sensor's
    // 0.5 N m (0.5 % of its range), and every reading 5 ms late.
    let study = tractive_studies::cases::load_example("bench").unwrap();
    let offline = tractive_studies::cases::run(&study).unwrap();
    let noisy = VirtualBenchParams {
        speed_noise_rad_s: 0.05,
        torque_noise_nm: 0.5,
        delay_s: 5e-3,
        seed: 7,
        ..VirtualBenchParams::default()
    };
    for ((name, sc), row) in study.cases.iter().zip(&offline) {
        let live = live_over_udp(sc, &noisy, &lockstep(sc));
        check(name, &live, row, BAND_WITH_NOISE);
        // What the noise and the delay themselves move.
        let clean = live_over_udp(sc, &VirtualBenchParams::default(), &lockstep(sc));
        let (a, b) = (live.total_energy_j.unwrap(), clean.total_energy_j.unwrap());
        assert!((a - b).abs() < NOISE_SHIFT * b, "{name}: {a} against {b}");
    }
}

/// docs/bench.md states these bands for the noisy, delayed bench: against
/// the offline case, and against the same bench without noise or delay.
const BAND_WITH_NOISE: f64 = 0.02;
const NOISE_SHIFT: f64 = 0.005;

#[test]
fn inertia_from_the_measured_speed_needs_a_bench_heavy_enough_for_its_drive() {
    let study = tractive_studies::cases::load_example("bench").unwrap();
    let offline = tractive_studies::cases::run(&study).unwrap();
    let (name, sc) = &study.cases[1];
    let measured = |jb: f64| {
        let cfg = LoopConfig {
            inertia_from: InertiaFrom::Measured,
            bench_inertia_kg_m2: jb,
            ..lockstep(sc)
        };
        let bench = VirtualBenchParams {
            bench_inertia_kg_m2: jb,
            ..VirtualBenchParams::default()
        };
        let mut link = LocalLink::new(VirtualBench::new(sc, &bench).unwrap());
        control::run(&mut link, sc, &cfg, None).unwrap().summary
    };
    // The bench's 0.1 kg m^2 shaft emulating 15.5 kg m^2: the servo's
    // feedback on the measured acceleration outruns the drive's damping,
    // the load grows within a second, and the run stops on the limit.
    let light = measured(0.1);
    assert!(
        matches!(light.fault, Some(control::Fault::Limit(_))),
        "{:?}",
        light.fault
    );
    assert!(light.duration_s < 20.0, "{}", light.duration_s);
    // A 5 kg m^2 flywheel: a ratio of 3, and the same case holds within 2 %.
    check(name, &measured(5.0), &offline[1], 0.02);
}

#[test]
fn the_comparison_sets_each_figure_beside_the_offline_run_of_the_same_scenario() {
    // Case 4, downhill: its net energy is small beside its energy out.
    let study = tractive_studies::cases::load_example("bench").unwrap();
    let (name, sc) = &study.cases[3];
    let mut link = LocalLink::new(VirtualBench::new(sc, &VirtualBenchParams::default()).unwrap());
    let live = control::run(&mut link, sc, &lockstep(sc), None)
        .unwrap()
        .summary;
    let offline = tractive_bench::compare::offline(sc).unwrap();
    assert_eq!(offline, sc.run().unwrap().summary);
    let figures = tractive_bench::compare::compare(&live, &offline);
    let keys: Vec<&str> = figures.iter().map(|f| f.key).collect();
    assert_eq!(
        keys,
        [
            "total_energy_j",
            "recovered_energy_j",
            "net_energy_j",
            "max_power_w",
            "friction_brake_energy_j",
            "final_soc",
            "distance_km"
        ]
    );
    let out = offline.battery_energy_out_kwh * 3.6e6;
    for f in &figures {
        let basis = if f.key == "net_energy_j" {
            out
        } else {
            f.offline
        };
        assert_eq!(f.basis, basis, "{name}: {}", f.key);
        let live = f.live.unwrap();
        assert_eq!(
            f.difference_pct.unwrap(),
            100.0 * (live - f.offline) / basis.abs()
        );
    }
    assert_eq!(figures[0].live, live.total_energy_j);
    assert_eq!(figures[3].live, live.max_power_per_cycle_step_w);
    // A bench that measures no power has no energies to compare.
    let unmeasured = BenchSummary {
        total_energy_j: None,
        ..live
    };
    let figures = tractive_bench::compare::compare(&unmeasured, &offline);
    assert_eq!(figures[0].live, None);
    assert_eq!(figures[0].difference_pct, None);
}
