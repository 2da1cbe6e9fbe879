//! `tractive cases`.

use std::fmt::Write as _;

use crate::args::CasesArgs;
use crate::common::json_text;
use crate::report::{or_na, say_written};
use tractive_io::output;

/// The case study a file or `--example` names (or `default`, a bundled
/// example, when neither is given).
pub(crate) fn load_study(
    file: Option<&std::path::Path>,
    example: Option<&str>,
    default: Option<&str>,
) -> anyhow::Result<tractive_studies::cases::CaseStudy> {
    Ok(match (
        file,
        example.or(if file.is_none() { default } else { None }),
    ) {
        (Some(path), None) => tractive_studies::cases::load_file(path),
        (None, Some(name)) => tractive_studies::cases::load_example(name),
        (Some(_), Some(_)) => {
            return Err(anyhow::anyhow!(
                "give a case-study file or --example, not both"
            ))
        }
        (None, None) => {
            return Err(anyhow::anyhow!(
                "give a case-study file, or --example bench (or roads)"
            ))
        }
    }?)
}

pub(crate) fn exec(args: CasesArgs, force: bool, out: &mut String) -> anyhow::Result<()> {
    let CasesArgs {
        file,
        example,
        out: out_dir,
        plot,
        figures,
        json,
    } = args;
    let plot = figures.for_plot(plot)?;
    let study = load_study(file.as_deref(), example.as_deref(), None)?;
    let (rows, results) = tractive_studies::cases::run_all(&study)?;
    if let Some(dir) = &out_dir {
        let inputs = file.iter().cloned().chain(
            study
                .cases
                .iter()
                .flat_map(|(_, sc)| sc.inputs.iter().cloned()),
        );
        let mut set = output::OutputDir::create(dir, &output::Overwrite::new(force, inputs))?;
        set.write(
            "cases.csv",
            tractive_studies::cases::cases_csv(&rows).as_bytes(),
        )?;
        if let Some(formats) = plot {
            let mut figures = vec![tractive_plot::compare::cases_figure(study.title(), &rows)];
            // Every row of each run: the figures are drawn at full resolution.
            let overlays = tractive_studies::cases::overlays(&study, &results, usize::MAX);
            figures.extend(tractive_plot::compare::overlay_figures(
                study.title(),
                &overlays,
            ));
            tractive_plot::write_into(&figures, &mut set, "plots/", formats)?;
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
        "{:<28} {:>12} {:>13} {:>12} {:>11} {:>10} {:>9} {:>8} {:>10}",
        "case",
        "total_J",
        "recovered_J",
        "net_J",
        "max_W",
        "change_%",
        "Wh/km",
        "km",
        "SOC_drop_%"
    );
    for (k, r) in rows.iter().enumerate() {
        let mark = if k == study.reference {
            " (reference)"
        } else {
            ""
        };
        say!(
            out,
            "{:<28} {:>12.0} {:>13.0} {:>12.0} {:>11.0} {:>+10.1} {:>9} {:>8.2} {:>10.2}{mark}",
            r.case,
            r.total_energy_j,
            r.recovered_energy_j,
            r.net_energy_j,
            r.max_power_w,
            r.net_energy_change_pct,
            or_na(r.energy_wh_per_km, |x| format!("{x:.2}")),
            r.distance_km,
            r.soc_drop_pct
        );
    }
    // The source's own figures beside the cases'.
    if rows.iter().any(|r| !r.published.is_empty()) {
        say!(out, "");
        say!(
            out,
            "{:<28} {:<24} {:>12} {:>12} {:>9}",
            "against the source",
            "figure",
            "tractive",
            "published",
            "ratio"
        );
        for r in &rows {
            for (key, published) in &r.published {
                let ours = r.figure(key);
                let ratio = ours.filter(|_| *published != 0.0).map(|x| x / published);
                say!(
                    out,
                    "{:<28} {:<24} {:>12} {:>12.3} {:>9}",
                    r.case,
                    key,
                    or_na(ours, |x| format!("{x:.3}")),
                    published,
                    or_na(ratio, |x| format!("{x:.2}"))
                );
            }
        }
    }
    Ok(())
}
