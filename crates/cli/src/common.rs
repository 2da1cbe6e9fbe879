//! What several subcommands share: reading scenarios and files, the output
//! policy, and the sections and figures the CLI writes.

#[allow(unused_imports)]
use std::fmt::Write as _;
use std::path::PathBuf;

use tractive_io::{output, Overrides};

use crate::report::{name_of, or_na};

/// The scenario file, or the bundled default scenario, as a source.
pub(crate) fn source(path: Option<&std::path::Path>) -> tractive_io::scenario::Source<'_> {
    path.map_or(
        tractive_io::scenario::Source::Default,
        tractive_io::scenario::Source::File,
    )
}

impl crate::args::ScenarioArgs {
    /// What these options change in the scenario: its vehicle, and `cycle`
    /// (a command's own option) its cycle.
    pub(crate) fn overrides(&self, cycle: Option<String>) -> Overrides {
        Overrides {
            vehicle: self.vehicle.clone(),
            cycle,
            ..Default::default()
        }
    }

    /// The scenario these options name, loaded with their vehicle and `cycle`.
    pub(crate) fn load(&self, cycle: Option<String>) -> anyhow::Result<tractive_io::Scenario> {
        load_scenario(self.scenario.as_deref(), &self.overrides(cycle))
    }
}

/// The scenario file, or the bundled default scenario, with the overrides applied.
pub(crate) fn load_scenario(
    path: Option<&std::path::Path>,
    overrides: &Overrides,
) -> anyhow::Result<tractive_io::scenario::Scenario> {
    let sc = tractive_io::scenario::Loader::reading_any(overrides).load(source(path), &[])?;
    for w in &sc.warnings {
        eprintln!("warning: {w}");
    }
    Ok(sc)
}

/// A scenario file read (with its label for errors, and its folder
/// anchoring its relative paths), or the bundled default scenario.
pub(crate) fn scenario_document(
    path: Option<&std::path::Path>,
) -> anyhow::Result<tractive_io::scenario::Document> {
    Ok(tractive_io::scenario::Loader::reading_any(&Overrides::default()).document(source(path))?)
}

/// The worker threads of a batch (`--threads N`, 1 to 1024; all cores
/// when not given).
pub(crate) fn worker_pool(threads: Option<usize>) -> anyhow::Result<rayon::ThreadPool> {
    if let Some(n) = threads {
        if n == 0 || n > 1024 {
            return Err(anyhow::anyhow!(
                "--threads {n} is out of range; allowed 1 to 1024"
            ));
        }
    }
    Ok(rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()?)
}

/// A setting's error as its command-line option's: `grade_pct` is `--grade-pct`.
pub(crate) fn flag(e: tractive_core::util::check::ParamError) -> anyhow::Error {
    anyhow::anyhow!("--{} {}", e.field.replace('_', "-"), e.message)
}

/// `tractive range --ambient-c ...`: the range test at each ambient
/// temperature (run in parallel), as a table, JSON or CSV.
pub(crate) fn range_by_ambient(
    out: &mut String,
    sc: &tractive_io::Scenario,
    (parts, what, trace_miss_kmh): (&[&tractive_core::Cycle], &str, f64),
    ambient_c: &[f64],
    (out_file, policy): (Option<PathBuf>, output::Overwrite),
    json: bool,
) -> anyhow::Result<()> {
    use tractive_studies::range;
    for &c in ambient_c {
        range::check_ambient(c).map_err(flag)?;
    }
    let rows = range::by_ambient(sc, parts, trace_miss_kmh, ambient_c)?;
    let change = |r: &range::AmbientRange| r.range_change_pct.unwrap_or(f64::NAN);
    if let Some(path) = &out_file {
        let csv = output::table_csv(
            &[
                "ambient_c",
                "range_km",
                "consumption_wh_per_km",
                "energy_used_kwh",
                "hvac_energy_kwh",
                "hvac_share_pct",
                "range_change_vs_20c_pct",
            ],
            rows.iter().map(|a| {
                let r = &a.range;
                [
                    a.ambient_c,
                    r.range_km,
                    r.consumption_wh_per_km.unwrap_or(f64::NAN),
                    r.energy_used_kwh,
                    r.hvac_energy_kwh,
                    a.hvac_share_pct,
                    change(a),
                ]
            }),
        );
        output::write_file(path, csv.as_bytes(), &policy)?;
    }
    if json {
        out.push_str(&json_text(&rows)?);
        return Ok(());
    }
    say!(
        out,
        "{} range on {what} by ambient temperature{}",
        sc.vehicle.name,
        if sc.vehicle.cabin.is_some() {
            ", cabin held at its set-point"
        } else {
            " (no cabin model: no HVAC load)"
        }
    );
    say!(
        out,
        "{:>10} {:>10} {:>8} {:>10} {:>10} {:>10}  ended",
        "ambient_C",
        "range_km",
        "Wh/km",
        "hvac_kWh",
        "hvac_%",
        "vs_20C_%"
    );
    for a in &rows {
        let r = &a.range;
        say!(
            out,
            "{:>10.1} {:>10.1} {:>8} {:>10.2} {:>10.1} {:>10}  {}",
            a.ambient_c,
            r.range_km,
            or_na(r.consumption_wh_per_km, |x| format!("{x:.1}")),
            r.hvac_energy_kwh,
            a.hvac_share_pct,
            a.range_change_pct
                .map_or("-".to_string(), |x| format!("{x:+.1}")),
            name_of(&r.end)
        );
    }
    if let Some(path) = &out_file {
        say!(out, "wrote {}", path.display());
    }
    Ok(())
}

