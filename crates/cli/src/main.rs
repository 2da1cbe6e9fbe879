//! `tractive`: electric-vehicle powertrain simulation from the command line.
//! A thin layer over `tractive-io` and `tractive-core`.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

mod progress;

use clap::{Parser, Subcommand};
use tractive_core::Summary;
use tractive_io::{cycles, output, presets, Overrides};

#[derive(Parser)]
#[command(
    name = "tractive",
    version,
    about = "Electric-vehicle powertrain modelling and simulation"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Replace earlier results at an --out path (a file, or a folder
    /// tractive wrote); without it, existing results are kept and the
    /// command stops. Inputs are never written over.
    #[arg(long, global = true)]
    force: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario (the bundled default when none is given) and print its summary.
    Run {
        /// Scenario TOML file.
        scenario: Option<PathBuf>,
        /// Use this vehicle preset instead of the scenario's vehicle.
        #[arg(long)]
        vehicle: Option<String>,
        /// Use this bundled cycle or CSV file instead of the scenario's cycle.
        #[arg(long)]
        cycle: Option<String>,
        /// Write DIR/timeseries.csv, DIR/summary.json and the motor's map
        /// (DIR/motor_map.csv, DIR/motor_envelope.csv).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Also draw the run's figures into DIR/plots (see `tractive plot`).
        #[arg(long, requires = "out")]
        plot: bool,
        /// Print the summary as JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// quasi-static (the trace followed backwards) or dynamic (driver,
        /// controller and [vehicle.machine] in time); default: the
        /// scenario's `options.mode`.
        #[arg(long, value_parser = ["quasi-static", "dynamic"])]
        mode: Option<String>,
        /// Drive a dynamic run by a pedal log instead of the driver: a CSV
        /// with time_s, throttle (0..1) or throttle_pct, optionally brake or
        /// brake_pct and the measured speed_kmh (which becomes the trace).
        #[arg(long, value_name = "CSV")]
        pedals: Option<PathBuf>,
    },
    /// Run a battery on its own on a current or power profile, as on a test bench.
    ///
    /// The battery is a battery preset (--battery), a vehicle preset's (--vehicle),
    /// a scenario's vehicle's, or the default scenario's.
    Battery {
        /// Scenario TOML file whose vehicle battery to use.
        scenario: Option<PathBuf>,
        /// Use this vehicle preset's battery.
        #[arg(long)]
        vehicle: Option<String>,
        /// Use this battery preset (see `tractive batteries list`).
        #[arg(long)]
        battery: Option<String>,
        /// cc:AMPS, cp:WATTS (or cp:5kW), pulses:AMPS,ON_S,OFF_S,COUNT, hppc, or a CSV
        /// file with time_s and current_a, power_w or power_kw.
        #[arg(long)]
        profile: String,
        /// Step, s.
        #[arg(long, default_value_t = 1.0)]
        dt: f64,
        /// Initial state of charge, 0..1 (default: the battery's).
        #[arg(long)]
        soc: Option<f64>,
        /// Ambient temperature, C (default: the scenario's).
        #[arg(long)]
        ambient_c: Option<f64>,
        /// Longest run for constant profiles, s.
        #[arg(long, default_value_t = 86_400.0)]
        max_s: f64,
        /// Write DIR/battery.csv and DIR/battery_summary.json.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Print the summary as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Fit model parameters to measurements.
    Fit {
        #[command(subcommand)]
        command: FitCommand,
    },
    /// The bundled battery packs.
    Batteries {
        #[command(subcommand)]
        command: VehiclesCommand,
    },
    /// Range test: repeat the scenario's cycle (or a sequence) from a full
    /// battery until the battery is empty or the vehicle misses the trace.
    Range {
        /// Scenario TOML file (default: the bundled default scenario).
        scenario: Option<PathBuf>,
        #[arg(long)]
        vehicle: Option<String>,
        /// Repeat this bundled cycle or CSV file instead of the scenario's cycle.
        #[arg(long)]
        cycle: Option<String>,
        /// Repeat a named sequence instead: `j1634` (4 UDDS, 2 HWFET, 65 mph phase).
        #[arg(long, value_parser = ["j1634"])]
        sequence: Option<String>,
        /// The test ends when the speed falls more than this below the trace, km/h.
        #[arg(long, default_value_t = 3.2)]
        trace_miss_kmh: f64,
        /// Repeat the test at each of these ambient temperatures, C
        /// (e.g. -10,0,10,20,30,40), in parallel, and print one row each.
        #[arg(
            long,
            value_delimiter = ',',
            allow_hyphen_values = true,
            value_name = "C,..."
        )]
        ambient_c: Vec<f64>,
        /// With --ambient-c: also write the table as CSV to FILE.
        #[arg(long, value_name = "FILE", requires = "ambient_c")]
        out: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Performance tests: 0-40/50/100 km/h, 400 m, top speed (flat and on a
    /// grade) and gradeability, with the limiting component.
    Perf {
        /// Scenario TOML file (default: the bundled default scenario).
        scenario: Option<PathBuf>,
        #[arg(long)]
        vehicle: Option<String>,
        /// Grade for the top speed on a grade, %.
        #[arg(long, default_value_t = 6.0)]
        grade_pct: f64,
        /// Speed for the gradeability at speed, km/h.
        #[arg(long, default_value_t = 50.0)]
        gradeability_speed_kmh: f64,
        #[arg(long)]
        json: bool,
    },
    /// Sweep parameters over a grid or a sample, in parallel; one summary row per run.
    Sweep {
        /// Scenario TOML file (default: the bundled default scenario).
        scenario: Option<PathBuf>,
        /// KEY=start:stop:step, KEY=a,b,c or KEY=lo..hi (with sampling); repeat for more keys.
        #[arg(long = "set", value_name = "KEY=SPEC", required = true)]
        sets: Vec<String>,
        /// grid (every combination), random or lhs (Latin hypercube, with --samples).
        #[arg(long, default_value = "grid", value_parser = ["grid", "random", "lhs"])]
        method: String,
        #[arg(long, default_value_t = 100)]
        samples: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Write the rows here: Parquet if FILE ends in .parquet, else CSV; otherwise print CSV.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
    /// Monte-Carlo uncertainty: outputs' mean, spread and percentiles for
    /// parameter tolerances and input noise, and each parameter's share of the variance.
    Uncertainty {
        /// Scenario TOML file (default: the bundled default scenario).
        scenario: Option<PathBuf>,
        #[arg(long)]
        vehicle: Option<String>,
        #[arg(long)]
        cycle: Option<String>,
        /// KEY=TOLERANCE, one standard deviation relative to the value (2% or 0.02); repeat.
        #[arg(long = "param", value_name = "KEY=TOL")]
        params: Vec<String>,
        /// Noise on the input trace: speed=1% (each sample, one standard deviation).
        #[arg(long, value_name = "speed=TOL")]
        input_noise: Option<String>,
        #[arg(long, default_value_t = 1000)]
        samples: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Summary keys to report (default: energy, SOC, power, regen, trace miss).
        #[arg(long = "output", value_name = "KEY")]
        outputs: Vec<String>,
        #[arg(long)]
        json: bool,
    },
    /// Run a case study: named variants of one scenario, compared in a table.
    Cases {
        /// Case-study TOML file (see the user guide).
        file: Option<PathBuf>,
        /// A bundled case study instead: `bench` (the five seed-004 cases on ECE-15).
        #[arg(long, value_parser = ["bench"])]
        example: Option<String>,
        /// Write DIR/cases.csv.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Also draw the comparison chart into DIR/plots.
        #[arg(long, requires = "out")]
        plot: bool,
        /// Print the rows as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Draw figures as PNG and SVG: of a run directory (`run --out DIR`), a
    /// case study's cases.csv (or its directory), or a sweep's CSV.
    Plot {
        /// A run directory, a cases.csv or its directory, a sweep CSV, or a timeseries.csv.
        path: PathBuf,
        /// Where to write the figures (default: PATH/plots, or plots/ beside a file).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        #[arg(long, default_value = "both", value_parser = ["png", "svg", "both"])]
        format: String,
        /// Sweeps: the column along x (default: the first swept parameter).
        #[arg(long, value_name = "KEY")]
        x: Option<String>,
        /// Sweeps: an output to plot, one panel each; repeat (default: energy, SOC, power, regen).
        #[arg(long = "y", value_name = "KEY")]
        y: Vec<String>,
    },
    /// A measured log replayed: the scenario's vehicle follows the log's speed,
    /// and each mapped signal is compared with the simulation (RMSE, MAE,
    /// maximum error, correlation, error of its integral).
    Compare {
        /// Scenario TOML file (default: the bundled default scenario); its cycle is replaced.
        scenario: Option<PathBuf>,
        /// Use this vehicle preset or vehicle file.
        #[arg(long)]
        vehicle: Option<String>,
        /// The log: a CSV with time_s and the mapped columns, up to 1 kHz.
        #[arg(long, value_name = "LOG.csv")]
        measured: PathBuf,
        /// SIGNAL=COLUMN or SIGNAL=COLUMN*FACTOR: a time-series column (unit in
        /// its name) and the log column measuring it; speed_kmh is required.
        #[arg(long = "map", value_name = "SIGNAL=COLUMN", required = true)]
        maps: Vec<String>,
        /// Step of the replay, s.
        #[arg(long, default_value_t = 1.0)]
        step: f64,
        /// Drive the run with the log's throttle and brake (--map throttle=COL
        /// --map brake=COL, 0..1) in dynamic mode, instead of following its speed.
        #[arg(long)]
        pedals: bool,
        /// Write DIR/compare.csv (both sides per signal) and DIR/compare.json.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Also draw one overlay per signal into DIR/plots.
        #[arg(long, requires = "out")]
        plot: bool,
        #[arg(long)]
        json: bool,
    },
    /// Predicted against measured energy: simulate each vehicle of a table of
    /// certified or measured figures (test weight, road-load coefficients,
    /// energy per cycle) on one stated powertrain assumption, the same for all.
    Validate {
        /// The table (default: the bundled EPA example,
        /// data/validation/epa_dc_consumption_examples.csv). Columns: see the user guide.
        data: Option<PathBuf>,
        /// The powertrain assumption: a vehicle file whose mass, road load and
        /// pack size each row replaces (default: data/validation/generic_powertrain.toml).
        #[arg(long, value_name = "FILE")]
        powertrain: Option<PathBuf>,
        /// Usable DC energy over AC recharge energy, for AC-based columns
        /// (instead of each row's charging_efficiency_ube_over_recharge).
        #[arg(long)]
        charging_efficiency: Option<f64>,
        /// Write the rows as CSV.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
        /// Print the rows as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Tune the dynamic mode's driver: the PI gains (kp, ki) that minimise
    /// a performance index of the speed error on the scenario's cycle (seed
    /// 003 eqs. 8-11 and Table 7). A log-spaced grid, then a pattern search
    /// around the best; prints the best trials and an [options.driver]
    /// section to paste.
    Tune {
        /// Scenario TOML file (default: the bundled default scenario).
        scenario: Option<PathBuf>,
        #[arg(long)]
        vehicle: Option<String>,
        #[arg(long)]
        cycle: Option<String>,
        /// iae, ise, itae or itse.
        #[arg(long, default_value = "iae")]
        index: String,
        /// Range of kp searched, LOW:HIGH (command per m/s).
        #[arg(long, default_value = "0.02:5")]
        kp: String,
        /// Range of ki searched, LOW:HIGH (command per m).
        #[arg(long, default_value = "0.002:2")]
        ki: String,
        /// Grid points per gain.
        #[arg(long, default_value_t = 7)]
        grid: usize,
        /// Rounds of the pattern search.
        #[arg(long, default_value_t = 6)]
        refinements: usize,
        /// Print the trials as JSON.
        #[arg(long)]
        json: bool,
    },
    /// The speed reference and load torque a servo dynamometer on the motor's
    /// shaft must follow to emulate the road for this vehicle and cycle (seed
    /// 004's bench), from a quasi-static run.
    Dyno {
        /// Scenario TOML file (default: the bundled default scenario).
        scenario: Option<PathBuf>,
        /// Use this vehicle preset instead of the scenario's vehicle.
        #[arg(long)]
        vehicle: Option<String>,
        /// Use this bundled cycle or CSV file instead of the scenario's cycle.
        #[arg(long)]
        cycle: Option<String>,
        /// Inertia physically on the bench's shaft (rotors, coupling), kg m^2:
        /// the motor accelerates it itself, so the dynamometer leaves it out.
        #[arg(
            long,
            default_value_t = 0.0,
            value_name = "KG_M2",
            allow_hyphen_values = true
        )]
        bench_inertia_kgm2: f64,
        /// Write the profile to this CSV (otherwise a summary is printed).
        #[arg(long, value_name = "CSV")]
        out: Option<PathBuf>,
    },
    /// A local web page and JSON API (127.0.0.1): set up a vehicle, run
    /// cycles and case studies, watch live plots (docs/web.md).
    Serve {
        /// Port (0: any free port).
        #[arg(long, default_value_t = 8470)]
        port: u16,
        /// A folder whose files scenarios sent to the server may name (its
        /// cycles, vehicles, pedal logs); without one the server reads no
        /// file and scenarios carry their data inline (docs/web.md).
        #[arg(long, value_name = "DIR")]
        data_dir: Option<PathBuf>,
    },
    /// Electric machines from their physics.
    Motor {
        #[command(subcommand)]
        command: MotorCommand,
    },
    /// Bring a vehicle from another tool: `tractive import fastsim VEHICLE.yaml > car.toml`,
    /// then `vehicle = "car.toml"` in a scenario or `run --vehicle car.toml`.
    Import {
        #[command(subcommand)]
        command: ImportCommand,
    },
    /// The drive-cycle library.
    Cycles {
        #[command(subcommand)]
        command: CyclesCommand,
    },
    /// The bundled vehicle presets.
    Vehicles {
        #[command(subcommand)]
        command: VehiclesCommand,
    },
}

#[derive(Subcommand)]
enum FitCommand {
    /// A separately-excited DC machine from bench tests (seed 001 slides
    /// 26-27), each a CSV of constant-input steps: the locked-rotor test
    /// (armature R over current, L_a; R_f and L_f with field columns), the
    /// no-load test (K_m over field current, viscous and Coulomb friction)
    /// and optionally a spin-down with the armature open (rotor inertia).
    /// Prints a [vehicle.machine.dc] section.
    DcMotor {
        /// time_s, armature_voltage_v, armature_current_a [, field_voltage_v, field_current_a].
        #[arg(long, value_name = "CSV")]
        locked_rotor: PathBuf,
        /// time_s, armature_voltage_v, armature_current_a, field_current_a, speed_rpm.
        #[arg(long, value_name = "CSV")]
        no_load: PathBuf,
        /// time_s, speed_rpm.
        #[arg(long, value_name = "CSV")]
        spin_down: Option<PathBuf>,
    },
    /// A machine's losses from measured operating points (a CSV with
    /// torque_nm, speed_rpm and elec_power_w per row): the loss polynomial
    /// kc T^2 + ki w + kw w^3 + c with 95 % confidence intervals, and with
    /// --as-map the efficiency map it gives over the envelope. Prints a
    /// [vehicle.motor.losses] section.
    Motor {
        points: PathBuf,
        /// Print an efficiency map over the envelope instead of the polynomial.
        #[arg(long)]
        as_map: bool,
        /// The map's grid points per axis.
        #[arg(long, default_value_t = 12)]
        map_points: usize,
        #[arg(long)]
        json: bool,
    },
    /// Road-load coefficients A, B, C from a coast-down log (time_s and
    /// speed_kmh / speed_mps / speed_mph, optional grade_pct and
    /// headwind_mps; several runs separated by gaps), with 95 % confidence
    /// intervals and the equivalent Crr and CdA. Prints a [vehicle.road_load]
    /// section.
    Coastdown {
        log: PathBuf,
        /// Test mass, kg.
        #[arg(long)]
        mass_kg: f64,
        /// Equivalent inertial mass over test mass (wheels, driveline, motor).
        #[arg(long, default_value_t = 1.0)]
        inertia_factor: f64,
        /// Air density for the equivalent CdA, kg/m^3 (default: from --ambient-c at sea level).
        #[arg(long)]
        air_density: Option<f64>,
        /// Ambient temperature for the air density, C.
        #[arg(long, default_value_t = 20.0)]
        ambient_c: f64,
        /// Width of the windows, each giving one deceleration, s.
        #[arg(long, default_value_t = 5.0)]
        window_s: f64,
        /// Leave out samples below this speed, km/h.
        #[arg(long, default_value_t = 15.0)]
        min_speed_kmh: f64,
        /// Print the fit as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Fit a battery cell model to a pulse test (HPPC-like) log: a CSV with
    /// time_s, current_a (positive discharging) and voltage_v, each row's current
    /// flowing over the interval ending at its time. Prints a scenario section.
    Battery {
        log: PathBuf,
        /// The model to fit.
        #[arg(long, value_parser = ["thevenin2rc"], default_value = "thevenin2rc")]
        model: String,
        /// Capacity of what was tested (cell or pack), Ah.
        #[arg(long)]
        capacity_ah: f64,
        /// SOC at the start of the log, 0..1.
        #[arg(long, default_value_t = 1.0)]
        initial_soc: f64,
        /// Cells in series and in parallel in what was tested, to give cell values.
        #[arg(long, default_value_t = 1)]
        cells_in_series: u32,
        #[arg(long, default_value_t = 1)]
        cells_in_parallel: u32,
        /// Shortest rest that gives an OCV point, s.
        #[arg(long, default_value_t = 300.0)]
        min_rest_s: f64,
    },
}

#[derive(Subcommand)]
enum MotorCommand {
    /// The efficiency map a physical machine gives at steady state, as the
    /// quasi-static engine reads it: a machine file (data/machines, e.g.
    /// dd_es10e33.toml: a [vehicle.machine] table and the supply_v the map
    /// is computed at; the controller's current limits bound it); the field
    /// current at each point is the one that loses least. Prints a
    /// [vehicle.motor] section (envelope and map) to paste.
    Map {
        machine: PathBuf,
        /// Write an efficiency map instead of a loss map (which, unlike an
        /// efficiency map, holds the losses at zero torque).
        #[arg(long)]
        efficiency: bool,
        /// Top of the speed axis, rpm.
        #[arg(long, default_value_t = 3000.0)]
        max_speed_rpm: f64,
        /// Points along speed and torque.
        #[arg(long, default_value_t = 12)]
        speeds: usize,
        #[arg(long, default_value_t = 10)]
        torques: usize,
        /// Write the section here instead of printing it.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
        /// Also draw the map with its envelope into DIR (motor_map.png and .svg).
        #[arg(long, value_name = "DIR")]
        plot: Option<PathBuf>,
    },
}

#[derive(Subcommand)]
enum ImportCommand {
    /// An NREL FASTSim 3 battery-electric vehicle file (YAML, as FASTSim's
    /// `to_yaml` or its resources write it). Prints the tractive vehicle file;
    /// what was not imported or only approximated is listed in its header and
    /// on stderr.
    Fastsim {
        file: PathBuf,
        /// Write the vehicle file here instead of printing it.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
}

#[derive(Subcommand)]
enum CyclesCommand {
    /// Name, duration and distance of every bundled cycle.
    List,
    /// Statistics of a bundled cycle or a cycle CSV file.
    Show {
        name_or_file: String,
        #[arg(long)]
        json: bool,
    },
    /// A GPS trace to a drive cycle: a GPX file or a CSV with time, latitude,
    /// longitude (optional elevation and receiver speed), smoothed, stops held
    /// at zero, grade from elevation, resampled. `--cycle TRACE.gpx` does the
    /// same with the defaults.
    Import {
        file: PathBuf,
        /// Write the cycle here (time_s, speed_kmh, grade_pct) instead of printing it.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
        /// Step of the cycle, s.
        #[arg(long, default_value_t = 1.0)]
        step: f64,
        /// Horizontal noise of the receiver, m (1 sigma per axis).
        #[arg(long, default_value_t = 3.0)]
        position_noise_m: f64,
        /// Vertical noise, m.
        #[arg(long, default_value_t = 6.0)]
        elevation_noise_m: f64,
    },
}

#[derive(Subcommand)]
enum VehiclesCommand {
    /// Every bundled vehicle preset.
    List,
    /// A preset's full definition, as TOML you can copy into a scenario.
    Show { name: String },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let mut out = String::new();
    let result = run(cli, &mut out);
    // A closed pipe (`tractive cycles list | head`) is not an error worth a panic.
    let _ = std::io::stdout().lock().write_all(out.as_bytes());
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}

/// Print into the command's output buffer.
macro_rules! say {
    ($out:expr, $($arg:tt)*) => {
        let _ = writeln!($out, $($arg)*);
    };
}

/// The scenario file, or the bundled default scenario, with the overrides applied.
fn load_scenario(
    path: Option<&std::path::Path>,
    overrides: &Overrides,
) -> Result<tractive_io::scenario::Scenario, String> {
    let sc = match path {
        Some(path) => tractive_io::load_file(path, overrides),
        None => tractive_io::load_default(overrides),
    }
    .map_err(|e| e.to_string())?;
    for w in &sc.warnings {
        eprintln!("warning: {w}");
    }
    Ok(sc)
}

/// A scenario file's label (for errors), text and directory (anchoring its
/// relative paths); with no file, the bundled default scenario.
fn scenario_text(path: Option<&std::path::Path>) -> Result<(String, String, PathBuf), String> {
    match path {
        Some(path) => {
            let (name, text) = read_text(path)?;
            Ok((
                name,
                text,
                path.parent().map(PathBuf::from).unwrap_or_default(),
            ))
        }
        None => Ok((
            "<default scenario>".to_string(),
            tractive_io::scenario::DEFAULT_SCENARIO.to_string(),
            PathBuf::from("."),
        )),
    }
}

/// `tractive range --ambient-c ...`: the range test at each ambient
/// temperature (run in parallel), as a table, JSON or CSV.
fn range_by_ambient(
    out: &mut String,
    sc: &tractive_io::Scenario,
    (parts, what, trace_miss_kmh): (&[&tractive_core::Cycle], &str, f64),
    ambient_c: &[f64],
    (out_file, policy): (Option<PathBuf>, output::Overwrite),
    json: bool,
) -> Result<(), String> {
    use rayon::prelude::*;
    for &c in ambient_c {
        if !(-60.0..=70.0).contains(&c) {
            return Err(format!(
                "--ambient-c {c} is out of range; allowed -60 to 70"
            ));
        }
    }
    let rows: Vec<(f64, tractive_core::procedures::range::RangeResult)> = ambient_c
        .par_iter()
        .map(|&c| {
            let env = tractive_core::Environment {
                ambient_temp_k: c + tractive_core::util::units::ZERO_CELSIUS_K,
                ..sc.environment.clone()
            };
            tractive_core::procedures::range::range_test(
                &sc.vehicle,
                &env,
                parts,
                trace_miss_kmh,
                &sc.options,
            )
            .map(|r| (c, r))
            .map_err(|e| format!("at {c} C: {e}"))
        })
        .collect::<Result<_, _>>()?;
    let reference = rows
        .iter()
        .find(|(c, _)| *c == 20.0)
        .map(|(_, r)| r.range_km);
    let change = |km: f64| reference.map_or(f64::NAN, |r| 100.0 * (km / r - 1.0));
    let hvac_share = |r: &tractive_core::procedures::range::RangeResult| {
        if r.energy_used_kwh > 0.0 {
            100.0 * r.hvac_energy_kwh / r.energy_used_kwh
        } else {
            0.0
        }
    };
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
            rows.iter().map(|(c, r)| {
                [
                    *c,
                    r.range_km,
                    r.consumption_wh_per_km.unwrap_or(f64::NAN),
                    r.energy_used_kwh,
                    r.hvac_energy_kwh,
                    hvac_share(r),
                    change(r.range_km),
                ]
            }),
        );
        output::write_file(path, csv.as_bytes(), &policy)?;
    }
    if json {
        let list: Vec<serde_json::Value> = rows
            .iter()
            .map(|(c, r)| serde_json::json!({ "ambient_c": c, "range": r }))
            .collect();
        out.push_str(&json_text(&list)?);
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
    for (c, r) in &rows {
        say!(
            out,
            "{:>10.1} {:>10.1} {:>8} {:>10.2} {:>10.1} {:>10}  {}",
            c,
            r.range_km,
            or_na(r.consumption_wh_per_km, |x| format!("{x:.1}")),
            r.hvac_energy_kwh,
            hvac_share(r),
            reference.map_or("-".to_string(), |_| format!("{:+.1}", change(r.range_km))),
            name_of(&r.end)
        );
    }
    if let Some(path) = &out_file {
        say!(out, "wrote {}", path.display());
    }
    Ok(())
}

/// A value as pretty JSON text with a closing newline, as every `--json` prints it.
/// A machine's steady-state map as a `[vehicle.motor]` section: the
/// envelope as peak torque, peak power and top speed, and the efficiency map
/// with cells beyond the envelope holding the nearest value below them.
fn machine_map_section(
    file: &str,
    machine: &tractive_io::machine::MachineFile,
    map: &tractive_core::components::machine::dc_machine::MachineMap,
    motor: &tractive_core::components::motor::MotorParams,
) -> Result<String, String> {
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
    vehicle.insert(
        "motor".into(),
        toml::Value::try_from(motor).map_err(|e| e.to_string())?,
    );
    let mut root = toml::Table::new();
    root.insert("vehicle".into(), toml::Value::Table(vehicle));
    s.push_str(&toml::to_string_pretty(&root).map_err(|e| e.to_string())?);
    Ok(s)
}

/// A machine's steady-state efficiency over its envelope.
fn machine_map_figure(
    file: &str,
    map: &tractive_core::components::machine::dc_machine::MachineMap,
) -> tractive_plot::figure::Figure {
    use tractive_plot::figure::{Body, Figure, MapPlot, Series, Style};
    let rpm = tractive_core::util::units::RPM_PER_RAD_S;
    let speeds: Vec<f64> = map.speed_rad_s.iter().map(|w| w * rpm).collect();
    Figure {
        name: "motor_map".into(),
        title: format!("Steady-state efficiency: {file}"),
        body: Body::Map(Box::new(MapPlot {
            x_label: "motor speed (rpm)".into(),
            y_label: "motor torque (N m)".into(),
            x: speeds.clone(),
            y: map.torque_nm.clone(),
            z: map
                .efficiency
                .iter()
                .map(|row| {
                    row.iter()
                        .map(|e| e.map_or(f64::NAN, |x| 100.0 * x))
                        .collect()
                })
                .collect(),
            z_label: "efficiency (%)".into(),
            upper: speeds
                .iter()
                .copied()
                .zip(map.envelope_torque_nm.iter().copied())
                .collect(),
            lower: speeds.iter().map(|&w| (w, 0.0)).collect(),
            points: Series {
                label: String::new(),
                x: Vec::new(),
                y: Vec::new(),
                style: Style::Points,
            },
        })),
    }
}

/// One overlay per compared signal: simulated against measured over time.
fn compare_figures(
    time: &[f64],
    stats: &[tractive_studies::compare::SignalStats],
) -> Vec<tractive_plot::figure::Figure> {
    use tractive_plot::figure::{Body, Figure, Panel, Series, Style};
    stats
        .iter()
        .map(|st| Figure {
            name: format!("compare_{}", st.signal),
            title: format!(
                "{}: simulated against measured ({}), RMSE {:.3}",
                st.signal, st.column, st.rmse
            ),
            body: Body::Panels {
                x_label: "time (s)".into(),
                panels: vec![Panel {
                    y_label: tractive_plot::figure::label_for_key(&st.signal),
                    series: vec![
                        Series {
                            label: "measured".into(),
                            x: time.to_vec(),
                            y: st.measured.clone(),
                            style: Style::Dashed,
                        },
                        Series {
                            label: "simulated".into(),
                            x: time.to_vec(),
                            y: st.simulated.clone(),
                            style: Style::Line,
                        },
                    ],
                }],
            },
        })
        .collect()
}

/// A file's name (for messages) and its text.
fn read_text(path: &std::path::Path) -> Result<(String, String), String> {
    let name = path.display().to_string();
    std::fs::read_to_string(path)
        .map(|text| (name.clone(), text))
        .map_err(|e| format!("{name}: cannot read: {e}"))
}

/// A file's name and text, or a bundled text under `label` when no file is given.
fn file_or_bundled(
    path: Option<&std::path::Path>,
    label: &str,
    bundled: &str,
) -> Result<(String, String), String> {
    match path {
        Some(p) => read_text(p),
        None => Ok((label.to_string(), bundled.to_string())),
    }
}

fn json_text(value: &impl serde::Serialize) -> Result<String, String> {
    serde_json::to_string_pretty(value)
        .map(|text| text + "\n")
        .map_err(|e| e.to_string())
}

/// A value's name as its JSON says it (`motor_power`, `battery_empty`):
/// text and JSON name things alike.
fn name_of(value: &impl serde::Serialize) -> String {
    match serde_json::to_value(value) {
        Ok(serde_json::Value::String(s)) => s,
        Ok(other) => other.to_string(),
        Err(_) => String::new(),
    }
}

/// `x` formatted by `f`, or `n/a` where the figure does not apply (no
/// distance, no trace).
fn or_na(x: Option<f64>, f: impl Fn(f64) -> String) -> String {
    x.map_or_else(|| "n/a".to_string(), f)
}

/// One line per file written.
fn say_written(out: &mut String, paths: &[std::path::PathBuf]) {
    for p in paths {
        say!(out, "wrote {}", p.display());
    }
}

/// What a command that read `sc` (from `file`) may write over.
fn policy(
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

fn run(cli: Cli, out: &mut String) -> Result<(), String> {
    let force = cli.force;
    match cli.command {
        Command::Run {
            scenario,
            vehicle,
            cycle,
            out: out_dir,
            plot,
            json,
            mode,
            pedals,
        } => {
            let overrides = Overrides {
                vehicle,
                cycle,
                pedals: pedals.map(|p| p.display().to_string()),
            };
            let mut sc = load_scenario(scenario.as_deref(), &overrides)?;
            match mode.as_deref() {
                Some("dynamic") => sc.options.mode = tractive_core::engine::options::Mode::Dynamic,
                Some(_) => sc.options.mode = tractive_core::engine::options::Mode::QuasiStatic,
                None => {}
            }
            let result = sc.run().map_err(|e| e.to_string())?;
            let mut written = Vec::new();
            if let Some(dir) = &out_dir {
                let mut set =
                    output::OutputDir::create(dir, &policy(force, scenario.as_deref(), &sc))?;
                output::write_run(
                    &mut set,
                    &result.summary,
                    result.timeseries.as_ref(),
                    &sc.vehicle.motor,
                )?;
                if plot {
                    // Drawn from the files just written: the same figures as `tractive plot DIR`.
                    let (figures, _) = tractive_plot::figures_for(set.path(), &Default::default())?;
                    tractive_plot::write_into(
                        &figures,
                        &mut set,
                        "plots/",
                        tractive_plot::Formats::BOTH,
                    )?;
                }
                written = set.commit()?;
            }
            if json {
                out.push_str(&output::summary_json(&result.summary));
            } else {
                print_summary(out, &result.summary);
                if !written.is_empty() {
                    say!(out, "");
                }
                say_written(out, &written);
            }
            Ok(())
        }
        Command::Battery {
            scenario,
            vehicle,
            battery,
            profile,
            dt,
            soc,
            ambient_c,
            max_s,
            out: out_dir,
            json,
        } => {
            let overrides = Overrides {
                vehicle,
                cycle: None,
                ..Default::default()
            };
            let sc = load_scenario(scenario.as_deref(), &overrides)?;
            let mut params = match &battery {
                Some(name) => tractive_io::battery_profile::battery_preset(name)?,
                None => sc.vehicle.battery.clone(),
            };
            if let Some(soc) = soc {
                if !(0.0..=1.0).contains(&soc) {
                    return Err(format!("--soc {soc} is out of range; allowed 0 to 1"));
                }
                params.initial_soc = soc;
            }
            if !(dt > 0.0 && dt <= 3600.0) {
                return Err(format!(
                    "--dt {dt} is out of range; allowed greater than 0 up to 3600 s"
                ));
            }
            if !(max_s > 0.0 && max_s <= 1e8) {
                return Err(format!(
                    "--max-s {max_s} is out of range; allowed greater than 0 up to 1e8 s"
                ));
            }
            let ambient_k = match ambient_c {
                Some(c) if (-60.0..=70.0).contains(&c) => {
                    c + tractive_core::util::units::ZERO_CELSIUS_K
                }
                Some(c) => {
                    return Err(format!(
                        "--ambient-c {c} is out of range; allowed -60 to 70"
                    ))
                }
                None => sc.environment.ambient_temp_k,
            };
            params.validate().map_err(|e| format!("battery: {e}"))?;
            let capacity_ah = params.capacity_c() / 3600.0;
            let prof = tractive_io::battery_profile::parse_profile(
                &profile,
                capacity_ah,
                max_s,
                std::path::Path::new("."),
            )?;
            let run =
                tractive_core::procedures::battery_profile::run(&params, &prof, ambient_k, dt)
                    .map_err(|e| format!("--dt {dt}: {}", e.message))?;
            let summary_json = json_text(&run.summary)?;
            let mut written = Vec::new();
            if let Some(dir) = &out_dir {
                let csv = output::table_csv(
                    &tractive_core::procedures::battery_profile::COLUMNS,
                    run.rows.iter().copied(),
                );
                let profile_file = std::path::Path::new(&profile);
                let inputs = policy(force, scenario.as_deref(), &sc)
                    .inputs
                    .into_iter()
                    .chain(profile_file.is_file().then(|| profile_file.to_path_buf()));
                let mut set =
                    output::OutputDir::create(dir, &output::Overwrite::new(force, inputs))?;
                set.write("battery.csv", csv.as_bytes())?;
                set.write("battery_summary.json", summary_json.as_bytes())?;
                written = set.commit()?;
            }
            if json {
                out.push_str(&summary_json);
            } else {
                let s = &run.summary;
                say!(out, "battery run on {profile}");
                say!(
                    out,
                    "  duration                {:.0} s ({})",
                    s.duration_s,
                    name_of(&s.stop_reason)
                );
                say!(
                    out,
                    "  charge out / in         {:.3} / {:.3} Ah",
                    s.charge_out_ah,
                    s.charge_in_ah
                );
                say!(
                    out,
                    "  energy out / in         {:.2} / {:.2} Wh",
                    s.energy_out_wh,
                    s.energy_in_wh
                );
                say!(out, "  heat                    {:.2} Wh", s.loss_wh);
                say!(
                    out,
                    "  SOC                     {:.2} % -> {:.2} %",
                    100.0 * s.initial_soc,
                    100.0 * s.final_soc
                );
                say!(
                    out,
                    "  voltage min / max       {:.3} / {:.3} V",
                    s.min_voltage_v,
                    s.max_voltage_v
                );
                say!(
                    out,
                    "  max temperature         {:.1} C",
                    s.max_temperature_c
                );
                if !written.is_empty() {
                    say!(out, "");
                }
                say_written(out, &written);
            }
            Ok(())
        }
        Command::Fit {
            command:
                FitCommand::DcMotor {
                    locked_rotor,
                    no_load,
                    spin_down,
                },
        } => {
            use tractive_io::table::NumericCsv;
            use tractive_studies::dc_fit;
            let lr = dc_fit::locked_rotor(&NumericCsv::read(&locked_rotor)?)?;
            let nl = dc_fit::no_load(&NumericCsv::read(&no_load)?, &lr)?;
            let j = spin_down
                .as_deref()
                .map(|p| dc_fit::spin_down(&NumericCsv::read(p)?, &nl))
                .transpose()?;
            let list = |v: &[f64], d: usize| {
                v.iter()
                    .map(|x| format!("{x:.d$}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            say!(
                out,
                "# Fitted by `tractive fit dc-motor` from {}, {}{}.",
                locked_rotor.display(),
                no_load.display(),
                spin_down
                    .as_ref()
                    .map_or(String::new(), |p| format!(", {}", p.display()))
            );
            say!(
                out,
                "# Friction line R^2 {:.4}; {} locked-rotor plateaus, {} field levels.",
                nl.friction_r2,
                lr.resistance.len(),
                nl.machine_constant.len()
            );
            say!(out, "[vehicle.machine.dc]");
            let (ia, ra): (Vec<f64>, Vec<f64>) = lr.resistance.iter().copied().unzip();
            say!(
                out,
                "armature_resistance_ohm = {{ current_a = [{}], resistance_ohm = [{}] }}",
                list(&ia, 1),
                list(&ra, 5)
            );
            let missing = |what: &str| {
                format!("# {what}: not found in the locked-rotor log (no step large enough)")
            };
            match lr.armature_inductance_h {
                Some(l) => {
                    say!(out, "armature_inductance_h = {l:.4e}");
                }
                None => {
                    say!(out, "{}", missing("armature_inductance_h"));
                }
            }
            match (lr.field_resistance_ohm, lr.field_inductance_h) {
                (Some(r), Some(l)) => {
                    say!(out, "field_resistance_ohm = {r:.4}");
                    say!(out, "field_inductance_h = {l:.4}");
                }
                _ => {
                    say!(out, "# field_resistance_ohm, field_inductance_h: give field_voltage_v and field_current_a in the locked-rotor log");
                }
            }
            match j {
                Some(j) => {
                    say!(out, "inertia_kg_m2 = {j:.4}");
                }
                None => {
                    say!(out, "# inertia_kg_m2: give --spin-down");
                }
            }
            say!(out, "viscous_nm_per_rad_s = {:.5}", nl.viscous_nm_per_rad_s);
            say!(out, "coulomb_nm = {:.4}", nl.coulomb_nm);
            let (f, k): (Vec<f64>, Vec<f64>) = nl.machine_constant.iter().copied().unzip();
            say!(
                out,
                "\n[vehicle.machine.dc.machine_constant]\nkind = \"table\""
            );
            say!(out, "field_current_a = [{}]", list(&f, 3));
            say!(out, "km = [{}]", list(&k, 5));
            Ok(())
        }
        Command::Fit {
            command:
                FitCommand::Motor {
                    points,
                    as_map,
                    map_points,
                    json,
                },
        } => {
            use tractive_studies::motor_fit;
            let (display, text) = read_text(&points)?;
            let p = motor_fit::read_points(&display, &text).map_err(|e| e.to_string())?;
            let f = motor_fit::fit(&display, &p).map_err(|e| e.to_string())?;
            if json {
                out.push_str(&json_text(&f)?);
                return Ok(());
            }
            say!(out, "# loss fit of {display}: {} operating points, residual {:.1} W RMS (R^2 {:.4}); +- is the 95 % interval.", f.points, f.residual_rms_w, f.r_squared);
            say!(out, "[vehicle.motor.losses]");
            if as_map {
                if !(3..=50).contains(&map_points) {
                    return Err(format!("--map-points {map_points}: allowed 3 to 50"));
                }
                let max_t = p.torque_nm.iter().fold(0.0f64, |m, t| m.max(t.abs()));
                let max_rpm = p.speed_rad_s.iter().fold(0.0f64, |m, w| m.max(w.abs()))
                    * tractive_core::util::units::RPM_PER_RAD_S;
                let (speeds, torques, eff) =
                    motor_fit::efficiency_map(&f, max_t, max_rpm, map_points);
                let list = |v: &[f64], digits: usize| {
                    v.iter()
                        .map(|x| format!("{x:.digits$}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                };
                say!(out, "# from the fitted polynomial over the points' envelope (|T| <= {max_t:.0} N m, <= {max_rpm:.0} rpm)");
                say!(out, "kind = \"efficiency_map\"");
                say!(out, "speed_rpm = [{}]", list(&speeds, 1));
                say!(out, "torque_nm = [{}]", list(&torques, 2));
                say!(out, "efficiency = [");
                for row in &eff {
                    say!(out, "  [{}],", list(row, 4));
                }
                say!(out, "]");
            } else {
                say!(out, "kind = \"polynomial\"");
                say!(
                    out,
                    "kc_w_per_nm2 = {:.6}       # +- {:.6}",
                    f.kc_w_per_nm2.value,
                    f.kc_w_per_nm2.ci95
                );
                say!(
                    out,
                    "ki_w_per_rad_s = {:.5}      # +- {:.5}",
                    f.ki_w_per_rad_s.value,
                    f.ki_w_per_rad_s.ci95
                );
                say!(
                    out,
                    "kw_w_per_rad3_s3 = {:.4e}  # +- {:.4e}",
                    f.kw_w_per_rad3_s3.value,
                    f.kw_w_per_rad3_s3.ci95
                );
                say!(
                    out,
                    "c_w = {:.2}                 # +- {:.2}",
                    f.c_w.value,
                    f.c_w.ci95
                );
            }
            Ok(())
        }
        Command::Fit {
            command:
                FitCommand::Coastdown {
                    log,
                    mass_kg,
                    inertia_factor,
                    air_density,
                    ambient_c,
                    window_s,
                    min_speed_kmh,
                    json,
                },
        } => {
            use tractive_studies::coastdown;
            let (display, text) = read_text(&log)?;
            let data = coastdown::read_log(&display, &text).map_err(|e| e.to_string())?;
            let env = tractive_core::Environment {
                ambient_temp_k: ambient_c + tractive_core::util::units::ZERO_CELSIUS_K,
                ..Default::default()
            };
            let rho = air_density.unwrap_or_else(|| env.air_density());
            let options = coastdown::CoastOptions {
                mass_kg,
                inertia_factor,
                air_density: rho,
                window_s,
                min_speed_mps: min_speed_kmh / 3.6,
            };
            let f = coastdown::fit(&display, &data, &options).map_err(|e| e.to_string())?;
            if json {
                out.push_str(&json_text(&f)?);
                return Ok(());
            }
            say!(
                out,
                "# coast-down fit of {display}: {} samples in {} run(s), {:.0} to {:.0} km/h,",
                f.samples,
                f.runs,
                f.speed_range_kmh.0,
                f.speed_range_kmh.1
            );
            say!(
                out,
                "# residual {:.2} N RMS (R^2 {:.5}); +- is the 95 % confidence interval.",
                f.residual_rms_n,
                f.r_squared
            );
            say!(
                out,
                "# Equivalent: Crr {:.5} +- {:.5} (test mass {mass_kg} kg), CdA {:.4} +- {:.4} m^2 (air {rho:.4} kg/m^3).",
                f.crr.value,
                f.crr.ci95,
                f.cda_m2.value,
                f.cda_m2.ci95
            );
            say!(out, "[vehicle.road_load]");
            say!(out, "kind = \"coastdown\"");
            say!(
                out,
                "a_n = {:.3}            # +- {:.3}",
                f.a_n.value,
                f.a_n.ci95
            );
            say!(
                out,
                "b_n_per_mps = {:.4}    # +- {:.4}",
                f.b_n_per_mps.value,
                f.b_n_per_mps.ci95
            );
            say!(
                out,
                "c_n_per_mps2 = {:.5}  # +- {:.5}",
                f.c_n_per_mps2.value,
                f.c_n_per_mps2.ci95
            );
            say!(
                out,
                "test_air_density_kg_m3 = {rho:.4}   # C scales with the run's air over this"
            );
            Ok(())
        }
        Command::Fit {
            command:
                FitCommand::Battery {
                    log,
                    model: _,
                    capacity_ah,
                    initial_soc,
                    cells_in_series,
                    cells_in_parallel,
                    min_rest_s,
                },
        } => {
            if !(capacity_ah > 0.0 && capacity_ah.is_finite()) {
                return Err(format!(
                    "--capacity-ah {capacity_ah} is not allowed; must be greater than 0"
                ));
            }
            if !(0.0..=1.0).contains(&initial_soc) {
                return Err(format!(
                    "--initial-soc {initial_soc} is out of range; allowed 0 to 1"
                ));
            }
            if cells_in_series == 0 || cells_in_parallel == 0 {
                return Err("--cells-in-series and --cells-in-parallel must be at least 1".into());
            }
            let pulses = tractive_io::battery_profile::read_pulse_log(
                &log,
                cells_in_series,
                cells_in_parallel,
            )?;
            let opts = tractive_core::procedures::battery_fit::FitOptions {
                capacity_ah: capacity_ah / cells_in_parallel as f64,
                initial_soc,
                min_rest_s,
            };
            let fit = tractive_core::procedures::battery_fit::fit_thevenin(&pulses, &opts)
                .map_err(|e| format!("{}: {e}", log.display()))?;
            say!(
                out,
                "# Thevenin 2-RC cell fitted to {} ({} samples, {} model evaluations)",
                log.display(),
                fit.samples,
                fit.evaluations
            );
            say!(
                out,
                "# voltage error per cell: RMS {:.3} mV, max {:.3} mV",
                fit.rms_error_v * 1e3,
                fit.max_error_v * 1e3
            );
            say!(
                out,
                "# time constants: tau1 = {:.2} s, tau2 = {:.1} s",
                fit.cell.r1_ohm * fit.cell.c1_f,
                fit.cell.r2_ohm * fit.cell.c2_f
            );
            out.push_str(
                &tractive_io::battery_profile::cell_section(&fit.cell)
                    .map_err(|e| e.to_string())?,
            );
            Ok(())
        }
        Command::Range {
            scenario,
            vehicle,
            cycle,
            sequence,
            trace_miss_kmh,
            ambient_c,
            out: out_file,
            json,
        } => {
            if !(trace_miss_kmh > 0.0 && trace_miss_kmh <= 100.0) {
                return Err(format!("--trace-miss-kmh {trace_miss_kmh} is out of range; allowed greater than 0 up to 100"));
            }
            let overrides = Overrides {
                vehicle,
                cycle,
                ..Default::default()
            };
            let sc = load_scenario(scenario.as_deref(), &overrides)?;
            let cycles = match &sequence {
                Some(name) => {
                    cycles::sequence(name).ok_or_else(|| format!("unknown sequence `{name}`"))?
                }
                None => vec![sc.cycle.clone()],
            };
            let parts: Vec<&tractive_core::Cycle> = cycles.iter().collect();
            if !ambient_c.is_empty() {
                let what = sequence.unwrap_or_else(|| sc.cycle.name.clone());
                let test = (parts.as_slice(), what.as_str(), trace_miss_kmh);
                let policy = policy(force, scenario.as_deref(), &sc);
                return range_by_ambient(out, &sc, test, &ambient_c, (out_file, policy), json);
            }
            let r = tractive_core::procedures::range::range_test(
                &sc.vehicle,
                &sc.environment,
                &parts,
                trace_miss_kmh,
                &sc.options,
            )
            .map_err(|e| e.to_string())?;
            if json {
                out.push_str(&json_text(&r)?);
                return Ok(());
            }
            let what = sequence.unwrap_or_else(|| sc.cycle.name.clone());
            say!(
                out,
                "{} range on {what}, from SOC {:.0} %",
                sc.vehicle.name,
                100.0 * r.initial_soc
            );
            say!(out, "  range                   {:.1} km", r.range_km);
            say!(
                out,
                "  ended                   {} in repetition {}, cycle {}",
                name_of(&r.end),
                r.repetition,
                r.cycle
            );
            say!(
                out,
                "  driving time            {:.2} h",
                r.duration_s / 3600.0
            );
            say!(
                out,
                "  battery energy used     {:.2} kWh ({} Wh/km)",
                r.energy_used_kwh,
                or_na(r.consumption_wh_per_km, |x| format!("{x:.1}"))
            );
            say!(
                out,
                "  final SOC               {:.2} %",
                100.0 * r.final_soc
            );
            // What the auxiliary loads and the cabin cost: the same test without them.
            if !sc.vehicle.aux_loads.is_empty() || sc.vehicle.cabin.is_some() {
                let mut bare = sc.vehicle.clone();
                bare.aux_loads.clear();
                bare.cabin = None;
                let without = tractive_core::procedures::range::range_test(
                    &bare,
                    &sc.environment,
                    &parts,
                    trace_miss_kmh,
                    &sc.options,
                )
                .map_err(|e| e.to_string())?;
                say!(
                    out,
                    "  without aux loads, HVAC {:.1} km ({:+.1} %)",
                    without.range_km,
                    100.0 * (without.range_km / r.range_km - 1.0)
                );
            }
            Ok(())
        }
        Command::Perf {
            scenario,
            vehicle,
            grade_pct,
            gradeability_speed_kmh,
            json,
        } => {
            if !(-30.0..=30.0).contains(&grade_pct) {
                return Err(format!(
                    "--grade-pct {grade_pct} is out of range; allowed -30 to 30"
                ));
            }
            if !(gradeability_speed_kmh > 0.0 && gradeability_speed_kmh <= 300.0) {
                return Err(format!("--gradeability-speed-kmh {gradeability_speed_kmh} is out of range; allowed greater than 0 up to 300"));
            }
            let overrides = Overrides {
                vehicle,
                cycle: None,
                ..Default::default()
            };
            let sc = load_scenario(scenario.as_deref(), &overrides)?;
            let p = tractive_core::procedures::perf::performance(
                &sc.vehicle,
                &sc.environment,
                grade_pct,
                gradeability_speed_kmh,
            )
            .map_err(|e| e.to_string())?;
            if json {
                out.push_str(&json_text(&p)?);
                return Ok(());
            }
            let t = |x: Option<f64>| x.map_or("not reached".to_string(), |s| format!("{s:.2} s"));
            say!(out, "{} performance", sc.vehicle.name);
            say!(
                out,
                "  0-40 / 0-50 / 0-100 km/h   {} / {} / {}",
                t(p.t_0_40_kmh_s),
                t(p.t_0_50_kmh_s),
                t(p.t_0_100_kmh_s)
            );
            say!(
                out,
                "  400 m                      {} at {}",
                t(p.t_400_m_s),
                p.speed_at_400_m_kmh
                    .map_or("-".into(), |v| format!("{v:.1} km/h"))
            );
            say!(
                out,
                "  acceleration limited by    {}",
                name_of(&p.acceleration_limit)
            );
            say!(
                out,
                "  top speed                  {:.1} km/h ({})",
                p.top_speed_kmh,
                name_of(&p.top_speed_limit)
            );
            say!(
                out,
                "  top speed on {:+.1} %        {:.1} km/h",
                p.grade_pct,
                p.top_speed_on_grade_kmh
            );
            // 50 % is the search's bound (tyre grip is not modelled yet).
            let grade = |g: f64| {
                if g >= 50.0 {
                    "50 % or more".to_string()
                } else {
                    format!("{g:.2} %")
                }
            };
            say!(
                out,
                "  steepest grade at {:.0} km/h  {}",
                p.gradeability_speed_kmh,
                grade(p.max_grade_at_speed_pct)
            );
            say!(
                out,
                "  steepest start             {}",
                grade(p.max_grade_from_standstill_pct)
            );
            Ok(())
        }
        Command::Sweep {
            scenario,
            sets,
            method,
            samples,
            seed,
            threads,
            out: out_file,
        } => {
            let (label, text, base_dir) = scenario_text(scenario.as_deref())?;
            // Check the base as a scenario first, for located errors.
            let checked = tractive_io::load_str(&label, &text, &base_dir, &Overrides::default())
                .map_err(|e| e.to_string())?;
            let sweep_policy = policy(force, scenario.as_deref(), &checked);
            let base: toml::Table = toml::from_str(&text).map_err(|e| format!("{label}: {e}"))?;
            let specs = sets
                .iter()
                .map(|a| tractive_studies::sweep::parse_set(a))
                .collect::<Result<Vec<_>, _>>()?;
            let sampling = match method.as_str() {
                "random" => tractive_studies::sweep::Sampling::Random,
                "lhs" => tractive_studies::sweep::Sampling::LatinHypercube,
                _ => tractive_studies::sweep::Sampling::Grid,
            };
            let runs = tractive_studies::sweep::plan(&specs, sampling, samples, seed)?;
            tractive_studies::sweep::check_keys(&base, &base_dir, &runs)?;
            if let Some(n) = threads {
                if n == 0 || n > 1024 {
                    return Err(format!("--threads {n} is out of range; allowed 1 to 1024"));
                }
            }
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads.unwrap_or(0))
                .build()
                .map_err(|e| e.to_string())?;
            let t0 = std::time::Instant::now();
            let (results, interrupted) = progress::watched("sweep", runs.len(), |p| {
                pool.install(|| tractive_studies::sweep::run(&base, &base_dir, &runs, p))
            });
            let elapsed = t0.elapsed().as_secs_f64();
            let finished = results.iter().flatten().count();
            let failed = results.iter().flatten().filter(|r| r.is_err()).count();
            match &out_file {
                Some(path) => {
                    let bytes = if path
                        .extension()
                        .is_some_and(|e| e.eq_ignore_ascii_case("parquet"))
                    {
                        tractive_studies::sweep::parquet(&runs, &results)?
                    } else {
                        tractive_studies::sweep::csv(&runs, &results).into_bytes()
                    };
                    output::write_file(path, &bytes, &sweep_policy)?;
                    say!(
                        out,
                        "{finished} runs ({failed} failed) in {elapsed:.3} s on {} threads ({:.0} runs/s); wrote {}",
                        pool.current_num_threads(),
                        finished as f64 / elapsed.max(1e-9),
                        path.display()
                    );
                }
                None => out.push_str(&tractive_studies::sweep::csv(&runs, &results)),
            }
            if let Some(Err(e)) = results.iter().flatten().find(|r| r.is_err()) {
                if failed == finished && !interrupted {
                    return Err(format!("every run failed; the first: {e}"));
                }
                eprintln!("note: {failed} runs failed; the first: {e}");
            }
            if interrupted {
                return Err(format!(
                    "interrupted: {finished} of {} runs finished; their rows are complete{}",
                    runs.len(),
                    out_file
                        .as_ref()
                        .map(|p| format!(" in {}", p.display()))
                        .unwrap_or_default()
                ));
            }
            Ok(())
        }
        Command::Uncertainty {
            scenario,
            vehicle,
            cycle,
            params,
            input_noise,
            samples,
            seed,
            outputs,
            json,
        } => {
            let overrides = Overrides {
                vehicle,
                cycle: cycle.clone(),
                ..Default::default()
            };
            let (label, text, base_dir) = scenario_text(scenario.as_deref())?;
            let sc = tractive_io::load_str(&label, &text, &base_dir, &overrides)
                .map_err(|e| e.to_string())?;
            // The cycle as the scenario names it (a file path stays relative to the scenario).
            let (cycle_ref, base_dir) = match &cycle {
                Some(c) => (c.clone(), PathBuf::from(".")),
                None => {
                    let t: toml::Table = toml::from_str(&text).map_err(|e| e.to_string())?;
                    let named = t.get("cycle").and_then(|v| v.as_str());
                    (named.unwrap_or(&sc.cycle.name).to_string(), base_dir)
                }
            };
            let tolerances = params
                .iter()
                .map(|p| tractive_studies::uncertainty::parse_tolerance(p))
                .collect::<Result<Vec<_>, _>>()?;
            let speed_noise = match &input_noise {
                None => 0.0,
                Some(spec) => {
                    let t = tractive_studies::uncertainty::parse_tolerance(spec)?;
                    if t.key != "speed" {
                        return Err(format!("--input-noise {spec}: only speed=TOL is supported"));
                    }
                    t.relative
                }
            };
            if tolerances.is_empty() && speed_noise == 0.0 {
                return Err("give at least one --param KEY=TOL or --input-noise speed=TOL".into());
            }
            let outs: Vec<String> = if outputs.is_empty() {
                tractive_studies::uncertainty::OUTPUTS
                    .iter()
                    .map(|s| s.to_string())
                    .collect()
            } else {
                outputs
            };
            let settings = tractive_studies::uncertainty::Settings {
                params: tolerances,
                speed_noise,
                samples,
                seed,
                outputs: outs,
            };
            let (stats, interrupted) = progress::watched("uncertainty", samples, |p| {
                tractive_studies::uncertainty::run(&sc, &cycle_ref, &base_dir, &settings, p)
            });
            let stats = stats?;
            let used = stats.first().map_or(0, |s| s.samples);
            if interrupted {
                eprintln!(
                    "interrupted: reporting on the {used} of {samples} samples that finished"
                );
            }
            if json {
                out.push_str(&json_text(&stats)?);
                return Ok(());
            }
            say!(
                out,
                "{} on {}: {used} samples, seed {seed}",
                sc.vehicle.name,
                sc.cycle.name
            );
            say!(
                out,
                "{:<24} {:>12} {:>12} {:>10} {:>7} {:>12} {:>12}",
                "output",
                "base",
                "mean",
                "std",
                "std_%",
                "p5",
                "p95"
            );
            for st in &stats {
                say!(
                    out,
                    "{:<24} {:>12.5} {:>12.5} {:>10.5} {:>7.2} {:>12.5} {:>12.5}",
                    st.output,
                    st.base,
                    st.mean,
                    st.std,
                    st.relative_std_pct,
                    st.p5,
                    st.p95
                );
                let shares: Vec<String> = st
                    .variance_share
                    .iter()
                    .map(|(k, v)| format!("{k} {:.0} %", 100.0 * v))
                    .collect();
                say!(out, "  share of variance: {}", shares.join(", "));
            }
            Ok(())
        }
        Command::Cases {
            file,
            example,
            out: out_dir,
            plot,
            json,
        } => {
            let study = match (&file, &example) {
                (Some(path), None) => tractive_studies::cases::load_file(path),
                (None, Some(_)) => tractive_studies::cases::load_str(
                    "<example bench>",
                    tractive_studies::cases::BENCH_EXAMPLE,
                    std::path::Path::new("."),
                ),
                (Some(_), Some(_)) => {
                    return Err("give a case-study file or --example, not both".into())
                }
                (None, None) => return Err("give a case-study file, or --example bench".into()),
            }
            .map_err(|e| e.to_string())?;
            let rows = tractive_studies::cases::run(&study)?;
            if let Some(dir) = &out_dir {
                let inputs = file.iter().cloned().chain(
                    study
                        .cases
                        .iter()
                        .flat_map(|(_, sc)| sc.inputs.iter().cloned()),
                );
                let mut set =
                    output::OutputDir::create(dir, &output::Overwrite::new(force, inputs))?;
                set.write(
                    "cases.csv",
                    tractive_studies::cases::cases_csv(&rows).as_bytes(),
                )?;
                if plot {
                    let figure = tractive_plot::compare::cases_figure(study.title(), &rows);
                    tractive_plot::write_into(
                        &[figure],
                        &mut set,
                        "plots/",
                        tractive_plot::Formats::BOTH,
                    )?;
                }
                let written = set.commit()?;
                let mut note = String::new();
                say_written(&mut note, &written);
                eprint!("{note}");
            }
            if json {
                out.push_str(&json_text(&rows)?);
                return Ok(());
            }
            say!(out, "{}", study.title());
            say!(
                out,
                "{:<28} {:>12} {:>13} {:>12} {:>11} {:>10} {:>9}",
                "case",
                "total_J",
                "recovered_J",
                "net_J",
                "max_W",
                "change_%",
                "Wh/km"
            );
            for (k, r) in rows.iter().enumerate() {
                let mark = if k == study.reference {
                    " (reference)"
                } else {
                    ""
                };
                say!(
                    out,
                    "{:<28} {:>12.0} {:>13.0} {:>12.0} {:>11.0} {:>+10.1} {:>9}{mark}",
                    r.case,
                    r.total_energy_j,
                    r.recovered_energy_j,
                    r.net_energy_j,
                    r.max_power_w,
                    r.net_energy_change_pct,
                    or_na(r.energy_wh_per_km, |x| format!("{x:.2}"))
                );
            }
            Ok(())
        }
        Command::Batteries {
            command: VehiclesCommand::List,
        } => {
            say!(
                out,
                "{:<24} {:>8} {:>10} {:>9}  model",
                "name",
                "cells",
                "energy_kwh",
                "mass_kg"
            );
            for name in presets::battery_names() {
                let b = tractive_io::battery_profile::battery_preset(name)?;
                let model = b.cell.tag();
                say!(
                    out,
                    "{:<24} {:>8} {:>10.2} {:>9}  {model}",
                    name,
                    format!("{}s{}p", b.cells_in_series, b.cells_in_parallel),
                    b.ocv_at(0.5) * b.capacity_c() / 3.6e6,
                    b.pack_mass_kg()
                        .map_or("-".to_string(), |m| format!("{m:.1}"))
                );
            }
            Ok(())
        }
        Command::Batteries {
            command: VehiclesCommand::Show { name },
        } => {
            out.push_str(
                presets::battery_text(&name).ok_or_else(|| presets::unknown_battery(&name))?,
            );
            Ok(())
        }
        Command::Plot {
            path,
            out: out_dir,
            format,
            x,
            y,
        } => {
            let formats = tractive_plot::Formats::parse(&format)?;
            let request = tractive_plot::PlotRequest { x, y };
            let (figures, default_dir) = tractive_plot::figures_for(&path, &request)?;
            let dir = out_dir.unwrap_or(default_dir);
            // What it drew from: the file, or every file of the folder.
            let inputs: Vec<PathBuf> = if path.is_dir() {
                std::fs::read_dir(&path)
                    .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
                    .unwrap_or_default()
            } else {
                vec![path.clone()]
            };
            let written = tractive_plot::write(
                &figures,
                &dir,
                formats,
                &output::Overwrite::new(force, inputs),
            )?;
            say_written(out, &written);
            Ok(())
        }
        Command::Cycles {
            command: CyclesCommand::List,
        } => {
            say!(
                out,
                "{:<22} {:>10} {:>13} {:>13}",
                "name",
                "duration_s",
                "distance_km",
                "max_speed_kmh"
            );
            for name in cycles::bundled_names() {
                let c = cycles::bundled(name).ok_or("bundled cycle missing")?;
                let s = c.stats();
                say!(
                    out,
                    "{:<22} {:>10.0} {:>13.3} {:>13.2}",
                    name,
                    s.duration_s,
                    s.distance_km,
                    s.max_speed_kmh
                );
            }
            Ok(())
        }
        Command::Cycles {
            command: CyclesCommand::Show { name_or_file, json },
        } => {
            let c = cycles::resolve(&name_or_file, std::path::Path::new("."))
                .map_err(|e| e.to_string())?;
            if json {
                out.push_str(&json_text(&c.stats())?);
            } else {
                print_cycle_stats(out, &c);
            }
            Ok(())
        }
        Command::Cycles {
            command:
                CyclesCommand::Import {
                    file,
                    out: target,
                    step,
                    position_noise_m,
                    elevation_noise_m,
                },
        } => {
            use tractive_io::gps;
            let (display, text) = read_text(&file)?;
            let options = gps::GpsOptions {
                step_s: step,
                position_noise_m,
                elevation_noise_m,
                ..Default::default()
            };
            for (name, v, lo, hi) in [
                ("--step", step, 0.01, 60.0),
                ("--position-noise-m", position_noise_m, 0.01, 100.0),
                ("--elevation-noise-m", elevation_noise_m, 0.01, 200.0),
            ] {
                if !(lo..=hi).contains(&v) {
                    return Err(format!("{name} {v}: allowed {lo} to {hi}"));
                }
            }
            let stem = file
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            let (cycle, report) = gps::cycle_from_text(&display, &stem, &text, &options)
                .map_err(|e| e.to_string())?;
            let d = tractive_core::cycle::cumulative_distance(cycle.time_s(), cycle.speed_mps());
            let mut cursor = 0;
            let rows: Vec<[f64; 3]> = (0..cycle.len())
                .map(|k| {
                    [
                        cycle.time_s()[k],
                        cycle.speed_mps()[k] * 3.6,
                        cycle.grade().at(d[k], &mut cursor) * 100.0,
                    ]
                })
                .collect();
            let csv =
                tractive_io::output::table_csv(&["time_s", "speed_kmh", "grade_pct"], rows.iter());
            match &target {
                Some(path) => {
                    output::write_file(
                        path,
                        csv.as_bytes(),
                        &output::Overwrite::new(force, [file.clone()]),
                    )?;
                    say!(
                        out,
                        "{display}: {} fixes, {:.3} km along the smoothed track{}{}",
                        report.fixes,
                        report.gps_distance_km,
                        if report.receiver_speed {
                            ", the receiver's speed"
                        } else {
                            ", speed from positions"
                        },
                        if report.elevation {
                            format!(
                                ", grade from elevation ({} outliers dropped)",
                                report.elevation_outliers
                            )
                        } else {
                            ", no elevation: flat".to_string()
                        }
                    );
                    print_cycle_stats(out, &cycle);
                    say!(out, "wrote {}", path.display());
                }
                None => out.push_str(&csv),
            }
            Ok(())
        }
        Command::Vehicles {
            command: VehiclesCommand::List,
        } => {
            say!(out, "{:<20} description", "name");
            for name in presets::names() {
                let v = tractive_io::preset(name).map_err(|e| e.to_string())?;
                say!(out, "{:<20} {}", name, v.description);
            }
            Ok(())
        }
        Command::Compare {
            scenario,
            vehicle,
            measured,
            maps,
            step,
            pedals,
            out: out_dir,
            plot,
            json,
        } => {
            use tractive_studies::compare;
            if !(0.01..=60.0).contains(&step) {
                return Err(format!("--step {step}: allowed 0.01 to 60 s"));
            }
            let maps: Vec<compare::Mapping> = maps
                .iter()
                .map(|m| compare::parse_mapping(m))
                .collect::<Result<_, _>>()?;
            let (file, text) = read_text(&measured)?;
            let log = compare::read_log(&file, &text, &maps)?;
            let overrides = Overrides {
                vehicle,
                cycle: None,
                ..Default::default()
            };
            let mut sc = load_scenario(scenario.as_deref(), &overrides)?;
            sc.cycle = compare::trace(&log, step)?;
            sc.options.record_timeseries = true;
            if pedals {
                sc.options.pedals = Some(compare::pedal_log(&log)?);
                sc.options.mode = tractive_core::engine::options::Mode::Dynamic;
            }
            let result = sc.run().map_err(|e| e.to_string())?;
            let ts = result
                .timeseries
                .as_ref()
                .ok_or("the run recorded no time series")?;
            let mut stats = compare::compare(&log, ts);
            let mut written = Vec::new();
            if pedals {
                // The pedals drove the run: they match by construction.
                stats.retain(|s| s.signal != "throttle" && s.signal != "brake");
            }
            if let Some(dir) = &out_dir {
                let time = ts.column("time_s").unwrap_or_default();
                let mut names = vec!["time_s".to_string()];
                for st in &stats {
                    names.push(format!("{}_simulated", st.signal));
                    names.push(format!("{}_measured", st.signal));
                }
                let rows: Vec<Vec<f64>> = (0..time.len())
                    .map(|k| {
                        std::iter::once(time[k])
                            .chain(
                                stats
                                    .iter()
                                    .flat_map(|st| [st.simulated[k], st.measured[k]]),
                            )
                            .collect()
                    })
                    .collect();
                let header: Vec<&str> = names.iter().map(String::as_str).collect();
                let csv = output::table_csv(&header, rows.iter());
                let inputs = policy(force, scenario.as_deref(), &sc)
                    .inputs
                    .into_iter()
                    .chain([measured.clone()]);
                let mut set =
                    output::OutputDir::create(dir, &output::Overwrite::new(force, inputs))?;
                set.write("compare.csv", csv.as_bytes())?;
                set.write("compare.json", json_text(&stats)?.as_bytes())?;
                if plot {
                    let figures = compare_figures(&time, &stats);
                    tractive_plot::write_into(
                        &figures,
                        &mut set,
                        "plots/",
                        tractive_plot::Formats::BOTH,
                    )?;
                }
                written = set.commit()?;
            }
            if json {
                out.push_str(&json_text(&stats)?);
                return Ok(());
            }
            say!(
                out,
                "{} replaying {file} ({} samples, {:.0} s)",
                sc.vehicle.name,
                log.time_s.len(),
                log.time_s[log.time_s.len() - 1]
            );
            say!(
                out,
                "{:<24} {:<20} {:>10} {:>10} {:>10} {:>8} {:>10}",
                "signal",
                "log column",
                "RMSE",
                "MAE",
                "max err",
                "corr",
                "integral"
            );
            for st in &stats {
                say!(
                    out,
                    "{:<24} {:<20} {:>10.4} {:>10.4} {:>10.4} {:>8.4} {:>+9.2}%",
                    st.signal,
                    st.column,
                    st.rmse,
                    st.mae,
                    st.max_error,
                    st.correlation,
                    st.integral_error_pct
                );
            }
            say_written(out, &written);
            Ok(())
        }
        Command::Validate {
            data,
            powertrain,
            charging_efficiency,
            out: target,
            json,
        } => {
            use tractive_studies::validate;
            let (data_file, data_text) =
                file_or_bundled(data.as_deref(), "<bundled EPA example>", validate::EXAMPLE)?;
            let (pt_file, pt_text) = file_or_bundled(
                powertrain.as_deref(),
                "<generic powertrain assumption>",
                validate::GENERIC_POWERTRAIN,
            )?;
            let assumption = validate::Assumption::load(&pt_file, &pt_text)?;
            let measurements = validate::read(&data_file, &data_text, charging_efficiency)?;
            let rows = validate::run(&measurements, &assumption)?;
            let mae = validate::mean_absolute_error_pct(&rows);
            if let Some(path) = &target {
                let mut csv = String::from("vehicle,cycle,measured_wh_per_km,predicted_wh_per_km,error_pct,max_speed_deficit_kmh\n");
                for r in &rows {
                    let _ = writeln!(
                        csv,
                        "{},{},{},{},{},{}",
                        r.vehicle,
                        r.cycle,
                        r.measured_wh_per_km,
                        r.predicted_wh_per_km,
                        r.error_pct,
                        r.max_speed_deficit_kmh
                    );
                }
                let inputs = data.iter().chain(&powertrain).cloned();
                output::write_file(path, csv.as_bytes(), &output::Overwrite::new(force, inputs))?;
            }
            if json {
                out.push_str(&json_text(&serde_json::json!({
                    "data": data_file,
                    "powertrain": pt_file,
                    "assumption": validate::describe(&assumption.vehicle),
                    "rows": rows,
                    "mean_absolute_error_pct": mae,
                }))?);
                return Ok(());
            }
            say!(out, "{data_file} on the powertrain assumption {pt_file}:");
            say!(
                out,
                "  {} (the same for every row)",
                validate::describe(&assumption.vehicle)
            );
            if measurements
                .iter()
                .any(|m| m.column.to_ascii_lowercase().starts_with("ac_"))
            {
                let eta = charging_efficiency.map_or(
                    "each row's charging_efficiency_ube_over_recharge".to_string(),
                    |e| e.to_string(),
                );
                say!(
                    out,
                    "  AC-based figures are made DC with the charging efficiency {eta}"
                );
            }
            say!(
                out,
                "{:<28} {:<10} {:>12} {:>12} {:>8}",
                "vehicle",
                "cycle",
                "measured",
                "predicted",
                "error"
            );
            say!(
                out,
                "{:<28} {:<10} {:>12} {:>12} {:>8}",
                "",
                "",
                "Wh/km",
                "Wh/km",
                "%"
            );
            for r in &rows {
                let behind = if r.max_speed_deficit_kmh > 0.5 {
                    format!(
                        "  (fell behind the trace by up to {:.1} km/h)",
                        r.max_speed_deficit_kmh
                    )
                } else {
                    String::new()
                };
                say!(
                    out,
                    "{:<28} {:<10} {:>12.1} {:>12.1} {:>+8.1}{behind}",
                    r.vehicle,
                    r.cycle,
                    r.measured_wh_per_km,
                    r.predicted_wh_per_km,
                    r.error_pct
                );
            }
            say!(
                out,
                "mean absolute error {mae:.1} % over {} measured figures",
                rows.len()
            );
            if let Some(path) = &target {
                say!(out, "wrote {}", path.display());
            }
            Ok(())
        }
        Command::Dyno {
            scenario,
            vehicle,
            cycle,
            bench_inertia_kgm2,
            out,
        } => {
            let overrides = Overrides {
                vehicle,
                cycle,
                pedals: None,
            };
            let sc = load_scenario(scenario.as_deref(), &overrides)?;
            let p = tractive_studies::dyno::profile(&sc, bench_inertia_kgm2)?;
            let peak = |x: &[f64]| x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            println!(
                "{} on {}: bench inertia {} kg m^2\n  peak speed reference {:.0} rpm, peak load torque {:.1} N m, peak load power {:.2} kW",
                sc.vehicle.name,
                sc.cycle.name,
                bench_inertia_kgm2,
                peak(&p.speed_reference_rpm),
                peak(&p.load_torque_nm),
                peak(&p.load_power_w) / 1e3
            );
            if let Some(path) = out {
                output::write_file(
                    &path,
                    tractive_studies::dyno::csv(&p).as_bytes(),
                    &policy(force, scenario.as_deref(), &sc),
                )?;
                println!("  wrote {} ({} rows)", path.display(), p.time_s.len());
            }
            Ok(())
        }
        Command::Serve { port, data_dir } => {
            let runtime = tokio::runtime::Builder::new_multi_thread()
                .enable_all()
                .build()
                .map_err(|e| format!("cannot start the server's runtime: {e}"))?;
            let files = match &data_dir {
                Some(d) => format!("files from {} only", d.display()),
                None => "no files (scenarios carry their data inline)".into(),
            };
            let config = tractive_web::Config {
                port,
                data_dir,
                ..Default::default()
            };
            runtime.block_on(tractive_web::serve(config, |ready| {
                eprintln!(
                    "tractive serving on {} (the page; Ctrl-C stops it; see docs/web.md)\n  \
                     reads {files}\n  API token for scripts: {} (header {})",
                    ready.url(),
                    ready.token,
                    tractive_web::TOKEN_HEADER
                );
            }))
        }
        Command::Tune {
            scenario,
            vehicle,
            cycle,
            index,
            kp,
            ki,
            grid,
            refinements,
            json,
        } => {
            let overrides = Overrides {
                vehicle,
                cycle,
                ..Default::default()
            };
            let sc = load_scenario(scenario.as_deref(), &overrides)?;
            let range = |flag: &str, text: &str| -> Result<(f64, f64), String> {
                let parsed = text
                    .split_once(':')
                    .and_then(|(a, b)| Some((a.trim().parse().ok()?, b.trim().parse().ok()?)));
                parsed.ok_or_else(|| format!("--{flag} {text}: give LOW:HIGH, e.g. 0.02:5"))
            };
            let options = tractive_studies::tune::TuneOptions {
                index: tractive_studies::tune::Index::parse(&index)?,
                kp_range: range("kp", &kp)?,
                ki_range: range("ki", &ki)?,
                grid,
                refinements,
            };
            let result = tractive_studies::tune::tune(&sc, &options)?;
            let row = |t: &tractive_studies::tune::Trial| {
                serde_json::json!({
                    "kp": t.kp, "ki": t.ki, "iae_m": t.indices.iae_m,
                    "ise_m2_per_s": t.indices.ise_m2_per_s, "itae_m_s": t.indices.itae_m_s,
                    "itse_m2": t.indices.itse_m2,
                    "max_tracking_error_kmh": t.indices.max_tracking_error_kmh,
                })
            };
            if json {
                let v = serde_json::json!({
                    "index": index.to_ascii_lowercase(),
                    "best_at_edge": {"kp": result.at_edge.0, "ki": result.at_edge.1},
                    "baseline": row(&result.baseline),
                    "trials": result.trials.iter().map(row).collect::<Vec<_>>(),
                });
                out.push_str(&json_text(&v)?);
                return Ok(());
            }
            say!(
                out,
                "{} on {}: driver gains by {} ({} runs)",
                sc.vehicle.name,
                sc.cycle.name,
                index.to_ascii_uppercase(),
                result.trials.len() + 1
            );
            say!(
                out,
                "{:>9} {:>9} {:>10} {:>12} {:>10} {:>12} {:>9}",
                "kp",
                "ki",
                "IAE m",
                "ISE m2/s",
                "ITAE m s",
                "ITSE m2",
                "max km/h"
            );
            let line = |t: &tractive_studies::tune::Trial, tag: &str| {
                // Tuning refuses runs without a trace: the indices are there.
                let i = |x: Option<f64>| x.unwrap_or(f64::NAN);
                format!(
                    "{:>9.4} {:>9.4} {:>10.4} {:>12.4e} {:>10.2} {:>12.4e} {:>9.3}{tag}",
                    t.kp,
                    t.ki,
                    i(t.indices.iae_m),
                    i(t.indices.ise_m2_per_s),
                    i(t.indices.itae_m_s),
                    i(t.indices.itse_m2),
                    i(t.indices.max_tracking_error_kmh)
                )
            };
            for t in result.trials.iter().take(8) {
                say!(out, "{}", line(t, ""));
            }
            say!(
                out,
                "{}",
                line(&result.baseline, "   (the scenario's gains)")
            );
            let best = &result.trials[0];
            for (at_edge, flag) in [(result.at_edge.0, "--kp"), (result.at_edge.1, "--ki")] {
                if at_edge {
                    say!(out, "note: the best gain is on the edge of {flag}'s range; widen it to search further");
                }
            }
            say!(
                out,
                "\n[options.driver]\nkp = {:.4}\nki = {:.4}",
                best.kp,
                best.ki
            );
            Ok(())
        }
        Command::Motor {
            command:
                MotorCommand::Map {
                    machine,
                    efficiency,
                    max_speed_rpm,
                    speeds,
                    torques,
                    out: target,
                    plot,
                },
        } => {
            let (display, text) = read_text(&machine)?;
            let file = tractive_io::machine::read(&display, &text)?;
            let grid = tractive_core::components::machine::MapGrid {
                speeds,
                torques,
                losses: if efficiency {
                    tractive_core::components::machine::MapKind::EfficiencyMap
                } else {
                    tractive_core::components::machine::MapKind::LossMap
                },
            };
            grid.validate().map_err(|e| format!("--{e}"))?;
            tractive_core::util::check::in_range("max-speed-rpm", max_speed_rpm, 100.0, 50_000.0)
                .map_err(|e| format!("--{e}"))?;
            let rpm = tractive_core::util::units::RPM_PER_RAD_S;
            let max_w = max_speed_rpm / rpm;
            let map = file
                .machine
                .efficiency_map(file.supply_v, max_w, speeds, torques);
            let motor = file
                .machine
                .quasi_static_motor(file.supply_v, max_w, grid)
                .map_err(|e| format!("{display}: {e}"))?;
            let section = machine_map_section(&display, &file, &map, &motor)?;
            let read = output::Overwrite::new(force, [machine.clone()]);
            if let Some(dir) = &plot {
                for f in tractive_plot::write(
                    &[machine_map_figure(&display, &map)],
                    dir,
                    tractive_plot::Formats::BOTH,
                    &read,
                )? {
                    eprintln!("wrote {}", f.display());
                }
            }
            match target {
                Some(path) => {
                    output::write_file(&path, section.as_bytes(), &read)?;
                    say!(out, "wrote {}", path.display());
                }
                None => out.push_str(&section),
            }
            Ok(())
        }
        Command::Import {
            command: ImportCommand::Fastsim { file, out: target },
        } => {
            let imported = tractive_io::fastsim::import_file(&file).map_err(|e| e.to_string())?;
            for item in &imported.approximated {
                eprintln!("approximated: {item}");
            }
            for item in &imported.not_imported {
                eprintln!("not imported: {item}");
            }
            match target {
                Some(path) => {
                    output::write_file(
                        &path,
                        imported.toml.as_bytes(),
                        &output::Overwrite::new(force, [file.clone()]),
                    )?;
                    say!(out, "wrote {}", path.display());
                }
                None => out.push_str(&imported.toml),
            }
            Ok(())
        }
        Command::Vehicles {
            command: VehiclesCommand::Show { name },
        } => {
            let text = presets::text(&name).ok_or_else(|| presets::unknown(&name))?;
            out.push_str(text);
            Ok(())
        }
    }
}

/// A cycle's statistics, one per line (as `tractive cycles show`).
fn print_cycle_stats(out: &mut String, c: &tractive_core::Cycle) {
    let s = c.stats();
    say!(out, "cycle                       {}", c.name);
    say!(out, "samples                     {}", c.len());
    say!(out, "duration                    {:.0} s", s.duration_s);
    say!(out, "distance                    {:.4} km", s.distance_km);
    say!(
        out,
        "max speed                   {:.2} km/h",
        s.max_speed_kmh
    );
    say!(
        out,
        "mean speed (with stops)     {:.2} km/h",
        s.mean_speed_kmh
    );
    say!(
        out,
        "mean speed (moving)         {:.2} km/h",
        s.mean_moving_speed_kmh
    );
    say!(
        out,
        "idle time                   {:.0} s ({:.1} %)",
        s.idle_time_s,
        s.idle_share_pct
    );
    say!(out, "stops                       {}", s.stops);
    say!(
        out,
        "max acceleration            {:.3} m/s^2",
        s.max_acceleration_mps2
    );
    say!(
        out,
        "max deceleration            {:.3} m/s^2",
        s.max_deceleration_mps2
    );
    say!(
        out,
        "RMS acceleration            {:.3} m/s^2",
        s.rms_acceleration_mps2
    );
    say!(
        out,
        "positive kinetic energy     {:.4} m/s^2",
        s.positive_kinetic_energy_mps2
    );
    say!(
        out,
        "kinetic intensity           {:.4} 1/km",
        s.kinetic_intensity_per_km
    );
    say!(
        out,
        "elevation gain              {:.1} m",
        s.elevation_gain_m
    );
}

/// An energy to four places, never "-0.0000": a total that rounds to zero
/// prints as zero whatever the sign of its rounding error.
fn f4(x: f64) -> String {
    let text = format!("{x:.4}");
    match text.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => text,
    }
}

fn print_summary(out: &mut String, s: &Summary) {
    say!(out, "{} on {}", s.vehicle, s.cycle);
    let mut row = |label: &str, value: String| {
        say!(out, "  {label:<38} {value}");
    };
    row(
        "distance",
        format!(
            "{:.3} km (trace {})",
            s.distance_km,
            or_na(s.trace_distance_km, |x| format!("{x:.3} km"))
        ),
    );
    row("duration", format!("{:.0} s", s.duration_s));
    row(
        "battery energy out / in / net",
        format!(
            "{} / {} / {} kWh",
            f4(s.battery_energy_out_kwh),
            f4(s.battery_energy_in_kwh),
            f4(s.battery_net_energy_kwh)
        ),
    );
    row(
        "consumption",
        match (s.energy_wh_per_km, s.energy_kwh_per_100km) {
            (Some(wh), Some(kwh)) => format!("{wh:.1} Wh/km ({kwh:.2} kWh/100 km)"),
            _ => "n/a (no distance driven)".to_string(),
        },
    );
    row(
        "SOC",
        format!(
            "{:.2} % -> {:.2} %",
            100.0 * s.initial_soc,
            100.0 * s.final_soc
        ),
    );
    row(
        "regen returned to DC bus",
        format!("{} kWh", f4(s.regen_energy_kwh)),
    );
    row(
        "friction brakes",
        format!("{} kWh", f4(s.friction_brake_energy_kwh)),
    );
    row("aux loads", format!("{} kWh", f4(s.aux_energy_kwh)));
    row(
        "losses: motor / inverter",
        format!("{} / {} kWh", f4(s.motor_loss_kwh), f4(s.inverter_loss_kwh)),
    );
    row(
        "motor shaft: out / in / of battery",
        format!(
            "{} / {} kWh / {}",
            f4(s.motor_shaft_energy_out_kwh),
            f4(s.motor_shaft_energy_in_kwh),
            s.battery_to_shaft_efficiency
                .map_or("-".to_string(), |e| format!("{:.1} %", 100.0 * e))
        ),
    );
    row(
        "losses: driveline / battery",
        format!(
            "{} / {} kWh",
            f4(s.driveline_loss_kwh),
            f4(s.battery_loss_kwh)
        ),
    );
    row(
        "road load: rolling / aero",
        format!(
            "{} / {} kWh",
            f4(s.rolling_resistance_energy_kwh),
            f4(s.aero_drag_energy_kwh)
        ),
    );
    row(
        "peak battery power / regen",
        format!(
            "{:.1} / {:.1} kW",
            s.max_battery_power_kw, s.max_regen_power_kw
        ),
    );
    row(
        "battery current max / voltage min",
        format!(
            "{:.1} A / {:.1} V",
            s.max_battery_current_a, s.min_battery_voltage_v
        ),
    );
    row(
        "trace: max speed deficit",
        or_na(s.max_speed_deficit_kmh, |x| format!("{x:.2} km/h")),
    );
    row(
        "trace: time below / distance lost",
        match (s.time_below_trace_s, s.distance_lost_km) {
            (Some(t), Some(d)) => format!("{t:.0} s / {d:.3} km"),
            _ => "n/a (no trace: a pedal replay without a measured speed)".to_string(),
        },
    );
    row(
        "time limited: motor / battery / regen",
        format!(
            "{:.0} / {:.0} / {:.0} s",
            s.time_motor_limited_s, s.time_battery_limited_s, s.time_regen_limited_s
        ),
    );
    if s.aux_energy_by_load_kwh.len() > 1 {
        let loads: Vec<String> = s
            .aux_energy_by_load_kwh
            .iter()
            .map(|(name, kwh)| format!("{name} {kwh:.4}"))
            .collect();
        row("aux loads by name, kWh", loads.join(", "));
    }
    if let Some(t) = &s.thermal {
        row(
            "max temp: motor / inverter / coolant",
            format!(
                "{:.1} / {:.1} / {:.1} C",
                t.motor_max_temp_c, t.inverter_max_temp_c, t.coolant_max_temp_c
            ),
        );
        row(
            "time above limit: mot / inv / coolant",
            format!(
                "{:.0} / {:.0} / {:.0} s (derated {:.0} s)",
                t.time_motor_above_limit_s,
                t.time_inverter_above_limit_s,
                t.time_coolant_above_limit_s,
                t.time_derated_s
            ),
        );
        row(
            "heat: generated / stored / to air",
            format!(
                "{} / {} / {} kWh (radiator {})",
                f4(t.heat_generated_kwh),
                f4(t.heat_stored_kwh),
                f4(t.heat_to_ambient_kwh),
                f4(t.radiator_heat_kwh)
            ),
        );
    }
    if let Some(t) = &s.tyres {
        row(
            "tyres: slip loss / grip-limited",
            format!(
                "{} kWh / {:.0} s",
                f4(t.tyre_slip_loss_kwh),
                t.time_traction_limited_s
            ),
        );
        row(
            "tyres: slip ratio range",
            format!("{} to {}", f4(t.min_slip_ratio), f4(t.max_slip_ratio)),
        );
    }
    if let Some(d) = &s.dynamic {
        row(
            "dynamic: machine / inner step",
            format!(
                "{} / {} ms ({} steps)",
                d.machine,
                d.inner_step_s * 1e3,
                d.inner_steps
            ),
        );
        row(
            "driver: IAE / ISE / ITAE / ITSE",
            match (d.iae_m, d.ise_m2_per_s, d.itae_m_s, d.itse_m2) {
                (Some(a), Some(b), Some(c), Some(e)) => {
                    format!("{a:.3} m / {b:.3e} m2/s / {c:.1} m s / {e:.3e} m2")
                }
                _ => "n/a (no trace to follow)".to_string(),
            },
        );
        row(
            "driver: max tracking error",
            or_na(d.max_tracking_error_kmh, |x| format!("{x:.2} km/h")),
        );
        row(
            "machine: max current / limited",
            format!(
                "{:.1} A / {:.0} s",
                d.max_machine_current_a, d.time_controller_limited_s
            ),
        );
    }
}
