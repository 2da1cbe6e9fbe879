//! Import NREL FASTSim 3 battery-electric vehicle files (YAML) as tractive
//! vehicles, so a user switching tools brings their vehicles along and both
//! tools can be run on the same description.
//!
//! What maps to what (FASTSim key -> tractive key):
//!
//! | FASTSim | tractive |
//! |---|---|
//! | `mass_kilograms` (everything, cargo included) | `mass_kg` (`payload_kg` 0) |
//! | `chassis.drag_coef`, `frontal_area_square_meters` | `road_load` physical `cd`, `frontal_area_m2` |
//! | `chassis.wheel_rr_coef` | `crr`, scaled by 9.8 / 9.80665 (FASTSim's g is 9.8) |
//! | `wheel_inertia_kilogram_square_meters` x `num_wheels` | `rotating_inertia` components |
//! | `wheel_radius_meters` | `wheel_radius_m` (gear ratio 1: the motor turns with the wheels) |
//! | `wheel_fric_coef` x `drive_axle_weight_frac` x m g r | the motor's torque limit: FASTSim's traction limit, static |
//! | `transmission.eff_interp` | `driveline.efficiency` |
//! | `em.pwr_out_max_watts`, `em.eff_interp_achieved` | motor `power_fraction_efficiency` (linear or step) |
//! | `res.energy_capacity_joules` | a flat-OCV Rint pack of the same energy |
//! | `res.eff_interp` Constant | the cells' one-way `efficiency`, resistance negligible |
//! | `res.eff_interp` CRateTemperature | approximated: efficiency and resistance fitted over C-rate at the pack's starting temperature (listed) |
//! | `res.min_soc`, `max_soc` | `soc_min`, `soc_max`, `regen.max_soc`; the run starts at `max_soc` as FASTSim's does |
//! | `res.pwr_out_max_watts` | pack discharge and charge power limits |
//! | `pwr_aux_base_watts` | one constant aux load |
//!
//! Everything else with a value (cabin, HVAC, the pack's thermal model, weight
//! transfer) is listed as not imported; run-time state (`state`, `history`,
//! `save_interval`) is skipped. FASTSim's drag uses air at 22 C and 180 m
//! ([`FASTSIM_AIR_DENSITY`]); give that as the environment's
//! `air_density_kg_m3` for the same conditions.

use std::cell::RefCell;
use std::collections::BTreeSet;
use std::fmt::Write as _;

use tractive_core::VehicleParams;
use yaml_rust2::{Yaml, YamlLoader};

/// FASTSim's gravitational acceleration, m/s^2.
pub const FASTSIM_G: f64 = 9.8;

/// The air density FASTSim's drag uses by default, kg/m^3: its NASA formula
/// (`get_density_air`) at 22 C and 180 m, p = 101.29 kPa ((T_std + 273.15) /
/// 288.08)^5.256 with T_std = 15.04 - 0.00649 h, over 287 J/(kg K) x 295.15 K.
pub const FASTSIM_AIR_DENSITY: f64 = 1.172_848;

/// Cells in series of the imported pack, at a flat 3.7 V: any count gives the
/// same energy; this one gives a familiar 355 V.
const CELLS: u32 = 96;
const CELL_OCV_V: f64 = 3.7;
/// The resistance used when FASTSim's battery has no resistive loss (its
/// efficiency is constant), ohm per cell: the smallest tractive accepts.
const NEGLIGIBLE_OHM: f64 = 1e-7;

/// A FASTSim vehicle turned into a tractive vehicle file.
#[derive(Debug, Clone)]
pub struct Imported {
    /// The vehicle file (TOML, with comments saying where each value came from).
    pub toml: String,
    /// The same, parsed and validated.
    pub vehicle: VehicleParams,
    /// FASTSim keys with values that were not imported, with the reason.
    pub not_imported: Vec<String>,
    /// What was imported only approximately, and how.
    pub approximated: Vec<String>,
}

