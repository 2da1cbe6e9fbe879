//! Predicted against measured energy: each row of a table of certified or
//! measured vehicles (test weight, road-load coefficients, energy per cycle)
//! is simulated on one stated powertrain assumption, the same for every row.
//!
//! Columns (case-insensitive; `#` starts a comment line):
//! - `vehicle`: a name;
//! - the test weight: `etw_lb` (pounds) or `test_weight_kg`;
//! - the road load: `target_A_lbf`, `target_B_lbf_per_mph`,
//!   `target_C_lbf_per_mph2` (EPA) or `a_n`, `b_n_per_mps`, `c_n_per_mps2`;
//! - optional `usable_battery_energy_dc_Wh`: the pack's capacity follows it
//!   (its cells' resistance inversely);
//! - one column per measurement, `dc_CYCLE_Wh_per_mi` or `dc_CYCLE_Wh_per_km`
//!   (battery side), or `ac_CYCLE_...` (from the mains; turned into DC with
//!   the row's `charging_efficiency_ube_over_recharge` or the command's
//!   `--charging-efficiency`). CYCLE is a bundled cycle; `highway` is the
//!   HWFET and `city` the UDDS. An empty cell is no measurement.

use crate::error::StudyError;
use std::path::Path;
use tractive_io::files::FileError;

use rayon::prelude::*;

use tractive_core::util::units::{MPS_PER_MPH, N_PER_LBF};
use tractive_io::scenario::set_path;
use tractive_io::scenario::{self, KnownCycle};
use tractive_io::table::NumericCsv;

/// The bundled example: EPA battery-side figures of a production BEV.
pub const EXAMPLE: &str = include_str!("../../../data/validation/epa_dc_consumption_examples.csv");
/// The bundled powertrain assumption.
pub const GENERIC_POWERTRAIN: &str =
    include_str!("../../../data/validation/generic_powertrain.toml");

const KG_PER_LB: f64 = 0.453_592_37;
const M_PER_MI: f64 = 1609.344;

/// One measured energy figure to reproduce.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    /// The vehicle preset it was measured on.
    pub vehicle: String,
    /// The bundled cycle it was measured on.
    pub cycle: String,
    /// Battery-side energy per km, Wh/km (AC figures already turned into DC).
    pub measured_wh_per_km: f64,
    /// The column it came from, e.g. `dc_udds_Wh_per_mi`.
    pub column: String,
    /// The data row, for messages (1 = the first row under the header).
    pub row: usize,
    /// Where the row is: "FILE, line L (data row R)", and the columns it
    /// sets the vehicle's mass, road load and pack from (errors in those
    /// name the table, not the powertrain file).
    place: String,
    row_columns: [(&'static str, String); 3],
    test_weight_kg: f64,
    road_load: [f64; 3],
    usable_energy_wh: Option<f64>,
}

impl Measurement {
    /// A scenario error of this row's run: in the table when the field is
    /// one the row sets, else in the powertrain assumption.
    fn located(&self, e: scenario::ScenarioError) -> String {
        let field = e.field.as_deref().unwrap_or("");
        match self
            .row_columns
            .iter()
            .find(|(prefix, header)| !header.is_empty() && field.starts_with(prefix))
        {
            Some((_, header)) => {
                format!("{}, column '{header}': {field}: {}", self.place, e.message)
            }
            None => e.to_string(),
        }
    }
}

/// A measurement beside its simulation.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ValidationRow {
    /// The vehicle.
    pub vehicle: String,
    /// The cycle.
    pub cycle: String,
    /// The measured consumption, Wh/km.
    pub measured_wh_per_km: f64,
    /// The simulated consumption, Wh/km.
    pub predicted_wh_per_km: f64,
    /// (predicted - measured) / measured, %.
    pub error_pct: f64,
    /// How far the simulated vehicle fell behind the trace, km/h (0 when it followed).
    pub max_speed_deficit_kmh: f64,
}

