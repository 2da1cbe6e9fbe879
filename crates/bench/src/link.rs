//! How the loop reaches a bench: datagrams over UDP, or a virtual bench in
//! the same process. The loop decodes and checks every datagram itself,
//! so that a link only moves bytes (and a test's link can corrupt them).

use std::collections::VecDeque;
use std::io;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::path::Path;
use std::time::{Duration, Instant};

use tractive_io::register_map::RegisterMap;

use crate::control::{LoopConfig, Pace};
use crate::modbus::ModbusLink;
use crate::protocol::{Command, Sequence, FLAG_STOP, MAX_DATAGRAM};
use crate::virtual_bench::VirtualBench;
use crate::BenchError;

/// A bench the user named (`tractive bench run --target`, `tractive serve
/// --bench-target`) and how to reach it.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// tractive's datagrams over UDP ([`crate::protocol`]).
    Udp(SocketAddr),
    /// Modbus TCP through a register map.
    Modbus(SocketAddr, RegisterMap),
}

impl Target {
    /// The bench at `address` (HOST:PORT) speaking `protocol` (`udp` or
    /// `modbus`); a Modbus bench through the register map in the TOML file
    /// `registers` (default: the bundled example of seed 004's bench).
    pub fn named(
        address: &str,
        protocol: &str,
        registers: Option<&Path>,
    ) -> Result<Target, BenchError> {
        let addr = resolve(address)
            .map_err(|e| BenchError::setting("target", format!("{address}: {e}")))?;
        match (protocol, registers) {
            ("udp", None) => Ok(Target::Udp(addr)),
            ("udp", Some(_)) => Err(BenchError::setting(
                "registers",
                "a register map is for the modbus protocol",
            )),
            ("modbus", path) => Ok(Target::Modbus(addr, read_register_map(path)?)),
            (other, _) => Err(BenchError::setting(
                "protocol",
                format!("`{other}`; allowed: udp, modbus"),
            )),
        }
    }

    /// A link to the bench for a loop run with `config`: a Modbus request
    /// may take at most the loop's lost-link time, and a Modbus bench runs
    /// on its own clock, so not in lockstep.
    pub fn connect(&self, config: &LoopConfig) -> Result<Box<dyn Link + Send>, BenchError> {
        let unreachable = |e: io::Error| BenchError::setting("target", format!("{self}: {e}"));
        match self {
            Target::Udp(addr) => Ok(Box::new(UdpLink::connect(*addr).map_err(unreachable)?)),
            Target::Modbus(addr, map) => {
                if config.pace == Pace::Lockstep {
                    return Err(BenchError::setting(
                        "pace",
                        "lockstep needs the datagrams' time stamps; a Modbus bench runs on its own clock (use UDP)",
                    ));
                }
                let timeout = Duration::from_secs_f64(config.stale_after_s);
                Ok(Box::new(
                    ModbusLink::connect(*addr, map.clone(), timeout).map_err(unreachable)?,
                ))
            }
        }
    }
}

/// The register map in the TOML file `path`, or the bundled example of
/// seed 004's bench.
pub fn read_register_map(path: Option<&Path>) -> Result<RegisterMap, BenchError> {
    let refused = |e: String| BenchError::setting("registers", e);
    match path {
        Some(path) => {
            let text = tractive_io::files::read_text(path).map_err(|e| refused(e.to_string()))?;
            RegisterMap::read(&path.display().to_string(), &text)
                .map_err(|e| refused(e.to_string()))
        }
        None => RegisterMap::read(
            "registers_seed004.toml",
            tractive_io::register_map::SEED004_EXAMPLE,
        )
        .map_err(|e| refused(e.to_string())),
    }
}

impl std::fmt::Display for Target {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Target::Udp(addr) => write!(f, "UDP {addr}"),
            Target::Modbus(addr, _) => write!(f, "Modbus TCP {addr}"),
        }
    }
}

/// A bidirectional datagram link to a bench.
pub trait Link {
    /// Send one datagram.
    fn send(&mut self, datagram: &[u8]) -> io::Result<()>;
    /// Wait up to `wait` for one datagram; its length in `buf`, or None
    /// when none came. A datagram longer than `buf` arrives cut to its
    /// length (and fails its length check).
    fn receive(&mut self, buf: &mut [u8], wait: Duration) -> io::Result<Option<usize>>;
}

/// UDP to one bench: the socket is connected to the bench's address, so
/// the kernel drops datagrams from anyone else.
pub struct UdpLink {
    socket: UdpSocket,
    nonblocking: bool,
}

/// The first address `target` names (HOST:PORT).
pub fn resolve(target: &str) -> io::Result<SocketAddr> {
    target.to_socket_addrs()?.next().ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::NotFound,
            format!("{target} names no address"),
        )
    })
}

