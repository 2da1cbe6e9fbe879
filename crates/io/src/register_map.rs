//! A bench's Modbus register map (`tractive bench run --protocol modbus
//! --registers FILE`): where the controller writes its command (holding
//! registers, one write per period) and reads the bench's measurement
//! (input registers, one read per period), each value's type and scale.
//! Every PLC's map differs; docs/bench.md and
//! `data/bench/registers_seed004.toml` show one.
//!
//! Keys carry their unit: `speed_reference_rpm`, `load_torque_nm`,
//! `speed_rpm`, `torque_nm`, `current_a`, `voltage_v`, `soc_pct`. A field's
//! `scale` is what one count of its register is in that unit (0.01: the
//! register holds hundredths).

use serde::Deserialize;
use tractive_core::util::units::RPM_PER_RAD_S;

use crate::locate::{parse_path, LocatedError};

/// The most registers one Modbus request may write (function 16).
pub const MAX_WRITE_REGISTERS: u16 = 123;
/// The most registers one Modbus request may read (function 4).
pub const MAX_READ_REGISTERS: u16 = 125;

/// How a value sits in its registers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RegisterType {
    /// One register, unsigned.
    U16,
    /// One register, two's complement.
    I16,
    /// Two registers, unsigned.
    U32,
    /// Two registers, two's complement.
    I32,
    /// Two registers, IEEE 754 single precision.
    F32,
}

impl RegisterType {
    /// Registers it takes.
    pub fn words(self) -> u16 {
        match self {
            RegisterType::U16 | RegisterType::I16 => 1,
            RegisterType::U32 | RegisterType::I32 | RegisterType::F32 => 2,
        }
    }

    /// The counts it holds, as a range of f64 (F32: its finite range).
    fn range(self) -> (f64, f64) {
        match self {
            RegisterType::U16 => (0.0, u16::MAX as f64),
            RegisterType::I16 => (i16::MIN as f64, i16::MAX as f64),
            RegisterType::U32 => (0.0, u32::MAX as f64),
            RegisterType::I32 => (i32::MIN as f64, i32::MAX as f64),
            RegisterType::F32 => (f32::MIN as f64, f32::MAX as f64),
        }
    }
}

/// Which register of a 32-bit value comes first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WordOrder {
    /// The high word first (Modbus's usual order).
    #[default]
    Big,
    /// The low word first (many PLCs, Delta's among them).
    Little,
}

/// One value's place in its block.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Field {
    /// Registers from the block's start.
    pub offset: u16,
    /// How it is stored.
    #[serde(rename = "type")]
    pub kind: RegisterType,
    /// What one count is, in the key's unit (default 1).
    #[serde(default = "one")]
    pub scale: f64,
}

fn one() -> f64 {
    1.0
}

/// The command's holding registers.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommandBlock {
    /// The first register's address.
    pub start: u16,
    /// The drive's speed reference.
    pub speed_reference_rpm: Field,
    /// The dynamometer's load torque.
    pub load_torque_nm: Field,
    /// The command's flags (bit 0 stop, bit 1 regeneration allowed), if the PLC reads them.
    #[serde(default)]
    pub flags: Option<Field>,
    /// The command's sequence number (its low bits), if the PLC reads it.
    #[serde(default)]
    pub sequence: Option<Field>,
}

/// The measurement's input registers.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasurementBlock {
    /// The first register's address.
    pub start: u16,
    /// A counter the bench advances with every new sample: a counter that
    /// stands still is no new sample, one that goes back is a replay.
    pub counter: Field,
    /// Shaft speed.
    pub speed_rpm: Field,
    /// Shaft torque.
    pub torque_nm: Field,
    /// Battery current, positive discharging (absent: not measured).
    #[serde(default)]
    pub current_a: Option<Field>,
    /// Battery voltage (absent: not measured).
    #[serde(default)]
    pub voltage_v: Option<Field>,
    /// State of charge (absent: not measured).
    #[serde(default)]
    pub soc_pct: Option<Field>,
}

/// A bench's register map.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegisterMap {
    /// The Modbus unit (slave) id, default 1.
    #[serde(default = "unit_one")]
    pub unit_id: u8,
    /// The word order of 32-bit values.
    #[serde(default)]
    pub word_order: WordOrder,
    /// What the controller writes.
    pub command: CommandBlock,
    /// What it reads.
    pub measurement: MeasurementBlock,
}

