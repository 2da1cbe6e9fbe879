//! `tractive cases`.

use std::fmt::Write as _;

use crate::args::CasesArgs;
use crate::common::json_text;
use crate::report::{or_na, say_written};
use tractive_io::output;

pub(crate) fn exec(args: CasesArgs, force: bool, out: &mut String) -> anyhow::Result<()> {
    let CasesArgs {
        file,
        example,
        out: out_dir,
        plot,
        json,
    } = args;
    let study = match (&file, &example) {
        (Some(path), None) => tractive_studies::cases::load_file(path),
        (None, Some(_)) => tractive_studies::cases::load_str(
            "<example bench>",
            tractive_studies::cases::BENCH_EXAMPLE,
            std::path::Path::new("."),
        ),
        (Some(_), Some(_)) => {
            return Err(anyhow::anyhow!(
                "give a case-study file or --example, not both"
            ))
        }
        (None, None) => {
            return Err(anyhow::anyhow!(
                "give a case-study file, or --example bench"
            ))
        }
    }?;
    let rows = tractive_studies::cases::run(&study)?;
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
        if plot {
            let figure = tractive_plot::compare::cases_figure(study.title(), &rows);
            tractive_plot::write_into(&[figure], &mut set, "plots/", tractive_plot::Formats::BOTH)?;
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