/// A file that cannot be imported: where, which key, and why.
pub type ImportError = crate::locate::LocatedError;

/// Read a FASTSim 3 vehicle file from disk.
pub fn import_file(path: &std::path::Path) -> Result<Imported, ImportError> {
    let file = path.display().to_string();
    let text = crate::files::read_text(path)?;
    import_str(&file, &text)
}

/// The most YAML nodes a vehicle file may expand to, aliases counted at
/// their expanded size (a FASTSim vehicle has about 300; an "alias bomb"
/// of nested aliases expands exponentially and is refused before it is
/// built).
pub const MAX_YAML_NODES: usize = 1_000_000;

/// Counts the nodes the YAML text expands to, each alias at the size of
/// the node it refers to, stopping at the first that passes the limit.
#[derive(Default)]
struct NodeCount {
    /// (anchor of the open collection, nodes in it so far).
    open: Vec<(usize, usize)>,
    anchored: std::collections::HashMap<usize, usize>,
    total: usize,
    over_at: Option<yaml_rust2::scanner::Marker>,
}

impl NodeCount {
    fn add(&mut self, nodes: usize, mark: yaml_rust2::scanner::Marker) {
        match self.open.last_mut() {
            Some((_, n)) => *n = n.saturating_add(nodes),
            None => self.total = self.total.saturating_add(nodes),
        }
        let inner: usize = self
            .open
            .iter()
            .map(|(_, n)| *n)
            .fold(0, usize::saturating_add);
        if self.over_at.is_none() && self.total.saturating_add(inner) > MAX_YAML_NODES {
            self.over_at = Some(mark);
        }
    }
}

impl yaml_rust2::parser::MarkedEventReceiver for NodeCount {
    fn on_event(&mut self, ev: yaml_rust2::Event, mark: yaml_rust2::scanner::Marker) {
        use yaml_rust2::Event;
        match ev {
            Event::Scalar(_, _, anchor, _) => {
                if anchor > 0 {
                    self.anchored.insert(anchor, 1);
                }
                self.add(1, mark);
            }
            Event::SequenceStart(anchor, _) | Event::MappingStart(anchor, _) => {
                self.open.push((anchor, 1));
            }
            Event::SequenceEnd | Event::MappingEnd => {
                if let Some((anchor, n)) = self.open.pop() {
                    if anchor > 0 {
                        self.anchored.insert(anchor, n);
                    }
                    self.add(n, mark);
                }
            }
            Event::Alias(anchor) => {
                let n = self.anchored.get(&anchor).copied().unwrap_or(1);
                self.add(n, mark);
            }
            _ => {}
        }
    }
}

/// Import a FASTSim 3 vehicle given as YAML text; `file` names it in errors
/// and in the vehicle file's header.
pub fn import_str(file: &str, text: &str) -> Result<Imported, ImportError> {
    let mut count = NodeCount::default();
    let scanned = yaml_rust2::parser::Parser::new_from_str(text).load(&mut count, true);
    if let (Ok(()), Some(mark)) = (scanned, count.over_at) {
        return Err(ImportError {
            file: file.to_string(),
            line: Some(mark.line()),
            column: Some(mark.col() + 1),
            field: None,
            message: format!(
                "the YAML expands to more than {MAX_YAML_NODES} nodes (aliases counted expanded); a FASTSim vehicle has a few hundred"
            ),
        });
    }
    let docs = YamlLoader::load_from_str(text).map_err(|e| ImportError {
        file: file.to_string(),
        line: Some(e.marker().line()),
        column: Some(e.marker().col() + 1),
        field: None,
        message: format!("not valid YAML: {}", e.info()),
    })?;
    let Some(root) = docs.first() else {
        return Err(ImportError::plain(
            file,
            "empty file; expected a FASTSim 3 vehicle",
        ));
    };
    let r = Reader {
        file,
        root,
        used: RefCell::default(),
    };
    let mut out = Builder::default();
    read_vehicle(&r, &mut out)?;
    let not_imported = r.not_imported();
    let toml = out.finish(file, &r, &not_imported);
    let vehicle: VehicleParams = toml::from_str(&toml).map_err(|e| r.err("", e.to_string()))?;
    vehicle
        .validate()
        .map_err(|e| r.err("", format!("the imported vehicle is not valid: {e}")))?;
    Ok(Imported {
        toml,
        vehicle,
        not_imported,
        approximated: out.approximated,
    })
}

