//! Comparison charts: a case study's cases side by side, and a sweep's
//! outputs against a swept parameter.

use tractive_io::suggest;
use tractive_studies::cases::{CaseRow, Overlay, SIGNALS};

use crate::figure::{label_for_key, BarPanel, Body, Figure, Panel, Series, Style};
use crate::render::tick;

/// Grouped bars per case: the energies of seed 004 Table 5 (drawn, recovered,
/// net), the peak battery power, and the net energy relative to the reference.
pub fn cases_figure(title: &str, rows: &[CaseRow]) -> Figure {
    let kj = |f: fn(&CaseRow) -> f64| rows.iter().map(|r| f(r) / 1e3).collect::<Vec<f64>>();
    Figure {
        name: "cases".into(),
        title: title.to_string(),
        body: Body::Bars {
            categories: rows.iter().map(|r| r.case.clone()).collect(),
            panels: vec![
                BarPanel {
                    y_label: "energy (kJ)".into(),
                    bars: vec![
                        ("total drawn".into(), kj(|r| r.total_energy_j)),
                        ("recovered".into(), kj(|r| r.recovered_energy_j)),
                        ("net".into(), kj(|r| r.net_energy_j)),
                    ],
                },
                BarPanel {
                    y_label: "power (kW)".into(),
                    bars: vec![("peak battery power".into(), kj(|r| r.max_power_w))],
                },
                BarPanel {
                    y_label: "change (%)".into(),
                    bars: vec![(
                        "net energy relative to the reference".into(),
                        rows.iter().map(|r| r.net_energy_change_pct).collect(),
                    )],
                },
            ],
        },
    }
}

/// Every signal of a case study's runs, one figure per group of
/// [`tractive_studies::cases::SIGNALS`] (`overlay_speed`, `overlay_battery`,
/// `overlay_motor`, `overlay_cooling`), each panel one signal with a line
/// per case over its own time: seed 002's section 3 for its four roads.
/// Signals no run has are left out, and figures with none.
pub fn overlay_figures(title: &str, runs: &[Overlay]) -> Vec<Figure> {
    let mut figures: Vec<Figure> = Vec::new();
    for s in &SIGNALS {
        let series: Vec<Series> = runs
            .iter()
            .filter_map(|r| {
                let y = r.signals.get(s.key)?;
                Some(Series {
                    label: r.case.clone(),
                    x: r.time_s.clone(),
                    y: y.clone(),
                    style: Style::Line,
                })
            })
            .collect();
        if series.is_empty() {
            continue;
        }
        let name = format!("overlay_{}", s.figure);
        let panel = Panel {
            y_label: s.label.to_string(),
            series,
        };
        match figures.iter_mut().find(|f| f.name == name) {
            Some(Figure {
                body: Body::Panels { panels, .. },
                ..
            }) => panels.push(panel),
            _ => figures.push(Figure {
                title: format!("{title}: {}", group_title(s.figure)),
                name,
                body: Body::Panels {
                    x_label: "time (s)".to_string(),
                    panels: vec![panel],
                },
            }),
        }
    }
    figures
}

/// A signal group's heading.
fn group_title(figure: &str) -> &str {
    match figure {
        "speed" => "speed, acceleration and distance",
        "battery" => "battery",
        "motor" => "motor",
        "cooling" => "cooling and loads",
        other => other,
    }
}

/// A table of numbers by column name (a sweep's rows, failed runs left out).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    /// Column names, units in the names.
    pub headers: Vec<String>,
    /// One vector per header, all of the same length.
    pub columns: Vec<Vec<f64>>,
    /// Rows left out because their run failed.
    pub failed_rows: usize,
}

impl Table {
    fn column(&self, name: &str) -> Option<&[f64]> {
        self.headers
            .iter()
            .position(|h| h == name)
            .map(|i| self.columns[i].as_slice())
    }

    /// The swept parameters: scenario paths, which are dotted (`vehicle.mass_kg`);
    /// summary keys are not.
    pub fn parameters(&self) -> Vec<&str> {
        self.headers
            .iter()
            .map(String::as_str)
            .filter(|h| h.contains('.'))
            .collect()
    }

