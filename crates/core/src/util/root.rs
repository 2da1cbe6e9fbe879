//! The boundary between what a component can and cannot do, found by a
//! bracketing root finder.

/// Along a segment from `x_ok` (where `g <= 0`: feasible) to `x_bad` (where
/// `g > 0`), find where `g` crosses zero; `g` must be monotone along the segment
/// (it may have jumps). Returns the bracket `(x_ok, x_bad)` it ends with: the
/// first is always feasible, the second never.
///
/// Illinois regula falsi: superlinear where `g` is smooth (typically under ten
/// evaluations), with bisection after 20 steps so that a jump in `g` (a motor
/// reaching its maximum speed) still converges. It stops when the bracket is
/// narrower than `x_tol` or `g(x_ok)` is within `g_tol` of zero.
pub fn boundary(
    (mut x_ok, mut g_ok): (f64, f64),
    (mut x_bad, mut g_bad): (f64, f64),
    x_tol: f64,
    g_tol: f64,
    g: impl Fn(f64) -> f64,
) -> (f64, f64) {
    // Which end the last step replaced: -1 the feasible one, 1 the other.
    let mut last = 0;
    for iteration in 0..200 {
        if (x_bad - x_ok).abs() <= x_tol || -g_ok <= g_tol {
            break;
        }
        let secant = x_ok - g_ok * (x_bad - x_ok) / (g_bad - g_ok);
        let inside = (secant - x_ok) * (x_bad - secant) > 0.0;
        let x = if iteration < 20 && inside && secant.is_finite() {
            secant
        } else {
            0.5 * (x_ok + x_bad)
        };
        let gx = g(x);
        if gx <= 0.0 {
            x_ok = x;
            g_ok = gx;
            if last == -1 {
                g_bad *= 0.5;
            }
            last = -1;
        } else {
            x_bad = x;
            g_bad = gx;
            if last == 1 {
                g_ok *= 0.5;
            }
            last = 1;
        }
    }
    (x_ok, x_bad)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::Cell;

    #[test]
    fn smooth_root_in_few_evaluations() {
        let calls = Cell::new(0);
        let g = |x: f64| {
            calls.set(calls.get() + 1);
            x * x * x + x - 3.0
        };
        let (ok, bad) = boundary((0.0, g(0.0)), (2.0, g(2.0)), 1e-13, 1e-14, g);
        assert!(g(ok) <= 0.0 && g(bad) > 0.0);
        assert!((ok - 1.213_411_662_762_23).abs() < 1e-12, "{ok}");
        assert!(calls.get() < 15, "{} evaluations", calls.get());
    }

    #[test]
    fn converges_to_a_jump_and_works_in_either_direction() {
        // Feasible for x >= -0.3 (decreasing direction), jump at -0.3.
        let g = |x: f64| if x < -0.3 { 1.0 } else { -1.0 - x };
        let (ok, bad) = boundary((0.0, g(0.0)), (-1.0, g(-1.0)), 1e-12, 0.0, g);
        assert!(
            ok >= -0.3 && bad < -0.3 && (ok - bad).abs() <= 1e-12,
            "{ok} {bad}"
        );
    }
}
