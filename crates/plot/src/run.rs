//! The figures of one run: speed, battery, motor, operating points over the
//! efficiency map, and the energy flow.

use std::collections::BTreeMap;

use tractive_core::engine::results::cumulative;

use crate::figure::{
    Body, Figure, FlowPlot, MapPlot, Panel, SankeyPlot, SankeyStage, Series, Style,
};

/// What the run figures are drawn from: time-series columns by name (units in
/// each name), the numeric summary, and the machine's map when known.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunData {
    /// Time-series columns by name, units in the names.
    pub columns: BTreeMap<String, Vec<f64>>,
    /// The summary's numbers by key.
    pub summary: BTreeMap<String, f64>,
    /// The vehicle's and the cycle's names, for titles.
    pub vehicle: String,
    /// See `vehicle`.
    pub cycle: String,
    /// The motor's map, for the operating-points figure.
    pub motor_map: Option<MotorMap>,
    /// Auxiliary energy by load, kWh (`aux_energy_by_load_kwh`), when known.
    pub aux_by_load: BTreeMap<String, f64>,
}

/// A machine's efficiency over speed and torque, and its torque envelope.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MotorMap {
    /// Speed breakpoints, rpm (ascending).
    pub speed_rpm: Vec<f64>,
    /// Torque breakpoints, N m (ascending).
    pub torque_nm: Vec<f64>,
    /// `efficiency_pct[j][i]` at (speed_rpm[i], torque_nm[j]); NaN outside the envelope.
    pub efficiency_pct: Vec<Vec<f64>>,
    /// (speed rpm, largest motoring torque N m, largest generating torque N m).
    pub envelope: Vec<(f64, f64, f64)>,
}

impl RunData {
    fn column(&self, name: &str) -> Option<&[f64]> {
        self.columns.get(name).map(Vec::as_slice)
    }

    fn scaled(&self, name: &str, factor: f64) -> Option<Vec<f64>> {
        self.column(name)
            .map(|c| c.iter().map(|v| v * factor).collect())
    }

    /// "vehicle on cycle" for titles, by their display names where they are
    /// bundled ones ("Tesla Model 3 RWD 2024 on EPA UDDS (city)").
    fn subtitle(&self) -> String {
        let vehicle = tractive_io::presets::display_name(&self.vehicle)
            .unwrap_or_else(|| self.vehicle.clone());
        let cycle = tractive_io::cycles::display_name(&self.cycle)
            .map_or_else(|| self.cycle.clone(), str::to_string);
        match (vehicle.is_empty(), cycle.is_empty()) {
            (false, false) => format!("{vehicle} on {cycle}"),
            (false, true) => vehicle,
            _ => cycle,
        }
    }
}

