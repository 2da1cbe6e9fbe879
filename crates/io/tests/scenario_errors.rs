//! Scenario files: overrides work, and every kind of bad input is reported
//! with file, line, column, field and what is allowed.

use std::path::Path;

use tractive_io::{load_str, Overrides, ScenarioError};

fn load(text: &str) -> Result<tractive_io::Scenario, ScenarioError> {
    load_str("s.toml", text, Path::new("."), &Overrides::default())
}

fn err(text: &str) -> String {
    load(text).unwrap_err().to_string()
}

#[test]
fn preset_with_overrides_and_environment() {
    let s = load(
        "cycle = \"ECE15\"\n[vehicle]\npreset = \"bench_light_ev\"\npayload_kg = 50\n[vehicle.regen]\nenabled = false\n[environment]\ngrade_pct = 3\nair_density_kg_m3 = 1.2\n",
    )
    .unwrap();
    assert_eq!(s.vehicle.payload_kg, 50.0);
    assert!(!s.vehicle.regen.enabled);
    assert_eq!(s.vehicle.mass_kg, 200.0);
    assert_eq!(s.environment.grade_pct, Some(3.0));
    assert_eq!(s.cycle.name, "ece15");
    let r = s.run().unwrap();
    assert_eq!(r.summary.battery_energy_in_kwh, 0.0);
}

#[test]
fn the_default_scenario_loads_and_cli_overrides_replace_vehicle_and_cycle() {
    let s = tractive_io::load_default(&Overrides::default()).unwrap();
    assert_eq!(s.vehicle.name, "tesla_model3_rwd");
    assert_eq!(s.cycle.name, "udds");
    let o = Overrides {
        vehicle: Some("bradley_muev".into()),
        cycle: Some("nycc".into()),
        ..Default::default()
    };
    let s = tractive_io::load_default(&o).unwrap();
    assert_eq!(
        (s.vehicle.name.as_str(), s.cycle.name.as_str()),
        ("bradley_muev", "nycc")
    );
}

#[test]
fn unknown_key_is_located_and_the_nearest_name_suggested() {
    let e = load("cycle = \"udds\"\n[vehicle]\npreset = \"nissan_leaf_2013\"\nmas_kg = 1200\n")
        .unwrap_err();
    assert_eq!((e.line, e.column), (Some(4), Some(1)));
    assert_eq!(e.field.as_deref(), Some("vehicle.mas_kg"));
    assert!(e.message.contains("unknown field `mas_kg`"), "{e}");
    assert!(e.message.ends_with("did you mean `mass_kg`?"), "{e}");
    let e =
        err("cycle = \"udds\"\nvehicle = \"nissan_leaf_2013\"\n[environment]\nambient_temp = 5\n");
    assert!(
        e.starts_with("s.toml:4:1: environment.ambient_temp: unknown field"),
        "{e}"
    );
    assert!(e.contains("did you mean `ambient_temp_c`?"), "{e}");
    let e = err("cycle = \"udds\"\nvehicle = \"nissan_leaf_2013\"\ncycles = 3\n");
    assert!(e.starts_with("s.toml:3:1: cycles: unknown field"), "{e}");
}

#[test]
fn wrong_type_is_located() {
    let e =
        load("cycle = \"udds\"\n[vehicle]\npreset = \"nissan_leaf_2013\"\nmass_kg = \"heavy\"\n")
            .unwrap_err();
    assert_eq!((e.line, e.column), (Some(4), Some(1)));
    assert_eq!(e.field.as_deref(), Some("vehicle.mass_kg"));
    // In words, not serde's Rust type names.
    assert_eq!(
        e.message, "expected a number, got the text \"heavy\"",
        "{e}"
    );
    let e = load("cycle = \"udds\"\n[vehicle]\npreset = \"nissan_leaf_2013\"\n[vehicle.battery]\ncells_in_series = 2.5\n")
        .unwrap_err();
    assert_eq!(e.field.as_deref(), Some("vehicle.battery.cells_in_series"));
    assert!(e.message.starts_with("expected a whole number"), "{e}");
    assert!(e.message.ends_with("got the number 2.5"), "{e}");
}

