//! Parameter validation: each check names the config key it guards and the
//! range it allows, so the I/O layer can point at the offending line.

use thiserror::Error;

/// A parameter outside its allowed range. `field` is the dotted config path
/// relative to the component (the caller prefixes the component's own path).
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{field}: {message}")]
pub struct ParamError {
    /// The dotted path of the offending key.
    pub field: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl ParamError {
    /// An error at `field`.
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }

    /// Prefix the field path with the enclosing table's key.
    pub fn within(mut self, parent: &str) -> Self {
        self.field = if self.field.is_empty() {
            parent.to_string()
        } else if self.field.starts_with('[') {
            format!("{parent}{}", self.field)
        } else {
            format!("{parent}.{}", self.field)
        };
        self
    }
}

/// The result of a check: nothing, or the first value out of range.
pub type Checked = Result<(), ParamError>;

fn fmt_value(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        format!("{v} (not a finite number)")
    }
}

/// `lo <= v <= hi`, finite.
pub fn in_range(field: &str, v: f64, lo: f64, hi: f64) -> Checked {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(ParamError::new(
            field,
            format!("{} is out of range; allowed {lo} to {hi}", fmt_value(v)),
        ))
    }
}

/// `lo < v <= hi`, finite.
pub fn above_up_to(field: &str, v: f64, lo: f64, hi: f64) -> Checked {
    if v.is_finite() && v > lo && v <= hi {
        Ok(())
    } else {
        Err(ParamError::new(
            field,
            format!(
                "{} is out of range; allowed greater than {lo} up to {hi}",
                fmt_value(v)
            ),
        ))
    }
}

/// `v > 0`, finite.
pub fn positive(field: &str, v: f64) -> Checked {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ParamError::new(
            field,
            format!("{} is not allowed; must be greater than 0", fmt_value(v)),
        ))
    }
}

/// `v >= 0`, finite.
pub fn non_negative(field: &str, v: f64) -> Checked {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(ParamError::new(
            field,
            format!("{} is not allowed; must be 0 or greater", fmt_value(v)),
        ))
    }
}

/// An efficiency: `0 < v <= 1`.
pub fn efficiency(field: &str, v: f64) -> Checked {
    if v.is_finite() && v > 0.0 && v <= 1.0 {
        Ok(())
    } else {
        Err(ParamError::new(
            field,
            format!(
                "{} is out of range; allowed greater than 0 up to 1",
                fmt_value(v)
            ),
        ))
    }
}

/// A finite number of any sign.
pub fn finite(field: &str, v: f64) -> Checked {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ParamError::new(
            field,
            format!("{} is not allowed; must be a finite number", fmt_value(v)),
        ))
    }
}

/// Breakpoints: at least `min_len` finite values, strictly increasing.
pub fn breakpoints(field: &str, xs: &[f64], min_len: usize) -> Checked {
    if crate::util::interp::strictly_increasing(xs, min_len) {
        Ok(())
    } else {
        Err(ParamError::new(
            field,
            format!("must hold at least {min_len} finite values in strictly increasing order (got {} values)", xs.len()),
        ))
    }
}

/// Every element of `values` within `lo..=hi`; the error names `field[i]`.
pub fn all_in_range(field: &str, values: &[f64], lo: f64, hi: f64) -> Checked {
    for (i, &v) in values.iter().enumerate() {
        if !(v.is_finite() && v >= lo && v <= hi) {
            return in_range(&format!("{field}[{i}]"), v, lo, hi);
        }
    }
    Ok(())
}

/// Every element an efficiency (`0 < v <= 1`); the error names `field[i]`.
pub fn all_efficiencies(field: &str, values: &[f64]) -> Checked {
    for (i, &v) in values.iter().enumerate() {
        if !(v.is_finite() && v > 0.0 && v <= 1.0) {
            return efficiency(&format!("{field}[{i}]"), v);
        }
    }
    Ok(())
}

/// A table stored as rows: `rows.len() == n_rows` (one row per `rows_axis`
/// value), each row `n_cols` long (one per `cols_axis` value), every value
/// within `lo..=hi`. Errors name `field[i]`.
pub fn grid(
    field: &str,
    rows: &[Vec<f64>],
    (n_rows, rows_axis): (usize, &str),
    (n_cols, cols_axis): (usize, &str),
    lo: f64,
    hi: f64,
) -> Checked {
    same_len(
        field,
        rows.len(),
        n_rows,
        &format!("{rows_axis} (one row per value)"),
    )?;
    for (i, row) in rows.iter().enumerate() {
        let f = format!("{field}[{i}]");
        same_len(
            &f,
            row.len(),
            n_cols,
            &format!("{cols_axis} (one column per value)"),
        )?;
        all_in_range(&f, row, lo, hi)?;
    }
    Ok(())
}

/// Two arrays that must have the same length.
pub fn same_len(field: &str, a: usize, b: usize, other: &str) -> Checked {
    if a == b {
        Ok(())
    } else {
        Err(ParamError::new(
            field,
            format!("has {a} values but {other} has {b}; they must have the same length"),
        ))
    }
}
