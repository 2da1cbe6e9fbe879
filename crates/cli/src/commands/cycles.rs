//! `tractive cycles`.

use std::fmt::Write as _;

use crate::args::{CyclesImportArgs, CyclesShowArgs};
use crate::common::{flag, json_text};
use crate::report::print_cycle_stats;
use tractive_io::cycles;
use tractive_io::output;

pub(crate) fn list(_force: bool, out: &mut String) -> anyhow::Result<()> {
    say!(
        out,
        "{:<22} {:>10} {:>13} {:>13}",
        "name",
        "duration_s",
        "distance_km",
        "max_speed_kmh"
    );
    for name in cycles::bundled_names() {
        let c = cycles::bundled(name).ok_or_else(|| anyhow::anyhow!("bundled cycle missing"))?;
        let s = c.stats();
        say!(
            out,
            "{:<22} {:>10.0} {:>13.3} {:>13.2}",
            name,
            s.duration_s,
            s.distance_km,
            s.max_speed_kmh
        );
    }
    Ok(())
}

pub(crate) fn show(args: CyclesShowArgs, _force: bool, out: &mut String) -> anyhow::Result<()> {
    let CyclesShowArgs { name_or_file, json } = args;
    let c = cycles::resolve(&name_or_file, std::path::Path::new("."))?;
    if json {
        out.push_str(&json_text(&c.stats())?);
    } else {
        print_cycle_stats(out, &c);
    }
    Ok(())
}

pub(crate) fn import(args: CyclesImportArgs, force: bool, out: &mut String) -> anyhow::Result<()> {
    let CyclesImportArgs {
        file,
        out: target,
        step,
        position_noise_m,
        elevation_noise_m,
    } = args;
    use tractive_io::gps;
    let display = file.display().to_string();
    let options = gps::GpsOptions {
        step_s: step,
        position_noise_m,
        elevation_noise_m,
        ..Default::default()
    };
    options.validate().map_err(|mut e| {
        // The option is --step.
        if e.field == "step_s" {
            e.field = "step".into();
        }
        flag(e)
    })?;
    let (cycle, report) = gps::cycle_from_file(&file, &options)?;
    let d = tractive_core::cycle::cumulative_distance(cycle.time_s(), cycle.speed_mps());
    let mut cursor = 0;
    let rows: Vec<[f64; 3]> = (0..cycle.len())
        .map(|k| {
            [
                cycle.time_s()[k],
                cycle.speed_mps()[k] * 3.6,
                cycle.grade().at(d[k], &mut cursor) * 100.0,
            ]
        })
        .collect();
    let csv = tractive_io::output::table_csv(&["time_s", "speed_kmh", "grade_pct"], rows.iter());
    match &target {
        Some(path) => {
            output::write_file(
                path,
                csv.as_bytes(),
                &output::Overwrite::new(force, [file.clone()]),
            )?;
            say!(
                out,
                "{display}: {} fixes, {:.3} km along the smoothed track{}{}",
                report.fixes,
                report.gps_distance_km,
                if report.receiver_speed {
                    ", the receiver's speed"
                } else {
                    ", speed from positions"
                },
                if report.elevation {
                    format!(
                        ", grade from elevation ({} outliers dropped)",
                        report.elevation_outliers
                    )
                } else {
                    ", no elevation: flat".to_string()
                }
            );
            print_cycle_stats(out, &cycle);
            say!(out, "wrote {}", path.display());
        }
        None => out.push_str(&csv),
    }
    Ok(())
}