fn unit_one() -> u8 {
    1
}

/// One measurement as the registers gave it, in SI (NaN: not measured).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    /// The bench's sample counter.
    pub counter: u32,
    /// Shaft speed, rad/s.
    pub speed_rad_s: f64,
    /// Shaft torque, N m.
    pub torque_nm: f64,
    /// Battery current, A.
    pub current_a: f64,
    /// Battery voltage, V.
    pub voltage_v: f64,
    /// SOC, 0 to 1.
    pub soc: f64,
}

/// One command as the registers hold it, in SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandValues {
    /// Sequence number (as many low bits as its register holds; 0 without one).
    pub sequence: u32,
    /// Flags (0 without a register).
    pub flags: u16,
    /// Speed reference, rad/s.
    pub speed_reference_rad_s: f64,
    /// Load torque, N m.
    pub load_torque_nm: f64,
}

/// The bundled example: seed 004's bench behind a Delta PLC, as docs/bench.md describes it.
pub const SEED004_EXAMPLE: &str = include_str!("../../../data/bench/registers_seed004.toml");

impl RegisterMap {
    /// A map from its TOML; errors name the file, line, column and key.
    pub fn read(file: &str, text: &str) -> Result<RegisterMap, LocatedError> {
        let table: toml::Table =
            toml::from_str(text).map_err(|e| LocatedError::of_toml(file, text, &e))?;
        let map: RegisterMap = serde_path_to_error::deserialize(toml::Value::Table(table))
            .map_err(|e| {
                let path = e.path().to_string();
                let message = crate::scenario::serde_message(&e.inner().to_string());
                LocatedError {
                    field: Some(path.clone()),
                    ..LocatedError::at_path(file, text, &parse_path(&path), message)
                }
            })?;
        map.validate().map_err(|(path, message)| LocatedError {
            field: Some(path.clone()),
            ..LocatedError::at_path(file, text, &parse_path(&path), message)
        })?;
        Ok(map)
    }

    fn command_fields(&self) -> Vec<(&'static str, Field)> {
        let c = &self.command;
        let mut v = vec![
            ("speed_reference_rpm", c.speed_reference_rpm),
            ("load_torque_nm", c.load_torque_nm),
        ];
        v.extend(c.flags.map(|f| ("flags", f)));
        v.extend(c.sequence.map(|f| ("sequence", f)));
        v
    }

    fn measurement_fields(&self) -> Vec<(&'static str, Field)> {
        let m = &self.measurement;
        let mut v = vec![
            ("counter", m.counter),
            ("speed_rpm", m.speed_rpm),
            ("torque_nm", m.torque_nm),
        ];
        v.extend(m.current_a.map(|f| ("current_a", f)));
        v.extend(m.voltage_v.map(|f| ("voltage_v", f)));
        v.extend(m.soc_pct.map(|f| ("soc_pct", f)));
        v
    }

