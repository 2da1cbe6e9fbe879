//! Drive cycles: the bundled library and custom CSV files.
//!
//! A cycle CSV has a header row. Recognised columns (case and spaces ignored,
//! extra columns ignored):
//! - time in seconds: `time_s`, `time`, `t`, `time (s)`;
//! - speed with its unit in the name: `speed_kmh` / `speed (km/h)` / `speed_kph`,
//!   `speed_mps` / `speed (m/s)`, or `speed_mph`;
//! - optional grade in percent: `grade_pct` / `grade (%)`, or elevation in metres:
//!   `elevation_m` / `altitude_m` (grade is then derived over distance).

use std::path::Path;

use crate::files::{FileAccess, FileError};

use tractive_core::cycle::{MAX_SAMPLES, MAX_SPEED_MPS, MAX_STEP_S};
use tractive_core::util::units::{kmh_to_mps, MPS_PER_MPH};
use tractive_core::{Cycle, CycleStats};

// The cycles built into the binary, as numbers (build.rs reads the
// project's `data/cycles`; `data/cycles/SOURCES.md` gives their provenance).
include!(concat!(env!("OUT_DIR"), "/bundled_cycles.rs"));

/// A bundled cycle by name (case-insensitive; `-` and `_` are interchangeable).
pub fn bundled(name: &str) -> Option<Cycle> {
    // Each bundled cycle is parsed once per process, on first use.
    static PARSED: std::sync::OnceLock<Vec<std::sync::OnceLock<Cycle>>> =
        std::sync::OnceLock::new();
    let parsed = PARSED.get_or_init(|| {
        BUNDLED_SAMPLES
            .iter()
            .map(|_| std::sync::OnceLock::new())
            .collect()
    });
    let key = name.trim().to_ascii_lowercase().replace('-', "_");
    let i = BUNDLED_SAMPLES.iter().position(|(n, _, _)| *n == key)?;
    let (n, time, speed_kmh) = BUNDLED_SAMPLES[i];
    Some(
        parsed[i]
            .get_or_init(|| {
                // As the CSV parser builds it (km/h to m/s by the same function).
                let speed = speed_kmh.iter().map(|&v| kmh_to_mps(v)).collect();
                Cycle::new(n, time.to_vec(), speed)
                    .unwrap_or_else(|e| unreachable!("bundled cycle {n} is malformed: {e}"))
            })
            .clone(),
    )
}

/// A bundled cycle's name as its regulation or source calls it (`udds` ->
/// "EPA UDDS"), for titles and menus (data/cycles/SOURCES.md); None for
/// any other name.
pub fn display_name(name: &str) -> Option<&'static str> {
    let key = name.trim().to_ascii_lowercase().replace('-', "_");
    Some(match key.as_str() {
        "artemis_motorway130" => "Artemis motorway (130 km/h)",
        "artemis_motorway150" => "Artemis motorway (150 km/h)",
        "artemis_rural" => "Artemis rural road",
        "artemis_urban" => "Artemis urban",
        "cltc_p" => "China CLTC-P",
        "ece15" => "UN ECE-15 (urban)",
        "eudc" => "EUDC (extra-urban)",
        "ftp75" => "EPA FTP-75",
        "hd_udds" => "EPA heavy-duty UDDS",
        "hwfet" => "EPA HWFET (highway)",
        "jc08" => "Japan JC08",
        "jp10_15" => "Japan 10-15 mode",
        "la92" => "CARB LA92",
        "nedc" => "NEDC",
        "nycc" => "EPA New York City Cycle",
        "sc03" => "EPA SC03",
        "udds" => "EPA UDDS (city)",
        "us06" => "EPA US06",
        "wltc_class1" => "WLTC class 1",
        "wltc_class2" => "WLTC class 2",
        "wltc_class3a" => "WLTC class 3a",
        "wltc_class3b" => "WLTC class 3b",
        _ => return None,
    })
}

/// The names of the bundled cycles, in their listed order.
pub fn bundled_names() -> impl Iterator<Item = &'static str> {
    BUNDLED_SAMPLES.iter().map(|(n, _, _)| *n)
}

/// A bundled cycle name, or else a CSV file (relative paths against `base_dir`).
pub fn resolve(name_or_file: &str, base_dir: &Path) -> Result<Cycle, FileError> {
    resolve_in(name_or_file, base_dir, &FileAccess::Any)
}

/// [`resolve`], reading a file only as `access` allows.
pub fn resolve_in(
    name_or_file: &str,
    base_dir: &Path,
    access: &FileAccess,
) -> Result<Cycle, FileError> {
    resolve_noted(name_or_file, base_dir, access).map(|(c, _)| c)
}