/// The measurements of a validation table, one per non-empty energy cell.
pub fn read(
    file: &str,
    text: &str,
    charging_efficiency: Option<f64>,
) -> Result<Vec<Measurement>, StudyError> {
    let t = NumericCsv::parse(file, text)?;
    let names = t.text_column(t.require(&["vehicle"])?);
    let (weight, weight_header): (Vec<f64>, _) =
        match (t.find(&["etw_lb"]), t.find(&["test_weight_kg"])) {
            (Some(c), _) => (
                t.column(c)?.into_iter().map(|lb| lb * KG_PER_LB).collect(),
                t.headers[c].clone(),
            ),
            (None, Some(c)) => (t.column(c)?, t.headers[c].clone()),
            (None, None) => {
                return Err(StudyError::from(FileError::file(
                    file,
                    format!(
                        "no test weight column (etw_lb or test_weight_kg); found: {}",
                        t.headers.join(", ")
                    ),
                )))
            }
        };
    let road_header = ["target_a_lbf", "a_n"]
        .iter()
        .find_map(|n| t.find(&[n]))
        .map_or(String::new(), |c| t.headers[c].clone());
    let energy_header = t
        .find(&["usable_battery_energy_dc_wh"])
        .map_or(String::new(), |c| t.headers[c].clone());
    let road: Vec<[f64; 3]> = if let Some(a) = t.find(&["target_a_lbf"]) {
        let b = t.column(t.require(&["target_b_lbf_per_mph"])?)?;
        let c = t.column(t.require(&["target_c_lbf_per_mph2"])?)?;
        let a = t.column(a)?;
        (0..a.len())
            .map(|i| {
                [
                    a[i] * N_PER_LBF,
                    b[i] * N_PER_LBF / MPS_PER_MPH,
                    c[i] * N_PER_LBF / (MPS_PER_MPH * MPS_PER_MPH),
                ]
            })
            .collect()
    } else if let Some(a) = t.find(&["a_n"]) {
        let b = t.column(t.require(&["b_n_per_mps"])?)?;
        let c = t.column(t.require(&["c_n_per_mps2"])?)?;
        let a = t.column(a)?;
        (0..a.len()).map(|i| [a[i], b[i], c[i]]).collect()
    } else {
        return Err(StudyError::from(FileError::file(file, format!("no road-load columns (target_A_lbf, target_B_lbf_per_mph, target_C_lbf_per_mph2, or a_n, b_n_per_mps, c_n_per_mps2); found: {}",
            t.headers.join(", ")
        ))));
    };
    let energy = match t.find(&["usable_battery_energy_dc_wh"]) {
        Some(c) => t.column_with_gaps(c)?,
        None => vec![f64::NAN; names.len()],
    };
    let charging = match t.find(&[
        "charging_efficiency_ube_over_recharge",
        "charging_efficiency",
    ]) {
        Some(c) => t.column_with_gaps(c)?,
        None => vec![f64::NAN; names.len()],
    };
    let mut out = Vec::new();
    let mut any_energy_column = false;
    for (c, header) in t.headers.iter().enumerate() {
        let Some((basis, cycle, per_m)) = energy_column(header) else {
            continue;
        };
        any_energy_column = true;
        if tractive_io::cycles::bundled(&cycle).is_none() {
            return Err(StudyError::from(FileError::file(file, format!("column '{header}': '{cycle}' is not a bundled cycle (`tractive cycles list`; `highway` and `city` stand for hwfet and udds)"
            ))));
        }
        let values = t.column_with_gaps(c)?;
        for (i, value) in values.into_iter().enumerate() {
            if value.is_nan() {
                continue;
            }
            let dc = if basis == "ac" {
                let eta = charging_efficiency.unwrap_or(charging[i]);
                if !(eta > 0.0 && eta <= 1.0) {
                    return Err(StudyError::setting(format!(
                        "{file}, data row {}: column '{header}' is AC-based and needs a charging efficiency in (0, 1]: give charging_efficiency_ube_over_recharge in the row or --charging-efficiency",
                        i + 1
                    )));
                }
                value * eta
            } else {
                value
            };
            out.push(Measurement {
                vehicle: names[i].to_string(),
                cycle: cycle.clone(),
                measured_wh_per_km: dc / per_m * 1000.0,
                column: header.clone(),
                row: i + 1,
                place: format!("{file}, line {} (data row {})", t.line_of(i), i + 1),
                row_columns: [
                    ("vehicle.mass_kg", weight_header.clone()),
                    ("vehicle.road_load", road_header.clone()),
                    ("vehicle.battery", energy_header.clone()),
                ],
                test_weight_kg: weight[i],
                road_load: road[i],
                usable_energy_wh: (!energy[i].is_nan()).then_some(energy[i]),
            });
        }
    }
    if !any_energy_column {
        return Err(StudyError::from(FileError::file(
            file,
            format!(
                "no energy column (dc_CYCLE_Wh_per_mi, dc_CYCLE_Wh_per_km or ac_...); found: {}",
                t.headers.join(", ")
            ),
        )));
    }
    Ok(out)
}

