//! What a figure shows, independent of how it is drawn: panels of series,
//! an efficiency map with operating points, or bars. Building these from data
//! (see [`crate::run`] and [`crate::compare`]) is plain code that tests can
//! inspect; [`crate::render`] turns them into SVG or PNG.

/// One figure, written as `<name>.svg` and/or `<name>.png`.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File stem.
    pub name: String,
    /// The heading drawn above the figure.
    pub title: String,
    /// What the figure draws.
    pub body: Body,
}

/// The kinds of figure.
#[derive(Debug, Clone, PartialEq)]
pub enum Body {
    /// Panels stacked top to bottom over one shared x axis.
    Panels {
        /// The shared x axis' name with its unit.
        x_label: String,
        /// Top to bottom.
        panels: Vec<Panel>,
    },
    /// A machine's efficiency map with operating points over it.
    Map(Box<MapPlot>),
    /// Bar panels stacked top to bottom over the same categories.
    Bars {
        /// The groups along the x axis, left to right.
        categories: Vec<String>,
        /// Top to bottom.
        panels: Vec<BarPanel>,
    },
    /// Horizontal stacked bars: where a quantity went, segment by segment.
    Flow(FlowPlot),
    /// A Sankey diagram: a quantity passed from stage to stage, what each
    /// stage loses peeling off, and what the last one delivers split at its end.
    Sankey(SankeyPlot),
}

/// One panel of series over the figure's x axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// The y axis' name with its unit, e.g. `speed (km/h)`.
    pub y_label: String,
    /// Drawn in order, each with its legend entry.
    pub series: Vec<Series>,
}

/// Points (x, y) drawn as one line, dashed line or scatter.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text; empty for a panel's only series.
    pub label: String,
    /// The x values, one per point.
    pub x: Vec<f64>,
    /// The y values, as many as `x`.
    pub y: Vec<f64>,
    /// How the points are drawn.
    pub style: Style,
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// A solid line through the points.
    Line,
    /// A dashed line (a reference, e.g. a measurement or the trace).
    Dashed,
    /// Unconnected markers (operating points).
    Points,
}

/// A value over a grid (a machine's efficiency over speed and torque),
/// masked outside an envelope, with points drawn over it.
#[derive(Debug, Clone, PartialEq)]
pub struct MapPlot {
    /// The x axis' name with its unit.
    pub x_label: String,
    /// The y axis' name with its unit.
    pub y_label: String,
    /// Cell centres along x (ascending).
    pub x: Vec<f64>,
    /// Cell centres along y (ascending).
    pub y: Vec<f64>,
    /// Value per cell, `z[j][i]` at (x[i], y[j]); NaN where there is none.
    pub z: Vec<Vec<f64>>,
    /// The colour scale's name with its unit.
    pub z_label: String,
    /// The envelope's upper (motoring) and lower (generating) edges as
    /// (x, y) points; the map is masked outside them.
    pub upper: Vec<(f64, f64)>,
    /// The lower edge, as `upper`.
    pub lower: Vec<(f64, f64)>,
    /// Operating points.
    pub points: Series,
}

/// One panel of grouped bars.
#[derive(Debug, Clone, PartialEq)]
pub struct BarPanel {
    /// The y axis' name with its unit.
    pub y_label: String,
    /// One group of bars per category; one named value per bar.
    pub bars: Vec<(String, Vec<f64>)>,
}

/// Where quantities went: one stacked horizontal bar per row.
#[derive(Debug, Clone, PartialEq)]
pub struct FlowPlot {
    /// The value axis' name with its unit.
    pub value_label: String,
    /// One bar per row: its name and its segments (name, value). Positive
    /// segments stack to the right of zero, negative ones to the left.
    pub rows: Vec<(String, Vec<(String, f64)>)>,
}

/// A flow through stages, left to right: `stages[k + 1].value` is
/// `stages[k].value` less `stages[k].losses`, and the `sinks` split the last
/// stage's value. Every value is positive or zero.
#[derive(Debug, Clone, PartialEq)]
pub struct SankeyPlot {
    /// The quantity's unit, e.g. `kWh`.
    pub unit: String,
    /// Left to right.
    pub stages: Vec<SankeyStage>,
    /// What the last stage delivers, top to bottom (name, value).
    pub sinks: Vec<(String, f64)>,
    /// A line under the diagram (what flowed back, say).
    pub note: String,
}

/// One stage of a [`SankeyPlot`].
#[derive(Debug, Clone, PartialEq)]
pub struct SankeyStage {
    /// What the flow is called here.
    pub name: String,
    /// What reaches it.
    pub value: f64,
    /// What leaves the flow here (name, value).
    pub losses: Vec<(String, f64)>,
}