/// [`resolve_in`], with the warnings of the reading (a GPS trace's
/// dropped fixes).
pub fn resolve_noted(
    name_or_file: &str,
    base_dir: &Path,
    access: &FileAccess,
) -> Result<(Cycle, Vec<String>), FileError> {
    if let Some(c) = bundled(name_or_file) {
        return Ok((c, Vec::new()));
    }
    let hint = || {
        crate::suggest::hint(name_or_file, bundled_names(), 0.85, || {
            "run `tractive cycles list` for the bundled cycles".to_string()
        })
    };
    if !access.reads_files() {
        return Err(FileError::File {
            file: name_or_file.to_string(),
            message: format!(
                "not a bundled cycle ({}); the server reads no files: send the cycle inline, \
                 cycle = {{ name = \"...\", csv = \"time_s,speed_kmh\\n...\" }} (see docs/web.md)",
                hint()
            ),
        });
    }
    let path = access.base(base_dir).join(name_or_file);
    let display = path.display().to_string();
    if *access == FileAccess::Any && !path.exists() {
        return Err(FileError::File {
            file: name_or_file.to_string(),
            message: format!("not a bundled cycle and no such file; {}", hint()),
        });
    }
    let text = access.read(&path, "cycle")?;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    from_text(
        &stem,
        &display,
        &text,
        display.to_ascii_lowercase().ends_with(".gpx"),
    )
}

/// A cycle from a file's text: a GPS trace (GPX when `gpx`, or CSV with
/// latitude and longitude) cleaned into a cycle, else a cycle CSV. `file`
/// names it in errors; the warnings are the GPS cleaning's.
pub fn from_text(
    name: &str,
    file: &str,
    text: &str,
    gpx: bool,
) -> Result<(Cycle, Vec<String>), FileError> {
    if gpx || crate::gps::is_gps_csv(text) {
        let o = crate::gps::GpsOptions::default();
        return crate::gps::cycle_from_text(file, name, text, &o)
            .map(|(c, report)| (c, prefixed(file, report.warnings)));
    }
    parse_csv_named(name, file, text).map(|c| (c, Vec::new()))
}

fn prefixed(file: &str, warnings: Vec<String>) -> Vec<String> {
    warnings
        .into_iter()
        .map(|w| format!("{file}: {w}"))
        .collect()
}

/// The names [`sequence`] knows.
pub const SEQUENCES: &[&str] = &["j1634"];

/// The cycles a range test repeats: the named sequence, or else `own`
/// alone; an unknown name is refused with the names allowed.
pub fn range_cycles(sequence_name: Option<&str>, own: &Cycle) -> Result<Vec<Cycle>, String> {
    match sequence_name {
        Some(name) => sequence(name).ok_or_else(|| {
            format!(
                "unknown sequence `{name}`; allowed: {}",
                SEQUENCES.join(", ")
            )
        }),
        None => Ok(vec![own.clone()]),
    }
}

/// Named cycle sequences for range tests: `j1634` is an SAE J1634-style
/// multi-cycle test, UDDS, HWFET, UDDS, UDDS, HWFET, UDDS and a 65 mph
/// constant-speed phase (one hour at speed, from and back to rest).
pub fn sequence(name: &str) -> Option<Vec<Cycle>> {
    match name.trim().to_ascii_lowercase().as_str() {
        "j1634" => {
            let (u, h) = (bundled("udds")?, bundled("hwfet")?);
            let csc = Cycle::constant_speed("csc_65mph", 65.0 * MPS_PER_MPH, 3600.0).ok()?;
            Some(vec![
                u.clone(),
                h.clone(),
                u.clone(),
                u,
                h,
                bundled("udds")?,
                csc,
            ])
        }
        _ => None,
    }
}

/// A cycle's statistics.
pub fn stats(c: &Cycle) -> CycleStats {
    c.stats()
}

/// Parse cycle CSV text; `name` names the cycle and the file in errors.
pub fn parse_csv(name: &str, text: &str) -> Result<Cycle, FileError> {
    parse_csv_named(name, name, text)
}

#[derive(Clone, Copy, PartialEq)]
enum SpeedUnit {
    Kmh,
    Mps,
    Mph,
}

enum Role {
    Time,
    Speed(SpeedUnit),
    GradePct,
    ElevationM,
}

/// Normalise a header: lower case, no spaces, units in brackets joined with '_'.
fn normalise(h: &str) -> String {
    h.trim()
        .trim_start_matches('\u{feff}')
        .to_ascii_lowercase()
        .replace(['(', '['], "_")
        .replace([')', ']', ' '], "")
        .replace("__", "_")
}

