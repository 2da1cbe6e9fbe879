//! Modbus TCP, as a PLC speaks it: the command written to holding
//! registers (one request, function 16) and the measurement read from
//! input registers (one request, function 4) every period, where a
//! register map ([`RegisterMap`], a TOML file) says. [`ModbusLink`]
//! presents this to the loop as the datagrams of [`crate::protocol`], so
//! that the loop's checks are the same over either transport: the map's
//! sample counter gives the sequence numbers (a counter that stands still
//! is no new sample, one that goes back a replay), the controller's clock
//! the time stamps. [`serve_modbus`] serves a virtual bench behind the same map.

use std::io;
use std::net::{SocketAddr, TcpListener};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tokio_modbus::client::sync::{Context, Reader as _, Writer as _};
use tokio_modbus::{ExceptionCode, Request, Response, Slave};
use tractive_io::register_map::{CommandValues, Reading, RegisterMap};

use crate::link::{Link, ServeReport};
use crate::protocol::{Command, Measurement, FLAG_STOP};
use crate::virtual_bench::VirtualBench;

fn failed(what: String) -> io::Error {
    io::Error::other(what)
}

/// Sequence numbers from a bench's sample counter of `bits` bits.
#[derive(Debug, Clone, Copy)]
struct SampleCounter {
    last: Option<u32>,
    seq: u32,
    range: u64,
}

impl SampleCounter {
    fn new(bits: u32) -> Self {
        SampleCounter {
            last: None,
            seq: 0,
            range: 1u64 << bits,
        }
    }

    /// The sequence number of a reading with `counter`, or None when the
    /// counter stood still (no new sample). A counter that went back
    /// (stepped more than half its range forward, modulo its range) keeps
    /// the last sequence number, which the loop refuses as a replay.
    fn next(&mut self, counter: u32) -> Option<u32> {
        match self.last {
            None => self.seq = 1,
            Some(last) => {
                let step = (counter as u64 + self.range - last as u64) % self.range;
                if step == 0 {
                    return None;
                }
                if step < self.range / 2 {
                    self.seq = self.seq.saturating_add(step as u32);
                }
            }
        }
        self.last = Some(counter);
        Some(self.seq)
    }
}

/// A Modbus TCP client to one bench.
pub struct ModbusLink {
    ctx: Context,
    map: RegisterMap,
    start: Instant,
    samples: SampleCounter,
    command_seq: u32,
    /// Whether the measurement after the last command was read.
    polled: bool,
}

impl ModbusLink {
    /// Connect to `target` (its Modbus TCP port, usually 502), each request
    /// given at most `timeout`.
    pub fn connect(target: SocketAddr, map: RegisterMap, timeout: Duration) -> io::Result<Self> {
        let ctx = tokio_modbus::client::sync::tcp::connect_slave_with_timeout(
            target,
            Slave(map.unit_id),
            Some(timeout),
        )?;
        let bits = 16 * map.measurement.counter.kind.words() as u32;
        Ok(ModbusLink {
            ctx,
            map,
            start: Instant::now(),
            samples: SampleCounter::new(bits),
            command_seq: 0,
            polled: true,
        })
    }
}

impl Link for ModbusLink {
    fn send(&mut self, datagram: &[u8]) -> io::Result<()> {
        let c =
            Command::decode(datagram).map_err(|e| io::Error::new(io::ErrorKind::InvalidData, e))?;
        let words = self
            .map
            .command_words(&CommandValues {
                sequence: c.seq,
                flags: c.flags,
                speed_reference_rad_s: c.speed_reference_rad_s,
                load_torque_nm: c.load_torque_nm,
            })
            .map_err(|m| io::Error::new(io::ErrorKind::InvalidInput, m))?;
        let start = self.map.command.start;
        match self.ctx.write_multiple_registers(start, &words) {
            Ok(Ok(())) => {}
            Ok(Err(code)) => {
                return Err(failed(format!(
                    "the bench refused the write of holding registers {start} to {}: {code:?} (check the register map)",
                    start as usize + words.len() - 1
                )))
            }
            Err(e) => return Err(failed(format!("writing holding registers {start}: {e}"))),
        }
        self.command_seq = c.seq;
        self.polled = false;
        Ok(())
    }

