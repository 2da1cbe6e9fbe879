#![warn(missing_docs)]
//! # tractive-io
//!
//! Everything between files and the engine: bundled drive cycles and vehicle
//! presets, custom cycle CSVs, scenario files with located errors, and the
//! result writers.

pub mod battery_profile;
pub mod cycles;
pub mod fastsim;
pub mod files;
pub mod gps;
pub mod locate;
pub mod machine;
pub mod output;
pub mod pedals;
pub mod presets;
pub mod register_map;
pub mod scenario;
pub mod suggest;
pub mod table;

pub use scenario::{load_default, load_file, load_str, preset, Overrides, Scenario, ScenarioError};
