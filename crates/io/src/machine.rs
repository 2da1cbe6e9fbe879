//! Machine files: a physical electric machine model with its supply and
//! controller limits (`data/machines`), from which `tractive motor map`
//! derives the quasi-static engine's efficiency map.

use serde::Deserialize;
use tractive_core::dc_machine::{DcLimits, DcMachineParams};

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct MachineDoc {
    kind: String,
    limits: LimitsDoc,
    dc: DcMachineParams,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct LimitsDoc {
    supply_v: f64,
    max_armature_a: f64,
    max_field_a: f64,
}

/// A separately-excited DC machine and its limits, checked.
pub fn read_dc(file: &str, text: &str) -> Result<(DcMachineParams, DcLimits), String> {
    let value: toml::Value = toml::from_str(text).map_err(|e| {
        let at = e
            .span()
            .map(|s| {
                let (l, c) = crate::locate::line_col(text, s.start);
                format!(":{l}:{c}")
            })
            .unwrap_or_default();
        format!("{file}{at}: {}", e.message().trim())
    })?;
    let doc: MachineDoc = serde_path_to_error::deserialize(value)
        .map_err(|e| format!("{file}: {}: {}", e.path(), e.inner()))?;
    if doc.kind != "separately_excited_dc" {
        return Err(format!(
            "{file}: kind: `{}`; machine files describe `separately_excited_dc` machines so far",
            doc.kind
        ));
    }
    doc.dc
        .validate()
        .map_err(|e| format!("{file}: dc.{}: {}", e.field, e.message))?;
    let l = doc.limits;
    for (name, v, hi) in [
        ("supply_v", l.supply_v, 2000.0),
        ("max_armature_a", l.max_armature_a, 5000.0),
        ("max_field_a", l.max_field_a, 500.0),
    ] {
        if !(v > 0.0 && v <= hi) {
            return Err(format!(
                "{file}: limits.{name}: {v} is out of range; allowed above 0 up to {hi}"
            ));
        }
    }
    Ok((
        doc.dc,
        DcLimits {
            supply_v: l.supply_v,
            max_armature_a: l.max_armature_a,
            max_field_a: l.max_field_a,
        },
    ))
}
