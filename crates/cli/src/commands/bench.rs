//! `tractive bench run | virtual | cases`.

use std::fmt::Write as _;
use std::net::{TcpListener, UdpSocket};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context as _;
use tractive_bench::control::{self, BenchSummary, LoopConfig, Pace};
use tractive_bench::link::{read_register_map, serve_udp, Target};
use tractive_bench::modbus::serve_modbus;
use tractive_bench::settings::BenchSettings;
use tractive_bench::virtual_bench::VirtualBench;
use tractive_io::output;

use crate::args::{BenchCommand, BenchHardwareArgs, BenchLoopArgs, BenchTransportArgs};
use crate::common::{json_text, policy};
use crate::report::say_written;

pub(crate) fn exec(command: BenchCommand, force: bool, out: &mut String) -> anyhow::Result<()> {
    match command {
        BenchCommand::Run(args) => run(args, force, out),
        BenchCommand::Virtual(args) => serve(args, out),
        BenchCommand::Cases(args) => cases(args, out),
    }
}

/// The bench's settings the command line gives.
fn settings(a: &BenchLoopArgs, pace: Pace) -> BenchSettings {
    BenchSettings {
        rate_hz: Some(a.rate_hz),
        pace: Some(pace),
        inertia: control::named(&a.inertia),
        bench_inertia_kgm2: Some(a.bench_inertia_kgm2),
        max_torque_nm: a.max_torque_nm,
        max_speed_rpm: a.max_speed_rpm,
        stale_ms: Some(a.stale_ms),
        ..BenchSettings::default()
    }
}

/// The loop's settings for `sc` from the command line.
fn loop_config(
    sc: &tractive_io::Scenario,
    a: &BenchLoopArgs,
    pace: Pace,
) -> anyhow::Result<LoopConfig> {
    settings(a, pace).loop_config(sc).context("bench settings")
}

/// `base` with the virtual bench's hardware settings from the command line.
fn with_hardware(a: &BenchHardwareArgs, base: BenchSettings) -> BenchSettings {
    BenchSettings {
        speed_noise_rpm: Some(a.speed_noise_rpm),
        torque_noise_nm: Some(a.torque_noise_nm),
        delay_ms: Some(a.delay_ms),
        seed: Some(a.seed),
        ..base
    }
}

/// Ctrl-C sets the flag (the loop then ramps down and stops the bench)
/// instead of killing the process with the load applied.
fn interrupt_flag() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let _ = signal_hook::flag::register(signal_hook::consts::SIGINT, stop.clone());
    stop
}

/// The bench `--target` and the transport flags name.
pub(crate) fn target(address: &str, t: &BenchTransportArgs) -> anyhow::Result<Target> {
    Target::named(address, &t.protocol, t.registers.as_deref())
        .with_context(|| format!("--target {address}"))
}

fn run(args: crate::args::BenchRunArgs, force: bool, out: &mut String) -> anyhow::Result<()> {
    let sc = args.source.load(args.cycle.clone())?;
    let pace = if args.lockstep {
        Pace::Lockstep
    } else {
        Pace::RealTime
    };
    let cfg = loop_config(&sc, &args.settings, pace)?;
    let target = target(&args.target, &args.transport)?;
    let mut link = target.connect(&cfg)?;
    let stop = interrupt_flag();
    let run = control::run(link.as_mut(), &sc, &cfg, Some(&stop))?;
    if let Some(dir) = &args.out {
        let mut set =
            output::OutputDir::create(dir, &policy(force, args.source.scenario.as_deref(), &sc))?;
        set.write("bench_log.csv", control::csv(&run).as_bytes())?;
        set.write("bench_summary.json", json_text(&run.summary)?.as_bytes())?;
        let mut note = String::new();
        say_written(&mut note, &set.commit()?);
        eprint!("{note}");
    }
    if args.json {
        out.push_str(&json_text(&run.summary)?);
    } else {
        summary_text(out, &run.summary);
    }
    if let Some(f) = &run.summary.fault {
        anyhow::bail!("the run stopped: {f}");
    }
    Ok(())
}

