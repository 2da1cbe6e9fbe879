//! `tractive vehicles`.

use std::fmt::Write as _;

use crate::args::VehiclesShowArgs;
use tractive_io::presets;

pub(crate) fn batteries_list(_force: bool, out: &mut String) -> anyhow::Result<()> {
    say!(
        out,
        "{:<24} {:>8} {:>10} {:>9}  model",
        "name",
        "cells",
        "energy_kwh",
        "mass_kg"
    );
    for name in presets::battery_names() {
        let b = tractive_io::battery_profile::battery_preset(name)?;
        let model = b.cell.tag();
        say!(
            out,
            "{:<24} {:>8} {:>10.2} {:>9}  {model}",
            name,
            format!("{}s{}p", b.cells_in_series, b.cells_in_parallel),
            b.ocv_at(0.5) * b.capacity_c() / 3.6e6,
            b.pack_mass_kg()
                .map_or("-".to_string(), |m| format!("{m:.1}"))
        );
    }
    Ok(())
}

pub(crate) fn batteries_show(
    args: VehiclesShowArgs,
    _force: bool,
    out: &mut String,
) -> anyhow::Result<()> {
    let VehiclesShowArgs { name } = args;
    out.push_str(
        presets::battery_text(&name)
            .ok_or_else(|| anyhow::anyhow!(presets::unknown_battery(&name)))?,
    );
    Ok(())
}

pub(crate) fn vehicles_list(_force: bool, out: &mut String) -> anyhow::Result<()> {
    say!(out, "{:<20} description", "name");
    for name in presets::names() {
        let v = tractive_io::preset(name)?;
        say!(out, "{:<20} {}", name, v.description);
    }
    Ok(())
}

pub(crate) fn vehicles_show(
    args: VehiclesShowArgs,
    _force: bool,
    out: &mut String,
) -> anyhow::Result<()> {
    let VehiclesShowArgs { name } = args;
    let text = presets::text(&name).ok_or_else(|| anyhow::anyhow!(presets::unknown(&name)))?;
    out.push_str(text);
    Ok(())
}
