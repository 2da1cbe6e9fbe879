//! Sweeps: plans, determinism, and rows equal to single runs.

use std::path::Path;

use tractive_studies::progress::Progress;
use tractive_studies::sweep::{self, Sampling, Spec};

fn base() -> toml::Table {
    toml::from_str(tractive_io::scenario::DEFAULT_SCENARIO).unwrap()
}

#[test]
fn specs_parse_and_grids_take_every_combination() {
    let (k, s) = sweep::parse_set("vehicle.mass_kg=150:250:10").unwrap();
    assert_eq!(k, "vehicle.mass_kg");
    let Spec::Values(v) = &s else { panic!() };
    assert_eq!(v.len(), 11);
    // Whole numbers stay whole, so integer keys take them.
    assert_eq!(v[10].as_integer(), Some(250));
    let (_, s) = sweep::parse_set("vehicle.mass_kg=150:250.5:0.5").unwrap();
    let Spec::Values(v) = &s else { panic!() };
    assert_eq!(v[1].as_float(), Some(150.5));
    let lists = [
        sweep::parse_set("a.b=1,2,3").unwrap(),
        sweep::parse_set("c.d=true,false").unwrap(),
    ];
    let runs = sweep::plan(&lists, Sampling::Grid, 0, 0).unwrap();
    assert_eq!(runs.len(), 6);
    assert_eq!(runs[5][0].value.as_integer(), Some(3));
    assert_eq!(runs[5][1].value.as_bool(), Some(false));
    for bad in [
        "vehicle.mass_kg",
        "a..b=1",
        ".b=1",
        "a.b=5:1:1",
        "a.b=1:2:0",
        "a.b=2..1",
        "a.b=x..1",
        "a.b=1:x:1",
    ] {
        assert!(sweep::parse_set(bad).is_err(), "{bad} should be rejected");
    }
    assert!(sweep::plan(
        &[sweep::parse_set("a.b=1..2").unwrap()],
        Sampling::Grid,
        0,
        0
    )
    .is_err());
}

#[test]
fn latin_hypercube_puts_one_sample_in_each_stratum() {
    let specs = [
        sweep::parse_set("a.b=0..1").unwrap(),
        sweep::parse_set("c.d=10..20").unwrap(),
    ];
    let runs = sweep::plan(&specs, Sampling::LatinHypercube, 50, 7).unwrap();
    for (k, (lo, hi)) in [(0, (0.0, 1.0)), (1, (10.0, 20.0))] {
        let mut strata: Vec<usize> = runs
            .iter()
            .map(|r| ((r[k].value.as_float().unwrap() - lo) / (hi - lo) * 50.0) as usize)
            .collect();
        strata.sort();
        assert_eq!(strata, (0..50).collect::<Vec<_>>());
    }
    // Same seed, same plan; another seed, another.
    assert_eq!(
        runs,
        sweep::plan(&specs, Sampling::LatinHypercube, 50, 7).unwrap()
    );
    assert_ne!(
        runs,
        sweep::plan(&specs, Sampling::LatinHypercube, 50, 8).unwrap()
    );
}

#[test]
fn rows_equal_single_runs_and_do_not_depend_on_threads() {
    let specs = [
        sweep::parse_set("vehicle.payload_kg=0,150").unwrap(),
        sweep::parse_set("environment.headwind_mps=-3..3").unwrap(),
    ];
    let runs = sweep::plan(&specs, Sampling::Random, 6, 3).unwrap();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| sweep::run(&base(), Path::new("."), &runs, &Progress::default()));
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap()
        .install(|| sweep::run(&base(), Path::new("."), &runs, &Progress::default()));
    assert_eq!(sweep::csv(&runs, &one), sweep::csv(&runs, &two));
    for (sets, r) in runs.iter().zip(&one) {
        let text = format!(
            "cycle = \"udds\"\n[vehicle]\npreset = \"tesla_model3_rwd\"\npayload_kg = {}\n[environment]\nambient_temp_c = 20.0\nheadwind_mps = {}\n[options]\ntrace_tolerance_kmh = 0.1\nrecord_timeseries = false\n",
            sets[0].value, sets[1].value
        );
        let direct = tractive_io::load_str("s.toml", &text, Path::new("."), &Default::default())
            .unwrap()
            .run()
            .unwrap()
            .summary;
        assert_eq!(r.as_ref().unwrap().as_ref().unwrap(), &direct);
    }
}

#[test]
fn integer_keys_take_whole_numbers_from_lists_and_ranges() {
    for spec in [
        "vehicle.battery.cells_in_parallel=1,2",
        "vehicle.battery.cells_in_parallel=1:2:1",
    ] {
        let runs = sweep::plan(&[sweep::parse_set(spec).unwrap()], Sampling::Grid, 0, 0).unwrap();
        let results = sweep::run(&base(), Path::new("."), &runs, &Progress::default());
        let summaries: Vec<_> = results
            .iter()
            .map(|r| r.as_ref().unwrap().as_ref().expect(spec))
            .collect();
        // Two strings in parallel: the same energy per km within the added
        // mass's effect, twice the capacity, so about half the SOC swing.
        let swing = |s: &tractive_core::Summary| s.initial_soc - s.final_soc;
        let ratio = swing(summaries[1]) / swing(summaries[0]);
        assert!(
            (ratio - 0.5).abs() < 0.05,
            "{spec}: SOC swing ratio {ratio}"
        );
    }
}

