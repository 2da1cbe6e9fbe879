//! Case studies: named variants of one scenario, run side by side.
//!
//! ```toml
//! reference = "baseline"              # the case others are compared with (default: the first)
//! [base]                              # a scenario, as in a scenario file
//! cycle = "ece15"
//! vehicle = { preset = "bench_light_ev" }
//! [[case]]
//! name = "baseline"
//! [[case]]
//! name = "heavier"
//! set = { "vehicle.payload_kg" = 50.0 }   # keys changed by dotted path
//! ```

use crate::error::StudyError;
use std::path::Path;

use std::collections::BTreeMap;

use serde::Serialize;
use tractive_core::engine::results::cumulative;
use tractive_core::{SimResult, Summary, TimeSeries};

use tractive_io::files::FileAccess;
use tractive_io::locate::{self, LocatedError, Segment};
use tractive_io::scenario::{self, set_path, Overrides, Scenario, ScenarioError};

/// The bundled example: the five case studies of seed 004.
pub const BENCH_EXAMPLE: &str = include_str!("../../../data/cases/bench_ece15.toml");

/// The bundled example: seed 002's car on its four roads.
pub const ROADS_EXAMPLE: &str = include_str!("../../../data/cases/seed002_roads.toml");

/// The bundled case studies by name, with their text.
pub const EXAMPLES: [(&str, &str); 2] = [("bench", BENCH_EXAMPLE), ("roads", ROADS_EXAMPLE)];

/// A bundled case study by name (`bench`, `roads`).
pub fn load_example(name: &str) -> Result<CaseStudy, ScenarioError> {
    let (_, text) = EXAMPLES.iter().find(|(n, _)| *n == name).ok_or_else(|| {
        let names: Vec<&str> = EXAMPLES.iter().map(|(n, _)| *n).collect();
        err(
            "--example",
            format!(
                "no bundled case study `{name}`; {}",
                tractive_io::suggest::hint(name, names.iter().copied(), 0.6, || format!(
                    "the bundled ones are {}",
                    names.join(", ")
                ))
            ),
        )
    })?;
    load_str(&format!("<example {name}>"), text, Path::new("."))
}

/// A loaded case study: each case's scenario, ready to run.
#[derive(Debug, Clone)]
pub struct CaseStudy {
    /// The study's title (its file's `name`).
    pub name: String,
    /// What it compares, in words.
    pub description: String,
    /// Index of the reference case (the others are compared with it).
    pub reference: usize,
    /// Each case's name and scenario.
    pub cases: Vec<(String, Scenario)>,
    /// Each case's published figures (empty where the file gives none).
    pub published: Vec<BTreeMap<String, f64>>,
}

/// One row of the comparison, in the units of seed 004 Table 5 (J, W).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaseRow {
    /// The case's name.
    pub case: String,
    /// Energy out of the battery, J.
    pub total_energy_j: f64,
    /// Energy regenerated into the battery, J.
    pub recovered_energy_j: f64,
    /// Energy out less energy in, J.
    pub net_energy_j: f64,
    /// The largest battery power, W.
    pub max_power_w: f64,
    /// Energy the friction brakes dissipated, J.
    pub friction_brake_energy_j: f64,
    /// None when the case goes nowhere.
    pub energy_wh_per_km: Option<f64>,
    /// State of charge at the end, 0 to 1.
    pub final_soc: f64,
    /// Net energy relative to the reference case, %.
    pub net_energy_change_pct: f64,
    /// How far the vehicle fell below the trace at worst, km/h.
    pub max_speed_deficit_kmh: Option<f64>,
    /// Distance driven, km.
    pub distance_km: f64,
    /// State of charge spent: initial less final, percentage points.
    pub soc_drop_pct: f64,
    /// The source's own figures for this case (its `published` table), by
    /// the key of the figure they stand beside.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub published: BTreeMap<String, f64>,
}

/// The figures a case's `published` table may give: those of a row.
pub const PUBLISHED_KEYS: [&str; 9] = [
    "total_energy_j",
    "recovered_energy_j",
    "net_energy_j",
    "max_power_w",
    "friction_brake_energy_j",
    "energy_wh_per_km",
    "final_soc",
    "distance_km",
    "soc_drop_pct",
];

