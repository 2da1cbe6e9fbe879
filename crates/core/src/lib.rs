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

mod accounting;
pub mod battery;
pub mod cabin;
pub mod check;
pub mod cycle;
pub mod dc_machine;
pub mod driveline;
pub mod dynamic;
pub mod environment;
pub mod interp;
pub mod motor;
pub mod num;
pub mod perf;
pub mod quasi_static;
pub mod range;
pub mod regen;
pub mod results;
pub mod road_load;
pub mod root;
pub mod thermal;
pub mod tyre;
pub mod units;
pub mod vehicle;

pub use cycle::{Cycle, CycleStats, GradeProfile};
pub use environment::Environment;
pub use quasi_static::{simulate, simulate_watched, SimError, SimOptions, Watch};
pub use results::{SimResult, Summary, TimeSeries};
pub use vehicle::VehicleParams;