#[test]
fn an_invalid_run_keeps_its_row_with_the_error() {
    let runs = sweep::plan(
        &[sweep::parse_set("vehicle.mass_kg=-5,1800").unwrap()],
        Sampling::Grid,
        0,
        0,
    )
    .unwrap();
    let results = sweep::run(&base(), Path::new("."), &runs, &Progress::default());
    assert!(results[0].as_ref().unwrap().is_err() && results[1].as_ref().unwrap().is_ok());
    let csv = sweep::csv(&runs, &results);
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 3);
    assert!(
        lines[1].contains("vehicle.mass_kg: -5 is out of range"),
        "{}",
        lines[1]
    );
}

#[test]
fn a_stopped_sweep_starts_no_more_runs_and_writes_only_finished_rows() {
    let runs = sweep::plan(
        &[sweep::parse_set("vehicle.payload_kg=0:300:100").unwrap()],
        Sampling::Grid,
        0,
        0,
    )
    .unwrap();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true));
    let progress = Progress::new(stop);
    let results = sweep::run(&base(), Path::new("."), &runs, &progress);
    assert!(results.iter().all(Option::is_none));
    assert_eq!(progress.done(), 0);
    // Only the header: no partial rows.
    assert_eq!(sweep::csv(&runs, &results).lines().count(), 1);
}

#[cfg(feature = "parquet")]
#[test]
fn parquet_holds_the_same_table_as_the_csv() {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    use parquet::record::Field;
    let runs = sweep::plan(
        &[
            sweep::parse_set("vehicle.mass_kg=-5,1800").unwrap(),
            sweep::parse_set("cycle=udds,ece15").unwrap(),
        ],
        Sampling::Grid,
        0,
        0,
    )
    .unwrap();
    let results = sweep::run(&base(), Path::new("."), &runs, &Progress::default());
    let path = std::env::temp_dir().join(format!("tractive-sweep-{}.parquet", std::process::id()));
    std::fs::write(&path, sweep::parquet(&runs, &results).unwrap()).unwrap();
    let reader = SerializedFileReader::new(std::fs::File::open(&path).unwrap()).unwrap();
    let rows: Vec<_> = reader
        .get_row_iter(None)
        .unwrap()
        .map(Result::unwrap)
        .collect();
    assert_eq!(rows.len(), 4);
    for (i, (row, (sets, result))) in rows.iter().zip(runs.iter().zip(&results)).enumerate() {
        let col = |name: &str| {
            row.get_column_iter()
                .find(|(n, _)| n.as_str() == name)
                .map(|(_, f)| f.clone())
                .unwrap()
        };
        assert_eq!(col("run"), Field::Long(i as i64 + 1));
        assert_eq!(
            col("vehicle.mass_kg"),
            Field::Double(sets[0].value.as_integer().unwrap() as f64)
        );
        assert_eq!(
            col("cycle"),
            Field::Str(sets[1].value.as_str().unwrap().to_string())
        );
        match result.as_ref().unwrap() {
            Ok(s) => {
                assert_eq!(
                    col("energy_wh_per_km"),
                    Field::Double(s.energy_wh_per_km.unwrap())
                );
                assert_eq!(col("error"), Field::Null);
            }
            Err(e) => {
                assert_eq!(col("energy_wh_per_km"), Field::Null);
                assert_eq!(col("error"), Field::Str(e.to_string()));
            }
        }
    }
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn a_csv_cycle_is_read_once_for_the_whole_sweep() {
    let dir = std::env::temp_dir().join(format!("tractive-sweep-csv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("trip.csv");
    let mut text = String::from("time_s,speed_kmh\n");
    for t in 0..=60 {
        text.push_str(&format!("{t},{}\n", (t.min(60 - t) as f64).min(20.0) * 2.0));
    }
    std::fs::write(&csv, text).unwrap();
    let base: toml::Table =
        toml::from_str("cycle = \"trip.csv\"\n[vehicle]\npreset = \"bench_light_ev\"\n").unwrap();
    let runs = sweep::plan(
        &[sweep::parse_set("vehicle.payload_kg=0,50,100").unwrap()],
        Sampling::Grid,
        0,
        0,
    )
    .unwrap();
    let before = sweep::run(&base, &dir, &runs, &Progress::default());
    // `sweep::run` reads the cycle once into a `KnownCycle` and loads every
    // run with it: such a load works with the file gone, and gives what a
    // scenario read from the file gives.
    let single = tractive_io::load_str(
        "<one>",
        "cycle = \"trip.csv\"\n[vehicle]\npreset = \"bench_light_ev\"\npayload_kg = 50\n",
        &dir,
        &Default::default(),
    )
    .unwrap()
    .run()
    .unwrap()
    .summary;
    let known = tractive_io::scenario::KnownCycle::of(&base, &dir);
    std::fs::remove_file(&csv).unwrap();
    let mut table = base.clone();
    tractive_io::scenario::set_path(&mut table, "vehicle.payload_kg", toml::Value::Float(50.0))
        .unwrap();
    let from_known = tractive_io::scenario::load_table("<known>", table, &dir, &known)
        .unwrap()
        .run()
        .unwrap()
        .summary;
    assert_eq!(from_known, single);
    let second = before[1].as_ref().unwrap().as_ref().unwrap();
    assert_eq!(second, &single);
    let _ = std::fs::remove_dir_all(&dir);
}