impl UdpLink {
    /// A link from an ephemeral local port to `target`.
    pub fn connect(target: SocketAddr) -> io::Result<Self> {
        let local: SocketAddr = if target.is_ipv4() {
            "0.0.0.0:0".parse().expect("an address")
        } else {
            "[::]:0".parse().expect("an address")
        };
        let socket = UdpSocket::bind(local)?;
        socket.connect(target)?;
        Ok(UdpLink {
            socket,
            nonblocking: false,
        })
    }
}

impl Link for UdpLink {
    fn send(&mut self, datagram: &[u8]) -> io::Result<()> {
        self.socket.send(datagram).map(|_| ())
    }

    fn receive(&mut self, buf: &mut [u8], wait: Duration) -> io::Result<Option<usize>> {
        // A zero read timeout is refused by the OS: poll without blocking.
        let nonblocking = wait.is_zero();
        if nonblocking != self.nonblocking {
            self.socket.set_nonblocking(nonblocking)?;
            self.nonblocking = nonblocking;
        }
        if !nonblocking {
            self.socket.set_read_timeout(Some(wait))?;
        }
        match self.socket.recv(buf) {
            Ok(n) => Ok(Some(n)),
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                ) =>
            {
                Ok(None)
            }
            Err(e) => Err(e),
        }
    }
}

/// A virtual bench in this process: each command is applied at once and
/// its measurement queued for the next receive.
pub struct LocalLink {
    bench: VirtualBench,
    pending: VecDeque<Vec<u8>>,
    commands: Sequence,
}

impl LocalLink {
    /// A link to `bench`.
    pub fn new(bench: VirtualBench) -> Self {
        LocalLink {
            bench,
            pending: VecDeque::new(),
            commands: Sequence::default(),
        }
    }

    /// The bench (to read its state after a run).
    pub fn bench(&self) -> &VirtualBench {
        &self.bench
    }
}

impl Link for LocalLink {
    fn send(&mut self, datagram: &[u8]) -> io::Result<()> {
        // As the UDP server does: a bad or replayed command is dropped.
        if let Ok(c) = Command::decode(datagram) {
            if self.commands.accept(c.seq, c.time_us).is_ok() {
                let m = self.bench.apply(&c);
                self.pending.push_back(m.encode().to_vec());
            }
        }
        Ok(())
    }

    fn receive(&mut self, buf: &mut [u8], _wait: Duration) -> io::Result<Option<usize>> {
        Ok(self.pending.pop_front().map(|d| {
            let n = d.len().min(buf.len());
            buf[..n].copy_from_slice(&d[..n]);
            n
        }))
    }
}

/// What a virtual bench's server did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ServeReport {
    /// Commands applied.
    pub commands: u64,
    /// Datagrams dropped: malformed, replayed, or from another address
    /// than the session's controller.
    pub dropped: u64,
    /// Why it stopped.
    pub ended: String,
}

/// Serve `bench` on `socket`: the first valid command's sender is the
/// session's controller; every valid command from it is applied and
/// answered; the session ends on a stop command or after `idle` without
/// one (a controller that went away).
pub fn serve_udp(
    socket: &UdpSocket,
    mut bench: VirtualBench,
    idle: Duration,
) -> io::Result<ServeReport> {
    socket.set_read_timeout(Some(idle))?;
    let mut report = ServeReport::default();
    let mut peer: Option<SocketAddr> = None;
    let mut commands = Sequence::default();
    let mut buf = [0u8; MAX_DATAGRAM + 1];
    let mut last = Instant::now();
    loop {
        let (n, from) = match socket.recv_from(&mut buf) {
            Ok(x) => x,
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                ) =>
            {
                report.ended = format!("no command for {:.1} s", idle.as_secs_f64());
                return Ok(report);
            }
            // An ICMP "port unreachable" from an earlier answer: the
            // controller went away; keep waiting until idle.
            Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => {
                if last.elapsed() > idle {
                    report.ended = "the controller went away".into();
                    return Ok(report);
                }
                continue;
            }
            Err(e) => return Err(e),
        };
        if peer.is_some_and(|p| p != from) {
            report.dropped += 1;
            continue;
        }
        let Ok(c) = Command::decode(&buf[..n]) else {
            report.dropped += 1;
            continue;
        };
        if commands.accept(c.seq, c.time_us).is_err() {
            report.dropped += 1;
            continue;
        }
        peer = Some(from);
        last = Instant::now();
        let m = bench.apply(&c);
        report.commands += 1;
        socket.send_to(&m.encode(), from)?;
        if c.flags & FLAG_STOP != 0 {
            report.ended = "stopped by the controller".into();
            return Ok(report);
        }
    }
}