fn role_of(header: &str) -> Result<Option<Role>, String> {
    let h = normalise(header);
    let (base, unit) = match h.split_once('_') {
        Some((b, u)) => (b.to_string(), u.to_string()),
        None => (h.clone(), String::new()),
    };
    let role = match base.as_str() {
        "time" | "t" => match unit.as_str() {
            "" | "s" | "sec" | "secs" => Role::Time,
            other => {
                return Err(format!(
                    "time must be in seconds (time_s); unit '{other}' is not supported"
                ))
            }
        },
        "speed" | "velocity" | "v" => match unit.as_str() {
            "kmh" | "km/h" | "kph" => Role::Speed(SpeedUnit::Kmh),
            "mps" | "m/s" | "ms" => Role::Speed(SpeedUnit::Mps),
            "mph" => Role::Speed(SpeedUnit::Mph),
            "" => {
                return Err(
                    "the speed column must name its unit: speed_kmh, speed_mps or speed_mph".into(),
                )
            }
            other => {
                return Err(format!(
                    "speed unit '{other}' is not supported; use km/h, m/s or mph"
                ))
            }
        },
        "grade" | "slope" => match unit.as_str() {
            "pct" | "%" | "percent" => Role::GradePct,
            "" => return Err("the grade column must name its unit: grade_pct".into()),
            other => {
                return Err(format!(
                    "grade unit '{other}' is not supported; use grade_pct (percent)"
                ))
            }
        },
        "elevation" | "altitude" => match unit.as_str() {
            "m" => Role::ElevationM,
            "" => return Err("the elevation column must name its unit: elevation_m".into()),
            other => {
                return Err(format!(
                    "elevation unit '{other}' is not supported; use elevation_m"
                ))
            }
        },
        _ => return Ok(None),
    };
    Ok(Some(role))
}

