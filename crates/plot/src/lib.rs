#![warn(missing_docs)]
//! # tractive-plot
//!
//! Figures of runs, case studies, sweeps and optimisations as SVG and PNG: what to draw is
//! built as plain data ([`figure`]) from results ([`run`], [`compare`]), read
//! back from files when needed ([`load`]), and drawn by [`render`].

pub mod compare;
pub mod error;
pub mod figure;
pub mod load;
pub mod optimize;
pub mod render;
pub mod run;

use std::path::{Path, PathBuf};

pub use error::PlotError;
pub use figure::Figure;
pub use render::Page;
use tractive_io::files::FileError;
use tractive_io::output::{OutputDir, Overwrite};

/// Which files to write per figure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Formats {
    /// Write `<name>.png`.
    pub png: bool,
    /// Write `<name>.svg`.
    pub svg: bool,
    /// Write `<name>.pdf`.
    pub pdf: bool,
    /// How big, and the PNG's resolution.
    pub page: Page,
}

impl Formats {
    /// PNG and SVG, at the default size.
    pub const BOTH: Formats = Formats {
        png: true,
        svg: true,
        pdf: false,
        page: Page::DEFAULT,
    };

    /// A comma-separated list of `png`, `svg`, `pdf`, or `both` (PNG and
    /// SVG) or `all`.
    pub fn parse(s: &str) -> Result<Formats, PlotError> {
        let mut f = Formats {
            png: false,
            svg: false,
            pdf: false,
            page: Page::DEFAULT,
        };
        for part in s.split(',').map(str::trim) {
            match part {
                "png" => f.png = true,
                "svg" => f.svg = true,
                "pdf" => f.pdf = true,
                "both" => (f.png, f.svg) = (true, true),
                "all" => (f.png, f.svg, f.pdf) = (true, true, true),
                other => {
                    return Err(PlotError::Request(format!(
                        "unknown plot format `{other}`; allowed: png, svg, pdf (comma-separated), both, all"
                    )))
                }
            }
        }
        Ok(f)
    }

    /// These formats on `page`.
    pub fn on(self, page: Page) -> Formats {
        Formats { page, ..self }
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
) -> Result<Vec<PathBuf>, PlotError> {
    let mut out = OutputDir::create(dir, policy)?;
    write_into(figures, &mut out, "", formats)?;
    Ok(out.commit()?)
}

/// A run written as one set of files in `dir` (what `tractive run --out DIR`
/// writes: summary.json, timeseries.csv, the motor's map) and, with
/// `plot`, its figures in `DIR/plots` in those formats, drawn from the files just written
/// (the same figures as `tractive plot DIR`); returns the paths written.
pub fn write_run(
    dir: &Path,
    policy: &Overwrite,
    result: &tractive_core::SimResult,
    motor: &tractive_core::components::motor::MotorParams,
    plot: Option<Formats>,
) -> Result<Vec<PathBuf>, PlotError> {
    let mut set = OutputDir::create(dir, policy)?;
    tractive_io::output::write_run(&mut set, &result.summary, result.timeseries.as_ref(), motor)?;
    if let Some(formats) = plot {
        let (figures, _) = figures_for(set.path(), &PlotRequest::default())?;
        write_into(&figures, &mut set, "plots/", formats)?;
    }
    Ok(set.commit()?)
}

/// The files the figures of `path` are drawn from (the file, or every file
/// of the folder): what writing them must never replace.
pub fn sources_of(path: &Path) -> Vec<PathBuf> {
    if path.is_dir() {
        std::fs::read_dir(path)
            .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
            .unwrap_or_default()
    } else {
        vec![path.to_path_buf()]
    }
}

/// Write each figure into the set `out` as `<prefix><name>.svg`, `.png`
/// and/or `.pdf`: laid out once as SVG, which the PNG and the PDF are
/// drawn from.
pub fn write_into(
    figures: &[Figure],
    out: &mut OutputDir,
    prefix: &str,
    formats: Formats,
) -> Result<(), PlotError> {
    let page = &formats.page;
    for fig in figures {
        let text = render::svg(fig, page)?;
        if formats.svg {
            out.write(&format!("{prefix}{}.svg", fig.name), text.as_bytes())?;
        }
        if formats.png || formats.pdf {
            let drawing = render::Drawing::of(fig, &text, page)?;
            if formats.png {
                out.write(&format!("{prefix}{}.png", fig.name), &drawing.png()?)?;
            }
            if formats.pdf {
                out.write(&format!("{prefix}{}.pdf", fig.name), &drawing.pdf()?)?;
            }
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

/// The figures for PATH: a run directory (from `tractive run --out`), an
/// optimisation's (`tractive optimize --out`), a
/// directory or file with a case study's `cases.csv`, a sweep's CSV, or a
/// `timeseries.csv`. Also returns the default output directory (`plots`
/// beside or inside PATH).
pub fn figures_for(
    path: &Path,
    request: &PlotRequest,
) -> Result<(Vec<Figure>, PathBuf), PlotError> {
    if path.is_dir() {
        let cases = path.join("cases.csv");
        let figures = if optimize::is_optimisation(path) {
            optimize::figures(path)?
        } else if cases.exists() && !path.join("summary.json").exists() {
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
        return Err(
            FileError::file(&path.display().to_string(), "no such file or directory").into(),
        );
    }
    let beside = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .join("plots");
    if path.extension().is_some_and(|e| e == "parquet") {
        return Err(FileError::file(
            &path.display().to_string(),
            "plot reads CSV; write the sweep with --out FILE.csv to plot it",
        )
        .into());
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
                    .map_err(|e| FileError::file(&path.display().to_string(), e.to_string()))?,
            ]
        }
        "time_s" => {
            let dir = path.parent().unwrap_or(Path::new("."));
            run::figures(&load::run_from(dir, path)?)
        }
        other => {
            return Err(FileError::file(
                &path.display().to_string(),
                format!(
                    "cannot tell what this file holds from its first column `{other}`; \
                     plot reads a run directory, cases.csv (first column `case`), a sweep CSV \
                     (first column `run`) or a time series (first column `time_s`)"
                ),
            )
            .into())
        }
    };
    Ok((figures, beside))
}

fn first_line(path: &Path) -> Result<String, PlotError> {
    use std::io::BufRead;
    let cannot = |e: std::io::Error| {
        FileError::file(&path.display().to_string(), format!("cannot read: {e}"))
    };
    let f = std::fs::File::open(path).map_err(cannot)?;
    let mut line = String::new();
    std::io::BufReader::new(f)
        .read_line(&mut line)
        .map_err(cannot)?;
    Ok(line)
}
