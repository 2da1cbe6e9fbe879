//! The tables and lines the subcommands print.

use std::fmt::Write as _;

use tractive_core::Summary;

/// A value's name as its JSON says it (`motor_power`, `battery_empty`):
/// text and JSON name things alike.
pub(crate) fn name_of(value: &impl serde::Serialize) -> String {
    match serde_json::to_value(value) {
        Ok(serde_json::Value::String(s)) => s,
        Ok(other) => other.to_string(),
        Err(_) => String::new(),
    }
}

/// `x` formatted by `f`, or `n/a` where the figure does not apply (no
/// distance, no trace).
pub(crate) fn or_na(x: Option<f64>, f: impl Fn(f64) -> String) -> String {
    x.map_or_else(|| "n/a".to_string(), f)
}

/// One line per file written.
pub(crate) fn say_written(out: &mut String, paths: &[std::path::PathBuf]) {
    for p in paths {
        say!(out, "wrote {}", p.display());
    }
}
/// A cycle's statistics, one per line (as `tractive cycles show`).
pub(crate) fn print_cycle_stats(out: &mut String, c: &tractive_core::Cycle) {
    let s = c.stats();
    say!(out, "cycle                       {}", c.name);
    say!(out, "samples                     {}", c.len());
    say!(out, "duration                    {:.0} s", s.duration_s);
    say!(out, "distance                    {:.4} km", s.distance_km);
    say!(
        out,
        "max speed                   {:.2} km/h",
        s.max_speed_kmh
    );
    say!(
        out,
        "mean speed (with stops)     {:.2} km/h",
        s.mean_speed_kmh
    );
    say!(
        out,
        "mean speed (moving)         {:.2} km/h",
        s.mean_moving_speed_kmh
    );
    say!(
        out,
        "idle time                   {:.0} s ({:.1} %)",
        s.idle_time_s,
        s.idle_share_pct
    );
    say!(out, "stops                       {}", s.stops);
    say!(
        out,
        "max acceleration            {:.3} m/s^2",
        s.max_acceleration_mps2
    );
    say!(
        out,
        "max deceleration            {:.3} m/s^2",
        s.max_deceleration_mps2
    );
    say!(
        out,
        "RMS acceleration            {:.3} m/s^2",
        s.rms_acceleration_mps2
    );
    say!(
        out,
        "positive kinetic energy     {:.4} m/s^2",
        s.positive_kinetic_energy_mps2
    );
    say!(
        out,
        "kinetic intensity           {:.4} 1/km",
        s.kinetic_intensity_per_km
    );
    say!(
        out,
        "elevation gain              {:.1} m",
        s.elevation_gain_m
    );
}

/// An energy to four places, never "-0.0000": a total that rounds to zero
/// prints as zero whatever the sign of its rounding error.
pub(crate) fn f4(x: f64) -> String {
    let text = format!("{x:.4}");
    match text.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => text,
    }
}