/// The vehicle file's text, key by key, and what had to be approximated.
#[derive(Default)]
struct Builder {
    body: String,
    approximated: Vec<String>,
}

impl Builder {
    fn line(&mut self, s: impl AsRef<str>) {
        self.body.push_str(s.as_ref());
        self.body.push('\n');
    }

    fn finish(&self, file: &str, r: &Reader, not_imported: &[String]) -> String {
        let mut head = String::new();
        let name = r.text("name").unwrap_or_default();
        let _ = writeln!(
            head,
            "# {name}: imported from the FASTSim 3 vehicle file {file}"
        );
        let _ = writeln!(
            head,
            "# by `tractive import fastsim`. FASTSim's drag uses air at 22 C and 180 m:"
        );
        let _ = writeln!(
            head,
            "# for the same conditions set [environment] air_density_kg_m3 = {FASTSIM_AIR_DENSITY}."
        );
        for (title, list) in [
            ("Approximated", &self.approximated[..]),
            ("Not imported", not_imported),
        ] {
            if !list.is_empty() {
                let _ = writeln!(head, "# {title}:");
                for item in list {
                    let _ = writeln!(head, "#   - {item}");
                }
            }
        }
        head + &self.body
    }
}

fn read_vehicle(r: &Reader, out: &mut Builder) -> Result<(), ImportError> {
    let name = r.text("name").unwrap_or_else(|| "fastsim_vehicle".into());
    for meta in [
        "year",
        "make",
        "model",
        "trim",
        "doc",
        "min_fastsim_version",
    ] {
        r.mark(meta);
    }
    let bev = "pt_type.BEV";
    if r.node(bev).is_none() {
        let found = match r.node("pt_type") {
            Some(Yaml::Hash(h)) => h
                .keys()
                .filter_map(Yaml::as_str)
                .collect::<Vec<_>>()
                .join(", "),
            _ => "none".into(),
        };
        return Err(r.err(
            "pt_type",
            format!(
                "tractive imports battery-electric vehicles (pt_type BEV); this file has {found}"
            ),
        ));
    }
    let mass = r.num(
        "mass_kilograms",
        "the vehicle's mass; tractive does not add up component masses",
    )?;
    for superseded in [
        "chassis.mass_kilograms",
        "chassis.glider_mass_kilograms",
        "chassis.cargo_mass_kilograms",
        "pt_type.BEV.mass_kilograms",
        "pt_type.BEV.res.mass_kilograms",
        "pt_type.BEV.res.specific_energy_joules_per_kilogram",
        "pt_type.BEV.em.mass_kilograms",
        "pt_type.BEV.em.specific_pwr_watts_per_kilogram",
        "pt_type.BEV.transmission.mass_kilograms",
    ] {
        // FASTSim too takes the vehicle's mass over its parts' when it is given.
        r.mark(superseded);
    }
    let radius = r.num("chassis.wheel_radius_meters", "the wheel radius")?;
    let inertia = r.num(
        "chassis.wheel_inertia_kilogram_square_meters",
        "the inertia of one wheel",
    )?;
    let wheels = r.num("chassis.num_wheels", "the number of wheels")?;
    let cd = r.num("chassis.drag_coef", "the drag coefficient")?;
    let area = r.num("chassis.frontal_area_square_meters", "the frontal area")?;
    let crr = r.num(
        "chassis.wheel_rr_coef",
        "the rolling-resistance coefficient",
    )?;
    let mu = r.num("chassis.wheel_fric_coef", "the tyre friction coefficient")?;
    let axle = r.num(
        "chassis.drive_axle_weight_frac",
        "the drive axle's share of the weight",
    )?;
    let aux = r.opt_num("pwr_aux_base_watts")?.unwrap_or(0.0);

    let res = format!("{bev}.res");
    let capacity_j = r.num(
        &format!("{res}.energy_capacity_joules"),
        "the battery's energy",
    )?;
    let min_soc = r.opt_num(&format!("{res}.min_soc"))?.unwrap_or(0.0);
    let max_soc = r.opt_num(&format!("{res}.max_soc"))?.unwrap_or(1.0);
    let res_power = r.opt_num(&format!("{res}.pwr_out_max_watts"))?;
    let cell = read_battery_efficiency(r, &res, capacity_j, out)?;

    let em = format!("{bev}.em");
    let em_power = r.num(
        &format!("{em}.pwr_out_max_watts"),
        "the machine's rated output",
    )?;
    let (fractions, efficiencies, interpolation) = read_em_curve(r, &em)?;
    // FASTSim derives this from the curve above, over input power.
    r.mark(&format!("{em}.eff_interp_at_max_input"));
    let gear_eff = read_constant(
        r,
        &format!("{bev}.transmission.eff_interp"),
        "the transmission efficiency",
    )?;

    // FASTSim's traction limit, mu x drive-axle weight, as a torque limit at
    // the wheels (gear ratio 1); its power limit does the rest.
    let traction_torque = mu * axle * mass * FASTSIM_G * radius;
    let top_speed_rpm = 250.0 / 3.6 / radius * 60.0 / std::f64::consts::TAU;
    let capacity_ah = capacity_j / (f64::from(CELLS) * CELL_OCV_V * 3600.0);

    out.line(format!("name = {}", toml_str(&slug(&name))));
    out.line(format!(
        "description = {}",
        toml_str(&format!("{name} (imported from FASTSim 3)"))
    ));
    out.line(format!(
        "mass_kg = {mass:?}          # mass_kilograms, cargo included"
    ));
    out.line("payload_kg = 0.0");
    out.line(format!("wheel_radius_m = {radius}"));
    out.line("");
    out.line("[rotating_inertia]");
    out.line("kind = \"components\"");
    out.line(format!(
        "wheels_kg_m2 = {}   # {wheels} wheels x {inertia} kg m^2",
        wheels * inertia
    ));
    out.line("");
    out.line("[road_load]");
    out.line("kind = \"physical\"");
    out.line(format!(
        "crr = {}   # wheel_rr_coef {crr} x 9.8 / 9.80665: FASTSim's g is 9.8",
        crr * FASTSIM_G / tractive_core::util::units::G
    ));
    out.line(format!("cd = {cd}"));
    out.line(format!("frontal_area_m2 = {area}"));
    out.line("");
    out.line("[driveline]");
    out.line("gear_ratio = 1.0   # FASTSim models the machine by power; it turns with the wheels");
    out.line(format!("efficiency = {gear_eff}"));
    out.line("");
    out.line("[motor]");
    out.line(format!(
        "peak_torque_nm = {traction_torque:.1}   # FASTSim's traction limit: {mu} x {axle} x m g r"
    ));
    out.line(format!("peak_power_kw = {:?}", em_power / 1e3));
    out.line(format!(
        "max_speed_rpm = {top_speed_rpm:.0}   # 250 km/h: FASTSim sets none"
    ));
    out.line("inverter_efficiency = 1.0   # within FASTSim's machine curve");
    out.line("");
    out.line("[motor.losses]");
    out.line("kind = \"power_fraction_efficiency\"");
    out.line(format!("reference_power_kw = {:?}", em_power / 1e3));
    out.line(format!("power_fraction = {}", toml_list(&fractions)));
    out.line(format!("efficiency = {}", toml_list(&efficiencies)));
    if interpolation == "step" {
        out.line("interpolation = \"step\"   # FASTSim: Step Lower");
    }
    // Measured from FASTSim 3.1.0's history: generating, its machine's
    // efficiency is the curve's first value at any power (it reads the curve
    // at the signed, negative, fraction).
    out.line(format!(
        "generating_efficiency = {:?}   # FASTSim 3.1.0 generates at its curve's first value",
        efficiencies[0]
    ));
    out.line("");
    out.line("[battery]");
    out.line(format!("cells_in_series = {CELLS}   # a flat {CELL_OCV_V} V per cell: SOC is energy, as in FASTSim"));
    out.line("cells_in_parallel = 1");
    out.line(format!(
        "cell_capacity_ah = {capacity_ah}   # {} kWh",
        capacity_j / 3.6e6
    ));
    out.line("cell_min_voltage_v = 2.0");
    out.line("cell_max_voltage_v = 4.5");
    out.line(format!(
        "initial_soc = {max_soc}   # FASTSim starts a BEV full (max_soc)"
    ));
    out.line(format!("soc_min = {min_soc}"));
    out.line(format!("soc_max = {max_soc}"));
    if let Some(p) = res_power {
        out.line(format!("max_discharge_power_kw = {}", p / 1e3));
        out.line(format!("max_charge_power_kw = {}", p / 1e3));
    }
    out.line("");
    out.line("[battery.cell]");
    out.line("model = \"rint\"");
    out.line(format!("r_discharge_ohm = {}", cell.r_ohm));
    out.line(format!("r_charge_ohm = {}", cell.r_ohm));
    out.line(format!("efficiency = {}", cell.efficiency));
    out.line("");
    out.line("[battery.cell.ocv]");
    out.line("soc = [0.0, 1.0]");
    out.line(format!("voltage_v = [{CELL_OCV_V}, {CELL_OCV_V}]"));
    out.line("");
    out.line("[regen]");
    out.line("enabled = true");
    out.line(format!("max_soc = {max_soc}"));
    out.line("fraction = 1.0   # FASTSim's BEV brakes with the machine as far as it can");
    out.line("fade_start_kmh = 0.0");
    out.line("fade_end_kmh = 0.0");
    if aux > 0.0 {
        out.line("");
        out.line("[[aux_loads]]");
        out.line("name = \"base_aux\"   # pwr_aux_base_watts");
        out.line(format!("power_w = {aux:?}"));
    }
    Ok(())
}

