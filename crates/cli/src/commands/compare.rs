//! `tractive compare`.

use std::fmt::Write as _;

use crate::args::CompareArgs;
use crate::common::{flag, json_text, policy, read_text};
use crate::report::say_written;
use tractive_io::output;

pub(crate) fn exec(args: CompareArgs, force: bool, out: &mut String) -> anyhow::Result<()> {
    let CompareArgs {
        source,
        measured,
        maps,
        step,
        pedals,
        out: out_dir,
        plot,
        figures,
        json,
    } = args;
    let plot = figures.for_plot(plot)?;
    use tractive_studies::compare;
    compare::check_step(step).map_err(flag)?;
    let maps: Vec<compare::Mapping> = maps
        .iter()
        .map(|m| compare::parse_mapping(m))
        .collect::<Result<_, _>>()?;
    let (file, text) = read_text(&measured)?;
    let log = compare::read_log(&file, &text, &maps)?;
    let sc = source.load(None)?;
    let compare::Replay { result, stats } = compare::replay(&sc, &log, step, pedals)?;
    let ts = result
        .timeseries
        .as_ref()
        .ok_or_else(|| anyhow::anyhow!("the run recorded no time series"))?;
    let mut written = Vec::new();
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
        let inputs = policy(force, source.scenario.as_deref(), &sc)
            .inputs
            .into_iter()
            .chain([measured.clone()]);
        let mut set = output::OutputDir::create(dir, &output::Overwrite::new(force, inputs))?;
        set.write("compare.csv", csv.as_bytes())?;
        set.write("compare.json", json_text(&stats)?.as_bytes())?;
        if let Some(formats) = plot {
            let figures = tractive_plot::compare::signals(&time, &stats);
            tractive_plot::write_into(&figures, &mut set, "plots/", formats)?;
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
