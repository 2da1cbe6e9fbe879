//! Reading what tractive wrote back for plotting: a run directory
//! (`timeseries.csv`, `summary.json`, `motor_map.csv`, `motor_envelope.csv`),
//! a case study's `cases.csv`, and a sweep's CSV.

use std::collections::BTreeMap;
use std::path::Path;

use tractive_io::files::FileError;
use tractive_io::output::{MOTOR_ENVELOPE_COLUMNS, MOTOR_MAP_COLUMNS};
use tractive_io::table::NumericCsv;
use tractive_studies::cases::CaseRow;

use crate::compare::Table;
use crate::run::{MotorMap, RunData};

/// A run directory; the time series is optional (a summary alone still gives
/// the energy-flow figure), the motor map too.
pub fn run_dir(dir: &Path) -> Result<RunData, FileError> {
    run_from(dir, &dir.join("timeseries.csv"))
}

/// A run from the time series at `ts` (when it exists) and the summary and
/// motor map in `dir`.
pub fn run_from(dir: &Path, ts: &Path) -> Result<RunData, FileError> {
    let mut run = RunData::default();
    if ts.exists() {
        run.columns = columns(&NumericCsv::read(ts)?)?;
    }
    let summary = dir.join("summary.json");
    if summary.exists() {
        let text = tractive_io::files::read_text(&summary)?;
        summary_into(&mut run, &summary.display().to_string(), &text)?;
    }
    if run.columns.is_empty() && run.summary.is_empty() {
        return Err(FileError::file(
            &dir.display().to_string(),
            format!(
                "no timeseries.csv or summary.json here; write them with `tractive run --out {}`",
                dir.display()
            ),
        ));
    }
    let map = dir.join("motor_map.csv");
    let envelope = dir.join("motor_envelope.csv");
    if map.exists() && envelope.exists() {
        run.motor_map = Some(motor_map(&map, &envelope)?);
    }
    Ok(run)
}

/// Every column of a numeric CSV by name.
fn columns(csv: &NumericCsv) -> Result<BTreeMap<String, Vec<f64>>, FileError> {
    csv.headers
        .iter()
        .enumerate()
        .map(|(c, h)| Ok((h.clone(), csv.column_with_gaps(c)?)))
        .collect()
}

/// The numeric fields of a summary's JSON, and its vehicle and cycle names;
/// `file` names the JSON in errors.
pub fn summary_into(run: &mut RunData, file: &str, json: &str) -> Result<(), FileError> {
    let value: serde_json::Value = serde_json::from_str(json)
        .map_err(|e| FileError::file(file, format!("not valid JSON: {e}")))?;
    let object = value
        .as_object()
        .ok_or_else(|| FileError::file(file, "expected a JSON object of summary fields"))?;
    for (k, v) in object {
        if let Some(x) = v.as_f64() {
            run.summary.insert(k.clone(), x);
        }
    }
    // The tyres' slip loss, a flow of the balance, sits in their own object.
    if let Some(x) = object
        .get("tyres")
        .and_then(|t| t.get("tyre_slip_loss_kwh"))
        .and_then(|v| v.as_f64())
    {
        run.summary.insert("tyre_slip_loss_kwh".into(), x);
    }
    if let Some(loads) = object
        .get("aux_energy_by_load_kwh")
        .and_then(|v| v.as_object())
    {
        run.aux_by_load = loads
            .iter()
            .filter_map(|(k, v)| v.as_f64().map(|x| (k.clone(), x)))
            .collect();
    }
    let text = |k: &str| {
        object
            .get(k)
            .and_then(|v| v.as_str())
            .unwrap_or("")
            .to_string()
    };
    run.vehicle = text("vehicle");
    run.cycle = text("cycle");
    Ok(())
}