    fn unknown(&self, what: &str, name: &str) -> String {
        let hint = suggest::hint(name, self.headers.iter().map(String::as_str), 0.85, || {
            format!("the columns are: {}", self.headers.join(", "))
        });
        format!("no {what} column `{name}` in the sweep table; {hint}")
    }
}

/// Outputs plotted when none are asked for.
pub const DEFAULT_SWEEP_OUTPUTS: [&str; 4] = [
    "energy_wh_per_km",
    "final_soc",
    "max_battery_power_kw",
    "regen_energy_kwh",
];

/// Each output in its own panel against `x` (default: the first swept
/// parameter). With a second parameter of at most eight values, one series per
/// value; lines when each series has one point per x (a grid), points otherwise.
pub fn sweep_figure(
    table: &Table,
    x: Option<&str>,
    outputs: &[String],
) -> Result<Figure, crate::PlotError> {
    let params = table.parameters();
    let x_name = match x {
        Some(name) => name,
        None => params.first().copied().ok_or(
            "the sweep table has no parameter column (a dotted name such as vehicle.mass_kg)",
        )?,
    };
    let xs = table
        .column(x_name)
        .ok_or_else(|| table.unknown("x", x_name))?;
    let outputs: Vec<String> = if outputs.is_empty() {
        DEFAULT_SWEEP_OUTPUTS
            .iter()
            .filter(|o| table.column(o).is_some())
            .map(|o| o.to_string())
            .collect()
    } else {
        outputs.to_vec()
    };
    if outputs.is_empty() {
        return Err("the sweep table has none of the default outputs; name some with --y".into());
    }
    let others: Vec<&str> = params.iter().copied().filter(|p| *p != x_name).collect();
    // A second parameter as colour: one series per value when it takes at
    // most eight (a grid), else per fifth of its runs (a random or Latin
    // hypercube sample), each labelled with its range.
    let group = others
        .iter()
        .copied()
        .find(|p| {
            let n = distinct(table.column(p).unwrap_or(&[])).len();
            (2..=8).contains(&n)
        })
        .or_else(|| {
            others
                .iter()
                .copied()
                .find(|p| distinct(table.column(p).unwrap_or(&[])).len() > 8)
        });
    let bands: Vec<(f64, f64)> = match group {
        Some(g) => bands_of(table.column(g).unwrap_or(&[])),
        None => Vec::new(),
    };
    let in_band = |k: usize, b: usize| match group {
        Some(g) => table.column(g).is_some_and(|c| in_band(c[k], &bands, b)),
        None => true,
    };
    let label = |b: usize| match group {
        Some(g) => band_label(g, bands[b]),
        None => String::new(),
    };
    // Lines only when nothing but x and a grid's group varies.
    let gridded = bands.iter().all(|(lo, hi)| lo == hi);
    let style = if others.iter().all(|p| Some(*p) == group) && gridded {
        Style::Line
    } else {
        Style::Points
    };
    let series_count = bands.len().max(1);
    let mut panels = Vec::new();
    for output in &outputs {
        let ys = table
            .column(output)
            .ok_or_else(|| table.unknown("output", output))?;
        let series = (0..series_count)
            .map(|b| {
                let mut pts: Vec<(f64, f64)> = (0..xs.len())
                    .filter(|&k| bands.is_empty() || in_band(k, b))
                    .map(|k| (xs[k], ys[k]))
                    .collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                Series {
                    label: if bands.is_empty() {
                        String::new()
                    } else {
                        label(b)
                    },
                    x: pts.iter().map(|p| p.0).collect(),
                    y: pts.iter().map(|p| p.1).collect(),
                    style,
                }
            })
            .collect();
        panels.push(Panel {
            y_label: label_for_key(output),
            series,
        });
    }
    let failed = match table.failed_rows {
        0 => String::new(),
        n => format!(", {n} failed runs left out"),
    };
    Ok(Figure {
        name: "sweep".into(),
        title: format!("Sweep over {x_name} ({} runs{failed})", xs.len()),
        body: Body::Panels {
            x_label: label_for_key(x_name),
            panels,
        },
    })
}