/// `dc_udds_Wh_per_mi` -> ("dc", "udds", metres per unit distance).
fn energy_column(header: &str) -> Option<(&'static str, String, f64)> {
    let h = header.to_ascii_lowercase();
    let (basis, rest) = if let Some(r) = h.strip_prefix("dc_") {
        ("dc", r)
    } else {
        ("ac", h.strip_prefix("ac_")?)
    };
    let (cycle, per_m) = if let Some(c) = rest.strip_suffix("_wh_per_mi") {
        (c, M_PER_MI)
    } else {
        (rest.strip_suffix("_wh_per_km")?, 1000.0)
    };
    let cycle = match cycle {
        "highway" | "hwy" => "hwfet",
        "city" => "udds",
        other => other,
    };
    Some((basis, cycle.to_string(), per_m))
}

/// The powertrain assumption: its file's name, its vehicle table, and that
/// vehicle loaded and validated as it is before any row changes it.
#[derive(Debug, Clone)]
pub struct Assumption {
    /// The file's name.
    pub file: String,
    table: toml::Table,
    /// The assumption's vehicle, checked.
    pub vehicle: tractive_core::VehicleParams,
}

impl Assumption {
    /// Read and check the assumption (a vehicle table in TOML).
    pub fn load(file: &str, text: &str) -> Result<Self, StudyError> {
        let table: toml::Table =
            toml::from_str(text).map_err(|e| format!("{file}: {}", e.message()))?;
        let vehicle = scenario::load_table(
            file,
            scenario_for(&table, None)?,
            Path::new("."),
            &KnownCycle::default(),
        )
        .map(|s| s.vehicle)
        .map_err(|e| e.to_string())?;
        Ok(Assumption {
            file: file.to_string(),
            table,
            vehicle,
        })
    }
}

/// Simulate every measurement on the assumption, in parallel; rows in input order.
pub fn run(
    measurements: &[Measurement],
    assumption: &Assumption,
) -> Result<Vec<ValidationRow>, StudyError> {
    measurements
        .par_iter()
        .map(|m| {
            let table = scenario_for(&assumption.table, Some(m))?;
            let label = format!("{} ({}, data row {})", assumption.file, m.column, m.row);
            let sc = scenario::load_table(&label, table, Path::new("."), &KnownCycle::default())
                .map_err(|e| m.located(e))?;
            let s = sc.run().map_err(|e| format!("{label}: {e}"))?.summary;
            // A bundled cycle goes somewhere, and the run follows its trace.
            let predicted = s.energy_wh_per_km.ok_or_else(|| {
                StudyError::setting(format!("{label}: the run covered no distance"))
            })?;
            Ok(ValidationRow {
                vehicle: m.vehicle.clone(),
                cycle: m.cycle.clone(),
                measured_wh_per_km: m.measured_wh_per_km,
                predicted_wh_per_km: predicted,
                error_pct: 100.0 * (predicted / m.measured_wh_per_km - 1.0),
                max_speed_deficit_kmh: s.max_speed_deficit_kmh.unwrap_or(0.0),
            })
        })
        .collect()
}

/// The assumption in one line: what every row shares.
pub fn describe(v: &tractive_core::VehicleParams) -> String {
    use tractive_core::components::motor::MotorLosses;
    let losses = match &v.motor.losses {
        MotorLosses::EfficiencyMap { .. } => "an efficiency map".to_string(),
        MotorLosses::LossMap { .. } => "a loss map".to_string(),
        MotorLosses::Polynomial { .. } => "a loss polynomial".to_string(),
        MotorLosses::ConstantEfficiency { efficiency } => {
            format!("{:.1} % constant", efficiency * 100.0)
        }
        MotorLosses::PowerFractionEfficiency { .. } => {
            "an efficiency curve over output power".to_string()
        }
    };
    let aux: f64 = v.aux_loads.iter().map(|a| a.power_w).sum();
    let regen = if v.regen.enabled {
        format!(
            "regeneration {:.0} % of braking above {:.0} km/h",
            v.regen.fraction * 100.0,
            v.regen.fade_start_mps * 3.6
        )
    } else {
        "no regeneration".to_string()
    };
    format!(
        "machine {losses}, inverter {:.1} %, gear {:.1} %, {aux:.0} W aux, {regen}, start at {:.0} % SOC",
        v.motor.inverter_efficiency * 100.0,
        v.driveline.efficiency * 100.0,
        v.battery.initial_soc * 100.0
    )
}

