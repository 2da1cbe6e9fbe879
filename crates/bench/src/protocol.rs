//! The bench's UDP datagrams: fixed-size, little-endian, one message per
//! datagram (docs/bench.md gives the layout a custom controller
//! implements).
//!
//! Every datagram starts with the same 20-byte header:
//!
//! | offset | bytes | field |
//! |---|---|---|
//! | 0 | 4 | magic `TRBN` |
//! | 4 | 1 | protocol version, 1 |
//! | 5 | 1 | kind: 1 command (controller to bench), 2 measurement (bench to controller) |
//! | 6 | 2 | flags (u16) |
//! | 8 | 4 | sequence number (u32): 1 for a session's first datagram, one more for each next |
//! | 12 | 8 | time stamp (u64), µs of the sender's session clock |
//!
//! A command then holds the speed reference (rad/s) and the load torque
//! (N m) as two f64: 36 bytes. A measurement holds the sequence number of
//! the last command the bench applied (u32) and four bytes of zeros, then
//! shaft speed (rad/s), shaft torque (N m), battery current (A, positive
//! discharging), battery voltage (V) and SOC (0 to 1), five f64: 68 bytes.
//! Current, voltage and SOC may be NaN: not measured.
//!
//! Decoding checks everything a datagram holds; the receiver checks that
//! sequence numbers only grow ([`Sequence`]).

use thiserror::Error;

/// The first four bytes of every datagram.
pub const MAGIC: [u8; 4] = *b"TRBN";
/// The protocol version this build speaks.
pub const VERSION: u8 = 1;
/// Bytes of the header.
pub const HEADER_LEN: usize = 20;
/// Bytes of a command datagram.
pub const COMMAND_LEN: usize = HEADER_LEN + 16;
/// Bytes of a measurement datagram.
pub const MEASUREMENT_LEN: usize = HEADER_LEN + 8 + 40;
/// The largest datagram either side sends (a receive buffer this size
/// holds any valid datagram; a longer one is refused by its length).
pub const MAX_DATAGRAM: usize = MEASUREMENT_LEN;

const KIND_COMMAND: u8 = 1;
const KIND_MEASUREMENT: u8 = 2;

/// Command flag: the run is over (or stopped); the bench brings its shaft to rest.
pub const FLAG_STOP: u16 = 1;
/// Command flag: the controller allows regeneration now (seed 004's SOC rule).
pub const FLAG_REGEN: u16 = 2;

/// What the controller sends the bench every loop period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Sequence number.
    pub seq: u32,
    /// The controller's clock, µs since the run started.
    pub time_us: u64,
    /// [`FLAG_STOP`], [`FLAG_REGEN`].
    pub flags: u16,
    /// The speed the drive under test follows, rad/s at the shaft.
    pub speed_reference_rad_s: f64,
    /// The torque the dynamometer applies against the shaft's rotation,
    /// N m (positive brakes a forward-turning shaft).
    pub load_torque_nm: f64,
}

/// What the bench sends back.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Sequence number.
    pub seq: u32,
    /// The bench's clock, µs.
    pub time_us: u64,
    /// Flags (none defined yet; sent as zero).
    pub flags: u16,
    /// The sequence number of the last command the bench applied (0: none yet).
    pub command_seq: u32,
    /// Shaft speed, rad/s.
    pub speed_rad_s: f64,
    /// Shaft torque from the torque sensor, N m.
    pub torque_nm: f64,
    /// Battery current, A (positive discharging; NaN: not measured).
    pub current_a: f64,
    /// Battery voltage, V (NaN: not measured).
    pub voltage_v: f64,
    /// State of charge, 0 to 1 (NaN: not measured).
    pub soc: f64,
}

/// Why a datagram was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DecodeError {
    /// Not the size of the message its kind names.
    #[error("a datagram of {got} bytes; a {kind} is {expected} bytes")]
    Length {
        /// The message kind expected.
        kind: &'static str,
        /// Bytes received.
        got: usize,
        /// Bytes a valid one has.
        expected: usize,
    },
    /// The header's magic, version or kind is not this protocol's.
    #[error("not a tractive bench {kind}: {what}")]
    Header {
        /// The message kind expected.
        kind: &'static str,
        /// What was wrong.
        what: String,
    },
    /// A field out of its allowed range.
    #[error("{field} = {value} in a {kind}; {allowed}")]
    Field {
        /// The message kind.
        kind: &'static str,
        /// The field's name.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
}

fn header(buf: &mut [u8], kind: u8, flags: u16, seq: u32, time_us: u64) {
    buf[0..4].copy_from_slice(&MAGIC);
    buf[4] = VERSION;
    buf[5] = kind;
    buf[6..8].copy_from_slice(&flags.to_le_bytes());
    buf[8..12].copy_from_slice(&seq.to_le_bytes());
    buf[12..20].copy_from_slice(&time_us.to_le_bytes());
}

