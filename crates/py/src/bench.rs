//! The live bench from Python: a scenario driven on the virtual bench in
//! this process or on a bench at HOST:PORT (as `tractive bench run`), and a
//! case study live (as `tractive bench cases`). Ctrl-C stops a run (and a
//! case study's running case) as the CLI's does: the load ramps to zero,
//! the stop is sent, and the result says `stopped`.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tractive_bench::control::{self, COLUMNS};
use tractive_bench::link::{Link, LocalLink, Target};
use tractive_bench::settings::BenchSettings;
use tractive_bench::virtual_bench::VirtualBench;
use tractive_bench::BenchError;
use tractive_io::scenario::ScenarioError as IoError;

use super::{load_study, plain_error, py_of, scenario_error, NativeScenario};

/// A bench setting's error as Python's, at the setting it names.
fn bench_error(py: Python<'_>, file: &str, e: BenchError) -> PyErr {
    scenario_error(py, &IoError::at_field(file, &e.key, e.message))
}

/// The settings Python's keywords gave, as JSON.
fn settings_of(py: Python<'_>, json: &str) -> PyResult<BenchSettings> {
    serde_json::from_str(json).map_err(|e| scenario_error(py, &plain_error("bench", e.to_string())))
}

/// Check for Ctrl-C (Python's signal handlers run only with the
/// interpreter) about ten times a second of the loop's time, and stop the
/// run when it came.
fn watch_interrupts<'a>(stop: &'a AtomicBool, every: usize) -> impl FnMut(&control::Tick<'_>) + 'a {
    move |tick| {
        if tick.done % every == 0 && Python::attach(|py| py.check_signals().is_err()) {
            stop.store(true, Ordering::Relaxed);
        }
    }
}

/// `tractive bench run`: (summary, comparison with the offline run, the
/// log by column). `target` None: the virtual bench in this process.
#[pyfunction]
#[pyo3(signature = (scenario, settings, target=None, protocol="udp", registers=None))]
fn bench_run(
    py: Python<'_>,
    scenario: &NativeScenario,
    settings: &str,
    target: Option<&str>,
    protocol: &str,
    registers: Option<&str>,
) -> PyResult<(Py<PyAny>, Py<PyAny>, Py<PyAny>)> {
    let file = scenario.file.as_str();
    let sc = &scenario.scenario;
    let settings = settings_of(py, settings)?;
    let config = settings
        .loop_config(sc)
        .map_err(|e| bench_error(py, file, e))?;
    let mut link: Box<dyn Link + Send> = match target {
        None => {
            let params = settings
                .virtual_bench(config.bench_inertia_kg_m2)
                .map_err(|e| bench_error(py, file, e))?;
            Box::new(LocalLink::new(
                VirtualBench::new(sc, &params).map_err(|e| bench_error(py, file, e))?,
            ))
        }
        Some(address) => Target::named(address, protocol, registers.map(Path::new))
            .and_then(|t| t.connect(&config))
            .map_err(|e| bench_error(py, file, e))?,
    };
    let stop = AtomicBool::new(false);
    let every = ((config.rate_hz / 10.0).round() as usize).max(1);
    let (run, offline) = py
        .detach(|| {
            let run = control::run_watched(
                link.as_mut(),
                sc,
                &config,
                Some(&stop),
                &mut watch_interrupts(&stop, every),
            )?;
            let offline = tractive_bench::compare::offline(sc)?;
            Ok::<_, BenchError>((run, offline))
        })
        .map_err(|e| bench_error(py, file, e))?;
    let comparison = tractive_bench::compare::compare(&run.summary, &offline);
    let log = PyDict::new(py);
    for (c, name) in COLUMNS.iter().enumerate() {
        let column: Vec<f64> = run.rows.iter().map(|r| r[c]).collect();
        log.set_item(*name, PyArray1::from_vec(py, column))?;
    }
    Ok((
        py_of(py, file, &run.summary)?,
        py_of(py, file, &comparison)?,
        log.into_any().unbind(),
    ))
}

/// `tractive bench cases --json`: each case live beside its offline row;
/// Ctrl-C stops the case running (ramped down) and the rest are not run.
#[pyfunction]
#[pyo3(signature = (kind, source, settings))]
fn bench_cases(
    py: Python<'_>,
    kind: &str,
    source: Option<&str>,
    settings: &str,
) -> PyResult<Py<PyAny>> {
    let study = load_study(py, kind, source)?;
    let settings = settings_of(py, settings)?;
    let stop = AtomicBool::new(false);
    // Ten times a second of loop time at the cases' rate (every case runs
    // at the one rate the settings give).
    let rate = settings.rate_hz.unwrap_or(control::DEFAULT_RATE_HZ);
    let every = ((rate / 10.0).round() as usize).max(1);
    let rows = py
        .detach(|| {
            tractive_bench::cases::run(
                &study,
                &settings,
                Some(&stop),
                &mut watch_interrupts(&stop, every),
            )
        })
        .map_err(|e| bench_error(py, &study.name, e))?;
    py_of(py, &study.name, &rows)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(bench_run, m)?)?;
    m.add_function(wrap_pyfunction!(bench_cases, m)?)?;
    Ok(())
}
