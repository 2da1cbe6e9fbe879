//! # tractive-io
//!
//! Everything between files and the engine: bundled drive cycles and vehicle
//! presets, custom cycle CSVs, scenario files with located errors, and the
//! result writers.

pub mod battery_profile;
pub mod cases;
pub mod coastdown;
pub mod compare;
pub mod cycles;
pub mod dc_fit;
pub mod dyno;
pub mod fastsim;
pub mod files;
pub mod gps;
pub mod locate;
pub mod lsq;
pub mod machine;
pub mod motor_fit;
pub mod output;
pub mod pedals;
pub mod presets;
pub mod progress;
pub mod scenario;
pub mod suggest;
pub mod sweep;
pub mod table;
pub mod tune;
pub mod uncertainty;
pub mod validate;

pub use scenario::{load_default, load_file, load_str, preset, Overrides, Scenario, ScenarioError};