fn summary_text(out: &mut String, s: &BenchSummary) {
    let j = |x: Option<f64>| x.map_or("not measured".to_string(), |v| format!("{v:.0} J"));
    say!(
        out,
        "{} on {}, live at {} Hz ({:?} pace, inertia from the {:?})",
        s.vehicle,
        s.cycle,
        s.config.rate_hz,
        s.config.pace,
        s.config.inertia_from
    );
    say!(
        out,
        "  {}",
        if s.completed {
            "completed".to_string()
        } else {
            format!(
                "stopped: {}",
                s.fault.as_ref().map(|f| f.to_string()).unwrap_or_default()
            )
        }
    );
    say!(
        out,
        "  ran {:.2} s, {} ticks, {:.3} km",
        s.duration_s,
        s.ticks,
        s.distance_km
    );
    say!(
        out,
        "  battery: out {}, recovered {}, net {}",
        j(s.total_energy_j),
        j(s.recovered_energy_j),
        j(s.net_energy_j)
    );
    if let (Some(p), Some(q)) = (s.max_power_w, s.max_power_per_cycle_step_w) {
        say!(
            out,
            "  peak power {p:.0} W ({q:.0} W over one of the cycle's steps), final SOC {:.4}",
            s.final_soc
        );
    }
    say!(
        out,
        "  friction brakes {:.0} J; speed error max {:.2} rpm, RMS {:.3} rpm",
        s.friction_brake_energy_j,
        s.max_speed_error_rpm,
        s.rms_speed_error_rpm
    );
    if let Some(t) = &s.timing {
        say!(
            out,
            "  loop period p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms; lateness p99 {:.3} ms; {} missed deadlines",
            t.period_p50_ms, t.period_p99_ms, t.period_max_ms, t.late_p99_ms, t.missed_deadlines
        );
    }
    for e in &s.events {
        say!(out, "  {e}");
    }
}

fn serve(args: crate::args::BenchVirtualArgs, out: &mut String) -> anyhow::Result<()> {
    let sc = args.source.load(None)?;
    let params = with_hardware(&args.hardware, BenchSettings::default())
        .virtual_bench(args.bench_inertia_kgm2)
        .context("virtual bench settings")?;
    let bench = VirtualBench::new(&sc, &params).context("the virtual bench")?;
    if !(0.1..=3600.0).contains(&args.idle_s) {
        anyhow::bail!("--idle-s {}: allowed 0.1 to 3600", args.idle_s);
    }
    let idle = Duration::from_secs_f64(args.idle_s);
    let report = match args.transport.protocol.as_str() {
        "modbus" => {
            let map = read_register_map(args.transport.registers.as_deref())?;
            let listen = args.listen.as_deref().unwrap_or("127.0.0.1:5020");
            let listener =
                TcpListener::bind(listen).with_context(|| format!("--listen {listen}"))?;
            eprintln!(
                "virtual bench for {} on modbus://{}",
                sc.vehicle.name,
                listener.local_addr()?
            );
            serve_modbus(listener, bench, map, idle)?
        }
        _ => {
            let listen = args.listen.as_deref().unwrap_or("127.0.0.1:5120");
            let socket = UdpSocket::bind(listen).with_context(|| format!("--listen {listen}"))?;
            eprintln!(
                "virtual bench for {} on udp://{}",
                sc.vehicle.name,
                socket.local_addr()?
            );
            serve_udp(&socket, bench, idle)?
        }
    };
    say!(
        out,
        "served {} commands ({} datagrams dropped); {}",
        report.commands,
        report.dropped,
        report.ended
    );
    Ok(())
}

fn cases(args: crate::args::BenchCasesArgs, out: &mut String) -> anyhow::Result<()> {
    let study =
        super::cases::load_study(args.file.as_deref(), args.example.as_deref(), Some("bench"))?;
    let pace = if args.real_time {
        Pace::RealTime
    } else {
        Pace::Lockstep
    };
    let settings = with_hardware(&args.hardware, settings(&args.settings, pace));
    let stop = interrupt_flag();
    let rows = tractive_bench::cases::run(&study, &settings, Some(&stop), &mut |_| {})?;
    if args.json {
        out.push_str(&json_text(&rows)?);
        return Ok(());
    }
    say!(
        out,
        "{}: live on the virtual bench (loopback UDP) against offline",
        study.title()
    );
    say!(
        out,
        "{:<28} {:>21} {:>21} {:>19} {:>19}  {}",
        "case",
        "total_J live/offline",
        "recov_J live/offline",
        "max_W live/offline",
        "speed_err max/rms",
        "ended"
    );
    for r in &rows {
        let l = &r.live;
        let pair = |a: Option<f64>, b: f64| {
            a.map_or(format!("n/a / {b:.0}"), |a| format!("{a:.0} / {b:.0}"))
        };
        say!(
            out,
            "{:<28} {:>21} {:>21} {:>19} {:>19}  {}",
            r.case,
            pair(l.total_energy_j, r.offline.total_energy_j),
            pair(l.recovered_energy_j, r.offline.recovered_energy_j),
            pair(l.max_power_per_cycle_step_w, r.offline.max_power_w),
            format!(
                "{:.1} / {:.2} rpm",
                l.max_speed_error_rpm, l.rms_speed_error_rpm
            ),
            l.fault
                .as_ref()
                .map_or("completed".to_string(), |f| f.to_string())
        );
        if let Some(t) = &l.timing {
            say!(
                out,
                "{:<28} period p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms, {} missed",
                "",
                t.period_p50_ms,
                t.period_p99_ms,
                t.period_max_ms,
                t.missed_deadlines
            );
        }
    }
    Ok(())
}