/// The imported cell: resistance per cell and one-way efficiency.
struct Cell {
    r_ohm: f64,
    efficiency: f64,
}

fn read_battery_efficiency(
    r: &Reader,
    res: &str,
    capacity_j: f64,
    out: &mut Builder,
) -> Result<Cell, ImportError> {
    let path = format!("{res}.eff_interp");
    if let Some(eta) = r.opt_num(&format!("{path}.Constant"))? {
        return Ok(Cell {
            r_ohm: NEGLIGIBLE_OHM,
            efficiency: eta,
        });
    }
    let table = format!("{path}.CRateTemperature.data");
    if r.node(&table).is_none() {
        let found = r
            .node(&path)
            .map(describe)
            .unwrap_or_else(|| "nothing".into());
        return Err(r.err(
            &path,
            format!("expected Constant or CRateTemperature, found {found}"),
        ));
    }
    r.mark(&format!("{path}.CRateTemperature"));
    let c_rates = r.num_list(&format!("{table}.grid.0"))?;
    let temps_c = r.num_list(&format!("{table}.grid.1"))?;
    let rows = r.num_rows(&format!("{table}.values"))?;
    if rows.len() != c_rates.len() || rows.iter().any(|row| row.len() != temps_c.len()) {
        return Err(r.err(
            &format!("{table}.values"),
            format!(
                "expected {} rows (C-rates) of {} values (temperatures)",
                c_rates.len(),
                temps_c.len()
            ),
        ));
    }
    // Read without marking: it is run-time state, skipped from the listing anyway.
    let start_k = r
        .node(&format!(
            "{res}.thrml.RESLumpedThermal.state.temperature_kelvin"
        ))
        .and_then(number)
        .unwrap_or(295.15);
    let start_c = start_k - 273.15;
    // Efficiency over C-rate at the starting temperature; then loss = a + k |c|,
    // which is a one-way efficiency 1 - a and a resistance k V / Q (Ah).
    let points: Vec<(f64, f64)> = c_rates
        .iter()
        .zip(&rows)
        .filter(|(c, _)| c.abs() > 0.0 && c.abs() <= 2.0)
        .map(|(c, row)| {
            (
                c.abs(),
                1.0 - tractive_core::util::interp::lerp_table(&temps_c, row, start_c),
            )
        })
        .collect();
    if points.len() < 2 {
        return Err(r.err(
            &format!("{table}.grid.0"),
            "needs at least two C-rates within +-2 C to fit a resistance".into(),
        ));
    }
    let (a, k) = fit_line(&points);
    let worst = points
        .iter()
        .map(|(c, loss)| (loss - a - k * c).abs())
        .fold(0.0, f64::max);
    let pack_v = f64::from(CELLS) * CELL_OCV_V;
    let capacity_ah = capacity_j / (pack_v * 3600.0);
    let r_cell = (k.max(0.0) * pack_v / capacity_ah / f64::from(CELLS)).max(NEGLIGIBLE_OHM);
    let efficiency = (1.0 - a).clamp(0.5, 1.0);
    out.approximated.push(format!(
        "{path}: efficiency over C-rate and temperature ({} x {} table) fitted at {start_c:.1} C over |C| <= 2 as one-way efficiency {efficiency:.5} and {r_cell:.3e} ohm per cell (largest misfit {:.2} % of energy)",
        c_rates.len(),
        temps_c.len(),
        worst * 100.0
    ));
    Ok(Cell {
        r_ohm: r_cell,
        efficiency,
    })
}

