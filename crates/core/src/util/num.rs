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

/// One classical fourth-order Runge-Kutta step of y' = f(y) over `h`, the
/// inputs held: the machines' and the dynamic engine's integrator.
#[inline]
pub fn rk4<const N: usize>(f: impl Fn([f64; N]) -> [f64; N], y: [f64; N], h: f64) -> [f64; N] {
    let add =
        |a: [f64; N], k: [f64; N], s: f64| -> [f64; N] { std::array::from_fn(|i| a[i] + s * k[i]) };
    let k1 = f(y);
    let k2 = f(add(y, k1, 0.5 * h));
    let k3 = f(add(y, k2, 0.5 * h));
    let k4 = f(add(y, k3, h));
    std::array::from_fn(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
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

/// The value at quantile `q` (0 to 1) of `sorted` (ascending), by the
/// nearest rank; 0 for no values. Not for the per-step loop.
pub fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    match sorted.len() {
        0 => 0.0,
        n => sorted[((q * (n - 1) as f64).round() as usize).min(n - 1)],
    }
}