/// Every figure the data allows, in a fixed order. Figures whose columns are
/// missing (an older or hand-made file) are left out; the caller lists what it wrote.
pub fn figures(run: &RunData) -> Vec<Figure> {
    let mut out = Vec::new();
    let Some(time) = run.column("time_s") else {
        return energy_flow(run)
            .into_iter()
            .chain(energy_sankey(run))
            .collect();
    };
    let line = |label: &str, y: Vec<f64>, style: Style| Series {
        label: label.to_string(),
        x: time.to_vec(),
        y,
        style,
    };
    let panel = |y_label: &str, series: Vec<Series>| Panel {
        y_label: y_label.to_string(),
        series,
    };
    let time_figure = |name: &str, title: &str, panels: Vec<Panel>| -> Option<Figure> {
        let panels: Vec<Panel> = panels
            .into_iter()
            .filter(|p| !p.series.is_empty())
            .collect();
        (!panels.is_empty()).then(|| Figure {
            name: name.to_string(),
            title: format!("{title}: {}", run.subtitle()),
            body: Body::Panels {
                x_label: "time (s)".to_string(),
                panels,
            },
        })
    };
    let get = |name: &str, factor: f64| run.scaled(name, factor);

    // Speed and acceleration (and the grade, when the route has one).
    // The trace dashed over the achieved speed, so both show where they agree.
    let mut speed = Vec::new();
    if let Some(y) = get("speed_kmh", 1.0) {
        speed.push(line("achieved", y, Style::Line));
    }
    if let Some(y) = get("target_speed_kmh", 1.0) {
        speed.push(line("target", y, Style::Dashed));
    }
    let mut panels = vec![
        panel("speed (km/h)", speed),
        panel(
            "acceleration (m/s²)",
            get("acceleration_mps2", 1.0)
                .map(|y| line("", y, Style::Line))
                .into_iter()
                .collect(),
        ),
    ];
    if let Some(g) = get("grade_pct", 1.0).filter(|g| g.iter().any(|v| *v != 0.0)) {
        panels.push(panel("grade (%)", vec![line("", g, Style::Line)]));
    }
    out.extend(time_figure("speed", "Speed", panels));

    // Battery: current, voltage, power, SOC and the energy drawn so far.
    let mut voltage = Vec::new();
    if let Some(y) = get("battery_voltage_v", 1.0) {
        voltage.push(line("terminal", y, Style::Line));
    }
    if let Some(y) = get("battery_ocv_v", 1.0) {
        voltage.push(line("open circuit", y, Style::Dashed));
    }
    let one = |name: &str, factor: f64| -> Vec<Series> {
        get(name, factor)
            .map(|y| line("", y, Style::Line))
            .into_iter()
            .collect()
    };
    let energy = run.column("battery_power_w").map(|p| {
        let kwh = cumulative(time, p).iter().map(|j| j / 3.6e6).collect();
        line("", kwh, Style::Line)
    });
    out.extend(time_figure(
        "battery",
        "Battery",
        vec![
            panel("current (A)", one("battery_current_a", 1.0)),
            panel("voltage (V)", voltage),
            panel("power (kW)", one("battery_power_w", 1e-3)),
            panel("SOC (%)", one("soc_pct", 1.0)),
            panel("net energy out (kWh)", energy.into_iter().collect()),
        ],
    ));

    // Motor: speed, torque, power at the shaft and at the terminals.
    let mut power = Vec::new();
    if let Some(y) = get("motor_mech_power_w", 1e-3) {
        power.push(line("mechanical", y, Style::Line));
    }
    if let Some(y) = get("motor_elec_power_w", 1e-3) {
        power.push(line("electrical", y, Style::Dashed));
    }
    out.extend(time_figure(
        "motor",
        "Motor",
        vec![
            panel("speed (rpm)", one("motor_speed_rpm", 1.0)),
            panel("torque (N m)", one("motor_torque_nm", 1.0)),
            panel("power (kW)", power),
        ],
    ));

    // Thermal model (when the vehicle has one): temperatures against the
    // motor's output power (seed 002's figures 23-24), heat flows, loads.
    let named = |pairs: &[(&str, &str, f64)], style: Style| -> Vec<Series> {
        pairs
            .iter()
            .filter_map(|(col, label, f)| get(col, *f).map(|y| line(label, y, style)))
            .collect()
    };
    let mut loads = named(&[("pump_power_w", "pump", 1.0)], Style::Line);
    loads.extend(named(
        &[("fan_power_w", "radiator fan", 1.0)],
        Style::Dashed,
    ));
    out.extend(time_figure(
        "thermal",
        "Temperatures",
        vec![
            panel(
                "temperature (°C)",
                named(
                    &[
                        ("motor_temp_c", "motor", 1.0),
                        ("inverter_temp_c", "inverter", 1.0),
                        ("coolant_temp_c", "coolant", 1.0),
                    ],
                    Style::Line,
                ),
            ),
            panel(
                "motor output power (kW)",
                if run.columns.contains_key("motor_temp_c") {
                    one("motor_mech_power_w", 1e-3)
                } else {
                    Vec::new()
                },
            ),
            panel(
                "heat (kW)",
                named(
                    &[
                        ("motor_heat_w", "motor losses", 1e-3),
                        ("inverter_heat_w", "inverter losses", 1e-3),
                        ("radiator_heat_w", "rejected by the radiator", 1e-3),
                    ],
                    Style::Line,
                ),
            ),
            panel("pump and fan power (W)", loads),
        ],
    ));

    // Cabin (when the vehicle has one): temperature and HVAC power.
    let mut hvac = named(&[("hvac_heating_power_w", "heating", 1e-3)], Style::Line);
    hvac.extend(named(
        &[("hvac_cooling_power_w", "cooling", 1e-3)],
        Style::Dashed,
    ));
    out.extend(time_figure(
        "cabin",
        "Cabin",
        vec![
            panel(
                "cabin temperature (°C)",
                named(&[("cabin_temp_c", "", 1.0)], Style::Line),
            ),
            panel("HVAC electrical power (kW)", hvac),
        ],
    ));

    // Tyres (when the vehicle has them): slip, the driven axle's load and
    // what the slip spends.
    out.extend(time_figure(
        "tyres",
        "Tyres",
        vec![
            panel(
                "slip ratio (%)",
                named(&[("slip_ratio", "", 100.0)], Style::Line),
            ),
            panel(
                "driven axle load (kN)",
                named(&[("driven_axle_load_n", "", 1e-3)], Style::Line),
            ),
            panel(
                "slip loss (W)",
                named(&[("tyre_slip_loss_w", "", 1.0)], Style::Line),
            ),
            // With a suspension: the body's pitch (seed 002 eq. 32).
            panel(
                "pitch (°, nose up)",
                named(
                    &[("pitch_rad", "", 180.0 / std::f64::consts::PI)],
                    Style::Line,
                ),
            ),
        ],
    ));

    // Dynamic mode: the machine's electrical signals, whichever machine ran,
    // the driver's pedals and the torque asked against the torque given.
    let mut torque = named(&[("torque_reference_nm", "reference", 1.0)], Style::Dashed);
    if !torque.is_empty() {
        torque.extend(named(&[("motor_torque_nm", "achieved", 1.0)], Style::Line));
    }
    let mut pedals = named(&[("throttle", "throttle", 1.0)], Style::Line);
    pedals.extend(named(&[("brake", "brake", 1.0)], Style::Dashed));
    out.extend(time_figure(
        "machine",
        "Machine and driver (dynamic mode)",
        vec![
            panel(
                "current (A)",
                named(
                    &[
                        ("armature_current_a", "armature", 1.0),
                        ("field_current_a", "field", 1.0),
                        ("d_current_a", "d axis", 1.0),
                        ("q_current_a", "q axis", 1.0),
                        ("line_current_a", "line", 1.0),
                    ],
                    Style::Line,
                ),
            ),
            panel(
                "voltage (V)",
                named(
                    &[
                        ("armature_voltage_v", "armature", 1.0),
                        ("field_voltage_v", "field", 1.0),
                        ("d_voltage_v", "d axis", 1.0),
                        ("q_voltage_v", "q axis", 1.0),
                        ("line_voltage_v", "line", 1.0),
                        ("back_emf_v", "back EMF", 1.0),
                    ],
                    Style::Line,
                ),
            ),
            panel("torque (N m)", torque),
            panel("pedals (0..1)", pedals),
        ],
    ));

    out.extend(operating_points(run));
    out.extend(energy_flow(run));
    out.extend(energy_sankey(run));
    out
}

