//! `tractive tune`.

use std::fmt::Write as _;

use crate::args::TuneArgs;
use crate::common::json_text;

pub(crate) fn exec(args: TuneArgs, _force: bool, out: &mut String) -> anyhow::Result<()> {
    let TuneArgs {
        source,
        cycle,
        index,
        kp,
        ki,
        grid,
        refinements,
        json,
    } = args;
    let sc = source.load(cycle)?;
    let range = |flag: &str, text: &str| -> anyhow::Result<(f64, f64)> {
        let parsed = text
            .split_once(':')
            .and_then(|(a, b)| Some((a.trim().parse().ok()?, b.trim().parse().ok()?)));
        parsed.ok_or_else(|| anyhow::anyhow!("--{flag} {text}: give LOW:HIGH, e.g. 0.02:5"))
    };
    let options = tractive_studies::tune::TuneOptions {
        index: tractive_studies::tune::Index::parse(&index)?,
        kp_range: range("kp", &kp)?,
        ki_range: range("ki", &ki)?,
        grid,
        refinements,
    };
    let total = tractive_studies::tune::most_trials(&options);
    let (result, interrupted) = crate::progress::watched("tune", total, |p| {
        tractive_studies::tune::tune(&sc, &options, p)
    });
    let result = result?;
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
            "interrupted": interrupted,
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
    // Interrupted before any trial: the scenario's own gains are the best known.
    let best = result.trials.first().unwrap_or(&result.baseline);
    if interrupted {
        say!(
            out,
            "interrupted (Ctrl-C) after {} trials: the best of those",
            result.trials.len() + 1
        );
    }
    for (at_edge, flag) in [(result.at_edge.0, "--kp"), (result.at_edge.1, "--ki")] {
        if at_edge {
            say!(
                out,
                "note: the best gain is on the edge of {flag}'s range; widen it to search further"
            );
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
