//! `tractive perf`.

use std::fmt::Write as _;

use crate::args::PerfArgs;
use crate::common::{flag, json_text};
use crate::report::name_of;

pub(crate) fn exec(args: PerfArgs, _force: bool, out: &mut String) -> anyhow::Result<()> {
    let PerfArgs {
        source,
        grade_pct,
        gradeability_speed_kmh,
        json,
    } = args;
    tractive_core::procedures::perf::check_settings(grade_pct, gradeability_speed_kmh)
        .map_err(flag)?;
    let sc = source.load(None)?;
    let p = tractive_core::procedures::perf::performance(
        &sc.vehicle,
        &sc.environment,
        grade_pct,
        gradeability_speed_kmh,
    )?;
    if json {
        out.push_str(&json_text(&p)?);
        return Ok(());
    }
    let t = |x: Option<f64>| x.map_or("not reached".to_string(), |s| format!("{s:.2} s"));
    say!(out, "{} performance", sc.vehicle.name);
    say!(
        out,
        "  0-40 / 0-50 / 0-100 km/h   {} / {} / {}",
        t(p.t_0_40_kmh_s),
        t(p.t_0_50_kmh_s),
        t(p.t_0_100_kmh_s)
    );
    say!(
        out,
        "  400 m                      {} at {}",
        t(p.t_400_m_s),
        p.speed_at_400_m_kmh
            .map_or("-".into(), |v| format!("{v:.1} km/h"))
    );
    say!(
        out,
        "  acceleration limited by    {}",
        name_of(&p.acceleration_limit)
    );
    say!(
        out,
        "  top speed                  {:.1} km/h ({})",
        p.top_speed_kmh,
        name_of(&p.top_speed_limit)
    );
    say!(
        out,
        "  top speed on {:+.1} %        {:.1} km/h",
        p.grade_pct,
        p.top_speed_on_grade_kmh
    );
    // 50 % is the search's bound (tyre grip is not modelled yet).
    let grade = |g: f64| {
        if g >= 50.0 {
            "50 % or more".to_string()
        } else {
            format!("{g:.2} %")
        }
    };
    say!(
        out,
        "  steepest grade at {:.0} km/h  {}",
        p.gradeability_speed_kmh,
        grade(p.max_grade_at_speed_pct)
    );
    say!(
        out,
        "  steepest start             {}",
        grade(p.max_grade_from_standstill_pct)
    );
    Ok(())
}