/// Operating points (motor speed, torque) over the efficiency map, or over the
/// envelope alone when there is no map.
fn operating_points(run: &RunData) -> Option<Figure> {
    let speed = run.column("motor_speed_rpm")?;
    let torque = run.column("motor_torque_nm")?;
    // Row 0 is the initial state, not a step.
    let (x, y): (Vec<f64>, Vec<f64>) = speed
        .iter()
        .zip(torque)
        .skip(1)
        .filter(|(w, t)| **w != 0.0 || **t != 0.0)
        .map(|(w, t)| (*w, *t))
        .unzip();
    let map = run.motor_map.as_ref()?;
    let edge = |pick: fn(&(f64, f64, f64)) -> f64| -> Vec<(f64, f64)> {
        map.envelope.iter().map(|e| (e.0, pick(e))).collect()
    };
    Some(Figure {
        name: "motor_map".into(),
        title: format!("Motor operating points: {}", run.subtitle()),
        body: Body::Map(Box::new(MapPlot {
            x_label: "motor speed (rpm)".into(),
            y_label: "motor torque (N m)".into(),
            x: map.speed_rpm.clone(),
            y: map.torque_nm.clone(),
            z: map.efficiency_pct.clone(),
            z_label: "efficiency (%)".into(),
            upper: edge(|e| e.1),
            lower: edge(|e| -e.2),
            points: Series {
                label: format!("operating points ({} steps)", x.len()),
                x,
                y,
                style: Style::Points,
            },
        })),
    })
}

