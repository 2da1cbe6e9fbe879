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