/// The scenario of one measurement: the assumption with the row's mass, road
/// load and pack size.
fn scenario_for(base: &toml::Table, m: Option<&Measurement>) -> Result<toml::Table, StudyError> {
    let mut vehicle = base.clone();
    let mut table = toml::Table::new();
    table.insert(
        "cycle".into(),
        toml::Value::String(m.map_or("udds", |m| m.cycle.as_str()).into()),
    );
    if let Some(m) = m {
        let mut set = |key: &str, v: f64| set_path(&mut vehicle, key, toml::Value::Float(v));
        set("mass_kg", m.test_weight_kg)?;
        set("payload_kg", 0.0)?;
        let mut road = toml::Table::new();
        road.insert("kind".into(), toml::Value::String("coastdown".into()));
        for (key, v) in ["a_n", "b_n_per_mps", "c_n_per_mps2"]
            .iter()
            .zip(m.road_load)
        {
            road.insert((*key).into(), toml::Value::Float(v));
        }
        vehicle.insert("road_load".into(), toml::Value::Table(road));
        if let Some(wh) = m.usable_energy_wh {
            scale_pack(&mut vehicle, wh)?;
        }
    }
    table.insert("vehicle".into(), toml::Value::Table(vehicle));
    Ok(table)
}

/// Give the pack `wh` of energy at its mean OCV by its cells' capacity, their
/// resistance scaled inversely (a bigger cell of the same chemistry).
fn scale_pack(vehicle: &mut toml::Table, wh: f64) -> Result<(), StudyError> {
    let num = |v: Option<&toml::Value>| {
        v.and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
    };
    let battery = vehicle
        .get_mut("battery")
        .and_then(toml::Value::as_table_mut)
        .ok_or("the powertrain assumption has no [battery] table")?;
    let series = num(battery.get("cells_in_series")).ok_or("battery.cells_in_series missing")?;
    let parallel = num(battery.get("cells_in_parallel")).unwrap_or(1.0);
    let old_ah = num(battery.get("cell_capacity_ah")).ok_or("battery.cell_capacity_ah missing")?;
    let cell = battery
        .get_mut("cell")
        .and_then(toml::Value::as_table_mut)
        .ok_or("the powertrain assumption has no [battery.cell] table")?;
    let ocv: Vec<f64> = cell
        .get("ocv")
        .and_then(|o| o.get("voltage_v"))
        .and_then(toml::Value::as_array)
        .map(|a| a.iter().filter_map(|v| num(Some(v))).collect())
        .unwrap_or_default();
    if ocv.is_empty() {
        return Err(StudyError::setting(
            "battery.cell.ocv.voltage_v missing: a pack is sized by its OCV",
        ));
    }
    let mean_v = ocv.iter().sum::<f64>() / ocv.len() as f64;
    let new_ah = wh / (series * parallel * mean_v);
    for key in ["r_discharge_ohm", "r_charge_ohm", "r0_ohm"] {
        if let Some(r) = num(cell.get(key)) {
            cell.insert(key.into(), toml::Value::Float(r * old_ah / new_ah));
        }
    }
    battery.insert("cell_capacity_ah".into(), toml::Value::Float(new_ah));
    Ok(())
}

/// Mean absolute error over the rows, %.
pub fn mean_absolute_error_pct(rows: &[ValidationRow]) -> f64 {
    rows.iter().map(|r| r.error_pct.abs()).sum::<f64>() / rows.len().max(1) as f64
}