    fn receive(&mut self, buf: &mut [u8], _wait: Duration) -> io::Result<Option<usize>> {
        // One read per command: the bench's answer to it.
        if self.polled {
            return Ok(None);
        }
        self.polled = true;
        let (start, len) = (self.map.measurement.start, self.map.measurement_len());
        let words = match self.ctx.read_input_registers(start, len) {
            Ok(Ok(w)) => w,
            Ok(Err(code)) => {
                return Err(failed(format!(
                    "the bench refused the read of input registers {start} to {}: {code:?} (check the register map)",
                    start as usize + len as usize - 1
                )))
            }
            Err(e) => return Err(failed(format!("reading input registers {start}: {e}"))),
        };
        if words.len() != len as usize {
            return Err(failed(format!(
                "the bench answered {} input registers; the map's measurement block is {len}",
                words.len()
            )));
        }
        let r = self.map.reading(&words);
        let Some(seq) = self.samples.next(r.counter) else {
            return Ok(None);
        };
        let m = Measurement {
            seq,
            time_us: self.start.elapsed().as_micros() as u64,
            flags: 0,
            command_seq: self.command_seq,
            speed_rad_s: r.speed_rad_s,
            torque_nm: r.torque_nm,
            current_a: r.current_a,
            voltage_v: r.voltage_v,
            soc: r.soc,
        };
        let d = m.encode();
        buf[..d.len()].copy_from_slice(&d);
        Ok(Some(d.len()))
    }
}

/// The virtual bench behind a register map, as the server's service holds it.
struct Served {
    bench: VirtualBench,
    map: RegisterMap,
    command_words: Vec<u16>,
    reading_words: Vec<u16>,
    first_command: Option<Instant>,
    counter: u32,
    last_activity: Instant,
    report: ServeReport,
    stopped: bool,
}

impl Served {
    fn write(&mut self, addr: u16, words: &[u16]) -> Result<Response, ExceptionCode> {
        if addr != self.map.command.start || words.len() != self.command_words.len() {
            self.report.dropped += 1;
            return Err(ExceptionCode::IllegalDataAddress);
        }
        let c = self.map.command_values(words);
        let started = *self.first_command.get_or_insert_with(Instant::now);
        let command = Command {
            seq: self.report.commands as u32 + 1,
            time_us: started.elapsed().as_micros() as u64,
            flags: c.flags,
            speed_reference_rad_s: c.speed_reference_rad_s,
            load_torque_nm: c.load_torque_nm,
        };
        let m = self.bench.apply(&command);
        self.counter = self.counter.wrapping_add(1);
        let reading = Reading {
            counter: self.counter,
            speed_rad_s: m.speed_rad_s,
            torque_nm: m.torque_nm,
            current_a: m.current_a,
            voltage_v: m.voltage_v,
            soc: m.soc,
        };
        // A reading beyond its register is the bench's fault: it stops
        // answering with a value rather than send a wrapped one.
        self.reading_words = self
            .map
            .reading_words(&reading)
            .map_err(|_| ExceptionCode::ServerDeviceFailure)?;
        self.command_words.copy_from_slice(words);
        self.report.commands += 1;
        self.last_activity = Instant::now();
        if c.flags & FLAG_STOP != 0 {
            self.stopped = true;
            self.report.ended = "stopped by the controller".into();
        }
        Ok(Response::WriteMultipleRegisters(addr, words.len() as u16))
    }