impl CaseRow {
    /// The row's figure of a [`PUBLISHED_KEYS`] key.
    pub fn figure(&self, key: &str) -> Option<f64> {
        Some(match key {
            "total_energy_j" => self.total_energy_j,
            "recovered_energy_j" => self.recovered_energy_j,
            "net_energy_j" => self.net_energy_j,
            "max_power_w" => self.max_power_w,
            "friction_brake_energy_j" => self.friction_brake_energy_j,
            "energy_wh_per_km" => self.energy_wh_per_km?,
            "final_soc" => self.final_soc,
            "distance_km" => self.distance_km,
            "soc_drop_pct" => self.soc_drop_pct,
            _ => return None,
        })
    }
}

fn err(file: &str, message: String) -> ScenarioError {
    ScenarioError::plain(file, message)
}

fn err_at(file: &str, text: &str, path: &[Segment], message: String) -> ScenarioError {
    LocatedError::at_path(file, text, path, message)
}

fn key(k: &str) -> Segment {
    Segment::key(k)
}

impl CaseStudy {
    /// What to call it: its description, or its name when it has none.
    pub fn title(&self) -> &str {
        if self.description.is_empty() {
            &self.name
        } else {
            &self.description
        }
    }
}

/// Load a case-study file.
pub fn load_file(path: &Path) -> Result<CaseStudy, ScenarioError> {
    let file = path.display().to_string();
    let text = tractive_io::files::read_text(path)?;
    load_str(&file, &text, path.parent().unwrap_or(Path::new(".")))
}

/// Load a case study from text; cycle files are found relative to `base_dir`.
pub fn load_str(file: &str, text: &str, base_dir: &Path) -> Result<CaseStudy, ScenarioError> {
    load_str_in(file, text, base_dir, &FileAccess::Any)
}