/// Where the energy drawn from the cells went, from the summary's energy
/// balance (battery losses, powertrain losses, aux loads, road loads, friction
/// brakes, and the change of kinetic and potential energy); regeneration is
/// shown as a second bar since it is energy going round, not a sink.
pub fn energy_flow(run: &RunData) -> Option<Figure> {
    const SINKS: [(&str, &str); 10] = [
        ("battery_loss_kwh", "battery loss"),
        ("inverter_loss_kwh", "inverter loss"),
        ("motor_loss_kwh", "motor loss"),
        ("driveline_loss_kwh", "driveline loss"),
        ("aux_energy_kwh", "auxiliary loads"),
        ("rolling_resistance_energy_kwh", "rolling resistance"),
        ("aero_drag_energy_kwh", "aerodynamic drag"),
        ("friction_brake_energy_kwh", "friction brakes"),
        ("kinetic_energy_change_kwh", "kinetic energy change"),
        ("potential_energy_change_kwh", "potential energy change"),
    ];
    let s = &run.summary;
    // The tyres' slip, with tyres: a flow of the balance like the others.
    let slip = s.get("tyre_slip_loss_kwh").copied();
    let drawn: f64 = SINKS
        .iter()
        .map(|(k, _)| s.get(*k).copied())
        .sum::<Option<f64>>()?
        + slip.unwrap_or(0.0);
    let share = |v: f64| {
        if drawn.abs() > 0.0 {
            format!(" ({:.1} %)", 100.0 * v / drawn)
        } else {
            String::new()
        }
    };
    let mut parts: Vec<(String, f64)> = Vec::new();
    for (k, name) in SINKS {
        if k == "aux_energy_kwh" {
            parts.extend(aux_parts(run, s[k]));
        } else {
            parts.push((name.to_string(), s[k]));
        }
        if k == "driveline_loss_kwh" {
            if let Some(v) = slip {
                parts.push(("tyre slip".to_string(), v));
            }
        }
    }
    let segments: Vec<(String, f64)> = parts
        .into_iter()
        .filter(|(_, v)| v.abs() > 1e-9)
        .map(|(name, v)| (format!("{name}: {v:.3} kWh{}", share(v)), v))
        .collect();
    let mut rows = vec![(format!("from the cells: {drawn:.3} kWh"), segments)];
    if let Some(&regen) = s.get("regen_energy_kwh").filter(|r| **r > 0.0) {
        rows.push((
            format!("regenerated: {regen:.3} kWh"),
            vec![(
                format!("returned to the battery by regen: {regen:.3} kWh"),
                regen,
            )],
        ));
    }
    let residual = s.get("energy_balance_residual_kwh").copied().unwrap_or(0.0);
    Some(Figure {
        name: "energy_flow".into(),
        title: format!(
            "Energy flow: {} (balance residual {residual:.1e} kWh)",
            run.subtitle()
        ),
        body: Body::Flow(FlowPlot {
            value_label: "energy (kWh)".into(),
            rows,
        }),
    })
}

/// The auxiliary energy `aux_kwh` by load when the summary has the split
/// (and it adds up), so a heater or a pump shows by name; else one part.
fn aux_parts(run: &RunData, aux_kwh: f64) -> Vec<(String, f64)> {
    let by_load_total: f64 = run.aux_by_load.values().sum();
    if run.aux_by_load.len() > 1
        && (by_load_total - aux_kwh).abs() <= 1e-9 * by_load_total.abs().max(1.0)
    {
        run.aux_by_load
            .iter()
            .map(|(name, v)| (format!("aux: {name}"), *v))
            .collect()
    } else {
        vec![("auxiliary loads".to_string(), aux_kwh)]
    }
}