/// Least squares y = a + k x.
fn fit_line(points: &[(f64, f64)]) -> (f64, f64) {
    let n = points.len() as f64;
    let (sx, sy) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
    let (mx, my) = (sx / n, sy / n);
    let (sxy, sxx) = points.iter().fold((0.0, 0.0), |(a, b), (x, y)| {
        (a + (x - mx) * (y - my), b + (x - mx) * (x - mx))
    });
    let k = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    (my - k * mx, k)
}

fn read_em_curve(r: &Reader, em: &str) -> Result<(Vec<f64>, Vec<f64>, &'static str), ImportError> {
    let curve = format!("{em}.eff_interp_achieved");
    let fractions = r.num_list(&format!("{curve}.data.grid.0"))?;
    let efficiencies = r.num_list(&format!("{curve}.data.values"))?;
    if fractions.len() != efficiencies.len() {
        return Err(r.err(
            &format!("{curve}.data.values"),
            format!(
                "{} values for {} grid points",
                efficiencies.len(),
                fractions.len()
            ),
        ));
    }
    r.mark(&format!("{curve}.extrapolate"));
    let strategy_path = format!("{curve}.strategy");
    let interpolation = match r.node(&strategy_path) {
        Some(Yaml::String(s)) if s == "Linear" => "linear",
        Some(Yaml::Hash(h))
            if h.get(&Yaml::String("Step".into())).and_then(Yaml::as_str) == Some("Lower") =>
        {
            "step"
        }
        None => "linear",
        Some(other) => {
            return Err(r.err(
                &strategy_path,
                format!(
                    "tractive reads Linear or Step: Lower, found {}",
                    describe(other)
                ),
            ))
        }
    };
    r.mark(&strategy_path);
    Ok((fractions, efficiencies, interpolation))
}

