//! Small numeric helpers for the per-step loop.
//!
//! `f64::max`/`min` carry NaN handling that costs several instructions each; the
//! engine's inputs are validated finite, so a plain comparison (one `maxsd`) is
//! enough there. Outside the hot loop, use the standard methods.

/// The larger of two finite numbers; `a` on a tie (so a running maximum that
/// starts at 0.0 never turns into -0.0).
#[inline(always)]
pub fn fmax(a: f64, b: f64) -> f64 {
    if b > a {
        b
    } else {
        a
    }
}

/// The smaller of two finite numbers; `a` on a tie.
#[inline(always)]
pub fn fmin(a: f64, b: f64) -> f64 {
    if b < a {
        b
    } else {
        a
    }
}