/// The header's flags, sequence number and time stamp, once its length,
/// magic, version and kind are checked.
fn read_header(
    buf: &[u8],
    kind: u8,
    name: &'static str,
    len: usize,
) -> Result<(u16, u32, u64), DecodeError> {
    if buf.len() != len {
        return Err(DecodeError::Length {
            kind: name,
            got: buf.len(),
            expected: len,
        });
    }
    let bad = |what: String| DecodeError::Header { kind: name, what };
    if buf[0..4] != MAGIC {
        return Err(bad(format!("magic {:02x?}, expected \"TRBN\"", &buf[0..4])));
    }
    if buf[4] != VERSION {
        return Err(bad(format!(
            "protocol version {}, this build speaks {VERSION}",
            buf[4]
        )));
    }
    if buf[5] != kind {
        return Err(bad(format!("message kind {}, expected {kind}", buf[5])));
    }
    let seq = u32::from_le_bytes(buf[8..12].try_into().expect("4 bytes"));
    if seq == 0 {
        return Err(bad("sequence number 0; a session's first is 1".into()));
    }
    Ok((
        u16::from_le_bytes([buf[6], buf[7]]),
        seq,
        u64::from_le_bytes(buf[12..20].try_into().expect("8 bytes")),
    ))
}

fn f64_at(buf: &[u8], at: usize) -> f64 {
    f64::from_le_bytes(buf[at..at + 8].try_into().expect("8 bytes"))
}

/// `value` when finite (or NaN where `nan_ok`), else the field's error.
fn finite(
    kind: &'static str,
    field: &'static str,
    value: f64,
    nan_ok: bool,
) -> Result<f64, DecodeError> {
    if value.is_finite() || (nan_ok && value.is_nan()) {
        Ok(value)
    } else {
        Err(DecodeError::Field {
            kind,
            field,
            value,
            allowed: if nan_ok {
                "a finite number, or NaN for not measured"
            } else {
                "a finite number"
            },
        })
    }
}

impl Command {
    /// The datagram.
    pub fn encode(&self) -> [u8; COMMAND_LEN] {
        let mut b = [0u8; COMMAND_LEN];
        header(&mut b, KIND_COMMAND, self.flags, self.seq, self.time_us);
        b[20..28].copy_from_slice(&self.speed_reference_rad_s.to_le_bytes());
        b[28..36].copy_from_slice(&self.load_torque_nm.to_le_bytes());
        b
    }

    /// A command from a datagram, every field checked.
    pub fn decode(buf: &[u8]) -> Result<Command, DecodeError> {
        const K: &str = "command";
        let (flags, seq, time_us) = read_header(buf, KIND_COMMAND, K, COMMAND_LEN)?;
        Ok(Command {
            seq,
            time_us,
            flags,
            speed_reference_rad_s: finite(K, "speed_reference_rad_s", f64_at(buf, 20), false)?,
            load_torque_nm: finite(K, "load_torque_nm", f64_at(buf, 28), false)?,
        })
    }
}

impl Measurement {
    /// The datagram.
    pub fn encode(&self) -> [u8; MEASUREMENT_LEN] {
        let mut b = [0u8; MEASUREMENT_LEN];
        header(&mut b, KIND_MEASUREMENT, self.flags, self.seq, self.time_us);
        b[20..24].copy_from_slice(&self.command_seq.to_le_bytes());
        for (k, v) in [
            self.speed_rad_s,
            self.torque_nm,
            self.current_a,
            self.voltage_v,
            self.soc,
        ]
        .into_iter()
        .enumerate()
        {
            b[28 + 8 * k..36 + 8 * k].copy_from_slice(&v.to_le_bytes());
        }
        b
    }

    /// A measurement from a datagram, every field checked.
    pub fn decode(buf: &[u8]) -> Result<Measurement, DecodeError> {
        const K: &str = "measurement";
        let (flags, seq, time_us) = read_header(buf, KIND_MEASUREMENT, K, MEASUREMENT_LEN)?;
        let soc = finite(K, "soc", f64_at(buf, 60), true)?;
        if !(soc.is_nan() || (0.0..=1.0).contains(&soc)) {
            return Err(DecodeError::Field {
                kind: K,
                field: "soc",
                value: soc,
                allowed: "0 to 1, or NaN for not measured",
            });
        }
        Ok(Measurement {
            seq,
            time_us,
            flags,
            command_seq: u32::from_le_bytes(buf[20..24].try_into().expect("4 bytes")),
            speed_rad_s: finite(K, "speed_rad_s", f64_at(buf, 28), false)?,
            torque_nm: finite(K, "torque_nm", f64_at(buf, 36), false)?,
            current_a: finite(K, "current_a", f64_at(buf, 44), true)?,
            voltage_v: finite(K, "voltage_v", f64_at(buf, 52), true)?,
            soc,
        })
    }
}

