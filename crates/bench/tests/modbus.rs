//! The loop over Modbus TCP against the virtual bench behind the bundled
//! register map, in real time on the loopback; a map the bench refuses.

use std::net::TcpListener;
use std::time::Duration;

use tractive_bench::control::{self, Fault, LoopConfig, Pace};
use tractive_bench::modbus::{serve_modbus, ModbusLink};
use tractive_bench::virtual_bench::{VirtualBench, VirtualBenchParams};
use tractive_core::cycle::Cycle;
use tractive_io::register_map::{RegisterMap, SEED004_EXAMPLE};
use tractive_io::Scenario;

fn map() -> RegisterMap {
    RegisterMap::read("registers_seed004.toml", SEED004_EXAMPLE).unwrap()
}

/// Seed 004's light EV on a short trace: up to 18 km/h in 4 s, 3 s at
/// speed, braking to rest in 6 s (ECE-15's rate: within what the pack's
/// 18 A of charge current takes), 1 s at rest.
fn short_trip() -> Scenario {
    let mut sc = tractive_studies::cases::load_example("bench")
        .unwrap()
        .cases[1]
        .1
        .clone();
    // Sampled every second, as the standard cycles are: the offline run's
    // steps are the trace's.
    let speed = |t: f64| (1.25 * t).min(5.0).min(5.0 * (13.0 - t) / 6.0).max(0.0);
    let time: Vec<f64> = (0..=14).map(f64::from).collect();
    sc.cycle = Cycle::new(
        "short trip",
        time.clone(),
        time.iter().map(|&t| speed(t)).collect(),
    )
    .unwrap();
    sc
}

fn run_against(
    served_map: RegisterMap,
    client_map: RegisterMap,
) -> (control::BenchRun, tractive_bench::link::ServeReport) {
    let sc = short_trip();
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let bench = VirtualBench::new(&sc, &VirtualBenchParams::default()).unwrap();
    let server = std::thread::spawn(move || {
        serve_modbus(listener, bench, served_map, Duration::from_secs(3)).unwrap()
    });
    let mut link = ModbusLink::connect(addr, client_map, Duration::from_secs(1)).unwrap();
    let cfg = LoopConfig {
        pace: Pace::RealTime,
        rate_hz: 100.0,
        // The tests beside this one load the machine: a pause of a
        // thread there is not the lost link this test is not about.
        stale_after_s: 1.0,
        ..LoopConfig::for_scenario(&sc)
    };
    let run = control::run(&mut link, &sc, &cfg, None).unwrap();
    drop(link);
    (run, server.join().unwrap())
}

#[test]
fn the_loop_drives_the_virtual_bench_over_modbus_in_real_time() {
    let (run, report) = run_against(map(), map());
    let s = &run.summary;
    assert!(s.completed, "{:?}", s.fault);
    assert_eq!(report.ended, "stopped by the controller");
    assert_eq!(report.dropped, 0);
    // The registers carry 0.01 rpm and 1 mN m: the trip's energy as the
    // offline run has it, within the wall clock's jitter.
    let offline = short_trip().run().unwrap().summary;
    let out = s.total_energy_j.unwrap();
    let want = offline.battery_energy_out_kwh * 3.6e6;
    assert!(
        (out - want).abs() < 0.02 * want,
        "live {out} J, offline {want} J"
    );
    let recovered = s.recovered_energy_j.unwrap();
    let want = offline.battery_energy_in_kwh * 3.6e6;
    assert!(
        (recovered - want).abs() < 0.05 * want,
        "live {recovered} J, offline {want} J"
    );
    assert!(s.rms_speed_error_rpm < 2.0, "{}", s.rms_speed_error_rpm);
}

#[test]
fn a_map_the_bench_refuses_stops_the_run_with_what_it_refused() {
    let mut wrong = map();
    wrong.command.start = 200;
    let (run, _) = run_against(map(), wrong);
    let Some(Fault::LostLink(m)) = &run.summary.fault else {
        panic!("{:?}", run.summary.fault)
    };
    assert!(
        m.contains("holding registers 200 to 205")
            && m.contains("IllegalDataAddress")
            && m.contains("register map"),
        "{m}"
    );
}