    /// Every block within what one request moves, inside the register
    /// space, its fields apart and their scales usable; the error's key
    /// path and message.
    fn validate(&self) -> Result<(), (String, String)> {
        // The counter wraps at its register's size: unsigned, one count a step.
        let c = &self.measurement.counter;
        if !matches!(c.kind, RegisterType::U16 | RegisterType::U32) {
            return Err((
                "measurement.counter.type".into(),
                format!(
                    "{:?} is not allowed; a sample counter is u16 or u32",
                    c.kind
                ),
            ));
        }
        if c.scale != 1.0 {
            return Err((
                "measurement.counter.scale".into(),
                format!(
                    "{} is not allowed; a sample counter counts samples, scale 1",
                    c.scale
                ),
            ));
        }
        for (block, start, fields, most) in [
            (
                "command",
                self.command.start,
                self.command_fields(),
                MAX_WRITE_REGISTERS,
            ),
            (
                "measurement",
                self.measurement.start,
                self.measurement_fields(),
                MAX_READ_REGISTERS,
            ),
        ] {
            let mut taken: Vec<(u16, u16, &str)> = Vec::new();
            for (name, f) in &fields {
                let key = format!("{block}.{name}");
                if !(f.scale.is_finite() && f.scale != 0.0 && f.scale.abs() <= 1e6) {
                    return Err((
                        format!("{key}.scale"),
                        format!(
                            "{} is not allowed; a non-zero number of at most 1e6 in size",
                            f.scale
                        ),
                    ));
                }
                let end = f.offset as u32 + f.kind.words() as u32;
                if end > most as u32 {
                    return Err((
                        format!("{key}.offset"),
                        format!(
                            "{} puts the field past the {most} registers one request moves",
                            f.offset
                        ),
                    ));
                }
                if let Some((_, _, other)) = taken
                    .iter()
                    .find(|(o, w, _)| f.offset < o + w && *o < f.offset + f.kind.words())
                {
                    return Err((
                        format!("{key}.offset"),
                        format!("{} overlaps {block}.{other}", f.offset),
                    ));
                }
                taken.push((f.offset, f.kind.words(), name));
            }
            let len = taken.iter().map(|(o, w, _)| o + w).max().unwrap_or(0);
            if start as u32 + len as u32 > 65_536 {
                return Err((
                    format!("{block}.start"),
                    format!("{start} puts the block past register 65535"),
                ));
            }
        }
        Ok(())
    }

    /// Registers the command block spans.
    pub fn command_len(&self) -> u16 {
        self.command_fields()
            .iter()
            .map(|(_, f)| f.offset + f.kind.words())
            .max()
            .unwrap_or(0)
    }

    /// Registers the measurement block spans.
    pub fn measurement_len(&self) -> u16 {
        self.measurement_fields()
            .iter()
            .map(|(_, f)| f.offset + f.kind.words())
            .max()
            .unwrap_or(0)
    }

    fn put(&self, words: &mut [u16], name: &str, f: &Field, value: f64) -> Result<(), String> {
        let counts = value / f.scale;
        let (lo, hi) = f.kind.range();
        let counts = if f.kind == RegisterType::F32 {
            counts
        } else {
            counts.round()
        };
        if !(lo..=hi).contains(&counts) {
            return Err(format!(
                "{name} = {value} is {counts} counts at scale {}; a {:?} register holds {lo} to {hi}",
                f.scale, f.kind
            ));
        }
        let at = f.offset as usize;
        let pair = |w: u32, words: &mut [u16]| {
            let (hi, lo) = ((w >> 16) as u16, w as u16);
            let (a, b) = match self.word_order {
                WordOrder::Big => (hi, lo),
                WordOrder::Little => (lo, hi),
            };
            words[at] = a;
            words[at + 1] = b;
        };
        match f.kind {
            RegisterType::U16 => words[at] = counts as u16,
            RegisterType::I16 => words[at] = counts as i16 as u16,
            RegisterType::U32 => pair(counts as u32, words),
            RegisterType::I32 => pair(counts as i32 as u32, words),
            RegisterType::F32 => pair((counts as f32).to_bits(), words),
        }
        Ok(())
    }

    fn get(&self, words: &[u16], f: &Field) -> f64 {
        let at = f.offset as usize;
        let pair = || {
            let (a, b) = (words[at] as u32, words[at + 1] as u32);
            match self.word_order {
                WordOrder::Big => (a << 16) | b,
                WordOrder::Little => (b << 16) | a,
            }
        };
        let counts = match f.kind {
            RegisterType::U16 => words[at] as f64,
            RegisterType::I16 => words[at] as i16 as f64,
            RegisterType::U32 => pair() as f64,
            RegisterType::I32 => pair() as i32 as f64,
            RegisterType::F32 => f32::from_bits(pair()) as f64,
        };
        counts * f.scale
    }

    /// The command block's registers for a command, or why a value does
    /// not fit its register.
    pub fn command_words(&self, c: &CommandValues) -> Result<Vec<u16>, String> {
        let mut words = vec![0u16; self.command_len() as usize];
        let b = &self.command;
        self.put(
            &mut words,
            "speed_reference_rpm",
            &b.speed_reference_rpm,
            c.speed_reference_rad_s * RPM_PER_RAD_S,
        )?;
        self.put(
            &mut words,
            "load_torque_nm",
            &b.load_torque_nm,
            c.load_torque_nm,
        )?;
        if let Some(f) = &b.flags {
            self.put(&mut words, "flags", f, c.flags as f64 * f.scale)?;
        }
        if let Some(f) = &b.sequence {
            // As many low bits as the register holds.
            let bits = if f.kind.words() == 1 {
                c.sequence & 0xffff
            } else {
                c.sequence
            };
            self.put(&mut words, "sequence", f, bits as f64 * f.scale)?;
        }
        Ok(words)
    }

