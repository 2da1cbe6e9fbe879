//! Every fault the loop watches for ramps the load torque to zero and
//! stops the bench with a message that says what happened: a lost link, a
//! frozen speed reading, a reading out of range, a malformed datagram, a
//! replayed one.

use std::io;
use std::net::UdpSocket;
use std::time::Duration;

use tractive_bench::control::{self, BenchRun, Fault, LoopConfig, Pace};
use tractive_bench::link::{Link, LocalLink, UdpLink};
use tractive_bench::protocol::{Command, Measurement, FLAG_STOP, MAX_DATAGRAM};
use tractive_bench::virtual_bench::{VirtualBench, VirtualBenchParams};
use tractive_io::Scenario;

fn scenario() -> Scenario {
    tractive_studies::cases::load_example("bench")
        .unwrap()
        .cases[1]
        .1
        .clone()
}

fn config(sc: &Scenario) -> LoopConfig {
    LoopConfig {
        pace: Pace::Lockstep,
        stale_after_s: 0.05,
        ..LoopConfig::for_scenario(sc)
    }
}

/// What goes wrong with the datagrams from the bench, from the `after`-th on.
#[derive(Clone, Copy)]
enum Inject {
    Silence,
    FreezeSpeed,
    OutOfRange,
    Truncate,
    Replay,
}

/// A link to an in-process virtual bench that breaks on purpose and keeps
/// every command the loop sent.
struct Faulty {
    inner: LocalLink,
    inject: Inject,
    after: usize,
    received: usize,
    frozen: Option<f64>,
    last: Vec<u8>,
    sent: Vec<Command>,
}

impl Link for Faulty {
    fn send(&mut self, datagram: &[u8]) -> io::Result<()> {
        self.sent
            .push(Command::decode(datagram).expect("the loop sends valid commands"));
        self.inner.send(datagram)
    }

    fn receive(&mut self, buf: &mut [u8], wait: Duration) -> io::Result<Option<usize>> {
        let Some(n) = self.inner.receive(buf, wait)? else {
            return Ok(None);
        };
        self.received += 1;
        let good = buf[..n].to_vec();
        if self.received < self.after {
            self.last = good;
            return Ok(Some(n));
        }
        let mut m = Measurement::decode(&good).unwrap();
        let out = match self.inject {
            Inject::Silence => return Ok(None),
            Inject::FreezeSpeed => {
                m.speed_rad_s = *self.frozen.get_or_insert(m.speed_rad_s);
                m.encode().to_vec()
            }
            Inject::OutOfRange => {
                m.speed_rad_s = 1e4;
                m.encode().to_vec()
            }
            Inject::Truncate => good[..40].to_vec(),
            Inject::Replay => self.last.clone(),
        };
        buf[..out.len()].copy_from_slice(&out);
        Ok(Some(out.len()))
    }
}

/// The run with `inject` from the `after`-th measurement, and its commands.
fn broken(inject: Inject, after: usize) -> (BenchRun, Vec<Command>) {
    let sc = scenario();
    let bench = VirtualBench::new(&sc, &VirtualBenchParams::default()).unwrap();
    let mut link = Faulty {
        inner: LocalLink::new(bench),
        inject,
        after,
        received: 0,
        frozen: None,
        last: Vec::new(),
        sent: Vec::new(),
    };
    let run = control::run(&mut link, &sc, &config(&sc), None).unwrap();
    (run, link.sent)
}

/// The load ramps from where it was to zero, never growing, then the stop.
fn ramped_and_stopped(run: &BenchRun, sent: &[Command]) {
    let cfg = config(&scenario());
    let ramp = (cfg.ramp_s * cfg.rate_hz).ceil() as usize;
    let (stop, rest) = sent.split_last().unwrap();
    assert!(
        stop.flags & FLAG_STOP != 0,
        "the last command stops the bench"
    );
    assert_eq!(
        (stop.speed_reference_rad_s, stop.load_torque_nm),
        (0.0, 0.0)
    );
    let ramp_cmds = &rest[rest.len() - ramp..];
    let before = rest[rest.len() - ramp - 1].load_torque_nm;
    let mut last = before.abs();
    for c in ramp_cmds {
        assert!(
            c.load_torque_nm.abs() <= last + 1e-12,
            "{} after {last}",
            c.load_torque_nm
        );
        assert_eq!(
            c.speed_reference_rad_s,
            rest[rest.len() - ramp - 1].speed_reference_rad_s
        );
        last = c.load_torque_nm.abs();
    }
    assert_eq!(last, 0.0, "the ramp ends at zero load");
    let events = run.summary.events.join("\n");
    assert!(
        events.contains("ramped to zero") && events.contains("stop sent"),
        "{events}"
    );
    assert!(!run.summary.completed);
}