/// The last sequence number and time stamp a receiver accepted: a datagram
/// that does not move both forward is a replay (or came out of order) and
/// is refused.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Sequence {
    last: Option<(u32, u64)>,
}

/// A datagram whose sequence number or time stamp did not move forward.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("sequence number {seq} (time stamp {time_us} µs) after {last_seq} ({last_time_us} µs): a replayed or reordered datagram")]
pub struct Replayed {
    /// The refused datagram's sequence number.
    pub seq: u32,
    /// Its time stamp, µs.
    pub time_us: u64,
    /// The last accepted sequence number.
    pub last_seq: u32,
    /// Its time stamp, µs.
    pub last_time_us: u64,
}

impl Sequence {
    /// Accept `seq` at `time_us` if both move forward (the time stamp may
    /// repeat: two datagrams within one microsecond).
    pub fn accept(&mut self, seq: u32, time_us: u64) -> Result<(), Replayed> {
        if let Some((last_seq, last_time_us)) = self.last {
            if seq <= last_seq || time_us < last_time_us {
                return Err(Replayed {
                    seq,
                    time_us,
                    last_seq,
                    last_time_us,
                });
            }
        }
        self.last = Some((seq, time_us));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn measurement() -> Measurement {
        Measurement {
            seq: 7,
            time_us: 123_456,
            flags: 0,
            command_seq: 6,
            speed_rad_s: 12.5,
            torque_nm: -3.25,
            current_a: f64::NAN,
            voltage_v: 72.5,
            soc: 0.85,
        }
    }

    #[test]
    fn datagrams_round_trip() {
        let c = Command {
            seq: 1,
            time_us: 5_000,
            flags: FLAG_REGEN,
            speed_reference_rad_s: 40.0,
            load_torque_nm: 7.5,
        };
        assert_eq!(Command::decode(&c.encode()).unwrap(), c);
        let m = measurement();
        let back = Measurement::decode(&m.encode()).unwrap();
        assert!(back.current_a.is_nan());
        assert_eq!(
            Measurement {
                current_a: 0.0,
                ..back
            },
            Measurement {
                current_a: 0.0,
                ..m
            }
        );
    }

    #[test]
    fn malformed_datagrams_are_refused_with_what_is_wrong() {
        let good = measurement().encode();
        let short = Measurement::decode(&good[..60]).unwrap_err();
        assert!(short.to_string().contains("60 bytes"), "{short}");
        let mut magic = good;
        magic[0] = b'X';
        assert!(Measurement::decode(&magic)
            .unwrap_err()
            .to_string()
            .contains("magic"));
        let mut version = good;
        version[4] = 9;
        assert!(Measurement::decode(&version)
            .unwrap_err()
            .to_string()
            .contains("version 9"));
        // A command where a measurement belongs.
        let command = Command {
            seq: 1,
            time_us: 0,
            flags: 0,
            speed_reference_rad_s: 0.0,
            load_torque_nm: 0.0,
        };
        assert!(matches!(
            Measurement::decode(&command.encode()),
            Err(DecodeError::Length { .. })
        ));
        let mut kind = good;
        kind[5] = 1;
        assert!(Measurement::decode(&kind)
            .unwrap_err()
            .to_string()
            .contains("kind 1"));
        let mut nan_speed = good;
        nan_speed[28..36].copy_from_slice(&f64::NAN.to_le_bytes());
        let e = Measurement::decode(&nan_speed).unwrap_err().to_string();
        assert!(e.contains("speed_rad_s") && e.contains("finite"), "{e}");
        let mut soc = good;
        soc[60..68].copy_from_slice(&1.5f64.to_le_bytes());
        let e = Measurement::decode(&soc).unwrap_err().to_string();
        assert!(e.contains("soc = 1.5"), "{e}");
        let mut zero = good;
        zero[8..12].copy_from_slice(&0u32.to_le_bytes());
        assert!(Measurement::decode(&zero).is_err());
    }

    #[test]
    fn a_sequence_only_moves_forward() {
        let mut s = Sequence::default();
        s.accept(1, 10).unwrap();
        s.accept(2, 10).unwrap();
        let e = s.accept(2, 20).unwrap_err();
        assert!(e.to_string().contains("replayed"), "{e}");
        assert!(s.accept(3, 5).is_err(), "a time stamp going back");
        s.accept(5, 30).unwrap();
    }
}