/// [`load_str`], reading the files its scenario names only as `access` allows.
pub fn load_str_in(
    file: &str,
    text: &str,
    base_dir: &Path,
    access: &FileAccess,
) -> Result<CaseStudy, ScenarioError> {
    let mut doc: toml::Table =
        toml::from_str(text).map_err(|e| LocatedError::of_toml(file, text, &e))?;
    let known = ["name", "description", "reference", "base", "case"];
    if let Some(k) = doc.keys().find(|k| !known.contains(&k.as_str())) {
        let hint = tractive_io::suggest::hint(k, known.iter().copied(), 0.7, || {
            format!("expected one of {}", known.join(", "))
        });
        return Err(err_at(
            file,
            text,
            &[key(k)],
            format!("unknown key `{k}`; {hint}"),
        ));
    }
    let text_of = |key: &str| {
        doc.get(key)
            .and_then(|v| v.as_str())
            .unwrap_or("")
            .to_string()
    };
    let (name, description) = (text_of("name"), text_of("description"));
    let reference_name = doc
        .get("reference")
        .and_then(|v| v.as_str())
        .map(str::to_string);
    let base = match doc.remove("base") {
        Some(toml::Value::Table(base)) => base,
        Some(_) => {
            return Err(err_at(
                file,
                text,
                &[key("base")],
                "base: expected the [base] scenario table".into(),
            ))
        }
        None => return Err(err(file, "missing the [base] scenario table".into())),
    };
    let list = match doc.remove("case") {
        Some(toml::Value::Array(list)) if !list.is_empty() => list,
        Some(toml::Value::Array(_)) | None => return Err(err(file, "no [[case]] entries".into())),
        Some(_) => {
            return Err(err_at(
                file,
                text,
                &[key("case")],
                "case: expected [[case]] tables".into(),
            ))
        }
    };
    let loader = scenario::Loader {
        overrides: Overrides::default(),
        access: access.clone(),
    };
    let known_cycle = scenario::KnownCycle::default();
    let mut cases = Vec::with_capacity(list.len());
    let mut published = Vec::with_capacity(list.len());
    for (i, entry) in list.into_iter().enumerate() {
        let at_case = |rest: &[Segment], message: String| {
            let mut path = vec![key("case"), Segment::Index(i)];
            path.extend_from_slice(rest);
            err_at(file, text, &path, message)
        };
        let toml::Value::Table(mut entry) = entry else {
            return Err(at_case(&[], format!("case {}: expected a table", i + 1)));
        };
        let case_name = match entry.remove("name") {
            Some(toml::Value::String(s)) => s,
            _ => return Err(at_case(&[], format!("case {}: needs a name", i + 1))),
        };
        let label = format!("{file} (case '{case_name}')");
        let mut table = base.clone();
        let mut set_keys = Vec::new();
        match entry.remove("set") {
            None => {}
            Some(toml::Value::Table(set)) => {
                for (path, value) in set {
                    set_path(&mut table, &path, value).map_err(|m| ScenarioError {
                        file: label.clone(),
                        ..at_case(&[key("set"), key(&path)], m)
                    })?;
                    set_keys.push(path);
                }
            }
            Some(_) => {
                return Err(at_case(
                    &[key("set")],
                    "`set` must be a table of dotted keys and values".into(),
                ))
            }
        }
        let figures = match entry.remove("published") {
            None => BTreeMap::new(),
            Some(toml::Value::Table(t)) => published_figures(t, &|rest, m| {
                let mut path = vec![key("published")];
                path.extend_from_slice(rest);
                at_case(&path, m)
            })?,
            Some(_) => {
                return Err(at_case(
                    &[key("published")],
                    "`published` must be a table of figures, e.g. { soc_drop_pct = 0.5 }".into(),
                ))
            }
        };
        if let Some(k) = entry.keys().next() {
            return Err(at_case(
                &[key(k)],
                format!("unknown key `{k}`; a case has `name`, `set` and `published`"),
            ));
        }
        let sc = loader
            .table(&label, table, base_dir, &known_cycle)
            .map_err(|e| locate_case_error(e, &label, text, i, &set_keys))?;
        cases.push((case_name, sc));
        published.push(figures);
    }
    let reference = match reference_name {
        None => 0,
        Some(r) => cases.iter().position(|(n, _)| *n == r).ok_or_else(|| {
            err_at(
                file,
                text,
                &[key("reference")],
                format!(
                    "reference `{r}` is not one of the cases ({})",
                    cases
                        .iter()
                        .map(|c| c.0.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })?,
    };
    Ok(CaseStudy {
        name,
        description,
        reference,
        cases,
        published,
    })
}

/// A case's `published` table: finite numbers under [`PUBLISHED_KEYS`].
fn published_figures(
    table: toml::Table,
    at: &dyn Fn(&[Segment], String) -> ScenarioError,
) -> Result<BTreeMap<String, f64>, ScenarioError> {
    let mut out = BTreeMap::new();
    for (k, v) in table {
        if !PUBLISHED_KEYS.contains(&k.as_str()) {
            let hint = tractive_io::suggest::hint(&k, PUBLISHED_KEYS.iter().copied(), 0.7, || {
                format!("a published figure is one of {}", PUBLISHED_KEYS.join(", "))
            });
            return Err(at(&[key(&k)], format!("unknown figure `{k}`; {hint}")));
        }
        let x = match v {
            toml::Value::Float(x) => x,
            toml::Value::Integer(i) => i as f64,
            _ => return Err(at(&[key(&k)], format!("{k}: expected a number"))),
        };
        if !x.is_finite() {
            return Err(at(&[key(&k)], format!("{k}: {x} is not a finite number")));
        }
        out.insert(k, x);
    }
    Ok(out)
}

/// A case's scenario error placed in the case-study text: at the `set` key
/// that wrote the field, else at the field under `[base]`; else where the
/// scenario placed it (in a preset), else at the case.
fn locate_case_error(
    e: ScenarioError,
    label: &str,
    text: &str,
    case: usize,
    set_keys: &[String],
) -> ScenarioError {
    let field = e.field.clone().unwrap_or_default();
    let case_path = vec![key("case"), Segment::Index(case)];
    let in_base = [vec![key("base")], locate::parse_path(&field)].concat();
    let path = match set_keys
        .iter()
        .find(|k| field == **k || field.starts_with(&format!("{k}.")) || k.starts_with(&field))
    {
        Some(k) => [case_path, vec![key("set"), key(k)]].concat(),
        None => match locate::locate(text, &in_base) {
            Some((n, _)) if n == in_base.len() => in_base,
            _ if e.line.is_some() => return e,
            _ => case_path,
        },
    };
    let (line, column) = locate::locate(text, &path)
        .map(|(_, span)| locate::line_col(text, span.start))
        .unzip();
    ScenarioError {
        file: label.to_string(),
        line,
        column,
        ..e
    }
}

/// Run every case and compare with the reference.
pub fn run(study: &CaseStudy) -> Result<Vec<CaseRow>, StudyError> {
    Ok(run_all(study)?.0)
}

/// [`run`], with each case's result (its time series for the overlays).
pub fn run_all(study: &CaseStudy) -> Result<(Vec<CaseRow>, Vec<SimResult>), StudyError> {
    let results: Vec<SimResult> = study
        .cases
        .iter()
        .map(|(name, sc)| {
            sc.run()
                .map_err(|e| StudyError::run(format!("case '{name}'"), e))
        })
        .collect::<Result<_, _>>()?;
    Ok((rows_of(study, &results), results))
}

fn rows_of(study: &CaseStudy, results: &[SimResult]) -> Vec<CaseRow> {
    let summaries: Vec<&Summary> = results.iter().map(|r| &r.summary).collect();
    let reference_net = summaries[study.reference].battery_net_energy_kwh;
    study
        .cases
        .iter()
        .zip(&summaries)
        .zip(&study.published)
        .map(|(((name, _), s), published)| {
            let j = |kwh: f64| kwh * 3.6e6;
            CaseRow {
                case: name.clone(),
                total_energy_j: j(s.battery_energy_out_kwh),
                recovered_energy_j: j(s.battery_energy_in_kwh),
                net_energy_j: j(s.battery_net_energy_kwh),
                max_power_w: s.max_battery_power_kw * 1e3,
                friction_brake_energy_j: j(s.friction_brake_energy_kwh),
                energy_wh_per_km: s.energy_wh_per_km,
                final_soc: s.final_soc,
                net_energy_change_pct: if reference_net != 0.0 {
                    100.0 * (s.battery_net_energy_kwh / reference_net - 1.0)
                } else {
                    0.0
                },
                max_speed_deficit_kmh: s.max_speed_deficit_kmh,
                distance_km: s.distance_km,
                soc_drop_pct: 100.0 * (s.initial_soc - s.final_soc),
                published: published.clone(),
            }
        })
        .collect()
}

/// Case-study rows as CSV.
pub fn cases_csv(rows: &[CaseRow]) -> String {
    use tractive_io::output::{Cell, CsvText};
    // The case, its figures (those a source may publish), then the comparisons.
    let header = std::iter::once("case")
        .chain(PUBLISHED_KEYS)
        .chain(["net_energy_change_pct", "max_speed_deficit_kmh"]);
    // The published figures any case gives, each beside the row's own.
    let published: Vec<&str> = PUBLISHED_KEYS
        .iter()
        .copied()
        .filter(|k| rows.iter().any(|r| r.published.contains_key(*k)))
        .collect();
    let names: Vec<String> = published.iter().map(|k| format!("published_{k}")).collect();
    let header: Vec<&str> = header.chain(names.iter().map(String::as_str)).collect();
    let mut out = CsvText::new(header, rows.len() * 200);
    // An empty cell where a figure does not apply.
    let cell = |x: Option<f64>| x.map_or(Cell::Empty, Cell::Num);
    for r in rows {
        out.row(
            std::iter::once(Cell::Text(&r.case))
                .chain(PUBLISHED_KEYS.iter().map(|k| cell(r.figure(k))))
                .chain([
                    Cell::Num(r.net_energy_change_pct),
                    cell(r.max_speed_deficit_kmh),
                ])
                .chain(published.iter().map(|k| cell(r.published.get(*k).copied()))),
        );
    }
    out.finish()
}

/// One signal the runs of a case study are overlaid by: seed 002's section
/// 3 draws each of them for its four roads together.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Signal {
    /// Its name in an [`Overlay`], with its unit.
    pub key: &'static str,
    /// The figure it is drawn in (`overlay_<figure>`).
    pub figure: &'static str,
    /// The panel's axis label, with its unit.
    pub label: &'static str,
    /// The time-series column it comes from.
    pub column: &'static str,
    /// The factor from the column's unit to the signal's.
    pub factor: f64,
    /// Summed over time (an energy from a power) rather than as recorded.
    pub cumulative: bool,
}

const fn signal(
    key: &'static str,
    figure: &'static str,
    label: &'static str,
    column: &'static str,
    factor: f64,
) -> Signal {
    Signal {
        key,
        figure,
        label,
        column,
        factor,
        cumulative: false,
    }
}

/// The overlaid signals, figure by figure: speed, acceleration, distance;
/// the battery's voltage, current, power, losses, energy and SOC; the
/// motor's speed, torque and power; coolant and motor temperature.
pub const SIGNALS: [Signal; 15] = [
    signal("speed_kmh", "speed", "speed (km/h)", "speed_kmh", 1.0),
    signal(
        "acceleration_mps2",
        "speed",
        "acceleration (m/s²)",
        "acceleration_mps2",
        1.0,
    ),
    signal("distance_km", "speed", "distance (km)", "distance_m", 1e-3),
    signal(
        "battery_voltage_v",
        "battery",
        "voltage (V)",
        "battery_voltage_v",
        1.0,
    ),
    signal(
        "battery_current_a",
        "battery",
        "current (A)",
        "battery_current_a",
        1.0,
    ),
    signal(
        "battery_power_kw",
        "battery",
        "power (kW)",
        "battery_power_w",
        1e-3,
    ),
    signal(
        "battery_loss_w",
        "battery",
        "losses (W)",
        "battery_loss_w",
        1.0,
    ),
    Signal {
        cumulative: true,
        ..signal(
            "battery_energy_kwh",
            "battery",
            "net energy out (kWh)",
            "battery_power_w",
            1.0 / 3.6e6,
        )
    },
    signal("soc_pct", "battery", "SOC (%)", "soc_pct", 1.0),
    signal(
        "motor_speed_rpm",
        "motor",
        "speed (rpm)",
        "motor_speed_rpm",
        1.0,
    ),
    signal(
        "motor_torque_nm",
        "motor",
        "torque (N m)",
        "motor_torque_nm",
        1.0,
    ),
    signal(
        "motor_power_kw",
        "motor",
        "mechanical power (kW)",
        "motor_mech_power_w",
        1e-3,
    ),
    signal(
        "coolant_temp_c",
        "cooling",
        "coolant (°C)",
        "coolant_temp_c",
        1.0,
    ),
    signal("motor_temp_c", "cooling", "motor (°C)", "motor_temp_c", 1.0),
    signal(
        "aux_power_w",
        "cooling",
        "auxiliary loads (W)",
        "aux_power_w",
        1.0,
    ),
];

/// A case's run as the overlays draw it: its times and each signal of
/// [`SIGNALS`] the run has, thinned to at most a given number of points.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Overlay {
    /// The case's name.
    pub case: String,
    /// s.
    pub time_s: Vec<f64>,
    /// By [`Signal::key`], in its unit.
    pub signals: BTreeMap<&'static str, Vec<f64>>,
}

/// Each case's run as [`Overlay`]s, every `k`-th row (and the last) so
/// that none has more than `max_points` points (at least 2).
pub fn overlays(study: &CaseStudy, results: &[SimResult], max_points: usize) -> Vec<Overlay> {
    study
        .cases
        .iter()
        .zip(results)
        .filter_map(|((name, _), r)| {
            let ts = r.timeseries.as_ref()?;
            Some(overlay_of(name, ts, max_points.max(2)))
        })
        .collect()
}

fn overlay_of(case: &str, ts: &TimeSeries, max_points: usize) -> Overlay {
    let time = ts.column("time_s").unwrap_or_default();
    let n = time.len();
    let every = n.div_ceil(max_points).max(1);
    let keep: Vec<usize> = (0..n).filter(|k| k % every == 0 || *k + 1 == n).collect();
    let thin = |v: &[f64]| keep.iter().map(|&k| v[k]).collect::<Vec<f64>>();
    let mut signals = BTreeMap::new();
    for s in &SIGNALS {
        let Some(column) = ts.column(s.column) else {
            continue;
        };
        let values: Vec<f64> = if s.cumulative {
            cumulative(&time, &column)
        } else {
            column
        }
        .iter()
        .map(|x| x * s.factor)
        .collect();
        signals.insert(s.key, thin(&values));
    }
    Overlay {
        case: case.to_string(),
        time_s: thin(&time),
        signals,
    }
}