fn parse_csv_named(name: &str, file: &str, text: &str) -> Result<Cycle, FileError> {
    let file_err = |message: String| FileError::File {
        file: file.to_string(),
        message,
    };
    let mut rdr = crate::table::reader_untrimmed_cells(text);
    let headers = rdr
        .headers()
        .map_err(|e| file_err(format!("cannot read the header row: {e}")))?
        .clone();
    let (mut time_col, mut speed_col, mut grade_col, mut elev_col) = (None, None, None, None);
    for (i, h) in headers.iter().enumerate() {
        let cell = |message: String| FileError::Cell {
            file: file.to_string(),
            line: 1,
            column: h.to_string(),
            message,
        };
        let slot = match role_of(h).map_err(cell)? {
            None => continue,
            Some(Role::Time) => &mut time_col,
            Some(Role::Speed(u)) => {
                if speed_col.is_some() {
                    return Err(cell("a second speed column; keep one".into()));
                }
                speed_col = Some((i, u));
                continue;
            }
            Some(Role::GradePct) => &mut grade_col,
            Some(Role::ElevationM) => &mut elev_col,
        };
        if slot.is_some() {
            return Err(cell("this column appears twice".into()));
        }
        *slot = Some(i);
    }
    let found = headers.iter().collect::<Vec<_>>().join(", ");
    let time_col = time_col.ok_or_else(|| {
        file_err(format!(
            "no time column (time_s) in the header; found: {found}"
        ))
    })?;
    let (speed_col, unit) = speed_col.ok_or_else(|| {
        file_err(format!(
            "no speed column (speed_kmh, speed_mps or speed_mph) in the header; found: {found}"
        ))
    })?;
    if grade_col.is_some() && elev_col.is_some() {
        return Err(file_err(
            "give either a grade column or an elevation column, not both".into(),
        ));
    }

    let mut time = Vec::new();
    let mut speed = Vec::new();
    let mut extra = Vec::new();
    // One record, reused row after row: no allocation per row.
    let mut rec = csv::StringRecord::new();
    loop {
        let more = rdr.read_record(&mut rec).map_err(|e| {
            let line = e.position().map(|p| p.line()).unwrap_or(0);
            FileError::Cell {
                file: file.to_string(),
                line,
                column: "*".into(),
                message: e.to_string(),
            }
        })?;
        if !more {
            break;
        }
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let get = |col: usize| -> Result<f64, FileError> {
            let raw = crate::table::trimmed(rec.get(col).unwrap_or(""));
            let cell = |message: String| FileError::Cell {
                file: file.to_string(),
                line,
                column: headers[col].to_string(),
                message,
            };
            let v: f64 = raw
                .parse()
                .map_err(|_| cell(format!("'{raw}' is not a number")))?;
            if !v.is_finite() {
                return Err(cell(format!("'{raw}' is not a finite number")));
            }
            Ok(v)
        };
        if time.len() >= MAX_SAMPLES {
            return Err(FileError::Cell {
                file: file.to_string(),
                line,
                column: "*".into(),
                message: format!(
                    "more than {MAX_SAMPLES} rows; a cycle may have at most that many"
                ),
            });
        }
        let t = get(time_col)?;
        if let Some(&prev) = time.last() {
            let at_time = |message: String| FileError::Cell {
                file: file.to_string(),
                line,
                column: headers[time_col].to_string(),
                message,
            };
            if t <= prev {
                return Err(at_time(format!("time {t} s is not greater than the previous row's {prev} s; time must increase strictly")));
            }
            if t - prev > MAX_STEP_S {
                return Err(at_time(format!("time {t} s is {} s after the previous row's; steps may be at most {MAX_STEP_S} s (a stray time stamp?)", t - prev)));
            }
        }
        let v = get(speed_col)?;
        let at_speed = |message: String| FileError::Cell {
            file: file.to_string(),
            line,
            column: headers[speed_col].to_string(),
            message,
        };
        if v < 0.0 {
            return Err(at_speed(format!(
                "speed {v} is negative; speeds must be 0 or greater"
            )));
        }
        let mps = match unit {
            SpeedUnit::Kmh => kmh_to_mps(v),
            SpeedUnit::Mps => v,
            SpeedUnit::Mph => v * MPS_PER_MPH,
        };
        if mps > MAX_SPEED_MPS {
            return Err(at_speed(format!(
                "speed {v} is faster than the {} km/h a trace may ask for",
                MAX_SPEED_MPS * 3.6
            )));
        }
        time.push(t);
        speed.push(mps);
        if let Some(c) = grade_col.or(elev_col) {
            let x = get(c)?;
            if grade_col.is_some() && x.abs() > 100.0 {
                return Err(FileError::Cell {
                    file: file.to_string(),
                    line,
                    column: headers[c].to_string(),
                    message: format!("grade {x} % is out of range; allowed -100 to 100"),
                });
            }
            extra.push(x);
        }
    }
    if time.len() < 2 {
        return Err(file_err(format!(
            "a cycle needs at least 2 data rows, found {}",
            time.len()
        )));
    }
    let cycle = Cycle::new(name, time, speed).map_err(|e| file_err(e.to_string()))?;
    let cycle = if grade_col.is_some() {
        let g: Vec<f64> = extra.iter().map(|p| p / 100.0).collect();
        cycle.with_grade_per_sample(&g)
    } else if elev_col.is_some() {
        cycle.with_elevation(&extra)
    } else {
        Ok(cycle)
    };
    cycle.map_err(|e| file_err(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_bundled_cycle_is_its_csv_parsed_at_run_time_bit_for_bit() {
        assert_eq!(BUNDLED_CSV.len(), BUNDLED_SAMPLES.len());
        assert_eq!(BUNDLED_SAMPLES.len(), 22);
        for (name, text) in BUNDLED_CSV {
            let parsed = parse_csv(name, text).unwrap();
            let built = bundled(name).unwrap();
            assert_eq!(built.name, parsed.name);
            let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(built.time_s()), bits(parsed.time_s()), "{name}");
            assert_eq!(bits(built.speed_mps()), bits(parsed.speed_mps()), "{name}");
            assert_eq!(built, parsed, "{name}");
        }
    }

    #[test]
    fn units_in_headers_are_honoured() {
        let kmh = parse_csv("a", "time_s,speed_kmh\n0,0\n1,36\n").unwrap();
        let mps = parse_csv("a", "Time (s), Speed (m/s)\n0,0\n1,10\n").unwrap();
        let mph = parse_csv("a", "t,speed_mph\n0,0\n1,22.369362920544\n").unwrap();
        assert!((kmh.speed_mps()[1] - 10.0).abs() < 1e-12);
        assert_eq!(mps.speed_mps()[1], 10.0);
        assert!((mph.speed_mps()[1] - 10.0).abs() < 1e-9);
    }

    #[test]
    fn errors_name_line_and_column() {
        let e = parse_csv("f.csv", "time_s,speed_kmh\n0,0\n1,-3\n")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "f.csv, line 3 (data row 2), column 'speed_kmh': speed -3 is negative; speeds must be 0 or greater"
        );
        let e = parse_csv("f.csv", "time_s,speed_kmh\n0,0\n0,3\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("f.csv, line 3 (data row 2), column 'time_s': time 0 s is not greater"),
            "{e}"
        );
        let e = parse_csv("f.csv", "time_s,speed_kmh\n0,0\n1,abc\n")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "f.csv, line 3 (data row 2), column 'speed_kmh': 'abc' is not a number"
        );
        let e = parse_csv("f.csv", "time_s,speed\n0,0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("must name its unit"), "{e}");
        let e = parse_csv("f.csv", "time_s,grade_pct\n0,0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("no speed column"), "{e}");
        let e = parse_csv("f.csv", "time_s,speed_kmh\n0,0\n1\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 3"), "{e}");
    }
}
