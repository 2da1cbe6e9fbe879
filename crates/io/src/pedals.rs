//! Pedal logs: throttle and brake over time, replayed by the dynamic mode
//! instead of its driver (a test such as seed 001's "throttle 50 % for
//! 30 s", or a measured pedal log). A CSV with `time_s`, `throttle` (0..1) or
//! `throttle_pct` (0..100), optionally `brake` / `brake_pct`, and
//! optionally the measured `speed_kmh`, which becomes the run's trace (the
//! target the summary's tracking figures compare against; zero without it).

use std::path::Path;

use tractive_core::engine::options::PedalLog;
use tractive_core::Cycle;

use crate::files::{FileAccess, FileError};
use crate::table::NumericCsv;

/// A pedal log and the trace it carries.
#[derive(Debug, Clone, PartialEq)]
pub struct PedalFile {
    /// Throttle and brake over time.
    pub log: PedalLog,
    /// The trace the log carries (its measured speed, or standstill without one).
    pub cycle: Cycle,
}

/// A pedal log from a CSV file (any path).
pub fn read(path: &Path) -> Result<PedalFile, FileError> {
    read_in(path, &FileAccess::Any)
}

/// [`read`], reading the file only as `access` allows.
pub fn read_in(path: &Path, access: &FileAccess) -> Result<PedalFile, FileError> {
    let text = access.read(path, "pedal log")?;
    let name = path
        .file_stem()
        .map_or("pedals".to_string(), |s| s.to_string_lossy().into_owned());
    parse_text(&path.display().to_string(), &name, &text)
}

/// A pedal log from its CSV text; `file` names it in errors, `name` names the trace.
pub fn parse_text(file: &str, name: &str, text: &str) -> Result<PedalFile, FileError> {
    parse(&NumericCsv::parse(file, text)?, name)
}

fn parse(t: &NumericCsv, name: &str) -> Result<PedalFile, FileError> {
    let time_s = t.time_column(t.require(&["time_s"])?)?;
    // A pedal as a fraction, or in percent; `required` pedals must be there.
    let pedal = |name: &str, required: bool| -> Result<Vec<f64>, FileError> {
        let pct = format!("{name}_pct");
        let (c, scale) = match (t.find(&[name]), t.find(&[&pct])) {
            (Some(c), _) => (c, 1.0),
            (None, Some(c)) => (c, 0.01),
            (None, None) if required => {
                return Err(t.whole(format!(
                    "no {name} column (0..1) or {pct} column (0..100) (found: {})",
                    t.headers.join(", ")
                )))
            }
            (None, None) => return Ok(vec![0.0; time_s.len()]),
        };
        t.column_in(c, 0.0, 1.0 / scale)
            .map(|v| v.into_iter().map(|x| x * scale).collect())
    };
    let log = PedalLog {
        throttle: pedal("throttle", true)?,
        brake: pedal("brake", false)?,
        time_s: time_s.clone(),
        has_trace: t.find(&["speed_kmh"]).is_some(),
    };
    let speed_mps = match t.find(&["speed_kmh"]) {
        Some(c) => t
            .column_in(c, 0.0, 500.0)?
            .into_iter()
            .map(|v| v / 3.6)
            .collect(),
        None => vec![0.0; time_s.len()],
    };
    let cycle = Cycle::new(name, time_s, speed_mps).map_err(|e| t.whole(e.to_string()))?;
    Ok(PedalFile { log, cycle })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parsed(text: &str) -> Result<PedalFile, String> {
        parse_text("p.csv", "p", text).map_err(|e| e.to_string())
    }

    #[test]
    fn percent_columns_scale_and_bad_rows_are_named() {
        let p = parsed("time_s,throttle_pct\n0,0\n1,50\n30,50\n").unwrap();
        assert_eq!(p.log.throttle, vec![0.0, 0.5, 0.5]);
        assert_eq!(p.log.brake, vec![0.0; 3]);
        assert_eq!(p.cycle.speed_mps(), &[0.0; 3]);
        let e = parsed("time_s,throttle,brake\n0,0.2,0\n1,1.5,0\n").unwrap_err();
        assert!(
            e.contains("line 3") && e.contains("'throttle'") && e.contains("0 to 1"),
            "{e}"
        );
        let e = parsed("time_s,brake\n0,0\n1,0\n").unwrap_err();
        assert!(e.contains("no throttle column"), "{e}");
        let e = parsed("time_s,throttle\n0,0\n0,0\n").unwrap_err();
        assert!(e.contains("line 3") && e.contains("not greater"), "{e}");
    }
}