/// Colour bands of a column: each value when it takes at most eight (a
/// grid's), else equal-count fifths of its finite values (a sample's).
pub(crate) fn bands_of(values: &[f64]) -> Vec<(f64, f64)> {
    let levels = distinct(values);
    if levels.len() <= 8 {
        return levels.iter().map(|&v| (v, v)).collect();
    }
    let mut all: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    all.sort_by(f64::total_cmp);
    // Equal-count fifths: edges at the 0, 20, ..., 80 % values and the last.
    let edge = |q: usize| all[(all.len() * q / 5).min(all.len() - 1)];
    (0..5).map(|q| (edge(q), edge(q + 1))).collect()
}

/// Whether `v` is in band `b` of `bands`: a grid's value, or a fifth (each
/// value in one band, the upper edge belonging to the last band only).
pub(crate) fn in_band(v: f64, bands: &[(f64, f64)], b: usize) -> bool {
    let (lo, hi) = bands[b];
    if lo == hi {
        v == lo
    } else {
        v >= lo && (v < hi || (b + 1 == bands.len() && v <= hi))
    }
}

/// A band's legend: `name = value`, or `name lo to hi`.
pub(crate) fn band_label(name: &str, (lo, hi): (f64, f64)) -> String {
    if lo == hi {
        format!("{name} = {lo}")
    } else {
        format!(
            "{name} {} to {}",
            tick(&four_digits(lo)),
            tick(&four_digits(hi))
        )
    }
}

/// `v` rounded to four significant digits (a legend's range, not a table's).
fn four_digits(v: f64) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let scale = 10f64.powi(3 - v.abs().log10().floor() as i32);
    (v * scale).round() / scale
}