/// A validation as `tractive validate --json` (and Python) report it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Report {
    /// The table's file (or the bundled example's label).
    pub data: String,
    /// The powertrain assumption's file (or the bundled one's label).
    pub powertrain: String,
    /// The assumption in one line ([`describe`]).
    pub assumption: String,
    /// Each vehicle and cycle, predicted against measured.
    pub rows: Vec<ValidationRow>,
    /// [`mean_absolute_error_pct`] of the rows.
    pub mean_absolute_error_pct: f64,
}

impl Report {
    /// The report of `rows`, simulated from the table `data` on the assumption
    /// read from `powertrain`.
    pub fn new(
        data: &str,
        powertrain: &str,
        assumption: &Assumption,
        rows: Vec<ValidationRow>,
    ) -> Report {
        Report {
            data: data.to_string(),
            powertrain: powertrain.to_string(),
            assumption: describe(&assumption.vehicle),
            mean_absolute_error_pct: mean_absolute_error_pct(&rows),
            rows,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn energy_columns_name_basis_cycle_and_distance() {
        assert_eq!(
            energy_column("dc_udds_Wh_per_mi"),
            Some(("dc", "udds".into(), M_PER_MI))
        );
        assert_eq!(
            energy_column("DC_highway_Wh_per_mi"),
            Some(("dc", "hwfet".into(), M_PER_MI))
        );
        assert_eq!(
            energy_column("ac_wltc3b_Wh_per_km"),
            Some(("ac", "wltc3b".into(), 1000.0))
        );
        assert_eq!(energy_column("usable_battery_energy_dc_Wh"), None);
    }

    #[test]
    fn the_bundled_example_reads_as_two_measurements_in_si() {
        let m = read("example", EXAMPLE, None).unwrap();
        assert_eq!(m.len(), 2);
        assert_eq!(
            (m[0].cycle.as_str(), m[1].cycle.as_str()),
            ("udds", "hwfet")
        );
        // 149.6 Wh/mi = 92.96 Wh/km; 4250 lb = 1927.8 kg; A = 27.02 lbf = 120.19 N.
        assert!((m[0].measured_wh_per_km - 149.6 / 1.609344).abs() < 1e-9);
        assert!((m[0].test_weight_kg - 1927.7676).abs() < 1e-4);
        assert!((m[0].road_load[0] - 120.191).abs() < 1e-3);
    }

    #[test]
    fn ac_figures_need_a_charging_efficiency() {
        let text = "vehicle,test_weight_kg,a_n,b_n_per_mps,c_n_per_mps2,ac_udds_Wh_per_km\ncar,1500,100,1,0.4,200\n";
        let err = read("t.csv", text, None).unwrap_err().to_string();
        assert!(err.contains("charging efficiency"), "{err}");
        let m = read("t.csv", text, Some(0.9)).unwrap();
        assert!((m[0].measured_wh_per_km - 180.0).abs() < 1e-12);
    }

    #[test]
    fn unknown_cycles_and_bad_cells_are_named() {
        let text = "vehicle,test_weight_kg,a_n,b_n_per_mps,c_n_per_mps2,dc_moon_Wh_per_km\ncar,1500,100,1,0.4,200\n";
        assert!(read("t.csv", text, None)
            .unwrap_err()
            .to_string()
            .contains("'moon' is not a bundled cycle"));
        let text = "vehicle,test_weight_kg,a_n,b_n_per_mps,c_n_per_mps2,dc_udds_Wh_per_km\ncar,heavy,100,1,0.4,200\n";
        let err = read("t.csv", text, None).unwrap_err().to_string();
        assert!(
            err.contains("t.csv") && err.contains("test_weight_kg") && err.contains("heavy"),
            "{err}"
        );
    }

    #[test]
    fn validation_rows_out_of_range_name_the_table_not_the_powertrain() {
        let text = "vehicle,test_weight_kg,a_n,b_n_per_mps,c_n_per_mps2,dc_udds_Wh_per_km\n\
                    car,1500,100,1,0.4,200\nbig,1e9,100,1,0.4,200\n";
        let m = read("t.csv", text, None).unwrap();
        let a = Assumption::load("pt.toml", GENERIC_POWERTRAIN).unwrap();
        let err = run(&m, &a).unwrap_err().to_string();
        assert!(
            err.starts_with(
                "t.csv, line 3 (data row 2), column 'test_weight_kg': vehicle.mass_kg:"
            ),
            "{err}"
        );
    }
}