#[test]
fn a_lost_link_ramps_to_zero_and_stops() {
    // Silence during the first acceleration, while the load is large.
    let (run, sent) = broken(Inject::Silence, 2_600);
    let Some(Fault::LostLink(m)) = &run.summary.fault else {
        panic!("{:?}", run.summary.fault)
    };
    assert!(
        m.contains("no measurement") && m.contains("stale_after_s"),
        "{m}"
    );
    ramped_and_stopped(&run, &sent);
    assert!(
        sent[sent.len() - 102].load_torque_nm.abs() > 1.0,
        "the ramp started from a real load"
    );
}

#[test]
fn a_frozen_speed_reading_ramps_to_zero_and_stops() {
    let (run, sent) = broken(Inject::FreezeSpeed, 2_300);
    let Some(Fault::FrozenSensor(m)) = &run.summary.fault else {
        panic!("{:?}", run.summary.fault)
    };
    assert!(
        m.contains("frozen_after_s") && m.contains("while the reference moved"),
        "{m}"
    );
    // Within the frozen window and a tick of the 0.5 s it allows.
    let t = run.summary.duration_s;
    assert!((t - (2_300.0 / 200.0 + 0.5)).abs() < 0.02, "{t}");
    ramped_and_stopped(&run, &sent);
}

#[test]
fn a_reading_out_of_range_ramps_to_zero_and_stops() {
    let (run, sent) = broken(Inject::OutOfRange, 2_400);
    let Some(Fault::OutOfRange(m)) = &run.summary.fault else {
        panic!("{:?}", run.summary.fault)
    };
    assert!(
        m.contains("speed_rad_s = 10000") && m.contains("allowed") && m.contains("max_speed_rad_s"),
        "{m}"
    );
    ramped_and_stopped(&run, &sent);
}

#[test]
fn a_malformed_datagram_ramps_to_zero_and_stops() {
    let (run, sent) = broken(Inject::Truncate, 2_400);
    let Some(Fault::Malformed(m)) = &run.summary.fault else {
        panic!("{:?}", run.summary.fault)
    };
    assert!(m.contains("40 bytes") && m.contains("68 bytes"), "{m}");
    ramped_and_stopped(&run, &sent);
}

#[test]
fn a_replayed_datagram_ramps_to_zero_and_stops() {
    let (run, sent) = broken(Inject::Replay, 2_400);
    let Some(Fault::Replayed(m)) = &run.summary.fault else {
        panic!("{:?}", run.summary.fault)
    };
    assert!(m.contains("replayed"), "{m}");
    ramped_and_stopped(&run, &sent);
}

#[test]
fn a_bench_that_goes_quiet_over_udp_is_a_lost_link() {
    // A bench that answers 500 commands, then only listens.
    let sc = scenario();
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = socket.local_addr().unwrap();
    let mut bench = VirtualBench::new(&sc, &VirtualBenchParams::default()).unwrap();
    let server = std::thread::spawn(move || {
        socket
            .set_read_timeout(Some(Duration::from_secs(3)))
            .unwrap();
        let mut buf = [0u8; MAX_DATAGRAM + 1];
        let mut heard = 0;
        while let Ok((n, from)) = socket.recv_from(&mut buf) {
            heard += 1;
            let c = Command::decode(&buf[..n]).unwrap();
            if heard <= 500 {
                socket.send_to(&bench.apply(&c).encode(), from).unwrap();
            }
            if c.flags & FLAG_STOP != 0 {
                return (heard, true);
            }
        }
        (heard, false)
    });
    let mut link = UdpLink::connect(addr).unwrap();
    let cfg = LoopConfig {
        pace: Pace::RealTime,
        // Long enough that a loaded machine's pause of a thread is not
        // taken for the silence this test makes.
        stale_after_s: 0.3,
        ..LoopConfig::for_scenario(&sc)
    };
    let run = control::run(&mut link, &sc, &cfg, None).unwrap();
    let (heard, stopped) = server.join().unwrap();
    assert!(
        matches!(run.summary.fault, Some(Fault::LostLink(_))),
        "{:?}",
        run.summary.fault
    );
    assert!(stopped, "the stop reached the bench");
    // 500 answered, the 0.3 s the loop waits (60 periods), the ramp of
    // 0.5 s (100) and the stop.
    assert!((650..=675).contains(&heard), "{heard}");
}
