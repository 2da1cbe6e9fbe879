//! `tractive optimize`.

use std::fmt::Write as _;

use crate::args::OptimizeArgs;
use crate::common::json_text;
use crate::progress;
use crate::report::say_written;
use tractive_io::output;
use tractive_studies::optimize::{self, report};

pub(crate) fn exec(args: OptimizeArgs, force: bool, out: &mut String) -> anyhow::Result<()> {
    let OptimizeArgs {
        file,
        example,
        threads,
        out: out_dir,
        plot,
        figures,
        json,
    } = args;
    let plot = figures.for_plot(plot)?;
    let study = match (&file, &example) {
        (Some(path), None) => optimize::load_file(path)?,
        (None, Some(name)) => optimize::load_example(name)?,
        (Some(_), Some(_)) => {
            return Err(anyhow::anyhow!("give a study file or --example, not both"))
        }
        (None, None) => {
            return Err(anyhow::anyhow!(
                "give a study file, or --example {}",
                optimize::EXAMPLES
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(" | ")
            ))
        }
    };
    let pool = crate::common::worker_pool(threads)?;
    // Refuse a taken output folder before the search, not after it.
    let policy = output::Overwrite::new(force, study.inputs.iter().cloned());
    let set = match &out_dir {
        Some(dir) => Some(output::OutputDir::create(dir, &policy)?),
        None => None,
    };
    let t0 = std::time::Instant::now();
    let (outcome, interrupted) =
        progress::watched("optimize", optimize::planned_evaluations(&study), |p| {
            pool.install(|| optimize::run(&study, p))
        });
    let elapsed = t0.elapsed().as_secs_f64();
    let summary = report::summary(&study, &outcome);
    if let Some(mut set) = set {
        set.write(
            "evaluations.csv",
            report::evaluations_csv(&study, &outcome).as_bytes(),
        )?;
        set.write(
            "evaluations.parquet",
            &report::evaluations_parquet(&study, &outcome)?,
        )?;
        set.write("front.csv", report::front_csv(&study, &outcome).as_bytes())?;
        if let Some(&best) = outcome.front.first() {
            let text = report::vehicle_toml(&study, &outcome.evaluations[best])
                .map_err(|e| anyhow::anyhow!("the best design: {e}"))?;
            set.write("best_vehicle.toml", text.as_bytes())?;
        }
        set.write("summary.json", json_text(&summary)?.as_bytes())?;
        if let Some(formats) = plot {
            // Drawn from the files just written, as `tractive plot DIR` draws them.
            let figures = tractive_plot::optimize::figures(set.path())?;
            tractive_plot::write_into(&figures, &mut set, "plots/", formats)?;
        }
        let written = set.commit()?;
        let mut note = String::new();
        say_written(&mut note, &written);
        eprint!("{note}");
    }
    if json {
        out.push_str(&json_text(&summary)?);
    } else {
        say!(
            out,
            "{}: {} designs evaluated ({} feasible) over {} generations in {elapsed:.1} s on {} threads ({:.1} designs/s)",
            if study.description.is_empty() { &study.name } else { &study.description },
            summary.evaluations,
            summary.feasible,
            summary.generations + 1,
            pool.current_num_threads(),
            summary.evaluations as f64 / elapsed.max(1e-9)
        );
        if outcome.front.is_empty() {
            say!(out, "no design met every constraint; the closest:");
            let closest = (0..outcome.evaluations.len()).min_by(|&a, &b| {
                outcome.evaluations[a]
                    .violation
                    .total_cmp(&outcome.evaluations[b].violation)
            });
            if let Some(i) = closest {
                front_rows(&study, &outcome, &[i], out);
            }
        } else {
            say!(out, "front ({} designs):", outcome.front.len());
            front_rows(&study, &outcome, &outcome.front, out);
        }
        if let Some(hv) = summary.hypervolume {
            say!(
                out,
                "hypervolume {hv:.6} (up to the worst feasible value of each objective)"
            );
        }
    }
    if interrupted {
        return Err(anyhow::anyhow!(
            "interrupted after {} generations: the {} designs evaluated are kept{}",
            outcome.generations + 1,
            outcome.evaluations.len(),
            out_dir
                .as_ref()
                .map(|p| format!(", in {}", p.display()))
                .unwrap_or_default()
        ));
    }
    Ok(())
}

/// The rows `which` as a text table: the variables, the objectives'
/// measures, and the binding constraint.
fn front_rows(
    study: &optimize::Study,
    outcome: &optimize::Outcome,
    which: &[usize],
    out: &mut String,
) {
    let mut head: Vec<String> = study.variables.iter().map(|v| v.key.clone()).collect();
    head.extend(
        study
            .objectives
            .iter()
            .map(|o| study.measures[o.measure].label.clone()),
    );
    head.push("binding (margin)".into());
    let widths: Vec<usize> = head.iter().map(|h| h.len().max(10)).collect();
    let line = |cells: &[String]| {
        cells
            .iter()
            .zip(&widths)
            .map(|(c, w)| format!("{c:>w$}"))
            .collect::<Vec<_>>()
            .join("  ")
    };
    say!(out, "  {}", line(&head));
    for &i in which {
        let e = &outcome.evaluations[i];
        let mut cells: Vec<String> = e.x.iter().map(|x| format!("{x:.4}")).collect();
        cells.extend(
            study
                .objectives
                .iter()
                .map(|o| e.values[o.measure].map_or("not reached".into(), |v| format!("{v:.3}"))),
        );
        cells.push(match (e.binding(), &e.error) {
            (_, Some(err)) => format!("failed: {err}"),
            (Some(c), None) => format!(
                "{} ({:+.1} %)",
                study.constraints[c].label,
                100.0 * e.margins[c]
            ),
            (None, None) => "-".into(),
        });
        say!(out, "  {}", line(&cells));
    }
}