/// Where the energy drawn from the cells went, as a Sankey diagram: from the
/// cells through the battery's terminals (the auxiliary loads leave there),
/// the inverter, the motor and the shaft to the wheels, each stage's loss
/// peeling off, and the wheels' energy split into rolling resistance,
/// aerodynamic drag, the friction brakes and the change of kinetic and
/// potential energy. Net over the run (the regenerated energy is netted out
/// and noted). None where a flow runs backwards (the run charged the pack,
/// or ended lower or faster than it began, so the road gave energy): the
/// `energy_flow` bars show those.
pub fn energy_sankey(run: &RunData) -> Option<Figure> {
    let s = &run.summary;
    let get = |k: &str| s.get(k).copied();
    let aux_losses = aux_parts(run, get("aux_energy_kwh")?);
    let chain: [(&str, Vec<(String, f64)>); 5] = [
        (
            "cells",
            vec![("battery loss".into(), get("battery_loss_kwh")?)],
        ),
        ("battery terminals", aux_losses),
        (
            "inverter",
            vec![("inverter loss".into(), get("inverter_loss_kwh")?)],
        ),
        (
            "motor terminals",
            vec![("motor loss".into(), get("motor_loss_kwh")?)],
        ),
        (
            "shaft",
            vec![("driveline loss".into(), get("driveline_loss_kwh")?)],
        ),
    ];
    let sinks: Vec<(String, f64)> = [
        ("rolling resistance", "rolling_resistance_energy_kwh"),
        ("aerodynamic drag", "aero_drag_energy_kwh"),
        ("friction brakes", "friction_brake_energy_kwh"),
        ("tyre slip", "tyre_slip_loss_kwh"),
        ("kinetic energy gained", "kinetic_energy_change_kwh"),
        ("potential energy gained", "potential_energy_change_kwh"),
    ]
    .into_iter()
    .filter_map(|(name, k)| Some((name.to_string(), get(k)?)))
    .collect();
    let at_wheels: f64 = sinks.iter().map(|x| x.1).sum();
    let drawn = at_wheels
        + chain
            .iter()
            .flat_map(|(_, l)| l.iter().map(|x| x.1))
            .sum::<f64>();
    // Rounding's sign is not a flow's direction.
    let tiny = 1e-9 * drawn.abs().max(1e-9);
    let all_forward = chain
        .iter()
        .flat_map(|(_, l)| l.iter().map(|x| x.1))
        .chain(sinks.iter().map(|x| x.1))
        .all(|v| v >= -tiny);
    if drawn <= 0.0 || !all_forward {
        return None;
    }
    let mut value = drawn;
    let mut stages: Vec<SankeyStage> = Vec::new();
    for (name, losses) in chain {
        let losses: Vec<(String, f64)> = losses.into_iter().filter(|l| l.1 > tiny).collect();
        let next = value - losses.iter().map(|l| l.1).sum::<f64>();
        stages.push(SankeyStage {
            name: name.to_string(),
            value,
            losses,
        });
        value = next;
    }
    stages.push(SankeyStage {
        name: "wheels".to_string(),
        value,
        losses: Vec::new(),
    });
    let regen = get("regen_energy_kwh").unwrap_or(0.0);
    let note = if regen > 0.0 {
        format!(
            "Shares of the energy from the cells, net over the run: the {regen:.3} kWh regenerated went back to the battery and is netted out of each flow."
        )
    } else {
        "Shares of the energy from the cells, over the run.".to_string()
    };
    Some(Figure {
        name: "energy_sankey".into(),
        title: format!("Energy from the cells: {}", run.subtitle()),
        body: Body::Sankey(SankeyPlot {
            unit: "kWh".into(),
            stages,
            sinks: sinks.into_iter().filter(|x| x.1 > tiny).collect(),
            note,
        }),
    })
}