/// The distinct finite values of a column, ascending.
fn distinct(values: &[f64]) -> Vec<f64> {
    let mut v: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// One overlay per compared signal: simulated against measured over time.
pub fn signals(
    time: &[f64],
    stats: &[tractive_studies::compare::SignalStats],
) -> Vec<crate::figure::Figure> {
    use crate::figure::{Body, Figure, Panel, Series, Style};
    stats
        .iter()
        .map(|st| Figure {
            name: format!("compare_{}", st.signal),
            title: format!(
                "{}: simulated against measured ({}), RMSE {:.3}",
                st.signal, st.column, st.rmse
            ),
            body: Body::Panels {
                x_label: "time (s)".into(),
                panels: vec![Panel {
                    y_label: crate::figure::label_for_key(&st.signal),
                    series: vec![
                        Series {
                            label: "measured".into(),
                            x: time.to_vec(),
                            y: st.measured.clone(),
                            style: Style::Dashed,
                        },
                        Series {
                            label: "simulated".into(),
                            x: time.to_vec(),
                            y: st.simulated.clone(),
                            style: Style::Line,
                        },
                    ],
                }],
            },
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Table {
        // mass 100, 150, 200 x cd 0.3, 0.4; energy = mass / 10 + 100 cd.
        let mut mass = Vec::new();
        let mut cd = Vec::new();
        let mut energy = Vec::new();
        for m in [200.0, 100.0, 150.0] {
            for c in [0.3, 0.4] {
                mass.push(m);
                cd.push(c);
                energy.push(m / 10.0 + 100.0 * c);
            }
        }
        Table {
            headers: vec![
                "run".into(),
                "vehicle.mass_kg".into(),
                "vehicle.road_load.cd".into(),
                "energy_wh_per_km".into(),
            ],
            columns: vec![(1..=6).map(f64::from).collect(), mass, cd, energy],
            failed_rows: 1,
        }
    }

    #[test]
    fn a_grid_gives_one_sorted_line_per_value_of_the_second_parameter() {
        let f = sweep_figure(&grid(), None, &[]).unwrap();
        assert!(f
            .title
            .contains("vehicle.mass_kg (6 runs, 1 failed runs left out)"));
        let Body::Panels { x_label, panels } = &f.body else {
            panic!()
        };
        assert_eq!(x_label, "vehicle.mass_kg (kg)");
        // Only the one default output present in the table.
        assert_eq!(panels.len(), 1);
        assert_eq!(panels[0].y_label, "energy_wh_per_km (Wh/km)");
        let s = &panels[0].series;
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].label, "vehicle.road_load.cd = 0.3");
        assert_eq!(s[0].x, [100.0, 150.0, 200.0]);
        assert_eq!(s[0].y, [40.0, 45.0, 50.0]);
        assert_eq!(s[0].style, Style::Line);
    }

    #[test]
    fn a_sample_colours_its_points_by_fifths_of_the_second_parameter() {
        // 40 Latin-hypercube-like runs: both parameters take 40 values.
        let n = 40;
        let mass: Vec<f64> = (0..n).map(|k| 100.0 + (k * 7 % n) as f64).collect();
        let cd: Vec<f64> = (0..n).map(|k| 0.25 + 0.005 * k as f64).collect();
        let energy: Vec<f64> = mass
            .iter()
            .zip(&cd)
            .map(|(m, c)| m / 10.0 + 100.0 * c)
            .collect();
        let table = Table {
            headers: vec![
                "vehicle.mass_kg".into(),
                "vehicle.road_load.cd".into(),
                "energy_wh_per_km".into(),
            ],
            columns: vec![mass, cd, energy],
            failed_rows: 0,
        };
        let f = sweep_figure(&table, None, &[]).unwrap();
        let Body::Panels { panels, .. } = &f.body else {
            panic!()
        };
        let s = &panels[0].series;
        assert_eq!(s.len(), 5);
        assert!(s.iter().all(|x| x.style == Style::Points));
        // Every run in exactly one band, eight to a band.
        assert_eq!(s.iter().map(|x| x.x.len()).sum::<usize>(), n);
        assert!(
            s.iter().all(|x| x.x.len() == 8),
            "{:?}",
            s.iter().map(|x| x.x.len()).collect::<Vec<_>>()
        );
        assert_eq!(s[0].label, "vehicle.road_load.cd 0.25 to 0.29");
        assert_eq!(s[4].label, "vehicle.road_load.cd 0.41 to 0.445");
    }

    #[test]
    fn unknown_columns_are_named_with_a_hint() {
        let e = sweep_figure(&grid(), Some("vehicle.mass"), &[])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("no x column `vehicle.mass`") && e.contains("vehicle.mass_kg"),
            "{e}"
        );
        let e = sweep_figure(&grid(), None, &["energy_wh_km".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("energy_wh_per_km"), "{e}");
    }

    #[test]
    fn cases_bars_are_in_kilojoules_and_kilowatts() {
        let row = CaseRow {
            case: "ref".into(),
            total_energy_j: 2000.0,
            recovered_energy_j: 500.0,
            net_energy_j: 1500.0,
            max_power_w: 3000.0,
            friction_brake_energy_j: 0.0,
            energy_wh_per_km: Some(10.0),
            final_soc: 0.8,
            net_energy_change_pct: 0.0,
            max_speed_deficit_kmh: Some(0.0),
            distance_km: 1.0,
            soc_drop_pct: 0.2,
            published: Default::default(),
        };
        let f = cases_figure("Cases", &[row]);
        let Body::Bars { categories, panels } = &f.body else {
            panic!()
        };
        assert_eq!(categories, &["ref"]);
        assert_eq!(panels[0].bars[0].1, [2.0]);
        assert_eq!(panels[1].bars[0].1, [3.0]);
    }

    #[test]
    fn overlays_draw_one_line_per_case_in_each_signals_panel() {
        let run = |case: &str, n: usize| Overlay {
            case: case.into(),
            time_s: (0..n).map(|k| k as f64).collect(),
            signals: [
                ("speed_kmh", vec![1.0; n]),
                ("coolant_temp_c", vec![30.0; n]),
            ]
            .into_iter()
            .collect(),
        };
        let figs = overlay_figures("Roads", &[run("a", 3), run("b", 5)]);
        let names: Vec<&str> = figs.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["overlay_speed", "overlay_cooling"]);
        let Body::Panels { panels, .. } = &figs[0].body else {
            panic!()
        };
        assert_eq!(panels.len(), 1);
        assert_eq!(panels[0].y_label, "speed (km/h)");
        let labels: Vec<&str> = panels[0].series.iter().map(|s| s.label.as_str()).collect();
        assert_eq!(labels, ["a", "b"]);
        assert_eq!(panels[0].series[1].x.len(), 5);
    }
}