/// A machine's steady-state map as a `[vehicle.motor]` section: the
/// envelope as peak torque, peak power and top speed, and the efficiency map
/// with cells beyond the envelope holding the nearest value below them.
pub(crate) fn machine_map_section(
    file: &str,
    machine: &tractive_io::machine::MachineFile,
    map: &tractive_core::components::machine::dc_machine::MachineMap,
    motor: &tractive_core::components::motor::MotorParams,
) -> anyhow::Result<String> {
    let rpm = tractive_core::util::units::RPM_PER_RAD_S;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Steady-state map of {file} by `tractive motor map`: {}.",
        machine.machine.limits_text(machine.supply_v)
    );
    let _ = writeln!(
        s,
        "# The envelope is approximated by its peak torque and peak power; cells above it hold the value below."
    );
    let _ = writeln!(
        s,
        "# Envelope (rpm: N m): {}",
        map.speed_rad_s
            .iter()
            .zip(&map.envelope_torque_nm)
            .map(|(w, t)| format!("{:.0}: {t:.1}", w * rpm))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let mut vehicle = toml::Table::new();
    vehicle.insert("motor".into(), toml::Value::try_from(motor)?);
    let mut root = toml::Table::new();
    root.insert("vehicle".into(), toml::Value::Table(vehicle));
    s.push_str(&toml::to_string_pretty(&root)?);
    Ok(s)
}

/// A file's name (for messages) and its text.
pub(crate) fn read_text(path: &std::path::Path) -> anyhow::Result<(String, String)> {
    let text = tractive_io::files::read_text(path)?;
    Ok((path.display().to_string(), text))
}

/// A file's name and text, or a bundled text under `label` when no file is given.
pub(crate) fn file_or_bundled(
    path: Option<&std::path::Path>,
    label: &str,
    bundled: &str,
) -> anyhow::Result<(String, String)> {
    match path {
        Some(p) => read_text(p),
        None => Ok((label.to_string(), bundled.to_string())),
    }
}

/// A value as pretty JSON text with a closing newline, as every `--json` prints it.
pub(crate) fn json_text(value: &impl serde::Serialize) -> anyhow::Result<String> {
    Ok(serde_json::to_string_pretty(value)? + "\n")
}

/// What a command that read `sc` (from `file`) may write over.
pub(crate) fn policy(
    force: bool,
    file: Option<&std::path::Path>,
    sc: &tractive_io::Scenario,
) -> output::Overwrite {
    output::Overwrite::new(
        force,
        file.map(PathBuf::from)
            .into_iter()
            .chain(sc.inputs.iter().cloned()),
    )
}

impl crate::args::FigureArgs {
    /// The formats and page these flags ask for (png and svg at 29 cm by
    /// default).
    pub(crate) fn formats(&self) -> anyhow::Result<tractive_plot::Formats> {
        Ok(
            tractive_plot::Formats::parse(self.format.as_deref().unwrap_or("both"))?
                .on(tractive_plot::Page::new(self.width_cm, self.dpi)?),
        )
    }

    /// [`Self::formats`] when a command draws its figures (`plot`); without
    /// it the flags have nothing to shape, and are refused.
    pub(crate) fn for_plot(&self, plot: bool) -> anyhow::Result<Option<tractive_plot::Formats>> {
        if plot {
            return self.formats().map(Some);
        }
        if self.format.is_some() || self.width_cm.is_some() || self.dpi.is_some() {
            anyhow::bail!("--format, --width-cm and --dpi shape the figures: add --plot");
        }
        Ok(None)
    }
}