/// An axis label for a column or summary key whose name ends in its unit, e.g.
/// `energy_wh_per_km` -> `energy_wh_per_km (Wh/km)`. Names without a known
/// unit suffix are returned as they are.
pub fn label_for_key(key: &str) -> String {
    const SUFFIXES: &[(&str, &str)] = &[
        ("_wh_per_km", "Wh/km"),
        ("_kwh_per_100km", "kWh/100 km"),
        ("_kwh", "kWh"),
        ("_wh", "Wh"),
        ("_kw", "kW"),
        ("_w", "W"),
        ("_kmh", "km/h"),
        ("_mps2", "m/s²"),
        ("_kg_m2", "kg m²"),
        ("_kg", "kg"),
        ("_km", "km"),
        ("_m2", "m²"),
        ("_m", "m"),
        ("_s", "s"),
        ("_ah", "Ah"),
        ("_a", "A"),
        ("_v", "V"),
        ("_c", "°C"),
        ("_pct", "%"),
        ("_nm", "N m"),
        ("_rpm", "rpm"),
        ("_j", "J"),
        ("_soc", "fraction"),
    ];
    let last = key.rsplit('.').next().unwrap_or(key);
    for (suffix, unit) in SUFFIXES {
        if last.ends_with(suffix) {
            return format!("{key} ({unit})");
        }
    }
    match last {
        "efficiency" | "inverter_efficiency" => format!("{key} (fraction)"),
        "cd" | "crr" => format!("{key} (-)"),
        _ => key.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_name_the_unit_of_the_suffix() {
        assert_eq!(
            label_for_key("energy_wh_per_km"),
            "energy_wh_per_km (Wh/km)"
        );
        assert_eq!(label_for_key("vehicle.mass_kg"), "vehicle.mass_kg (kg)");
        assert_eq!(
            label_for_key("max_battery_power_kw"),
            "max_battery_power_kw (kW)"
        );
        assert_eq!(label_for_key("final_soc"), "final_soc (fraction)");
        assert_eq!(
            label_for_key("vehicle.road_load.cd"),
            "vehicle.road_load.cd (-)"
        );
        assert_eq!(label_for_key("run"), "run");
    }
}

/// The line where a gridded value crosses `level`, as segments: marching
/// squares over the cells between grid points (`z[j][i]` at (x[i], y[j])),
/// each edge crossed where the linear interpolation meets the level; a cell
/// with a missing corner (NaN) has none. A saddle (all four edges crossed)
/// is split by the cell's mean.
pub fn iso_segments(x: &[f64], y: &[f64], z: &[Vec<f64>], level: f64) -> Vec<[(f64, f64); 2]> {
    let mut out = Vec::new();
    let at = |a: (f64, f64, f64), b: (f64, f64, f64)| {
        let t = (level - a.2) / (b.2 - a.2);
        (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1))
    };
    for j in 0..y.len().saturating_sub(1) {
        for i in 0..x.len().saturating_sub(1) {
            let (Some(r0), Some(r1)) = (z.get(j), z.get(j + 1)) else {
                continue;
            };
            let corner = |row: &Vec<f64>, ii: usize, yy: f64| row.get(ii).map(|v| (x[ii], yy, *v));
            // Counter-clockwise from the lower left.
            let (Some(a), Some(b), Some(c), Some(d)) = (
                corner(r0, i, y[j]),
                corner(r0, i + 1, y[j]),
                corner(r1, i + 1, y[j + 1]),
                corner(r1, i, y[j + 1]),
            ) else {
                continue;
            };
            if [a, b, c, d].iter().any(|p| !p.2.is_finite()) {
                continue;
            }
            let above = |p: (f64, f64, f64)| p.2 >= level;
            let edges = [(a, b), (b, c), (c, d), (d, a)];
            let crossings: Vec<(f64, f64)> = edges
                .iter()
                .filter(|(p, q)| above(*p) != above(*q))
                .map(|(p, q)| at(*p, *q))
                .collect();
            match crossings.len() {
                2 => out.push([crossings[0], crossings[1]]),
                4 => {
                    // Crossings on edges ab, bc, cd, da: join each to the
                    // neighbour across the corner that lies on its side of the mean.
                    let mean = (a.2 + b.2 + c.2 + d.2) / 4.0;
                    if (mean >= level) == above(a) {
                        out.push([crossings[0], crossings[1]]);
                        out.push([crossings[2], crossings[3]]);
                    } else {
                        out.push([crossings[3], crossings[0]]);
                        out.push([crossings[1], crossings[2]]);
                    }
                }
                _ => {}
            }
        }
    }
    out
}

/// The efficiency levels worth a contour line on a map spanning `lo` to
/// `hi` %: the usual ones of published motor maps that fall inside.
pub fn iso_levels(lo: f64, hi: f64) -> Vec<f64> {
    [
        50.0, 60.0, 70.0, 80.0, 85.0, 88.0, 90.0, 92.0, 94.0, 95.0, 96.0, 97.0, 98.0,
    ]
    .into_iter()
    .filter(|l| *l > lo && *l < hi)
    .collect()
}

#[cfg(test)]
mod iso_tests {
    use super::*;

    #[test]
    fn a_plane_crosses_each_level_on_a_straight_line() {
        // z = 10 x + y: the level 25 runs along x = (25 - y) / 10.
        let x: Vec<f64> = (0..6).map(f64::from).collect();
        let y: Vec<f64> = (0..4).map(f64::from).collect();
        let z: Vec<Vec<f64>> = y
            .iter()
            .map(|yy| x.iter().map(|xx| 10.0 * xx + yy).collect())
            .collect();
        let segs = iso_segments(&x, &y, &z, 25.0);
        assert_eq!(segs.len(), 3);
        for s in &segs {
            for (px, py) in s {
                assert!((10.0 * px + py - 25.0).abs() < 1e-12);
            }
        }
        // A missing corner drops its cell; a level outside the map has none.
        let mut holed = z.clone();
        holed[0][2] = f64::NAN;
        assert_eq!(iso_segments(&x, &y, &holed, 25.0).len(), 2);
        assert!(iso_segments(&x, &y, &z, 99.0).is_empty());
        assert_eq!(iso_levels(86.0, 95.5), [88.0, 90.0, 92.0, 94.0, 95.0]);
    }
}
