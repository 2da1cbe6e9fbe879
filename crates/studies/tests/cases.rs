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
