//! `tractive run`.

use std::fmt::Write as _;

use crate::args::RunArgs;
use crate::common::{load_scenario, policy};
use crate::report::{print_summary, say_written};
use tractive_io::output;
use tractive_io::Overrides;

pub(crate) fn exec(args: RunArgs, force: bool, out: &mut String) -> anyhow::Result<()> {
    let RunArgs {
        source,
        cycle,
        out: out_dir,
        plot,
        figures,
        json,
        mode,
        pedals,
    } = args;
    let plot = figures.for_plot(plot)?;
    let overrides = Overrides {
        pedals: pedals.map(|p| p.display().to_string()),
        ..source.overrides(cycle)
    };
    let mut sc = load_scenario(source.scenario.as_deref(), &overrides)?;
    match mode.as_deref() {
        Some("dynamic") => sc.options.mode = tractive_core::engine::options::Mode::Dynamic,
        Some(_) => sc.options.mode = tractive_core::engine::options::Mode::QuasiStatic,
        None => {}
    }
    // Nothing reads the time series unless it is written.
    if out_dir.is_none() {
        sc.options.record_timeseries = false;
    }
    // A long run (the dynamic mode, a long log) shows its progress in cycle
    // seconds; Ctrl-C stops it where it is.
    let total_s = sc.cycle.duration_s().ceil() as usize;
    let (result, _) = crate::progress::watched("run", total_s, |p| {
        sc.run_watched(&mut |t_s, _| {
            p.reached(t_s as usize);
            !p.stopped()
        })
    });
    let result = result?;
    let written = match &out_dir {
        Some(dir) => tractive_plot::write_run(
            dir,
            &policy(force, source.scenario.as_deref(), &sc),
            &result,
            &sc.vehicle.motor,
            plot,
        )?,
        None => Vec::new(),
    };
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
