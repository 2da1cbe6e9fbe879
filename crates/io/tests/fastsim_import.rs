//! FASTSim 3 vehicle files imported and run: tractive must reproduce FASTSim
//! 3.1.0 on its own vehicles. The reference figures below were produced by
//! FASTSim 3.1.0 itself (`SimDrive(Vehicle.from_resource(NAME),
//! Cycle.from_resource(CYCLE)).run()`, battery terminal power integrated over
//! the history); bench/fastsim_compare.py reproduces them with FASTSim
//! installed. The YAML files are FASTSim's resources written by its `to_yaml`
//! (data/fastsim/README.md).

use std::path::Path;

use tractive_core::{simulate, Environment, SimOptions};
use tractive_io::fastsim::{import_file, import_str, FASTSIM_AIR_DENSITY};

fn fastsim_file(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/fastsim")
        .join(name)
}

fn fastsim_air() -> Environment {
    Environment {
        ambient_temp_k: 295.15,
        air_density_kg_m3: Some(FASTSIM_AIR_DENSITY),
        ..Environment::default()
    }
}

/// (file, cycle, FASTSim net battery energy kWh, energy into the battery kWh, final SOC)
const REFERENCE: [(&str, &str, f64, f64, f64); 3] = [
    (
        "2022_Renault_Zoe_ZE50_R135.yaml",
        "udds",
        1.357098,
        0.507456,
        0.9545082,
    ),
    (
        "2022_Tesla_Model_3_RWD_thrml.yaml",
        "hwfet",
        1.615153,
        0.219506,
        0.9495069,
    ),
    (
        "2020_Chevrolet_Bolt_EV_thrml.yaml",
        "udds",
        1.057968,
        0.594147,
        0.9838269,
    ),
];

#[test]
fn imported_vehicles_reproduce_fastsim_on_its_own_cycles() {
    for (file, cycle, net_kwh, in_kwh, soc) in REFERENCE {
        let v = import_file(&fastsim_file(file)).unwrap().vehicle;
        let c = tractive_io::cycles::bundled(cycle).unwrap();
        let s = simulate(&v, &fastsim_air(), &c, &SimOptions::default())
            .unwrap()
            .summary;
        // The models are the same step for step (mean-speed forces, one-way
        // battery efficiency, the same machine curve); what is left is the
        // bundled trace against FASTSim's (0.002 % in distance) and, for the
        // Bolt, the battery's C-rate table fitted as a resistance. 0.1 %
        // leaves room for neither the 1 % target nor a model change to hide.
        let rel = |a: f64, b: f64| (a - b).abs() / b;
        assert!(
            rel(s.battery_net_energy_kwh, net_kwh) < 1e-3,
            "{file} {cycle}: net {} vs FASTSim {net_kwh}",
            s.battery_net_energy_kwh
        );
        assert!(
            rel(s.battery_energy_in_kwh, in_kwh) < 1e-3,
            "{file} {cycle}: in {} vs FASTSim {in_kwh}",
            s.battery_energy_in_kwh
        );
        assert!(
            rel(
                v.battery.initial_soc - s.final_soc,
                v.battery.initial_soc - soc
            ) < 1e-3,
            "{file} {cycle}: SOC {} vs FASTSim {soc}",
            s.final_soc
        );
    }
}

#[test]
fn every_bundled_fastsim_bev_imports_and_lists_what_it_leaves() {
    for name in [
        "2016_Nissan_Leaf_30_kWh_thrml.yaml",
        "2020_Chevrolet_Bolt_EV_thrml.yaml",
        "2022_Tesla_Model_3_RWD_thrml.yaml",
        "2022_Renault_Zoe_ZE50_R135.yaml",
    ] {
        let imported = import_file(&fastsim_file(name)).unwrap();
        assert!(imported
            .toml
            .contains("kind = \"power_fraction_efficiency\""));
        // Weight transfer is never imported; thermal vehicles list their cabin.
        assert!(
            imported
                .not_imported
                .iter()
                .any(|n| n.starts_with("chassis.cg_height_meters")),
            "{name}"
        );
        assert_eq!(
            name.contains("thrml"),
            imported.not_imported.iter().any(|n| n.starts_with("cabin")),
            "{name}"
        );
        // Run-time state is not vehicle data.
        assert!(
            !imported.not_imported.iter().any(|n| n.contains("state")),
            "{name}: {:?}",
            imported.not_imported
        );
    }
    let bolt = import_file(&fastsim_file("2020_Chevrolet_Bolt_EV_thrml.yaml")).unwrap();
    assert!(
        bolt.approximated[0].contains("CRateTemperature")
            || bolt.approximated[0].contains("C-rate")
    );
}

#[test]
fn the_printed_file_loads_as_a_scenario_vehicle() {
    let dir = std::env::temp_dir().join(format!("tractive-fastsim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let imported = import_file(&fastsim_file("2022_Renault_Zoe_ZE50_R135.yaml")).unwrap();
    std::fs::write(dir.join("zoe.toml"), &imported.toml).unwrap();
    std::fs::write(
        dir.join("scenario.toml"),
        "cycle = \"udds\"\n[vehicle]\npreset = \"zoe.toml\"\n[vehicle.battery]\ninitial_soc = 0.8\n",
    )
    .unwrap();
    let sc = tractive_io::load_file(&dir.join("scenario.toml"), &Default::default()).unwrap();
    assert_eq!(sc.vehicle, {
        let mut v = imported.vehicle.clone();
        v.battery.initial_soc = 0.8;
        v
    });
    // A bad key in the vehicle file points into that file.
    std::fs::write(
        dir.join("zoe.toml"),
        imported.toml.replace("cd = 0.33", "cd = -1.0"),
    )
    .unwrap();
    let err = tractive_io::load_file(&dir.join("scenario.toml"), &Default::default()).unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("vehicle file") && text.contains("zoe.toml") && err.line.is_some(),
        "{text}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn files_it_cannot_import_say_where_and_why() {
    let bad_yaml = import_str("v.yaml", "name: x\n  - : [\n").unwrap_err();
    assert!(
        bad_yaml.line.is_some() && bad_yaml.to_string().starts_with("v.yaml:"),
        "{bad_yaml}"
    );

    let conv = import_str(
        "conv.yaml",
        "name: car\npt_type:\n  ConventionalVehicle:\n    fc: {}\n",
    )
    .unwrap_err();
    assert_eq!(conv.field.as_deref(), Some("pt_type"));
    assert!(
        conv.message.contains("BEV") && conv.message.contains("ConventionalVehicle"),
        "{conv}"
    );

    let zoe = std::fs::read_to_string(fastsim_file("2022_Renault_Zoe_ZE50_R135.yaml")).unwrap();
    let no_mass = import_str(
        "zoe.yaml",
        &zoe.replace("mass_kilograms: 1600.0", "mass_kilograms: ~"),
    )
    .unwrap_err();
    assert_eq!(
        no_mass.field.as_deref(),
        Some("mass_kilograms"),
        "{no_mass}"
    );
    let bad_number = import_str(
        "zoe.yaml",
        &zoe.replace("drag_coef: 0.33", "drag_coef: low"),
    )
    .unwrap_err();
    assert_eq!(bad_number.field.as_deref(), Some("chassis.drag_coef"));
    assert!(bad_number.message.contains("`low`"), "{bad_number}");
}
