//! What a figure shows, independent of how it is drawn: panels of series,
//! an efficiency map with operating points, or bars. Building these from data
//! (see [`crate::run`] and [`crate::compare`]) is plain code that tests can
//! inspect; [`crate::render`] turns them into SVG or PNG.

/// One figure, written as `<name>.svg` and/or `<name>.png`.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File stem.
    pub name: String,
    pub title: String,
    pub body: Body,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Body {
    /// Panels stacked top to bottom over one shared x axis.
    Panels { x_label: String, panels: Vec<Panel> },
    /// A machine's efficiency map with operating points over it.
    Map(Box<MapPlot>),
    /// Bar panels stacked top to bottom over the same categories.
    Bars {
        categories: Vec<String>,
        panels: Vec<BarPanel>,
    },
    /// Horizontal stacked bars: where a quantity went, segment by segment.
    Flow(FlowPlot),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// The y axis' name with its unit, e.g. `speed (km/h)`.
    pub y_label: String,
    pub series: Vec<Series>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text; empty for a panel's only series.
    pub label: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub style: Style,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    Line,
    Dashed,
    Points,
}

#[derive(Debug, Clone, PartialEq)]
pub struct MapPlot {
    pub x_label: String,
    pub y_label: String,
    /// Cell centres along x (ascending).
    pub x: Vec<f64>,
    /// Cell centres along y (ascending).
    pub y: Vec<f64>,
    /// Value per cell, `z[j][i]` at (x[i], y[j]); NaN where there is none.
    pub z: Vec<Vec<f64>>,
    pub z_label: String,
    /// The envelope's upper (motoring) and lower (generating) edges as
    /// (x, y) points; the map is masked outside them.
    pub upper: Vec<(f64, f64)>,
    pub lower: Vec<(f64, f64)>,
    /// Operating points.
    pub points: Series,
}

#[derive(Debug, Clone, PartialEq)]
pub struct BarPanel {
    pub y_label: String,
    /// One group of bars per category; one named value per bar.
    pub bars: Vec<(String, Vec<f64>)>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct FlowPlot {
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