/// A number, or `Constant: number`.
fn read_constant(r: &Reader, path: &str, what: &str) -> Result<f64, ImportError> {
    match r.opt_num(&format!("{path}.Constant"))? {
        Some(x) => Ok(x),
        None => r.num(path, what),
    }
}

/// The YAML tree, with the keys read so far (to list the rest).
struct Reader<'a> {
    file: &'a str,
    root: &'a Yaml,
    used: RefCell<BTreeSet<String>>,
}

impl Reader<'_> {
    fn err(&self, field: &str, message: String) -> ImportError {
        ImportError {
            file: self.file.to_string(),
            line: None,
            column: None,
            field: (!field.is_empty()).then(|| field.to_string()),
            message,
        }
    }

    fn mark(&self, path: &str) {
        self.used.borrow_mut().insert(path.to_string());
    }

    /// The value at a dotted path (list items by index); none when absent,
    /// `~` or FASTSim's `None`.
    fn node(&self, path: &str) -> Option<&Yaml> {
        let mut at = self.root;
        for key in path.split('.') {
            at = match at {
                Yaml::Hash(h) => h.get(&Yaml::String(key.to_string()))?,
                Yaml::Array(a) => a.get(key.parse::<usize>().ok()?)?,
                _ => return None,
            };
        }
        (!is_absent(at)).then_some(at)
    }

    fn text(&self, path: &str) -> Option<String> {
        self.mark(path);
        self.node(path).and_then(|y| match y {
            Yaml::String(s) => Some(s.clone()),
            Yaml::Integer(i) => Some(i.to_string()),
            _ => None,
        })
    }

    fn opt_num(&self, path: &str) -> Result<Option<f64>, ImportError> {
        self.mark(path);
        match self.node(path) {
            None => Ok(None),
            Some(y) => number(y)
                .map(Some)
                .ok_or_else(|| self.err(path, format!("expected a number, found {}", describe(y)))),
        }
    }

    fn num(&self, path: &str, what: &str) -> Result<f64, ImportError> {
        self.opt_num(path)?
            .ok_or_else(|| self.err(path, format!("missing: {what} is needed")))
    }

    fn num_list(&self, path: &str) -> Result<Vec<f64>, ImportError> {
        self.mark(path);
        let Some(Yaml::Array(items)) = self.node(path) else {
            return Err(self.err(path, "missing or not a list of numbers".into()));
        };
        items
            .iter()
            .enumerate()
            .map(|(i, y)| {
                number(y).ok_or_else(|| {
                    self.err(
                        &format!("{path}.{i}"),
                        format!("expected a number, found {}", describe(y)),
                    )
                })
            })
            .collect()
    }

    fn num_rows(&self, path: &str) -> Result<Vec<Vec<f64>>, ImportError> {
        self.mark(path);
        let Some(Yaml::Array(rows)) = self.node(path) else {
            return Err(self.err(path, "missing or not a list of lists".into()));
        };
        (0..rows.len())
            .map(|i| self.num_list(&format!("{path}.{i}")))
            .collect()
    }

    /// Every key with a value that nothing read, with why it is not imported.
    fn not_imported(&self) -> Vec<String> {
        let used = self.used.borrow();
        let mut out = Vec::new();
        collect_unread(self.root, "", &used, &mut out);
        out
    }
}