    fn call(&mut self, req: Request<'static>) -> Result<Response, ExceptionCode> {
        match req {
            Request::WriteMultipleRegisters(addr, words) => self.write(addr, &words),
            Request::ReadInputRegisters(addr, n)
                if addr == self.map.measurement.start && n as usize == self.reading_words.len() =>
            {
                Ok(Response::ReadInputRegisters(self.reading_words.clone()))
            }
            Request::ReadHoldingRegisters(addr, n)
                if addr == self.map.command.start && n as usize == self.command_words.len() =>
            {
                Ok(Response::ReadHoldingRegisters(self.command_words.clone()))
            }
            Request::ReadInputRegisters(..) | Request::ReadHoldingRegisters(..) => {
                self.report.dropped += 1;
                Err(ExceptionCode::IllegalDataAddress)
            }
            _ => {
                self.report.dropped += 1;
                Err(ExceptionCode::IllegalFunction)
            }
        }
    }
}

/// The served bench, whether or not a request's handler panicked while
/// holding it (its state is plain numbers: still usable).
fn lock(served: &Mutex<Served>) -> std::sync::MutexGuard<'_, Served> {
    served
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

#[derive(Clone)]
struct Service(Arc<Mutex<Served>>);

impl tokio_modbus::server::Service for Service {
    type Request = Request<'static>;
    type Response = Response;
    type Exception = ExceptionCode;
    type Future = std::future::Ready<Result<Response, ExceptionCode>>;

    fn call(&self, req: Self::Request) -> Self::Future {
        std::future::ready(lock(&self.0).call(req))
    }
}

/// Serve `bench` behind `map` on `listener` (Modbus TCP) until the
/// controller's stop or `idle` without a command. Every connection talks
/// to the same bench, as a PLC serves any client: keep a bench's network
/// to itself. The bench's
/// clock is the wall clock from the first command: the registers carry no
/// time stamp.
pub fn serve_modbus(
    listener: TcpListener,
    bench: VirtualBench,
    map: RegisterMap,
    idle: Duration,
) -> io::Result<ServeReport> {
    let reading_words = vec![0u16; map.measurement_len() as usize];
    let command_words = vec![0u16; map.command_len() as usize];
    let served = Arc::new(Mutex::new(Served {
        bench,
        map,
        command_words,
        reading_words,
        first_command: None,
        counter: 0,
        last_activity: Instant::now(),
        report: ServeReport::default(),
        stopped: false,
    }));
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_io()
        .enable_time()
        .build()?;
    listener.set_nonblocking(true)?;
    let watched = served.clone();
    let service = Service(served.clone());
    runtime.block_on(async move {
        let listener = tokio::net::TcpListener::from_std(listener)?;
        let server = tokio_modbus::server::tcp::Server::new(listener);
        let on_connected = move |stream, addr: SocketAddr| {
            let service = service.clone();
            async move {
                tokio_modbus::server::tcp::accept_tcp_connection(stream, addr, move |_| {
                    Ok(Some(service.clone()))
                })
            }
        };
        // Ends the server: the stop, or no command for `idle`.
        let done = async move {
            loop {
                tokio::time::sleep(Duration::from_millis(20)).await;
                let mut s = lock(&watched);
                if s.stopped {
                    return;
                }
                if s.last_activity.elapsed() > idle {
                    s.report.ended = format!("no command for {:.1} s", idle.as_secs_f64());
                    return;
                }
            }
        };
        server
            .serve_until(&on_connected, |_e| {}, done)
            .await
            .map(|_| ())
    })?;
    let report = lock(&served).report.clone();
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sample_counter_gives_sequence_numbers_and_spots_replays() {
        let mut c = SampleCounter::new(16);
        assert_eq!(c.next(65_530), Some(1));
        assert_eq!(c.next(65_530), None, "no new sample");
        assert_eq!(c.next(65_533), Some(4), "three samples on");
        assert_eq!(c.next(2), Some(9), "across the wrap");
        // Back by one: kept at 9, which the loop's Sequence refuses.
        assert_eq!(c.next(1), Some(9));
    }
}
