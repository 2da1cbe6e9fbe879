//! The vehicle's parts, one file (or folder) each: what it is (its
//! parameters, validated once), what changes during a run (a small state,
//! where it has one) and its steady-state behaviour.

pub mod battery;
pub mod cabin;
pub mod driveline;
pub mod environment;
pub mod machine;
pub mod motor;
pub mod regen;
pub mod road_load;
pub mod suspension;
pub mod thermal;
pub mod tyre;
pub mod vehicle;
