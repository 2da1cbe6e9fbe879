//! The open-circuit voltage curve the table-based cell models share.

use serde::{Deserialize, Serialize};

use crate::util::check::{self, Checked};
use crate::util::interp::lerp_table;

/// Open-circuit voltage of a cell over SOC.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OcvCurve {
    /// SOC breakpoints, 0..1, strictly increasing.
    pub soc: Vec<f64>,
    /// Cell voltage at each, V.
    pub voltage_v: Vec<f64>,
}

impl OcvCurve {
    pub(crate) fn validate(&self) -> Checked {
        check::breakpoints("soc", &self.soc, 2)?;
        check::all_in_range("soc", &self.soc, 0.0, 1.0)?;
        check::same_len("voltage_v", self.voltage_v.len(), self.soc.len(), "soc")?;
        check::all_in_range("voltage_v", &self.voltage_v, 0.01, 1000.0)
    }
}

impl OcvCurve {
    /// Cell voltage at a SOC (linear between breakpoints, flat beyond them), V.
    pub fn at(&self, soc: f64) -> f64 {
        lerp_table(&self.soc, &self.voltage_v, soc)
    }
}
