//! The bundled drive cycles (data/cycles/*.csv) as numbers, so that no
//! command parses their text at run time: each file's `time_s` and
//! `speed_kmh` columns become two f64 arrays in `$OUT_DIR/bundled_cycles.rs`,
//! written with Rust's shortest round-trip formatting, so each literal reads
//! back as the very f64 the runtime CSV parser gives (a test in
//! src/cycles.rs checks each cycle against its CSV parsed at run time, bit
//! for bit). The runtime still validates them as it builds each `Cycle`.

use std::fmt::Write as _;
use std::path::Path;

fn main() {
    let manifest = std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR");
    let dir = Path::new(&manifest).join("../../data/cycles");
    println!("cargo:rerun-if-changed={}", dir.display());
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| {
            let name = e.ok()?.file_name().into_string().ok()?;
            name.strip_suffix(".csv").map(str::to_string)
        })
        .collect();
    names.sort();
    let mut out = String::from(
        "/// The bundled cycles: (name, time in s, speed in km/h), from data/cycles.\n\
         pub const BUNDLED_SAMPLES: &[(&str, &[f64], &[f64])] = &[\n",
    );
    let mut texts = String::from(
        "/// The same cycles' CSV text, for the test that checks the numbers.\n\
         #[cfg(test)]\npub const BUNDLED_CSV: &[(&str, &str)] = &[\n",
    );
    for name in &names {
        let path = dir.join(format!("{name}.csv"));
        println!("cargo:rerun-if-changed={}", path.display());
        let text =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut lines = text.lines();
        let header = lines.next().unwrap_or("").trim();
        assert_eq!(
            header,
            "time_s,speed_kmh",
            "{}: a bundled cycle's header is time_s,speed_kmh",
            path.display()
        );
        let (mut time, mut speed) = (String::new(), String::new());
        for (k, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
            let mut cells = line
                .split(',')
                .map(|c| c.trim_matches(|c: char| c.is_ascii_whitespace()));
            let mut number = |what: &str| -> f64 {
                let cell = cells.next().unwrap_or("");
                let v: f64 = cell.parse().unwrap_or_else(|_| {
                    panic!(
                        "{} line {}: {what} `{cell}` is not a number",
                        path.display(),
                        k + 2
                    )
                });
                assert!(
                    v.is_finite(),
                    "{} line {}: {what} is not finite",
                    path.display(),
                    k + 2
                );
                v
            };
            let (t, v) = (number("time_s"), number("speed_kmh"));
            write!(time, "{t:?},").unwrap();
            write!(speed, "{v:?},").unwrap();
        }
        writeln!(out, "    (\"{name}\", &[{time}], &[{speed}]),").unwrap();
        writeln!(
            texts,
            "    (\"{name}\", include_str!({:?})),",
            path.display().to_string()
        )
        .unwrap();
    }
    out.push_str("];\n");
    texts.push_str("];\n");
    let target =
        Path::new(&std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("bundled_cycles.rs");
    std::fs::write(&target, out + &texts).unwrap_or_else(|e| panic!("{}: {e}", target.display()));
}
