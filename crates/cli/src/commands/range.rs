//! `tractive range`.

use std::fmt::Write as _;

use crate::args::RangeArgs;
use crate::common::{flag, json_text, policy, range_by_ambient};
use crate::report::{name_of, or_na};
use tractive_io::cycles;

pub(crate) fn exec(args: RangeArgs, force: bool, out: &mut String) -> anyhow::Result<()> {
    let RangeArgs {
        source,
        cycle,
        sequence,
        trace_miss_kmh,
        ambient_c,
        out: out_file,
        json,
    } = args;
    tractive_core::procedures::range::check_trace_miss(trace_miss_kmh).map_err(flag)?;
    let sc = source.load(cycle)?;
    let cycles = cycles::range_cycles(sequence.as_deref(), &sc.cycle)
        .map_err(|m| anyhow::anyhow!("--sequence: {m}"))?;
    let parts: Vec<&tractive_core::Cycle> = cycles.iter().collect();
    if !ambient_c.is_empty() {
        let what = sequence.unwrap_or_else(|| sc.cycle.name.clone());
        let test = (parts.as_slice(), what.as_str(), trace_miss_kmh);
        let policy = policy(force, source.scenario.as_deref(), &sc);
        return range_by_ambient(out, &sc, test, &ambient_c, (out_file, policy), json);
    }
    let r = tractive_core::procedures::range::range_test(
        &sc.vehicle,
        &sc.environment,
        &parts,
        trace_miss_kmh,
        &sc.options,
    )?;
    if json {
        out.push_str(&json_text(&r)?);
        return Ok(());
    }
    let what = sequence.unwrap_or_else(|| sc.cycle.name.clone());
    say!(
        out,
        "{} range on {what}, from SOC {:.0} %",
        sc.vehicle.name,
        100.0 * r.initial_soc
    );
    say!(out, "  range                   {:.1} km", r.range_km);
    say!(
        out,
        "  ended                   {} in repetition {}, cycle {}",
        name_of(&r.end),
        r.repetition,
        r.cycle
    );
    say!(
        out,
        "  driving time            {:.2} h",
        r.duration_s / 3600.0
    );
    say!(
        out,
        "  battery energy used     {:.2} kWh ({} Wh/km)",
        r.energy_used_kwh,
        or_na(r.consumption_wh_per_km, |x| format!("{x:.1}"))
    );
    say!(
        out,
        "  final SOC               {:.2} %",
        100.0 * r.final_soc
    );
    // What the auxiliary loads and the cabin cost: the same test without them.
    if !sc.vehicle.aux_loads.is_empty() || sc.vehicle.cabin.is_some() {
        let mut bare = sc.vehicle.clone();
        bare.aux_loads.clear();
        bare.cabin = None;
        let without = tractive_core::procedures::range::range_test(
            &bare,
            &sc.environment,
            &parts,
            trace_miss_kmh,
            &sc.options,
        )?;
        say!(
            out,
            "  without aux loads, HVAC {:.1} km ({:+.1} %)",
            without.range_km,
            100.0 * (without.range_km / r.range_km - 1.0)
        );
    }
    Ok(())
}
