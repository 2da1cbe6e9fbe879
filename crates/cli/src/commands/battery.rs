//! `tractive battery`.

use std::fmt::Write as _;

use crate::args::BatteryArgs;
use crate::common::{flag, json_text, policy};
use crate::report::{name_of, say_written};
use tractive_io::output;

pub(crate) fn exec(args: BatteryArgs, force: bool, out: &mut String) -> anyhow::Result<()> {
    let BatteryArgs {
        source,
        battery,
        profile,
        dt,
        soc,
        ambient_c,
        max_s,
        out: out_dir,
        json,
    } = args;
    let sc = source.load(None)?;
    let mut params = match &battery {
        Some(name) => tractive_io::battery_profile::battery_preset(name)?,
        None => sc.vehicle.battery.clone(),
    };
    // The pack's own check (initial_soc 0 to 1) guards --soc.
    if let Some(soc) = soc {
        params.initial_soc = soc;
    }
    let ambient_k = ambient_c.map_or(sc.environment.ambient_temp_k, |c| {
        c + tractive_core::util::units::ZERO_CELSIUS_K
    });
    tractive_core::procedures::battery_profile::check_run(dt, ambient_k).map_err(flag)?;
    params
        .validate()
        .map_err(|e| anyhow::anyhow!("battery: {e}"))?;
    let capacity_ah = params.capacity_c() / 3600.0;
    let prof = tractive_io::battery_profile::parse_profile(
        &profile,
        capacity_ah,
        max_s,
        std::path::Path::new("."),
    )?;
    let run = tractive_core::procedures::battery_profile::run(&params, &prof, ambient_k, dt)
        .map_err(|e| anyhow::anyhow!("--dt {dt}: {}", e.message))?;
    let summary_json = json_text(&run.summary)?;
    let mut written = Vec::new();
    if let Some(dir) = &out_dir {
        let csv = output::table_csv(
            &tractive_core::procedures::battery_profile::COLUMNS,
            run.rows.iter().copied(),
        );
        let profile_file = std::path::Path::new(&profile);
        let inputs = policy(force, source.scenario.as_deref(), &sc)
            .inputs
            .into_iter()
            .chain(profile_file.is_file().then(|| profile_file.to_path_buf()));
        let mut set = output::OutputDir::create(dir, &output::Overwrite::new(force, inputs))?;
        set.write("battery.csv", csv.as_bytes())?;
        set.write("battery_summary.json", summary_json.as_bytes())?;
        written = set.commit()?;
    }
    if json {
        out.push_str(&summary_json);
    } else {
        let s = &run.summary;
        say!(out, "battery run on {profile}");
        say!(
            out,
            "  duration                {:.0} s ({})",
            s.duration_s,
            name_of(&s.stop_reason)
        );
        say!(
            out,
            "  charge out / in         {:.3} / {:.3} Ah",
            s.charge_out_ah,
            s.charge_in_ah
        );
        say!(
            out,
            "  energy out / in         {:.2} / {:.2} Wh",
            s.energy_out_wh,
            s.energy_in_wh
        );
        say!(out, "  heat                    {:.2} Wh", s.loss_wh);
        say!(
            out,
            "  SOC                     {:.2} % -> {:.2} %",
            100.0 * s.initial_soc,
            100.0 * s.final_soc
        );
        say!(
            out,
            "  voltage min / max       {:.3} / {:.3} V",
            s.min_voltage_v,
            s.max_voltage_v
        );
        say!(
            out,
            "  max temperature         {:.1} C",
            s.max_temperature_c
        );
        if !written.is_empty() {
            say!(out, "");
        }
        say_written(out, &written);
    }
    Ok(())
}
