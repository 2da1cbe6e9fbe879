//! Ordinary least squares for the fits (coast-down, motor losses): a few
//! regressors, many rows, and confidence intervals that stay honest when
//! the noise grows with the signal.

/// A fitted coefficient with its 95 % confidence half-width.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Estimate {
    /// The fitted value.
    pub value: f64,
    /// The half-width of its 95 % confidence interval.
    pub ci95: f64,
}

/// A least-squares fit of `y` on the columns of `x`.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit<const N: usize> {
    /// The fitted coefficients.
    pub beta: [f64; N],
    /// (X'X)^-1.
    pub xtx_inv: [[f64; N]; N],
    /// Sum of squared residuals.
    pub residual_ss: f64,
    /// Total sum of squares about the mean of `y`.
    pub total_ss: f64,
    /// Rows fitted.
    pub rows: usize,
    /// White's heteroscedasticity-consistent variances (HC1) of the coefficients.
    pub robust_var: [f64; N],
}

impl<const N: usize> Fit<N> {
    /// 95 % confidence half-width of coefficient `i` (Student's t, within
    /// 1 % of the normal's 1.96 beyond 120 degrees of freedom).
    pub fn ci95(&self, i: usize) -> f64 {
        let dof = (self.rows - N) as f64;
        let t95 = if dof > 120.0 { 1.96 } else { 1.96 + 2.5 / dof };
        t95 * self.robust_var[i].max(0.0).sqrt()
    }

    /// Share of the variance of `y` the fit explains.
    pub fn r_squared(&self) -> f64 {
        if self.total_ss > 0.0 {
            1.0 - self.residual_ss / self.total_ss
        } else {
            0.0
        }
    }

    /// Root mean square of the residuals.
    pub fn residual_rms(&self) -> f64 {
        (self.residual_ss / self.rows as f64).sqrt()
    }
}

/// Least squares of `y` on rows `x`; None with fewer rows than N + 1 or
/// columns that cannot be told apart.
pub fn fit<const N: usize>(x: &[[f64; N]], y: &[f64]) -> Option<Fit<N>> {
    if x.len() <= N {
        return None;
    }
    // Columns scaled to unit size, so v^2 beside 1 stays well conditioned.
    let mut scale = [0.0f64; N];
    for row in x {
        for j in 0..N {
            scale[j] = scale[j].max(row[j].abs());
        }
    }
    if scale.contains(&0.0) {
        return None;
    }
    let mut a = [[0.0; N]; N];
    let mut b = [0.0; N];
    for (row, &yi) in x.iter().zip(y) {
        for i in 0..N {
            let ri = row[i] / scale[i];
            b[i] += ri * yi;
            for j in 0..N {
                a[i][j] += ri * row[j] / scale[j];
            }
        }
    }
    let inv = invert(a)?;
    let mut beta = [0.0; N];
    let mut xtx_inv = [[0.0; N]; N];
    for i in 0..N {
        beta[i] = (0..N).map(|j| inv[i][j] * b[j]).sum::<f64>() / scale[i];
        for j in 0..N {
            xtx_inv[i][j] = inv[i][j] / (scale[i] * scale[j]);
        }
    }
    let residual = |row: &[f64; N], yi: f64| yi - (0..N).map(|j| beta[j] * row[j]).sum::<f64>();
    let residual_ss = x
        .iter()
        .zip(y)
        .map(|(r, &yi)| residual(r, yi).powi(2))
        .sum();
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let total_ss = y.iter().map(|v| (v - mean).powi(2)).sum();
    // (X'X)^-1 X' diag(e^2) X (X'X)^-1, times n / (n - N).
    let mut meat = [[0.0; N]; N];
    for (row, &yi) in x.iter().zip(y) {
        let e2 = residual(row, yi).powi(2);
        for i in 0..N {
            for j in 0..N {
                meat[i][j] += e2 * row[i] * row[j];
            }
        }
    }
    let n = x.len() as f64;
    let robust_var = std::array::from_fn(|i| {
        let mut v = 0.0;
        for p in 0..N {
            for q in 0..N {
                v += xtx_inv[i][p] * meat[p][q] * xtx_inv[q][i];
            }
        }
        v * n / (n - N as f64)
    });
    Some(Fit {
        beta,
        xtx_inv,
        residual_ss,
        total_ss,
        rows: x.len(),
        robust_var,
    })
}

/// Gauss-Jordan inversion with partial pivoting; None when singular.
fn invert<const N: usize>(mut a: [[f64; N]; N]) -> Option<[[f64; N]; N]> {
    let norm = a.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
    let mut inv = [[0.0; N]; N];
    for (i, row) in inv.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for col in 0..N {
        let pivot = (col..N).max_by(|&p, &q| a[p][col].abs().total_cmp(&a[q][col].abs()))?;
        if a[pivot][col].abs() <= 1e-12 * norm {
            return None;
        }
        a.swap(col, pivot);
        inv.swap(col, pivot);
        let d = a[col][col];
        for j in 0..N {
            a[col][j] /= d;
            inv[col][j] /= d;
        }
        for r in 0..N {
            if r != col {
                let f = a[r][col];
                if f != 0.0 {
                    for j in 0..N {
                        a[r][j] -= f * a[col][j];
                        inv[r][j] -= f * inv[col][j];
                    }
                }
            }
        }
    }
    Some(inv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_exact_line_comes_back_with_zero_residual() {
        let x: Vec<[f64; 3]> = (0..20)
            .map(|k| {
                let v = k as f64;
                [1.0, v, v * v]
            })
            .collect();
        let y: Vec<f64> = x.iter().map(|r| 3.0 - 2.0 * r[1] + 0.5 * r[2]).collect();
        let f = fit(&x, &y).unwrap();
        assert!(
            (f.beta[0] - 3.0).abs() < 1e-9
                && (f.beta[1] + 2.0).abs() < 1e-9
                && (f.beta[2] - 0.5).abs() < 1e-10
        );
        assert!(f.residual_ss < 1e-12 && f.r_squared() > 0.999_999);
    }

    #[test]
    fn collinear_columns_are_refused() {
        let x: Vec<[f64; 2]> = (0..10).map(|k| [k as f64, 2.0 * k as f64]).collect();
        assert!(fit(&x, &[1.0; 10]).is_none());
    }
}