fn motor_map(map: &Path, envelope: &Path) -> Result<MotorMap, FileError> {
    let csv = NumericCsv::read(map)?;
    let col =
        |name: &str| -> Result<Vec<f64>, FileError> { csv.column_with_gaps(csv.require(&[name])?) };
    let (w, t, eta) = (
        col(MOTOR_MAP_COLUMNS[0])?,
        col(MOTOR_MAP_COLUMNS[1])?,
        col(MOTOR_MAP_COLUMNS[2])?,
    );
    let axis = |v: &[f64]| {
        let mut a: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
        a.sort_by(f64::total_cmp);
        a.dedup();
        a
    };
    let (speed_rpm, torque_nm) = (axis(&w), axis(&t));
    if speed_rpm.len() < 2 || torque_nm.len() < 2 || speed_rpm.len() * torque_nm.len() != eta.len()
    {
        return Err(csv.whole(format!(
            "expected one row per point of a speed x torque grid ({} speeds x {} torques, {} rows)",
            speed_rpm.len(),
            torque_nm.len(),
            eta.len()
        )));
    }
    let mut efficiency_pct = vec![vec![f64::NAN; speed_rpm.len()]; torque_nm.len()];
    for k in 0..eta.len() {
        let i = speed_rpm.partition_point(|&s| s < w[k]);
        let j = torque_nm.partition_point(|&s| s < t[k]);
        efficiency_pct[j][i] = eta[k];
    }
    let csv = NumericCsv::read(envelope)?;
    let col = |name: &str| -> Result<Vec<f64>, FileError> { csv.column(csv.require(&[name])?) };
    let (ew, em, eg) = (
        col(MOTOR_ENVELOPE_COLUMNS[0])?,
        col(MOTOR_ENVELOPE_COLUMNS[1])?,
        col(MOTOR_ENVELOPE_COLUMNS[2])?,
    );
    Ok(MotorMap {
        speed_rpm,
        torque_nm,
        efficiency_pct,
        envelope: (0..ew.len()).map(|k| (ew[k], em[k], eg[k])).collect(),
    })
}

/// A case study's rows from its `cases.csv`.
pub fn cases_csv(path: &Path) -> Result<Vec<CaseRow>, FileError> {
    let csv = NumericCsv::read(path)?;
    let names = csv.text_column(csv.require(&["case"])?);
    let col = |name: &str| -> Result<Vec<f64>, FileError> { csv.column(csv.require(&[name])?) };
    // A figure that does not apply is an empty cell.
    let optional = |name: &str| -> Result<Vec<Option<f64>>, FileError> {
        let v = csv.column_with_gaps(csv.require(&[name])?)?;
        Ok(v.into_iter().map(|x| (!x.is_nan()).then_some(x)).collect())
    };
    let total = col("total_energy_j")?;
    let recovered = col("recovered_energy_j")?;
    let net = col("net_energy_j")?;
    let max_power = col("max_power_w")?;
    let friction = col("friction_brake_energy_j")?;
    let per_km = optional("energy_wh_per_km")?;
    let soc = col("final_soc")?;
    let change = col("net_energy_change_pct")?;
    let deficit = optional("max_speed_deficit_kmh")?;
    // Columns a file written before they were added lacks.
    let newer = |name: &str| -> Result<Vec<f64>, FileError> {
        match csv.find(&[name]) {
            Some(c) => csv.column(c),
            None => Ok(vec![f64::NAN; names.len()]),
        }
    };
    let distance = newer("distance_km")?;
    let soc_drop = newer("soc_drop_pct")?;
    Ok((0..names.len())
        .map(|k| CaseRow {
            case: names[k].to_string(),
            total_energy_j: total[k],
            recovered_energy_j: recovered[k],
            net_energy_j: net[k],
            max_power_w: max_power[k],
            friction_brake_energy_j: friction[k],
            energy_wh_per_km: per_km[k],
            final_soc: soc[k],
            net_energy_change_pct: change[k],
            max_speed_deficit_kmh: deficit[k],
            distance_km: distance[k],
            soc_drop_pct: soc_drop[k],
            published: Default::default(),
        })
        .collect())
}

/// A sweep's CSV: numeric columns, rows whose `error` cell is set left out.
pub fn sweep_csv(path: &Path) -> Result<Table, FileError> {
    let csv = NumericCsv::read(path)?;
    let failed: Vec<bool> = match csv.find(&["error"]) {
        Some(c) => csv.text_column(c).iter().map(|e| !e.is_empty()).collect(),
        None => vec![false; csv.text_column(0).len()],
    };
    let mut table = Table {
        failed_rows: failed.iter().filter(|f| **f).count(),
        ..Table::default()
    };
    for (c, h) in csv.headers.iter().enumerate() {
        if h == "error" {
            continue;
        }
        // Text columns (a swept cycle name, say) cannot be an axis: left out.
        let Ok(values) = csv.column_with_gaps(c) else {
            continue;
        };
        table.headers.push(h.clone());
        table.columns.push(
            values
                .into_iter()
                .zip(&failed)
                .filter(|(_, f)| !**f)
                .map(|(v, _)| v)
                .collect(),
        );
    }
    Ok(table)
}
