//! Result writers. Each file is written to a temporary name beside its target
//! and renamed into place, so a reader sees the whole file or none of it.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

use tractive_core::motor::{EfficiencyGrid, MotorParams};
use tractive_core::units::rad_s_to_rpm;
use tractive_core::{Summary, TimeSeries};

/// Write `bytes` to `path` atomically (temporary file + rename), creating
/// missing parent directories.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// The time series as CSV text: a header of column names (units in each), one
/// row per sample; the thermal model's columns follow when the run had one.
pub fn timeseries_csv(ts: &TimeSeries) -> String {
    if ts.extra_names().is_empty() {
        return table_csv(ts.names(), ts.rows());
    }
    let names: Vec<&str> = ts.names().iter().chain(ts.extra_names()).copied().collect();
    let rows = ts.rows().enumerate().map(|(k, row)| {
        let mut all = row.to_vec();
        all.extend_from_slice(ts.extra_row(k));
        all
    });
    table_csv(&names, rows)
}

/// Rows of numbers under a header as CSV text.
pub fn table_csv<R: AsRef<[f64]>>(
    names: &[&str],
    rows: impl ExactSizeIterator<Item = R>,
) -> String {
    let mut out = String::with_capacity(rows.len() * names.len() * 10);
    out.push_str(&names.join(","));
    out.push('\n');
    let mut floats = ryu::Buffer::new();
    for row in rows {
        for (c, &v) in row.as_ref().iter().enumerate() {
            if c > 0 {
                out.push(',');
            }
            // Shortest text that reads back to the same number (ryu); integers without ".0".
            if v == v.trunc() && v.abs() < 1e15 {
                let _ = write!(out, "{}", v as i64);
            } else if v.is_finite() {
                out.push_str(floats.format_finite(v));
            } else {
                out.push_str("NaN");
            }
        }
        out.push('\n');
    }
    out
}

pub fn summary_json(summary: &Summary) -> String {
    serde_json::to_string_pretty(summary)
        .unwrap_or_else(|e| unreachable!("summary serialises: {e}"))
        + "\n"
}

/// Write `DIR/timeseries.csv` (when recorded), `DIR/summary.json` and, for
/// plots over the machine's map, `DIR/motor_map.csv` and
/// `DIR/motor_envelope.csv`, creating DIR.
pub fn write_run(
    dir: &Path,
    summary: &Summary,
    ts: Option<&TimeSeries>,
    motor: &MotorParams,
) -> std::io::Result<()> {
    if let Some(ts) = ts {
        write_atomic(&dir.join("timeseries.csv"), timeseries_csv(ts).as_bytes())?;
    }
    let grid = motor.efficiency_grid(MAP_SPEEDS, MAP_TORQUES);
    write_atomic(&dir.join("motor_map.csv"), motor_map_csv(&grid).as_bytes())?;
    write_atomic(
        &dir.join("motor_envelope.csv"),
        motor_envelope_csv(&grid).as_bytes(),
    )?;
    write_atomic(&dir.join("summary.json"), summary_json(summary).as_bytes())
}

/// Grid of the written motor map (speed cells; torque cells per side): fine
/// enough that cells are smaller than the map's features on a plot, small
/// enough to stay near 100 kB.
const MAP_SPEEDS: usize = 60;
const MAP_TORQUES: usize = 30;

/// The efficiency grid as long-form CSV, one row per grid point, NaN outside
/// the envelope or where no mechanical power flows.
pub fn motor_map_csv(grid: &EfficiencyGrid) -> String {
    let rows = grid.torque_nm.iter().enumerate().flat_map(|(j, &t)| {
        grid.speed_rad_s.iter().enumerate().map(move |(i, &w)| {
            let eta = grid.efficiency[j][i].map_or(f64::NAN, |e| e * 100.0);
            [rad_s_to_rpm(w), t, eta]
        })
    });
    let rows: Vec<[f64; 3]> = rows.collect();
    table_csv(MOTOR_MAP_COLUMNS, rows.into_iter())
}

pub const MOTOR_MAP_COLUMNS: &[&str] = &["speed_rpm", "torque_nm", "efficiency_pct"];
pub const MOTOR_ENVELOPE_COLUMNS: &[&str] = &[
    "speed_rpm",
    "max_motoring_torque_nm",
    "max_generating_torque_nm",
];

/// The torque envelope as CSV.
pub fn motor_envelope_csv(grid: &EfficiencyGrid) -> String {
    let rows = (0..grid.envelope_speed_rad_s.len()).map(|i| {
        [
            rad_s_to_rpm(grid.envelope_speed_rad_s[i]),
            grid.max_motoring_torque_nm[i],
            grid.max_generating_torque_nm[i],
        ]
    });
    table_csv(MOTOR_ENVELOPE_COLUMNS, rows)
}

/// Case-study rows as CSV.
pub fn cases_csv(rows: &[crate::cases::CaseRow]) -> String {
    let mut out = String::from(
        "case,total_energy_j,recovered_energy_j,net_energy_j,max_power_w,friction_brake_energy_j,energy_wh_per_km,final_soc,net_energy_change_pct,max_speed_deficit_kmh\n",
    );
    for r in rows {
        let _ = writeln!(
            out,
            "\"{}\",{},{},{},{},{},{},{},{},{}",
            r.case.replace('"', "\"\""),
            r.total_energy_j,
            r.recovered_energy_j,
            r.net_energy_j,
            r.max_power_w,
            r.friction_brake_energy_j,
            r.energy_wh_per_km,
            r.final_soc,
            r.net_energy_change_pct,
            r.max_speed_deficit_kmh
        );
    }
    out
}