/// Keys under which a FASTSim file holds run-time state, not the vehicle.
const RUN_STATE: [&str; 3] = ["state", "history", "save_interval"];

fn collect_unread(node: &Yaml, path: &str, used: &BTreeSet<String>, out: &mut Vec<String>) {
    if is_absent(node) || RUN_STATE.iter().any(|k| path.rsplit('.').next() == Some(k)) {
        return;
    }
    let covered = used.iter().any(|u| {
        path == u
            || path
                .strip_prefix(u.as_str())
                .is_some_and(|rest| rest.starts_with('.'))
    });
    if covered {
        return;
    }
    let parent_of_used = used.iter().any(|u| {
        path.is_empty()
            || u.strip_prefix(path)
                .is_some_and(|rest| rest.starts_with('.'))
    });
    let child = |key: String| {
        if path.is_empty() {
            key
        } else {
            format!("{path}.{key}")
        }
    };
    match node {
        Yaml::Hash(h) if parent_of_used => {
            for (k, v) in h {
                let key = k
                    .as_str()
                    .map(str::to_string)
                    .unwrap_or_else(|| describe(k));
                collect_unread(v, &child(key), used, out);
            }
        }
        Yaml::Array(items) if parent_of_used => {
            for (i, v) in items.iter().enumerate() {
                collect_unread(v, &child(i.to_string()), used, out);
            }
        }
        _ => out.push(format!("{path} ({})", why_not(path))),
    }
}