    /// The command the block's registers hold (`words`: the whole block).
    pub fn command_values(&self, words: &[u16]) -> CommandValues {
        let b = &self.command;
        CommandValues {
            sequence: b
                .sequence
                .map_or(0, |f| (self.get(words, &f) / f.scale).round() as u32),
            flags: b
                .flags
                .map_or(0, |f| (self.get(words, &f) / f.scale).round() as u16),
            speed_reference_rad_s: self.get(words, &b.speed_reference_rpm) / RPM_PER_RAD_S,
            load_torque_nm: self.get(words, &b.load_torque_nm),
        }
    }

    /// The measurement the block's registers hold (`words`: the whole block).
    pub fn reading(&self, words: &[u16]) -> Reading {
        let m = &self.measurement;
        let opt = |f: &Option<Field>| f.as_ref().map_or(f64::NAN, |f| self.get(words, f));
        Reading {
            counter: self.get(words, &m.counter) as u32,
            speed_rad_s: self.get(words, &m.speed_rpm) / RPM_PER_RAD_S,
            torque_nm: self.get(words, &m.torque_nm),
            current_a: opt(&m.current_a),
            voltage_v: opt(&m.voltage_v),
            soc: opt(&m.soc_pct) / 100.0,
        }
    }

    /// The measurement block's registers for a reading (a value that does
    /// not fit its register is an error).
    pub fn reading_words(&self, r: &Reading) -> Result<Vec<u16>, String> {
        let mut words = vec![0u16; self.measurement_len() as usize];
        let m = &self.measurement;
        let counter_range = m.counter.kind.range().1 as u64 + 1;
        self.put(
            &mut words,
            "counter",
            &m.counter,
            (r.counter as u64 % counter_range) as f64,
        )?;
        self.put(
            &mut words,
            "speed_rpm",
            &m.speed_rpm,
            r.speed_rad_s * RPM_PER_RAD_S,
        )?;
        self.put(&mut words, "torque_nm", &m.torque_nm, r.torque_nm)?;
        for (name, f, v) in [
            ("current_a", &m.current_a, r.current_a),
            ("voltage_v", &m.voltage_v, r.voltage_v),
            ("soc_pct", &m.soc_pct, 100.0 * r.soc),
        ] {
            if let Some(f) = f {
                self.put(&mut words, name, f, v)?;
            }
        }
        Ok(words)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bundled_map_reads_and_round_trips() {
        let map = RegisterMap::read("registers_seed004.toml", SEED004_EXAMPLE).unwrap();
        let c = CommandValues {
            sequence: 70_001,
            flags: 3,
            speed_reference_rad_s: 41.25,
            load_torque_nm: -12.5,
        };
        let back = map.command_values(&map.command_words(&c).unwrap());
        assert_eq!(back.sequence, 70_001 & 0xffff);
        assert_eq!(back.flags, 3);
        assert!(
            (back.speed_reference_rad_s - c.speed_reference_rad_s).abs() < 0.01 / RPM_PER_RAD_S
        );
        assert!((back.load_torque_nm - c.load_torque_nm).abs() < 1e-9);
        let r = Reading {
            counter: 65_537,
            speed_rad_s: 40.0,
            torque_nm: 17.125,
            current_a: -12.5,
            voltage_v: 75.5,
            soc: 0.8512,
        };
        let back = map.reading(&map.reading_words(&r).unwrap());
        assert_eq!(back.counter, 1, "the counter wraps at its register's size");
        assert!((back.speed_rad_s - 40.0).abs() < 0.01 / RPM_PER_RAD_S);
        assert!((back.torque_nm - 17.125).abs() < 1e-9);
        assert!((back.current_a + 12.5).abs() < 1e-9 && (back.voltage_v - 75.5).abs() < 1e-9);
        assert!((back.soc - 0.8512).abs() < 1e-9);
    }

    #[test]
    fn both_word_orders_and_every_type_round_trip() {
        for order in ["big", "little"] {
            for kind in ["u16", "i16", "u32", "i32", "f32"] {
                let text = format!(
                    "word_order = \"{order}\"\n[command]\nstart = 0\nspeed_reference_rpm = {{ offset = 0, type = \"{kind}\" }}\n\
                     load_torque_nm = {{ offset = 2, type = \"{kind}\", scale = 0.5 }}\n\
                     [measurement]\nstart = 10\ncounter = {{ offset = 0, type = \"u16\" }}\n\
                     speed_rpm = {{ offset = 1, type = \"{kind}\" }}\ntorque_nm = {{ offset = 3, type = \"{kind}\" }}\n"
                );
                let map = RegisterMap::read("<map>", &text).unwrap();
                let c = CommandValues {
                    sequence: 0,
                    flags: 0,
                    speed_reference_rad_s: 300.0 / RPM_PER_RAD_S,
                    load_torque_nm: 21.5,
                };
                let back = map.command_values(&map.command_words(&c).unwrap());
                assert!((back.load_torque_nm - 21.5).abs() < 1e-9, "{order} {kind}");
                assert!(
                    (back.speed_reference_rad_s * RPM_PER_RAD_S - 300.0).abs() < 1e-9,
                    "{order} {kind}"
                );
            }
        }
    }

    #[test]
    fn bad_maps_and_values_that_do_not_fit_are_refused_by_key() {
        let bad = |text: &str, key: &str, says: &str| {
            let e = RegisterMap::read("map.toml", text).unwrap_err();
            assert_eq!(e.field.as_deref(), Some(key), "{e}");
            assert!(e.to_string().contains(says), "{e}");
            assert!(e.to_string().contains("map.toml"), "{e}");
        };
        let base = "[command]\nstart = 0\nspeed_reference_rpm = { offset = 0, type = \"i32\" }\n\
                    load_torque_nm = { offset = 2, type = \"i16\", scale = 0.01 }\n\
                    [measurement]\nstart = 0\ncounter = { offset = 0, type = \"u16\" }\n\
                    speed_rpm = { offset = 1, type = \"i32\" }\ntorque_nm = { offset = 3, type = \"i16\" }\n";
        assert!(RegisterMap::read("map.toml", base).is_ok());
        bad(
            &base.replace("offset = 2, type = \"i16\"", "offset = 1, type = \"i16\""),
            "command.load_torque_nm.offset",
            "overlaps command.speed_reference_rpm",
        );
        bad(
            &base.replace(
                "type = \"i16\", scale = 0.01",
                "type = \"i8\", scale = 0.01",
            ),
            "command.load_torque_nm.type",
            "i8",
        );
        bad(
            &base.replace("scale = 0.01", "scale = 0.0"),
            "command.load_torque_nm.scale",
            "non-zero",
        );
        bad(
            &base.replace("torque_nm = { offset = 3", "torque_nm = { offset = 125"),
            "measurement.torque_nm.offset",
            "125 registers",
        );
        bad(
            &base.replace(
                "counter = { offset = 0, type = \"u16\" }",
                "counter = { offset = 0, type = \"i16\" }",
            ),
            "measurement.counter.type",
            "u16 or u32",
        );
        bad(
            &base.replace(
                "counter = { offset = 0, type = \"u16\" }",
                "counter = { offset = 0, type = \"u16\", scale = 2.0 }",
            ),
            "measurement.counter.scale",
            "scale 1",
        );
        bad(
            &base.replace("start = 0\ncounter", "start = 65535\ncounter"),
            "measurement.start",
            "past register 65535",
        );
        bad(
            &base.replace("[measurement]", "colour = 1\n[measurement]"),
            "command.colour",
            "colour",
        );
        let map = RegisterMap::read("map.toml", base).unwrap();
        let too_big = CommandValues {
            sequence: 0,
            flags: 0,
            speed_reference_rad_s: 1.0,
            load_torque_nm: 400.0,
        };
        let e = map.command_words(&too_big).unwrap_err();
        assert!(
            e.contains("load_torque_nm = 400") && e.contains("-32768 to 32767"),
            "{e}"
        );
    }
}
