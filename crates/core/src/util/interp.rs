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

/// y(x) of a step function: each value holds from its breakpoint to the
/// next ("previous" interpolation), the first one below the range.
#[inline]
pub fn step_table(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    ys[xs.partition_point(|&b| b <= x).saturating_sub(1)]
}

/// A piecewise-linear table prepared for repeated lookups of a slowly moving
/// argument (SOC, distance): each segment stores its line y = intercept +
/// slope x, and the caller keeps the index of the segment last used, so a
/// lookup usually costs two comparisons, a multiply and an add instead of a
/// binary search and a division. Edge values are held outside the range.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    segments: Vec<Segment>,
    first: f64,
    last: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Segment {
    x_lo: f64,
    x_hi: f64,
    slope: f64,
    intercept: f64,
}

impl Table {
    /// `xs` strictly increasing with at least two points (checked when params
    /// are validated), `ys` as long; `scale` multiplies every `y`.
    pub fn new(xs: &[f64], ys: &[f64], scale: f64) -> Self {
        let segments = xs
            .windows(2)
            .zip(ys.windows(2))
            .map(|(x, y)| {
                let slope = scale * (y[1] - y[0]) / (x[1] - x[0]);
                Segment {
                    x_lo: x[0],
                    x_hi: x[1],
                    slope,
                    intercept: scale * y[0] - slope * x[0],
                }
            })
            .collect();
        Table {
            segments,
            first: scale * ys[0],
            last: scale * ys[ys.len() - 1],
        }
    }

    /// The value at `x`, searching from `cursor` (kept for the next, nearby call).
    #[inline]
    pub fn at(&self, x: f64, cursor: &mut usize) -> f64 {
        let segs = &self.segments;
        let n = segs.len();
        if x <= segs[0].x_lo {
            return self.first;
        }
        if x >= segs[n - 1].x_hi {
            return self.last;
        }
        let mut i = (*cursor).min(n - 1);
        while x >= segs[i].x_hi {
            i += 1;
        }
        while x < segs[i].x_lo {
            i -= 1;
        }
        *cursor = i;
        segs[i].intercept + x * segs[i].slope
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

/// Values on evenly spaced points, read by linear interpolation in constant
/// time (no search: the segment is the scaled argument's integer part);
/// edge values held outside. For the controllers' calibration tables, read
/// at every inner step of the dynamic mode.
#[derive(Debug, Clone, PartialEq)]
pub struct UniformTable {
    x0: f64,
    inv_dx: f64,
    ys: Vec<f64>,
}

impl UniformTable {
    /// `ys` at x0, x0 + dx, ... (at least two points, dx > 0).
    pub fn new(x0: f64, dx: f64, ys: Vec<f64>) -> Self {
        UniformTable {
            x0,
            inv_dx: 1.0 / dx,
            ys,
        }
    }

    /// The segment of `x` and the weight of its upper point.
    #[inline]
    fn locate(x0: f64, inv_dx: f64, n: usize, x: f64) -> (usize, f64) {
        let u = ((x - x0) * inv_dx).clamp(0.0, (n - 1) as f64);
        let i = (u as usize).min(n - 2);
        (i, u - i as f64)
    }

    /// The value at `x` (linear, held beyond the ends).
    #[inline]
    pub fn at(&self, x: f64) -> f64 {
        let (i, w) = Self::locate(self.x0, self.inv_dx, self.ys.len(), x);
        self.ys[i] + w * (self.ys[i + 1] - self.ys[i])
    }
}

/// z(x, y) on an evenly spaced grid, bilinear in constant time (see
/// [`UniformTable`]); `z[iy][ix]`.
#[derive(Debug, Clone, PartialEq)]
pub struct UniformGrid {
    x: (f64, f64, usize),
    y: (f64, f64, usize),
    z: Vec<f64>,
}

impl UniformGrid {
    /// Rows of `z` along y (from y0 by dy), each along x (from x0 by dx).
    pub fn new(x0: f64, dx: f64, y0: f64, dy: f64, z: &[Vec<f64>]) -> Self {
        let nx = z[0].len();
        UniformGrid {
            x: (x0, 1.0 / dx, nx),
            y: (y0, 1.0 / dy, z.len()),
            z: z.iter().flatten().copied().collect(),
        }
    }

    /// The value at (`x`, `y`) (bilinear, held beyond the edges).
    #[inline]
    pub fn at(&self, x: f64, y: f64) -> f64 {
        let (ix, wx) = UniformTable::locate(self.x.0, self.x.1, self.x.2, x);
        let (iy, wy) = UniformTable::locate(self.y.0, self.y.1, self.y.2, y);
        let nx = self.x.2;
        let row = |r: usize| {
            let a = self.z[r * nx + ix];
            a + wx * (self.z[r * nx + ix + 1] - a)
        };
        let lo = row(iy);
        lo + wy * (row(iy + 1) - lo)
    }
}

/// True when `xs` has at least `min_len` finite, strictly increasing values.
pub fn strictly_increasing(xs: &[f64], min_len: usize) -> bool {
    xs.len() >= min_len && xs.iter().all(|x| x.is_finite()) && xs.windows(2).all(|w| w[1] > w[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_tables_read_as_the_searched_ones() {
        let xs: Vec<f64> = (0..5).map(|k| 10.0 * k as f64).collect();
        let ys = vec![1.0, 3.0, 2.0, 8.0, 8.5];
        let rows = vec![
            ys.clone(),
            ys.iter().map(|y| 2.0 * y + 1.0).collect(),
            vec![0.0; 5],
        ];
        let y_axis = vec![-1.0, 0.0, 1.0];
        let t = UniformTable::new(0.0, 10.0, ys.clone());
        let g = UniformGrid::new(0.0, 10.0, -1.0, 1.0, &rows);
        for x in [-5.0, 0.0, 3.0, 10.0, 27.5, 40.0, 55.0] {
            assert!((t.at(x) - lerp_table(&xs, &ys, x)).abs() < 1e-12, "{x}");
            for y in [-2.0, -1.0, -0.25, 0.0, 0.6, 1.0, 3.0] {
                let want = bilinear(&xs, &y_axis, &rows, x, y);
                assert!((g.at(x, y) - want).abs() < 1e-12, "{x} {y}");
            }
        }
    }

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