#[test]
fn out_of_range_values_name_the_allowed_range() {
    let e = load("cycle = \"udds\"\n[vehicle]\npreset = \"nissan_leaf_2013\"\nmass_kg = -5\n")
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "s.toml:4:1: vehicle.mass_kg: -5 is out of range; allowed 1 to 100000"
    );
    let e = err("cycle = \"udds\"\n[vehicle]\npreset = \"nissan_leaf_2013\"\n[vehicle.driveline]\nefficiency = 1.2\n");
    assert_eq!(e, "s.toml:5:1: vehicle.driveline.efficiency: 1.2 is out of range; allowed greater than 0 up to 1");
    let e = err("cycle = \"udds\"\n[vehicle]\npreset = \"nissan_leaf_2013\"\n[vehicle.motor]\ninverter_efficiency = nan\n");
    assert!(
        e.contains("vehicle.motor.inverter_efficiency: NaN (not a finite number)"),
        "{e}"
    );
    let e = err(
        "cycle = \"udds\"\nvehicle = \"nissan_leaf_2013\"\n[environment]\nambient_temp_c = 300\n",
    );
    assert_eq!(
        e,
        "s.toml:4:1: environment.ambient_temp_c: 300 is out of range; allowed -60 to 70"
    );
    let e = err("cycle = \"udds\"\n[vehicle]\npreset = \"nissan_leaf_2013\"\n[vehicle.battery]\nsoc_min = 0.5\nsoc_max = 0.4\n");
    assert!(
        e.starts_with("s.toml:6:1: vehicle.battery.soc_max: 0.4 is out of range"),
        "{e}"
    );
    let e = err("cycle = \"udds\"\n[vehicle]\npreset = \"nissan_leaf_2013\"\n[vehicle.battery.cell.ocv]\nvoltage_v = [3.0, 4.0]\n");
    assert!(
        e.contains("vehicle.battery.cell.ocv.voltage_v: has 2 values but soc has 12"),
        "{e}"
    );
    // An error inside a tagged enum keeps its one-line form.
    let e = err("cycle = \"udds\"\n[vehicle]\npreset = \"nissan_leaf_2013\"\n[vehicle.battery.cell]\nocv_v = 3\n");
    assert!(
        e.ends_with("unknown field `ocv_v`, expected one of `r_discharge_ohm`, `r_charge_ohm`, `ocv`, `efficiency`; did you mean `ocv`?"),
        "{e}"
    );
}

#[test]
fn a_value_kept_from_the_preset_is_located_in_the_preset() {
    // soc_min 0.05 comes from the preset; the override makes soc_max fall below it.
    let e = load("cycle = \"udds\"\n[vehicle]\npreset = \"nissan_leaf_2013\"\n[vehicle.battery]\nsoc_max = 0.01\n").unwrap_err();
    assert_eq!(e.line, Some(5));
    // cell_min_voltage_v set here makes the preset's cell_max_voltage_v (4.2 V) fall below it.
    let e = load("cycle = \"udds\"\n[vehicle]\npreset = \"nissan_leaf_2013\"\n[vehicle.battery]\ncell_min_voltage_v = 4.3\n").unwrap_err();
    assert_eq!(
        e.field.as_deref(),
        Some("vehicle.battery.cell_max_voltage_v")
    );
    let text = tractive_io::presets::text("nissan_leaf_2013").unwrap();
    let line = text
        .lines()
        .position(|l| l.starts_with("cell_max_voltage_v"))
        .unwrap()
        + 1;
    assert_eq!(e.line, Some(line));
    assert!(
        e.file.contains("data/vehicles/nissan_leaf_2013.toml"),
        "{e}"
    );
}

#[test]
fn wrong_variant_and_missing_pieces() {
    let e = err("cycle = \"udds\"\n[vehicle]\npreset = \"nissan_leaf_2013\"\n[vehicle.road_load]\nkind = \"physicl\"\n");
    assert!(
        e.contains("unknown variant `physicl`") && e.contains("did you mean `physical`?"),
        "{e}"
    );
    let e = err("cycle = \"udds\"\nvehicle = \"nisan_leaf_2013\"\n");
    assert!(e.starts_with("s.toml:2:1: vehicle: unknown vehicle preset `nisan_leaf_2013`; did you mean `nissan_leaf_2013`?"), "{e}");
    let e = err("cycle = \"udds\"\n");
    assert!(e.contains("vehicle: missing"), "{e}");
    let e = err("vehicle = \"nissan_leaf_2013\"\n");
    assert!(
        e.contains("cycle: missing") && e.contains("options.pedals"),
        "{e}"
    );
    let e = err("cycle = \"udsd\"\nvehicle = \"nissan_leaf_2013\"\n");
    assert!(
        e.starts_with(
            "s.toml:1:1: cycle: udsd: not a bundled cycle and no such file; did you mean `udds`?"
        ),
        "{e}"
    );
}

#[test]
fn syntax_errors_are_located() {
    let e = load("cycle = \"udds\"\n[vehicle\npreset = 3\n").unwrap_err();
    assert_eq!(e.line, Some(2), "{e}");
    assert!(e.column.is_some());
}

