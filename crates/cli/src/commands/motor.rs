//! `tractive motor`.

use std::fmt::Write as _;

use crate::args::MotorMapArgs;
use crate::common::{machine_map_section, read_text};
use tractive_io::output;

pub(crate) fn map(args: MotorMapArgs, force: bool, out: &mut String) -> anyhow::Result<()> {
    let MotorMapArgs {
        machine,
        efficiency,
        max_speed_rpm,
        speeds,
        torques,
        out: target,
        plot,
        figures,
    } = args;
    let formats = figures.for_plot(plot.is_some())?;
    let (display, text) = read_text(&machine)?;
    let file = tractive_io::machine::read(&display, &text)?;
    let grid = tractive_core::components::machine::MapGrid {
        speeds,
        torques,
        losses: if efficiency {
            tractive_core::components::machine::MapKind::EfficiencyMap
        } else {
            tractive_core::components::machine::MapKind::LossMap
        },
    };
    grid.validate().map_err(|e| anyhow::anyhow!("--{e}"))?;
    tractive_core::util::check::in_range("max-speed-rpm", max_speed_rpm, 100.0, 50_000.0)
        .map_err(|e| anyhow::anyhow!("--{e}"))?;
    let rpm = tractive_core::util::units::RPM_PER_RAD_S;
    let max_w = max_speed_rpm / rpm;
    let map = file
        .machine
        .efficiency_map(file.supply_v, max_w, speeds, torques);
    let motor = file
        .machine
        .quasi_static_motor(file.supply_v, max_w, grid)
        .map_err(|e| anyhow::anyhow!("{display}: {e}"))?;
    let section = machine_map_section(&display, &file, &map, &motor)?;
    let read = output::Overwrite::new(force, [machine.clone()]);
    if let (Some(dir), Some(formats)) = (&plot, formats) {
        for f in tractive_plot::write(
            &[tractive_plot::run::machine_map(&display, &map)],
            dir,
            formats,
            &read,
        )? {
            eprintln!("wrote {}", f.display());
        }
    }
    match target {
        Some(path) => {
            output::write_file(&path, section.as_bytes(), &read)?;
            say!(out, "wrote {}", path.display());
        }
        None => out.push_str(&section),
    }
    Ok(())
}
