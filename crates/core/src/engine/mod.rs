//! The simulation engines and what they report.

pub mod accounting;
pub mod dynamic;
pub mod quasi_static;
pub mod results;
