#![warn(missing_docs)]
//! # tractive-plot
//!
//! Figures of runs, case studies and sweeps as SVG and PNG: what to draw is
//! built as plain data ([`figure`]) from results ([`run`], [`compare`]), read
//! back from files when needed ([`load`]), and drawn by [`render`].

pub mod compare;
pub mod figure;
pub mod load;
pub mod render;
pub mod run;

use std::path::{Path, PathBuf};

pub use figure::Figure;
use tractive_io::output::{OutputDir, Overwrite};

/// Which files to write per figure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Formats {
    /// Write `<name>.png`.
    pub png: bool,
    /// Write `<name>.svg`.
    pub svg: bool,
}

impl Formats {
    /// PNG and SVG.
    pub const BOTH: Formats = Formats {
        png: true,
        svg: true,
    };

    /// `png`, `svg` or `both`.
    pub fn parse(s: &str) -> Result<Formats, String> {
        match s {
            "png" => Ok(Formats {
                png: true,
                svg: false,
            }),
            "svg" => Ok(Formats {
                png: false,
                svg: true,
            }),
            "both" => Ok(Formats::BOTH),
            other => Err(format!(
                "unknown plot format `{other}`; allowed: png, svg, both"
            )),
        }
    }
}

/// Write each figure as `DIR/<name>.png` and/or `.svg`, as one set
/// ([`OutputDir`]: the folder is new, empty, or earlier figures that
/// `policy` lets it replace); returns the paths written.
pub fn write(
    figures: &[Figure],
    dir: &Path,
    formats: Formats,
    policy: &Overwrite,
) -> Result<Vec<PathBuf>, String> {
    let mut out = OutputDir::create(dir, policy)?;
    write_into(figures, &mut out, "", formats)?;
    out.commit()
}

/// Write each figure into the set `out` as `<prefix><name>.png` and/or `.svg`.
pub fn write_into(
    figures: &[Figure],
    out: &mut OutputDir,
    prefix: &str,
    formats: Formats,
) -> Result<(), String> {
    for fig in figures {
        if formats.svg {
            let text = render::svg(fig).map_err(|e| format!("figure {}: {e}", fig.name))?;
            out.write(&format!("{prefix}{}.svg", fig.name), text.as_bytes())?;
        }
        if formats.png {
            let bytes = render::png(fig).map_err(|e| format!("figure {}: {e}", fig.name))?;
            out.write(&format!("{prefix}{}.png", fig.name), &bytes)?;
        }
    }
    Ok(())
}

/// What `tractive plot PATH` draws, and where by default.
#[derive(Debug, Clone, Default)]
pub struct PlotRequest {
    /// For sweeps: the x column (default: the first swept parameter).
    pub x: Option<String>,
    /// For sweeps: the outputs, one panel each (default: [`compare::DEFAULT_SWEEP_OUTPUTS`]).
    pub y: Vec<String>,
}

/// The figures for PATH: a run directory (from `tractive run --out`), a
/// directory or file with a case study's `cases.csv`, a sweep's CSV, or a
/// `timeseries.csv`. Also returns the default output directory (`plots`
/// beside or inside PATH).
pub fn figures_for(path: &Path, request: &PlotRequest) -> Result<(Vec<Figure>, PathBuf), String> {
    if path.is_dir() {
        let cases = path.join("cases.csv");
        let figures = if cases.exists() && !path.join("summary.json").exists() {
            vec![compare::cases_figure(
                "Case study",
                &load::cases_csv(&cases)?,
            )]
        } else {
            run::figures(&load::run_dir(path)?)
        };
        return Ok((figures, path.join("plots")));
    }
    if !path.exists() {
        return Err(format!("{}: no such file or directory", path.display()));
    }
    let beside = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .join("plots");
    if path.extension().is_some_and(|e| e == "parquet") {
        return Err(format!(
            "{}: plot reads CSV; write the sweep with --out FILE.csv to plot it",
            path.display()
        ));
    }
    let header = first_line(path)?;
    let first = header
        .split(',')
        .next()
        .unwrap_or("")
        .trim()
        .trim_matches('"');
    let figures = match first {
        "case" => vec![compare::cases_figure("Case study", &load::cases_csv(path)?)],
        "run" => {
            vec![
                compare::sweep_figure(&load::sweep_csv(path)?, request.x.as_deref(), &request.y)
                    .map_err(|e| format!("{}: {e}", path.display()))?,
            ]
        }
        "time_s" => {
            let dir = path.parent().unwrap_or(Path::new("."));
            run::figures(&load::run_from(dir, path)?)
        }
        other => {
            return Err(format!(
                "{}: cannot tell what this file holds from its first column `{other}`; \
                 plot reads a run directory, cases.csv (first column `case`), a sweep CSV \
                 (first column `run`) or a time series (first column `time_s`)",
                path.display()
            ))
        }
    };
    Ok((figures, beside))
}

fn first_line(path: &Path) -> Result<String, String> {
    use std::io::BufRead;
    let f =
        std::fs::File::open(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let mut line = String::new();
    std::io::BufReader::new(f)
        .read_line(&mut line)
        .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    Ok(line)
}
