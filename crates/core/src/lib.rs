#![warn(missing_docs)]
//! # tractive-core
//!
//! Electric-vehicle powertrain models and the simulation engine. No file or
//! network I/O and no threads: the I/O crate reads scenarios and writes results,
//! the CLI, Python and web front ends call both.
//!
//! Every component has the same shape: a `...Params` struct (serde, validated
//! once, immutable during a run, SI inside with units in non-SI config keys),
//! a small `Copy` state where it has one, and steady-state functions used by the
//! quasi-static engine. Alternatives are serde-tagged enums dispatched by `match`.

pub mod components;
pub mod cycle;
pub mod engine;
pub mod limit;
pub mod procedures;
pub mod reference;
pub mod util;

pub use components::environment::Environment;
pub use components::vehicle::VehicleParams;
pub use cycle::{Cycle, CycleStats, GradeProfile};
pub use engine::results::{SimResult, Summary, TimeSeries};
pub use engine::{simulate, simulate_watched, SimError, SimOptions, Watch};