/// A machine's steady-state efficiency over its envelope.
pub fn machine_map(
    file: &str,
    map: &tractive_core::components::machine::dc_machine::MachineMap,
) -> crate::figure::Figure {
    use crate::figure::{Body, Figure, MapPlot, Series, Style};
    let rpm = tractive_core::util::units::RPM_PER_RAD_S;
    let speeds: Vec<f64> = map.speed_rad_s.iter().map(|w| w * rpm).collect();
    Figure {
        name: "motor_map".into(),
        title: format!("Steady-state efficiency: {file}"),
        body: Body::Map(Box::new(MapPlot {
            x_label: "motor speed (rpm)".into(),
            y_label: "motor torque (N m)".into(),
            x: speeds.clone(),
            y: map.torque_nm.clone(),
            z: map
                .efficiency
                .iter()
                .map(|row| {
                    row.iter()
                        .map(|e| e.map_or(f64::NAN, |x| 100.0 * x))
                        .collect()
                })
                .collect(),
            z_label: "efficiency (%)".into(),
            upper: speeds
                .iter()
                .copied()
                .zip(map.envelope_torque_nm.iter().copied())
                .collect(),
            lower: speeds.iter().map(|&w| (w, 0.0)).collect(),
            points: Series {
                label: String::new(),
                x: Vec::new(),
                y: Vec::new(),
                style: Style::Points,
            },
        })),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> RunData {
        let t: Vec<f64> = (0..5).map(f64::from).collect();
        let mut columns = BTreeMap::new();
        columns.insert("time_s".into(), t.clone());
        columns.insert("target_speed_kmh".into(), vec![0.0, 10.0, 20.0, 20.0, 0.0]);
        columns.insert("speed_kmh".into(), vec![0.0, 10.0, 19.0, 20.0, 0.0]);
        columns.insert(
            "battery_power_w".into(),
            vec![0.0, 3600.0, 7200.0, 0.0, -3600.0],
        );
        columns.insert(
            "motor_speed_rpm".into(),
            vec![0.0, 500.0, 1000.0, 1000.0, 0.0],
        );
        columns.insert("motor_torque_nm".into(), vec![0.0, 50.0, 40.0, 0.0, 0.0]);
        let summary = [
            ("battery_loss_kwh", 0.1),
            ("inverter_loss_kwh", 0.1),
            ("motor_loss_kwh", 0.2),
            ("driveline_loss_kwh", 0.0),
            ("aux_energy_kwh", 0.1),
            ("rolling_resistance_energy_kwh", 0.3),
            ("aero_drag_energy_kwh", 0.2),
            ("friction_brake_energy_kwh", 0.05),
            ("kinetic_energy_change_kwh", 0.0),
            ("potential_energy_change_kwh", -0.05),
            ("regen_energy_kwh", 0.2),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        RunData {
            columns,
            summary,
            vehicle: "car".into(),
            cycle: "udds".into(),
            motor_map: None,
            aux_by_load: BTreeMap::new(),
        }
    }

    fn panels(f: &Figure) -> &[Panel] {
        match &f.body {
            Body::Panels { panels, .. } => panels,
            other => panic!("not panels: {other:?}"),
        }
    }

    #[test]
    fn speed_figure_has_target_and_achieved_with_units() {
        let figs = figures(&sample());
        let speed = figs.iter().find(|f| f.name == "speed").unwrap();
        let p = panels(speed);
        assert_eq!(p[0].y_label, "speed (km/h)");
        let labels: Vec<&str> = p[0].series.iter().map(|s| s.label.as_str()).collect();
        assert_eq!(labels, ["achieved", "target"]);
        // No acceleration column in the sample: that panel is dropped, not drawn empty.
        assert_eq!(p.len(), 1);
        // A bundled cycle goes by its display name; an unknown vehicle by its own.
        assert!(
            speed.title.contains("car on EPA UDDS (city)"),
            "{}",
            speed.title
        );
        let mut tesla = sample();
        tesla.vehicle = "tesla_model3_rwd".into();
        let titled = figures(&tesla);
        assert!(titled[0]
            .title
            .contains("Tesla Model 3 RWD 2024 on EPA UDDS (city)"));
    }

    #[test]
    fn battery_energy_integrates_step_mean_power() {
        let figs = figures(&sample());
        let battery = figs.iter().find(|f| f.name == "battery").unwrap();
        let energy = panels(battery)
            .iter()
            .find(|p| p.y_label.starts_with("net energy"))
            .unwrap();
        // 1 s at 3.6 kW, 1 s at 7.2 kW, 0, then 1 s back at 3.6 kW: 1e-3 + 2e-3 - 1e-3 kWh.
        let e = &energy.series[0].y;
        assert_eq!(e.len(), 5);
        assert!(
            (e[2] - 3e-3).abs() < 1e-15 && (e[4] - 2e-3).abs() < 1e-15,
            "{e:?}"
        );
    }

    #[test]
    fn energy_flow_segments_sum_to_the_energy_drawn() {
        let f = energy_flow(&sample()).unwrap();
        let Body::Flow(flow) = &f.body else { panic!() };
        let drawn: f64 = flow.rows[0].1.iter().map(|s| s.1).sum();
        assert!((drawn - 1.0).abs() < 1e-12);
        // The zero driveline loss and kinetic change are left out; the
        // negative potential change stays.
        assert_eq!(flow.rows[0].1.len(), 8);
        assert!(flow.rows[0].1.iter().any(|s| s.1 == -0.05));
        assert!(flow.rows[0].0.contains("1.000 kWh"));
        assert!(flow.rows[1].0.contains("regenerated: 0.200 kWh"));
        assert_eq!(flow.value_label, "energy (kWh)");
    }

    #[test]
    fn energy_flow_counts_the_tyres_slip_among_the_sinks() {
        let mut run = sample();
        run.summary.insert("tyre_slip_loss_kwh".into(), 0.02);
        let f = energy_flow(&run).unwrap();
        let Body::Flow(flow) = &f.body else { panic!() };
        let drawn: f64 = flow.rows[0].1.iter().map(|s| s.1).sum();
        assert!((drawn - 1.02).abs() < 1e-12);
        assert!(flow.rows[0].0.contains("1.020 kWh"));
        assert!(flow.rows[0]
            .1
            .iter()
            .any(|s| s.0.starts_with("tyre slip: 0.020 kWh")));
    }

    #[test]
    fn the_sankey_passes_each_stage_on_less_its_losses_and_ends_in_the_sinks() {
        let mut run = sample();
        // The sample's road gives 0.05 kWh back: a flow runs backwards.
        assert!(energy_sankey(&run).is_none());
        run.summary
            .insert("potential_energy_change_kwh".into(), 0.05);
        run.summary.insert("tyre_slip_loss_kwh".into(), 0.02);
        let f = energy_sankey(&run).unwrap();
        let Body::Sankey(s) = &f.body else { panic!() };
        let names: Vec<&str> = s.stages.iter().map(|x| x.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "cells",
                "battery terminals",
                "inverter",
                "motor terminals",
                "shaft",
                "wheels"
            ]
        );
        // Everything the balance names, from the cells: 1.12 kWh.
        assert!((s.stages[0].value - 1.12).abs() < 1e-12);
        for w in s.stages.windows(2) {
            let lost: f64 = w[0].losses.iter().map(|l| l.1).sum();
            assert!((w[0].value - lost - w[1].value).abs() < 1e-12);
        }
        let sinks: f64 = s.sinks.iter().map(|x| x.1).sum();
        assert!((sinks - s.stages[5].value).abs() < 1e-12);
        // The zero driveline loss and kinetic change are left out.
        assert!(s.stages[4].losses.is_empty());
        assert!(!s.sinks.iter().any(|x| x.0.starts_with("kinetic")));
        assert!(s.sinks.iter().any(|x| x.0 == "tyre slip"));
        assert!(s.note.contains("0.200 kWh regenerated"));
        // A run that charged the pack has none either.
        run.summary
            .insert("potential_energy_change_kwh".into(), -5.0);
        assert!(energy_sankey(&run).is_none());
    }

    #[test]
    fn energy_flow_names_each_aux_load_when_the_split_adds_up() {
        let mut run = sample();
        run.aux_by_load = [("heater".to_string(), 0.07), ("pump".to_string(), 0.03)]
            .into_iter()
            .collect();
        let f = energy_flow(&run).unwrap();
        let Body::Flow(flow) = &f.body else { panic!() };
        let names: Vec<&str> = flow.rows[0].1.iter().map(|s| s.0.as_str()).collect();
        assert!(
            names
                .iter()
                .any(|n| n.starts_with("aux: heater: 0.070 kWh")),
            "{names:?}"
        );
        assert!(!names.iter().any(|n| n.starts_with("auxiliary loads")));
        let drawn: f64 = flow.rows[0].1.iter().map(|s| s.1).sum();
        assert!((drawn - 1.0).abs() < 1e-12);
        // A split that does not add up is not trusted: one aux segment.
        run.aux_by_load.insert("other".into(), 5.0);
        let f = energy_flow(&run).unwrap();
        let Body::Flow(flow) = &f.body else { panic!() };
        assert!(flow.rows[0]
            .1
            .iter()
            .any(|s| s.0.starts_with("auxiliary loads")));
    }

    #[test]
    fn thermal_figure_only_with_thermal_columns() {
        let mut run = sample();
        assert!(!figures(&run).iter().any(|f| f.name == "thermal"));
        for col in [
            "motor_temp_c",
            "inverter_temp_c",
            "coolant_temp_c",
            "motor_mech_power_w",
        ] {
            run.columns.insert(col.into(), vec![20.0; 5]);
        }
        let figs = figures(&run);
        let thermal = figs.iter().find(|f| f.name == "thermal").unwrap();
        let p = panels(thermal);
        assert_eq!(p[0].y_label, "temperature (°C)");
        assert_eq!(p[0].series.len(), 3);
        assert_eq!(p[1].y_label, "motor output power (kW)");
    }

    #[test]
    fn tyres_figure_only_with_tyre_columns() {
        let mut run = sample();
        assert!(!figures(&run).iter().any(|f| f.name == "tyres"));
        for col in ["slip_ratio", "driven_axle_load_n", "tyre_slip_loss_w"] {
            run.columns.insert(col.into(), vec![0.01; 5]);
        }
        let figs = figures(&run);
        let p = panels(figs.iter().find(|f| f.name == "tyres").unwrap());
        assert_eq!(p.len(), 3);
        assert_eq!(p[0].y_label, "slip ratio (%)");
        // A pitching body adds its angle.
        run.columns.insert("pitch_rad".into(), vec![0.01; 5]);
        let figs = figures(&run);
        let p = panels(figs.iter().find(|f| f.name == "tyres").unwrap());
        assert_eq!(p[3].y_label, "pitch (°, nose up)");
    }

    #[test]
    fn machine_figure_only_in_dynamic_runs() {
        let mut run = sample();
        assert!(!figures(&run).iter().any(|f| f.name == "machine"));
        for col in [
            "d_current_a",
            "q_current_a",
            "torque_reference_nm",
            "throttle",
            "brake",
        ] {
            run.columns.insert(col.into(), vec![1.0; 5]);
        }
        let figs = figures(&run);
        let m = figs.iter().find(|f| f.name == "machine").unwrap();
        let p = panels(m);
        assert_eq!(p[0].series.len(), 2);
        // The reference beside the torque achieved.
        let torque = p.iter().find(|p| p.y_label == "torque (N m)").unwrap();
        assert_eq!(torque.series.len(), 2);
    }

    #[test]
    fn map_figure_needs_a_map_and_skips_idle_steps() {
        let mut run = sample();
        assert!(operating_points(&run).is_none());
        run.motor_map = Some(MotorMap {
            speed_rpm: vec![0.0, 1000.0],
            torque_nm: vec![-50.0, 50.0],
            efficiency_pct: vec![vec![f64::NAN, 90.0], vec![f64::NAN, 92.0]],
            envelope: vec![(0.0, 50.0, 50.0), (1000.0, 50.0, 40.0)],
        });
        let f = operating_points(&run).unwrap();
        let Body::Map(m) = &f.body else { panic!() };
        // Rows 1..: (500, 50), (1000, 40), (1000, 0); (0, 0) is idle.
        assert_eq!(m.points.x, [500.0, 1000.0, 1000.0]);
        assert_eq!(m.lower, [(0.0, -50.0), (1000.0, -40.0)]);
    }
}
