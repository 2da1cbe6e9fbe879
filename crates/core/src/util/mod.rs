//! Helpers without physics of their own: parameter checks, tables and
//! interpolation, fast numerics, root finding, units.

pub mod check;
pub mod interp;
pub mod num;
pub mod root;
pub mod units;