pub(crate) fn print_summary(out: &mut String, s: &Summary) {
    say!(out, "{} on {}", s.vehicle, s.cycle);
    let mut row = |label: &str, value: String| {
        say!(out, "  {label:<38} {value}");
    };
    row(
        "distance",
        format!(
            "{:.3} km (trace {})",
            s.distance_km,
            or_na(s.trace_distance_km, |x| format!("{x:.3} km"))
        ),
    );
    row("duration", format!("{:.0} s", s.duration_s));
    row(
        "battery energy out / in / net",
        format!(
            "{} / {} / {} kWh",
            f4(s.battery_energy_out_kwh),
            f4(s.battery_energy_in_kwh),
            f4(s.battery_net_energy_kwh)
        ),
    );
    row(
        "consumption",
        match (s.energy_wh_per_km, s.energy_kwh_per_100km) {
            (Some(wh), Some(kwh)) => format!("{wh:.1} Wh/km ({kwh:.2} kWh/100 km)"),
            _ => "n/a (no distance driven)".to_string(),
        },
    );
    row(
        "SOC",
        format!(
            "{:.2} % -> {:.2} %",
            100.0 * s.initial_soc,
            100.0 * s.final_soc
        ),
    );
    row(
        "regen returned to DC bus",
        format!("{} kWh", f4(s.regen_energy_kwh)),
    );
    row(
        "friction brakes",
        format!("{} kWh", f4(s.friction_brake_energy_kwh)),
    );
    row("aux loads", format!("{} kWh", f4(s.aux_energy_kwh)));
    row(
        "losses: motor / inverter",
        format!("{} / {} kWh", f4(s.motor_loss_kwh), f4(s.inverter_loss_kwh)),
    );
    row(
        "motor shaft: out / in / of battery",
        format!(
            "{} / {} kWh / {}",
            f4(s.motor_shaft_energy_out_kwh),
            f4(s.motor_shaft_energy_in_kwh),
            s.battery_to_shaft_efficiency
                .map_or("-".to_string(), |e| format!("{:.1} %", 100.0 * e))
        ),
    );
    row(
        "losses: driveline / battery",
        format!(
            "{} / {} kWh",
            f4(s.driveline_loss_kwh),
            f4(s.battery_loss_kwh)
        ),
    );
    row(
        "road load: rolling / aero",
        format!(
            "{} / {} kWh",
            f4(s.rolling_resistance_energy_kwh),
            f4(s.aero_drag_energy_kwh)
        ),
    );
    row(
        "peak battery power / regen",
        format!(
            "{:.1} / {:.1} kW",
            s.max_battery_power_kw, s.max_regen_power_kw
        ),
    );
    row(
        "battery current max / voltage min",
        format!(
            "{:.1} A / {:.1} V",
            s.max_battery_current_a, s.min_battery_voltage_v
        ),
    );
    row(
        "trace: max speed deficit",
        or_na(s.max_speed_deficit_kmh, |x| format!("{x:.2} km/h")),
    );
    row(
        "trace: time below / distance lost",
        match (s.time_below_trace_s, s.distance_lost_km) {
            (Some(t), Some(d)) => format!("{t:.0} s / {d:.3} km"),
            _ => "n/a (no trace: a pedal replay without a measured speed)".to_string(),
        },
    );
    row(
        "time limited: motor / battery / regen",
        format!(
            "{:.0} / {:.0} / {:.0} s",
            s.time_motor_limited_s, s.time_battery_limited_s, s.time_regen_limited_s
        ),
    );
    if s.aux_energy_by_load_kwh.len() > 1 {
        let loads: Vec<String> = s
            .aux_energy_by_load_kwh
            .iter()
            .map(|(name, kwh)| format!("{name} {kwh:.4}"))
            .collect();
        row("aux loads by name, kWh", loads.join(", "));
    }
    if let Some(t) = &s.thermal {
        row(
            "max temp: motor / inverter / coolant",
            format!(
                "{:.1} / {:.1} / {:.1} C",
                t.motor_max_temp_c, t.inverter_max_temp_c, t.coolant_max_temp_c
            ),
        );
        row(
            "time above limit: mot / inv / coolant",
            format!(
                "{:.0} / {:.0} / {:.0} s (derated {:.0} s)",
                t.time_motor_above_limit_s,
                t.time_inverter_above_limit_s,
                t.time_coolant_above_limit_s,
                t.time_derated_s
            ),
        );
        row(
            "heat: generated / stored / to air",
            format!(
                "{} / {} / {} kWh (radiator {})",
                f4(t.heat_generated_kwh),
                f4(t.heat_stored_kwh),
                f4(t.heat_to_ambient_kwh),
                f4(t.radiator_heat_kwh)
            ),
        );
    }
    if let Some(t) = &s.tyres {
        row(
            "tyres: slip loss / grip-limited",
            format!(
                "{} kWh / {:.0} s",
                f4(t.tyre_slip_loss_kwh),
                t.time_traction_limited_s
            ),
        );
        row(
            "tyres: slip ratio range",
            format!("{} to {}", f4(t.min_slip_ratio), f4(t.max_slip_ratio)),
        );
    }
    if let Some(d) = &s.dynamic {
        row(
            "dynamic: machine / inner step",
            format!(
                "{} / {} ms ({} steps)",
                d.machine,
                d.inner_step_s * 1e3,
                d.inner_steps
            ),
        );
        row(
            "driver: IAE / ISE / ITAE / ITSE",
            match (d.iae_m, d.ise_m2_per_s, d.itae_m_s, d.itse_m2) {
                (Some(a), Some(b), Some(c), Some(e)) => {
                    format!("{a:.3} m / {b:.3e} m2/s / {c:.1} m s / {e:.3e} m2")
                }
                _ => "n/a (no trace to follow)".to_string(),
            },
        );
        row(
            "driver: max tracking error",
            or_na(d.max_tracking_error_kmh, |x| format!("{x:.2} km/h")),
        );
        row(
            "machine: max current / limited",
            format!(
                "{:.1} A / {:.0} s",
                d.max_machine_current_a, d.time_controller_limited_s
            ),
        );
    }
}
