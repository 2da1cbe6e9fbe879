//! Case studies: the bundled seed-004 example and the file format's errors.

use std::path::Path;

use tractive_studies::cases;

#[test]
fn the_seed_004_cases_run_and_compare_as_the_physics_says() {
    let study = cases::load_str("bench.toml", cases::BENCH_EXAMPLE, Path::new(".")).unwrap();
    assert_eq!(study.cases.len(), 5);
    assert_eq!(study.cases[study.reference].0, "2 regen on, flat");
    let rows = cases::run(&study).unwrap();
    let [off, on, up, down, heavy] = [&rows[0], &rows[1], &rows[2], &rows[3], &rows[4]];
    // Regeneration off recovers nothing and costs more net energy.
    assert_eq!(off.recovered_energy_j, 0.0);
    assert!(on.recovered_energy_j > 0.0 && off.net_energy_j > on.net_energy_j);
    // Climbing costs more, descending less (here the descent even charges the pack), load costs more.
    assert!(up.net_energy_j > on.net_energy_j && up.max_power_w > on.max_power_w);
    assert!(down.net_energy_j < on.net_energy_j && down.recovered_energy_j > on.recovered_energy_j);
    assert!(heavy.net_energy_j > on.net_energy_j && heavy.max_power_w > on.max_power_w);
    assert_eq!(on.net_energy_change_pct, 0.0);
    // The bench vehicle follows ECE-15 in every case (seed 004, Figure 10).
    assert!(
        rows.iter().all(|r| r.max_speed_deficit_kmh.unwrap() < 0.5),
        "{rows:?}"
    );
}

#[test]
fn a_case_equals_the_scenario_it_describes() {
    let study = cases::load_str("bench.toml", cases::BENCH_EXAMPLE, Path::new(".")).unwrap();
    let direct = tractive_io::load_str(
        "s.toml",
        "cycle = \"ece15\"\n[vehicle]\npreset = \"bench_light_ev\"\npayload_kg = 50.0\n[environment]\nair_density_kg_m3 = 1.2\n",
        Path::new("."),
        &Default::default(),
    )
    .unwrap();
    let a = study.cases[4].1.run().unwrap().summary;
    let b = direct.run().unwrap().summary;
    assert_eq!(a, b);
}

#[test]
fn bad_case_files_say_what_is_wrong() {
    let base = "[base]\ncycle = \"ece15\"\nvehicle = \"bench_light_ev\"\n";
    let e = |text: &str| {
        cases::load_str("c.toml", text, Path::new("."))
            .unwrap_err()
            .to_string()
    };
    // Located at the `set` key that wrote the field (line 6, column 9).
    assert!(e(&format!(
        "{base}[[case]]\nname = \"a\"\nset = {{ \"vehicle.payload_kgg\" = 1.0 }}\n"
    ))
    .contains("c.toml (case 'a'):6:9: vehicle.payload_kgg: unknown field"));
    assert!(e(&format!(
        "{base}[[case]]\nname = \"a\"\nset = {{ \"vehicle.mass_kg\" = -1.0 }}\n"
    ))
    .contains("vehicle.mass_kg: -1 is out of range"));
    assert!(
        e(&format!("refrence = \"a\"\n{base}[[case]]\nname = \"a\"\n"))
            .contains("unknown key `refrence`; did you mean `reference`?")
    );
    assert!(e(&format!(
        "reference = \"b\"\n{base}[[case]]\nname = \"a\"\n"
    ))
    .contains("reference `b` is not one of the cases (a)"));
    assert!(e(base).contains("no [[case]] entries"));
    assert!(e("[[case]]\nname = \"a\"\n").contains("missing the [base] scenario table"));
    assert!(e(&format!("{base}[[case]]\nset = {{}}\n")).contains("case 1: needs a name"));
}

/// Seed 002's four roads: each case drives its stand-in cycle with its own
/// accessory load, the rows carry the distance and SOC drained beside the
/// seed's figures, and the overlays hold every signal of each run.
#[test]
fn the_four_roads_run_their_own_cycles_and_loads_beside_the_seeds_figures() {
    let study = cases::load_example("roads").unwrap();
    let names: Vec<&str> = study.cases.iter().map(|c| c.0.as_str()).collect();
    assert_eq!(names, ["crowded", "urban", "rural", "highway"]);
    let aux: Vec<f64> = study
        .cases
        .iter()
        .map(|(_, sc)| sc.vehicle.aux_loads[0].power_w)
        .collect();
    assert_eq!(aux, [1000.0, 800.0, 600.0, 500.0]);
    let (rows, results) = cases::run_all(&study).unwrap();
    for ((row, (_, sc)), r) in rows.iter().zip(&study.cases).zip(&results) {
        // The row's distance is the run's, its SOC drop the run's in points.
        let s = &r.summary;
        assert_eq!(row.distance_km, s.distance_km);
        assert!((row.soc_drop_pct - 100.0 * (s.initial_soc - s.final_soc)).abs() < 1e-12);
        // Each car follows its road (the cycles are within the car's reach).
        assert!(row.max_speed_deficit_kmh.unwrap() < 1.0, "{row:?}");
        assert!((s.distance_km - sc.cycle.distance_m() / 1e3).abs() < 0.01 * s.distance_km);
        assert_eq!(row.published.len(), 2);
    }
    let published: Vec<f64> = rows.iter().map(|r| r.published["soc_drop_pct"]).collect();
    assert_eq!(published, [0.5, 1.4, 3.4, 7.1]);
    // The highway drains the most per km (the drag at 97 km/h mean), as in the seed.
    let per_km: Vec<f64> = rows
        .iter()
        .map(|r| r.soc_drop_pct / r.distance_km)
        .collect();
    assert!(per_km[3] > per_km[0] && per_km[3] > per_km[1] && per_km[3] > per_km[2]);
    let csv = cases::cases_csv(&rows);
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .ends_with("max_speed_deficit_kmh,published_distance_km,published_soc_drop_pct"));
    // The overlays: every signal, thinned to the points asked for.
    let overlays = cases::overlays(&study, &results, 200);
    assert_eq!(overlays.len(), 4);
    for o in &overlays {
        assert!(o.time_s.len() <= 200 && o.time_s.len() > 100);
        assert_eq!(
            o.signals.len(),
            cases::SIGNALS.len(),
            "{:?}",
            o.signals.keys()
        );
        assert!(o.signals.values().all(|v| v.len() == o.time_s.len()));
    }
    // The cumulative energy ends at the row's net energy.
    let full = cases::overlays(&study, &results, usize::MAX);
    for (o, row) in full.iter().zip(&rows) {
        let e = *o.signals["battery_energy_kwh"].last().unwrap();
        assert!((e * 3.6e6 - row.net_energy_j).abs() < 1e-9 * row.net_energy_j);
    }
}

#[test]
fn a_published_figure_must_be_a_known_number() {
    let file = "reference = \"a\"\n[base]\ncycle = \"ece15\"\nvehicle = \"bench_light_ev\"\n[[case]]\nname = \"a\"\npublished = { soc_drop = 0.5 }\n";
    let e = cases::load_str("p.toml", file, Path::new(".")).unwrap_err();
    assert!(e.to_string().contains("soc_drop_pct"), "{e}");
    assert_eq!(e.line, Some(7));
    let file = file.replace("soc_drop = 0.5", "soc_drop_pct = \"half\"");
    let e = cases::load_str("p.toml", &file, Path::new(".")).unwrap_err();
    assert!(e.to_string().contains("expected a number"), "{e}");
    let e = cases::load_example("road").unwrap_err();
    assert!(e.to_string().contains("roads"), "{e}");
}
