//! `tractive dyno`.

use crate::args::DynoArgs;
use crate::common::policy;
use tractive_io::output;

pub(crate) fn exec(args: DynoArgs, force: bool, _out: &mut String) -> anyhow::Result<()> {
    let DynoArgs {
        source,
        cycle,
        bench_inertia_kgm2,
        out,
    } = args;
    let sc = source.load(cycle)?;
    let p = tractive_studies::dyno::profile(&sc, bench_inertia_kgm2)?;
    let peak = |x: &[f64]| x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    println!(
            "{} on {}: bench inertia {} kg m^2\n  peak speed reference {:.0} rpm, peak load torque {:.1} N m, peak load power {:.2} kW",
            sc.vehicle.name,
            sc.cycle.name,
            bench_inertia_kgm2,
            peak(&p.speed_reference_rpm),
            peak(&p.load_torque_nm),
            peak(&p.load_power_w) / 1e3
        );
    if let Some(path) = out {
        output::write_file(
            &path,
            tractive_studies::dyno::csv(&p).as_bytes(),
            &policy(force, source.scenario.as_deref(), &sc),
        )?;
        println!("  wrote {} ({} rows)", path.display(), p.time_s.len());
    }
    Ok(())
}