/// Why a FASTSim key is not imported.
fn why_not(path: &str) -> &'static str {
    let last = path.rsplit('.').next().unwrap_or(path);
    if path.starts_with("cabin") || path.starts_with("hvac") {
        "FASTSim's cabin and HVAC model; describe the cabin in tractive's [cabin]"
    } else if path.ends_with("res.thrml") || path.contains(".thrml") {
        "FASTSim's thermal model; tractive's pack temperature is [battery.thermal]"
    } else if matches!(
        last,
        "cg_height_meters" | "wheel_base_meters" | "drive_type"
    ) {
        "weight transfer; the traction limit uses drive_axle_weight_frac statically"
    } else if last == "tire_code" {
        "FASTSim derives the wheel radius from it; wheel_radius_meters is used"
    } else {
        "not modelled by tractive"
    }
}

fn is_absent(y: &Yaml) -> bool {
    matches!(y, Yaml::Null | Yaml::BadValue) || y.as_str() == Some("None")
}

fn number(y: &Yaml) -> Option<f64> {
    match y {
        Yaml::Real(_) => y.as_f64(),
        Yaml::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

fn describe(y: &Yaml) -> String {
    match y {
        Yaml::Real(s) | Yaml::String(s) => format!("`{s}`"),
        Yaml::Integer(i) => format!("`{i}`"),
        Yaml::Boolean(b) => format!("`{b}`"),
        Yaml::Array(a) => format!("a list of {}", a.len()),
        Yaml::Hash(h) => {
            let keys: Vec<&str> = h.keys().filter_map(Yaml::as_str).collect();
            format!("a table with {}", keys.join(", "))
        }
        _ => "nothing".into(),
    }
}

/// A preset-style identifier: lower case, words joined by `_`.
fn slug(name: &str) -> String {
    let mut s = String::new();
    for ch in name.chars() {
        if ch.is_ascii_alphanumeric() {
            s.push(ch.to_ascii_lowercase());
        } else if !s.ends_with('_') && !s.is_empty() {
            s.push('_');
        }
    }
    s.trim_end_matches('_').to_string()
}

fn toml_str(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

fn toml_list(xs: &[f64]) -> String {
    let items: Vec<String> = xs.iter().map(|x| format!("{x:?}")).collect();
    format!("[{}]", items.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fastsim_air_density_is_its_formula_at_22_c_and_180_m() {
        let t_std = 15.04 - 0.00649 * 180.0 + 273.15;
        let p = 101.29e3 * (t_std / 288.08_f64).powf(5.256);
        let rho = p / (287.0 * 295.15);
        assert!((rho - FASTSIM_AIR_DENSITY).abs() < 1e-6, "{rho}");
    }

    #[test]
    fn a_line_fit_recovers_its_line() {
        let (a, k) = fit_line(&[(0.5, 0.02), (1.0, 0.03), (2.0, 0.05)]);
        assert!((a - 0.01).abs() < 1e-12 && (k - 0.02).abs() < 1e-12);
    }

    #[test]
    fn slugs() {
        assert_eq!(slug("2022 Tesla Model 3 RWD"), "2022_tesla_model_3_rwd");
        assert_eq!(slug("  Zoe ZE50 (R135) "), "zoe_ze50_r135");
    }
}
