//! Cell chemistries for pack mass and rough sizing (seed 003 Table 5).

use serde::{Deserialize, Serialize};

/// Battery chemistries of seed 003 Table 5, for pack mass and rough sizing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Chemistry {
    /// Lead-acid.
    LeadAcid,
    /// Nickel-metal hydride.
    Nimh,
    /// Lithium-ion.
    LiIon,
    /// Lithium titanate.
    Lto,
}

/// Typical properties of a chemistry (mid-range of the table's spans).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ChemistryProperties {
    /// Nominal cell voltage, V.
    pub cell_voltage_v: f64,
    /// Specific energy, Wh/kg.
    pub specific_energy_wh_per_kg: f64,
    /// Specific power, W/kg (none published for LTO in the table).
    pub specific_power_w_per_kg: Option<f64>,
}

impl Chemistry {
    /// The chemistry's typical properties.
    pub fn properties(self) -> ChemistryProperties {
        let (v, e, p) = match self {
            Chemistry::LeadAcid => (2.0, 35.0, Some(375.0)),
            Chemistry::Nimh => (1.2, 65.0, Some(400.0)),
            Chemistry::LiIon => (3.8, 120.0, Some(425.0)),
            Chemistry::Lto => (2.5, 75.0, None),
        };
        ChemistryProperties {
            cell_voltage_v: v,
            specific_energy_wh_per_kg: e,
            specific_power_w_per_kg: p,
        }
    }
}
