//! Seed 004's regenerative test bench, live: tractive as the bench's
//! controller. [`control::run`] is the real-time road-load loop,
//! [`protocol`] its datagrams, [`link`] how it reaches a bench (UDP, or a
//! virtual bench in process), [`modbus`] Modbus TCP through a register
//! map, [`virtual_bench`] the hardware emulated with tractive's own models,
//! [`compare`] a live run beside the offline one. docs/bench.md is the
//! user's guide.

pub mod cases;
pub mod compare;
pub mod control;
pub mod link;
pub mod modbus;
pub mod protocol;
pub mod road;
pub mod settings;
pub mod virtual_bench;

use thiserror::Error;

/// A bench setting out of range, or a vehicle the bench cannot emulate.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{key}: {message}")]
pub struct BenchError {
    /// The setting's name.
    pub key: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl BenchError {
    /// An error naming `key`.
    pub fn setting(key: impl Into<String>, message: impl Into<String>) -> Self {
        BenchError {
            key: key.into(),
            message: message.into(),
        }
    }

    /// `value` of setting `key` within `lo..=hi`, or the error that says so.
    pub fn in_range(key: &str, value: f64, lo: f64, hi: f64) -> Result<(), BenchError> {
        if (lo..=hi).contains(&value) {
            Ok(())
        } else {
            Err(BenchError::setting(
                key,
                format!("{value} is out of range; allowed {lo} to {hi}"),
            ))
        }
    }
}
