//! Lookup tables: piecewise-linear in one variable, bilinear in two.
//!
//! Outside the breakpoints both hold the edge value (no extrapolation): a map
//! measured up to 300 Nm says nothing reliable about 350 Nm, and holding the
//! edge keeps losses bounded and monotone where a linear extension could turn
//! negative.

/// Index `i` with `xs[i] <= x < xs[i+1]`, clamped to `0..=len-2`. `xs` must be
/// strictly increasing with at least two points (checked when params are validated).
#[inline]
fn segment(xs: &[f64], x: f64) -> usize {
    let n = xs.len();
    if x <= xs[0] {
        return 0;
    }
    if x >= xs[n - 1] {
        return n - 2;
    }
    // partition_point: first index whose breakpoint is > x.
    xs.partition_point(|&b| b <= x).saturating_sub(1).min(n - 2)
}

/// Weight of the upper breakpoint, clamped to [0, 1].
#[inline]
fn weight(x0: f64, x1: f64, x: f64) -> f64 {
    ((x - x0) / (x1 - x0)).clamp(0.0, 1.0)
}

/// y(x) by linear interpolation, edge values held outside the range.
#[inline]
pub fn lerp_table(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    if xs.len() == 1 {
        return ys[0];
    }
    let i = segment(xs, x);
    let w = weight(xs[i], xs[i + 1], x);
    ys[i] + w * (ys[i + 1] - ys[i])
}

/// A piecewise-linear table prepared for repeated lookups of a slowly moving
/// argument (SOC, distance): slopes computed once, and a segment index kept by
/// the caller, so a lookup costs a comparison or two and a multiply instead of
/// a binary search and a division. Edge values are held outside the range.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    xs: Vec<f64>,
    ys: Vec<f64>,
    slopes: Vec<f64>,
    /// y = intercept + slope x on each segment: one multiply and one add per lookup.
    intercepts: Vec<f64>,
}

impl Table {
    /// `xs` strictly increasing (checked when params are validated), `ys` as long, `scale` applied to `ys`.
    pub fn new(xs: &[f64], ys: &[f64], scale: f64) -> Self {
        let ys: Vec<f64> = ys.iter().map(|y| y * scale).collect();
        let slopes: Vec<f64> = xs
            .windows(2)
            .zip(ys.windows(2))
            .map(|(x, y)| (y[1] - y[0]) / (x[1] - x[0]))
            .collect();
        let intercepts = slopes
            .iter()
            .enumerate()
            .map(|(i, s)| ys[i] - s * xs[i])
            .collect();
        Table {
            xs: xs.to_vec(),
            ys,
            slopes,
            intercepts,
        }
    }

    #[inline]
    pub fn at(&self, x: f64, cursor: &mut usize) -> f64 {
        let n = self.xs.len();
        if n == 1 || x <= self.xs[0] {
            return self.ys[0];
        }
        if x >= self.xs[n - 1] {
            return self.ys[n - 1];
        }
        let mut i = (*cursor).min(n - 2);
        while x >= self.xs[i + 1] {
            i += 1;
        }
        while x < self.xs[i] {
            i -= 1;
        }
        *cursor = i;
        self.intercepts[i] + x * self.slopes[i]
    }
}

/// z(x, y) by bilinear interpolation on a grid stored as rows, `rows[iy][ix]`
/// (one row per `ys` value): linear along the two bracketing rows, then between
/// them; edge values held outside the grid.
#[inline]
pub fn bilinear(xs: &[f64], ys: &[f64], rows: &[Vec<f64>], x: f64, y: f64) -> f64 {
    let iy = segment(ys, y);
    let wy = weight(ys[iy], ys[iy + 1], y);
    let lo = lerp_table(xs, &rows[iy], x);
    let hi = lerp_table(xs, &rows[iy + 1], x);
    lo + wy * (hi - lo)
}

/// True when `xs` has at least `min_len` finite, strictly increasing values.
pub fn strictly_increasing(xs: &[f64], min_len: usize) -> bool {
    xs.len() >= min_len && xs.iter().all(|x| x.is_finite()) && xs.windows(2).all(|w| w[1] > w[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_inside_and_held_outside() {
        let xs = [0.0, 1.0, 3.0];
        let ys = [10.0, 20.0, 0.0];
        assert_eq!(lerp_table(&xs, &ys, 0.5), 15.0);
        assert_eq!(lerp_table(&xs, &ys, 2.0), 10.0);
        assert_eq!(lerp_table(&xs, &ys, -5.0), 10.0);
        assert_eq!(lerp_table(&xs, &ys, 9.0), 0.0);
        assert_eq!(lerp_table(&xs, &ys, 1.0), 20.0);
        assert_eq!(lerp_table(&xs, &ys, 3.0), 0.0);
    }

    #[test]
    fn prepared_table_equals_plain_lookup() {
        let xs = [0.0, 0.1, 0.5, 0.9, 1.0];
        let ys = [3.0, 3.4, 3.7, 4.0, 4.2];
        let t = Table::new(&xs, &ys, 2.0);
        let mut cursor = 0;
        for x in [
            -1.0, 0.0, 0.05, 0.95, 0.3, 0.1, 1.0, 2.0, 0.5, 0.49, 0.0, 0.9,
        ] {
            let plain = 2.0 * lerp_table(&xs, &ys, x);
            assert!((t.at(x, &mut cursor) - plain).abs() < 1e-12, "{x}");
        }
    }

    #[test]
    fn bilinear_reproduces_a_plane_and_holds_edges() {
        let xs = [0.0, 2.0, 4.0];
        let ys = [0.0, 1.0];
        // z = x + 10 y
        let z = vec![vec![0.0, 2.0, 4.0], vec![10.0, 12.0, 14.0]];
        assert!((bilinear(&xs, &ys, &z, 1.0, 0.5) - 6.0).abs() < 1e-12);
        assert!((bilinear(&xs, &ys, &z, 3.0, 0.25) - 5.5).abs() < 1e-12);
        assert_eq!(bilinear(&xs, &ys, &z, 10.0, 10.0), 14.0);
        assert_eq!(bilinear(&xs, &ys, &z, -1.0, -1.0), 0.0);
    }
}