#[test]
fn cycle_files_resolve_next_to_the_scenario_and_report_rows() {
    let dir = std::env::temp_dir().join(format!("tractive-scn-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("mine.csv"),
        "time_s,speed_mph,grade_pct\n0,0,0\n1,10,2\n2,20,2\n3,0,2\n",
    )
    .unwrap();
    std::fs::write(dir.join("bad.csv"), "time_s,speed_kmh\n0,0\n1,x\n").unwrap();
    let ok = dir.join("ok.toml");
    std::fs::write(
        &ok,
        "cycle = \"mine.csv\"\nvehicle = \"nissan_leaf_2013\"\n",
    )
    .unwrap();
    let s = tractive_io::load_file(&ok, &Overrides::default()).unwrap();
    assert!((s.cycle.speed_mps()[2] - 20.0 * 0.44704).abs() < 1e-12);
    assert!(!s.cycle.grade().is_flat());
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        "cycle = \"bad.csv\"\nvehicle = \"nissan_leaf_2013\"\n",
    )
    .unwrap();
    let e = tractive_io::load_file(&bad, &Overrides::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bad.csv, line 3 (data row 2), column 'speed_kmh': 'x' is not a number"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn thermal_cabin_and_aux_load_errors_name_their_field() {
    let e = err("cycle = \"udds\"\n[vehicle]\npreset = \"tesla_model3_rwd\"\n[[vehicle.aux_loads]]\nname = \"logger\"\npower_w = 5\nschedule = { time_s = [0.0], power_w = [1.0] }\n");
    assert!(
        e.contains("vehicle.aux_loads[0].power_w: give power_w or a schedule, not both"),
        "{e}"
    );
    let e = err("cycle = \"udds\"\n[vehicle]\npreset = \"tesla_model3_rwd\"\n[[vehicle.aux_loads]]\nname = \"logger\"\nschedule = { time_s = [5.0, 1.0], power_w = [1.0, 2.0] }\n");
    assert!(e.contains("vehicle.aux_loads[0].schedule.time_s"), "{e}");
    let e = err("cycle = \"udds\"\n[vehicle]\npreset = \"seed002_pmsm_car\"\n[vehicle.thermal.coolant.radiator]\nfan_off_c = 70\n");
    assert!(
        e.contains("vehicle.thermal.coolant.radiator.fan_off_c") && e.contains("allowed -60 to 50"),
        "{e}"
    );
    let e = err("cycle = \"udds\"\n[vehicle]\npreset = \"tesla_model3_rwd\"\n[vehicle.cabin]\nheat_capacity_j_per_k = 7e4\nua_w_per_k = 80\n[vehicle.cabin.heating]\nmax_power_w = 6000\ncop = 0\n[vehicle.cabin.cooling]\nmax_power_w = 3000\ncop = 2.5\n");
    assert!(
        e.contains("vehicle.cabin.heating.cop: 0 is out of range; allowed 0.1 to 10"),
        "{e}"
    );
    let e = err("cycle = \"udds\"\n[vehicle]\npreset = \"tesla_model3_rwd\"\n[environment]\nsolar_irradiance_w_m2 = 2000\n");
    assert!(
        e.contains("environment.solar_irradiance_w_m2: 2000 is out of range"),
        "{e}"
    );
}

#[test]
fn dynamic_mode_errors_name_the_machine_and_what_it_needs() {
    // A machine preset that is not bundled: the field and the ones that are.
    let e = err("cycle = \"ece15\"\n[vehicle]\npreset = \"bradley_muev\"\n[vehicle.machine]\npreset = \"dd_es10e\"\n");
    assert!(
        e.contains("vehicle.machine.preset") && e.contains("dd_es10e33"),
        "{e}"
    );
    // A machine key out of range, located in the file.
    let e = err("cycle = \"ece15\"\n[vehicle]\npreset = \"bradley_muev\"\n[vehicle.machine.chopper]\nmax_field_a = -3\n");
    assert!(
        e.contains("s.toml:5:") && e.contains("vehicle.machine.chopper.max_field_a"),
        "{e}"
    );
    // Overrides merge onto the machine preset.
    let s = load("cycle = \"ece15\"\n[vehicle]\npreset = \"vw_ecrafter_leaf\"\n[vehicle.machine.inverter]\nmax_current_a = 400\n[options]\nmode = \"dynamic\"\ninner_step_ms = 0.2\n").unwrap();
    match s.vehicle.machine.as_ref().unwrap() {
        tractive_core::components::machine::MachineParams::Pmsm { inverter, pmsm } => {
            assert_eq!(inverter.max_current_a, 400.0);
            assert_eq!(pmsm.pole_pairs, 4);
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(s.options.inner_step_s, Some(2e-4));
    // A machine beside a motor of its own: two descriptions of one machine
    // that could disagree, refused with both named.
    let e = err("cycle = \"ece15\"\n[vehicle]\npreset = \"seed002_pmsm_car\"\n[vehicle.machine]\npreset = \"ecrafter_pmsm\"\n");
    assert!(
        e.contains("[vehicle.motor]") && e.contains("[vehicle.machine]") && e.contains("not both"),
        "{e}"
    );
    // The van's motor is its PMSM's: at standstill the MTPA torque of its
    // 460 A, 1.5 p (psi iq + (Ld - Lq) id iq) on the current circle, less
    // the hysteresis drag; its inverter's 80 kW; its 8000 rpm and rotor.
    let van = tractive_io::preset("vw_ecrafter_leaf").unwrap();
    assert!(van.motor_from_machine);
    let m = &van.motor;
    let mtpa = (0..=15_708)
        .map(|k| {
            let (id, iq) = (
                -460.0 * (k as f64 * 1e-4).sin(),
                460.0 * (k as f64 * 1e-4).cos(),
            );
            1.5 * 4.0 * (0.08 * iq + (0.2e-3 - 0.4e-3) * id * iq)
        })
        .fold(0.0f64, f64::max);
    assert!(
        (m.peak_torque_nm / (mtpa - 0.6) - 1.0).abs() < 1e-3,
        "{m:?} vs {mtpa}"
    );
    assert!((m.peak_power_w / 80e3 - 1.0).abs() < 1e-9, "{m:?}");
    assert!((m.max_speed_rad_s * 30.0 / std::f64::consts::PI - 8000.0).abs() < 1.0);
    assert_eq!(m.inertia_kg_m2, 0.00039);
    // Each machine its own derived motor (the derivations this process
    // remembers are told apart by every parameter), the same as derived afresh.
    let strong = tractive_io::preset("bradley_muev").unwrap();
    let weak = load("cycle = \"ece15\"\n[vehicle]\npreset = \"bradley_muev\"\n[vehicle.machine.chopper]\nmax_field_a = 2\n")
        .unwrap()
        .vehicle;
    assert!(weak.motor.peak_torque_nm < strong.motor.peak_torque_nm);
    let b = &weak.battery;
    let fresh = weak
        .machine
        .as_ref()
        .unwrap()
        .quasi_static_motor(
            b.ocv_at(0.5 * (b.soc_min + b.soc_max)),
            weak.machine.as_ref().unwrap().max_speed_rad_s().unwrap(),
            tractive_core::components::machine::MapGrid::VEHICLE,
        )
        .unwrap();
    assert_eq!(weak.motor, fresh);
    // The bundled DC machine is the core's reference machine, value for value.
    let file = tractive_io::machine::read(
        "dd_es10e33.toml",
        include_str!("../../../data/machines/dd_es10e33.toml"),
    )
    .unwrap();
    match file.machine {
        tractive_core::components::machine::MachineParams::SeparatelyExcitedDc { dc, .. } => {
            assert_eq!(dc, tractive_core::reference::es10e33())
        }
        other => panic!("{other:?}"),
    }
    // Dynamic mode on a vehicle without a machine: a clear error, no panic.
    let s =
        load("cycle = \"ece15\"\nvehicle = \"tesla_model3_rwd\"\n[options]\nmode = \"dynamic\"\n")
            .unwrap();
    let e = s.run().unwrap_err().to_string();
    assert!(
        e.contains("vehicle.machine") && e.contains("bradley_muev"),
        "{e}"
    );
    let e = err("cycle = \"ece15\"\nvehicle = \"bradley_muev\"\n[options]\nmode = \"dynamic\"\ninner_step_ms = 500\n");
    assert!(e.contains("options.inner_step_ms"), "{e}");
    // A step the machine's circuits or current loops cannot be integrated at
    // is refused with the longest one allowed (RK4 diverges at 50 ms).
    let s = load("cycle = \"ece15\"\nvehicle = \"bradley_muev\"\n[options]\nmode = \"dynamic\"\ninner_step_ms = 50\n").unwrap();
    let e = s.run().unwrap_err().to_string();
    assert!(
        e.contains("options.inner_step_ms") && e.contains("allowed up to 1.5915 ms"),
        "{e}"
    );
}

#[test]
fn a_vehicle_loads_on_its_own_with_its_errors_located() {
    use tractive_io::files::FileAccess;
    let text = "[vehicle]\npreset = \"tesla_model3_rwd\"\nmass_kg = -5\n";
    let doc: toml::Table = toml::from_str(text).unwrap();
    let e = tractive_io::scenario::load_vehicle(
        "v.toml",
        text,
        doc["vehicle"].clone(),
        std::path::Path::new("."),
        &FileAccess::None,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.starts_with("v.toml:3:") && e.contains("vehicle.mass_kg"),
        "{e}"
    );
    // A preset by name, with nothing read from disk.
    let v = tractive_io::scenario::load_vehicle(
        "<name>",
        "",
        toml::Value::String("bradley_muev".into()),
        std::path::Path::new("."),
        &FileAccess::None,
    )
    .unwrap();
    assert!(v.motor_from_machine && v.machine.is_some());
}
