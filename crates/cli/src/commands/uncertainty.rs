//! `tractive uncertainty`.

use std::path::PathBuf;

use crate::progress;
use std::fmt::Write as _;

use crate::args::UncertaintyArgs;
use crate::common::{json_text, scenario_document};

pub(crate) fn exec(args: UncertaintyArgs, _force: bool, out: &mut String) -> anyhow::Result<()> {
    let UncertaintyArgs {
        source,
        cycle,
        params,
        input_noise,
        samples,
        seed,
        outputs,
        json,
    } = args;
    let overrides = source.overrides(cycle.clone());
    let doc = scenario_document(source.scenario.as_deref())?;
    let sc = tractive_io::scenario::Loader::reading_any(&overrides).load_document(
        doc.clone(),
        &[],
        None,
    )?;
    // The cycle as the scenario names it (a file path stays relative to the scenario).
    let (cycle_ref, base_dir) = match &cycle {
        Some(c) => (c.clone(), PathBuf::from(".")),
        None => {
            let named = doc.table.get("cycle").and_then(|v| v.as_str());
            (
                named.unwrap_or(&sc.cycle.name).to_string(),
                doc.base_dir.clone(),
            )
        }
    };
    let settings = tractive_studies::uncertainty::Settings::from_specs(
        &params,
        input_noise.as_deref(),
        samples,
        seed,
        outputs,
    )?;
    let (stats, interrupted) = progress::watched("uncertainty", samples, |p| {
        tractive_studies::uncertainty::run(&sc, &cycle_ref, &base_dir, &settings, p)
    });
    let stats = stats?;
    let used = stats.first().map_or(0, |s| s.samples);
    if interrupted {
        eprintln!("interrupted: reporting on the {used} of {samples} samples that finished");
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
