//! Seed inputs of every target, from the project's bundled data: the
//! fuzzers start from them (`cargo run -p tractive-fuzz --example seeds`
//! writes them into `fuzz/corpus`), and the tests replay them.

/// The longest seed, bytes (libFuzzer's default input length): a longer
/// file is cut at the last whole line within it.
pub const MAX_SEED_BYTES: usize = 4096;

const SCENARIOS: &[&str] = &[
    include_str!("../../../data/scenarios/default.toml"),
    include_str!("../../../data/scenarios/bench_ece15.toml"),
    include_str!("../../../data/scenarios/ecrafter_tyres.toml"),
    include_str!("../../../data/scenarios/seed002_hot_day.toml"),
    include_str!("../../../data/scenarios/seed002_pitch.toml"),
    include_str!("../../../data/scenarios/seed003_ramp.toml"),
    include_str!("../../../data/scenarios/tesla_cabin.toml"),
    "vehicle = \"bench_light_ev\"\n[cycle]\nname = \"trip\"\ncsv = \"time_s,speed_kmh\\n0,0\\n10,36\\n20,0\\n\"\n",
    "vehicle = \"bench_light_ev\"\n[options]\nmode = \"dynamic\"\npedals = { csv = \"time_s,throttle\\n0,0\\n5,0.5\\n10,0\\n\" }\n",
];

const JSON_SCENARIOS: &[&str] = &[
    "{\"cycle\": \"ece15\", \"vehicle\": \"bench_light_ev\", \"environment\": {\"grade_pct\": 3.0}}",
    "{\"cycle\": {\"name\": \"t\", \"csv\": \"time_s,speed_kmh\\n0,0\\n5,20\\n9,0\\n\"}, \"vehicle\": {\"preset\": \"nissan_leaf_2013\", \"payload_kg\": 80}}",
];

const VEHICLES: &[&str] = &[
    include_str!("../../../data/vehicles/bench_light_ev.toml"),
    include_str!("../../../data/vehicles/bradley_muev.toml"),
    include_str!("../../../data/vehicles/nissan_leaf_2013.toml"),
    include_str!("../../../data/vehicles/seed002_pmsm_car.toml"),
    include_str!("../../../data/vehicles/tesla_model3_rwd.toml"),
    include_str!("../../../data/vehicles/vw_ecrafter_leaf.toml"),
];

const BATTERIES: &[&str] = &[
    include_str!("../../../data/batteries/gel_12v60ah_6s.toml"),
    include_str!("../../../data/batteries/interstate_sla1161_3s.toml"),
    include_str!("../../../data/batteries/nissan_leaf_2011_24kwh.toml"),
];

const MACHINES: &[&str] = &[
    include_str!("../../../data/machines/bench_bldc_hub.toml"),
    include_str!("../../../data/machines/dd_es10e33.toml"),
    include_str!("../../../data/machines/ecrafter_pmsm.toml"),
];

const CYCLES: &[&str] = &[
    include_str!("../../../data/cycles/ece15.csv"),
    include_str!("../../../data/scenarios/hilly_commute.csv"),
    include_str!("../../../data/scenarios/seed003_ramp.csv"),
];

const GPX: &[&str] = &[
    "<gpx><trk><trkseg><trkpt lat=\"47.0\" lon=\"8.5\"><ele>400</ele><time>2024-05-01T08:00:00Z</time></trkpt><trkpt lat=\"47.0003\" lon=\"8.5\"><ele>401</ele><time>2024-05-01T08:00:03Z</time></trkpt><trkpt lat=\"47.0009\" lon=\"8.5\"><ele>402</ele><time>2024-05-01T08:00:09Z</time></trkpt><trkpt lat=\"47.0012\" lon=\"8.5\"><time>2024-05-01T08:00:12Z</time></trkpt></trkseg></trk></gpx>",
];

const GPS_CSV: &[&str] = &[
    "time_s,lat,lon,elevation_m\n0,47.0,8.5,400\n3,47.0003,8.5,401\n6,47.0006,8.5,401.5\n9,47.0009,8.5,402\n12,47.0012,8.5,402\n",
];

/// (format byte, file) of the `log` target, in its order.
const LOGS: &[(u8, &str)] = &[
    (0, include_str!("../../../data/logs/drive_leaf_udds.csv")),
    (1, "time_s,throttle_pct,brake,speed_kmh\n0,0,0,0\n1,50,0,2\n30,50,0,40\n31,0,0.4,39\n40,0,0.4,0\n"),
    (2, include_str!("../../../data/logs/coastdown_leaf.csv")),
    (3, include_str!("../../../data/logs/motor_points_leaf.csv")),
    (4, include_str!("../../../data/logs/dc_locked_rotor.csv")),
    (4, include_str!("../../../data/logs/dc_no_load.csv")),
    (5, "time_s,current_a,voltage_v\n0,0,4.1\n400,0,4.1\n410,30,3.9\n450,0,4.05\n460,-22,4.2\n500,0,4.08\n900,0,4.07\n"),
    (6, "time_s,current_a\n0,30\n600,0\n1200,-20\n1800,0\n"),
];

const FASTSIM: &[&str] = &[include_str!(
    "../../../data/fastsim/2022_Renault_Zoe_ZE50_R135.yaml"
)];

const CASES: &[&str] = &[include_str!("../../../data/cases/bench_ece15.toml")];

const VALIDATION: &[&str] = &[include_str!(
    "../../../data/validation/epa_dc_consumption_examples.csv"
)];

/// `text` cut to whole lines within [`MAX_SEED_BYTES`] (less its format byte).
fn cut(text: &str) -> &str {
    if text.len() < MAX_SEED_BYTES {
        return text;
    }
    let mut end = MAX_SEED_BYTES - 1;
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    let head = &text[..end];
    head.rfind('\n').map_or(head, |i| &head[..=i])
}

fn prefixed(kind: u8, text: &str) -> Vec<u8> {
    let mut v = vec![kind];
    v.extend_from_slice(cut(text).as_bytes());
    v
}

/// The seeds of target `name` (one of [`crate::TARGETS`]).
pub fn of(name: &str) -> Vec<Vec<u8>> {
    let with = |kind: u8, texts: &[&str]| -> Vec<Vec<u8>> {
        texts.iter().map(|t| prefixed(kind, t)).collect()
    };
    let plain = |texts: &[&str]| -> Vec<Vec<u8>> {
        texts.iter().map(|t| cut(t).as_bytes().to_vec()).collect()
    };
    match name {
        "scenario" => [with(0, SCENARIOS), with(1, JSON_SCENARIOS)].concat(),
        "component" => [with(0, VEHICLES), with(1, BATTERIES), with(2, MACHINES)].concat(),
        "cycle" => [with(0, CYCLES), with(1, GPX), with(2, GPS_CSV)].concat(),
        "log" => LOGS.iter().map(|(k, t)| prefixed(*k, t)).collect(),
        "fastsim" => plain(FASTSIM),
        "cases" => plain(CASES),
        "validation" => plain(VALIDATION),
        "bench" => bench_seeds(),
        _ => Vec::new(),
    }
}

/// A measurement and a command datagram, and the bundled register map.
fn bench_seeds() -> Vec<Vec<u8>> {
    use tractive_bench::protocol::{Command, Measurement};
    let m = Measurement {
        seq: 1,
        time_us: 5_000,
        flags: 0,
        command_seq: 1,
        speed_rad_s: 20.0,
        torque_nm: 30.0,
        current_a: 12.0,
        voltage_v: 75.0,
        soc: 0.85,
    };
    let c = Command {
        seq: 2,
        time_us: 10_000,
        flags: 2,
        speed_reference_rad_s: 21.0,
        load_torque_nm: 28.0,
    };
    vec![
        [&[0u8][..], &m.encode()].concat(),
        [&[0u8][..], &c.encode()].concat(),
        prefixed(1, tractive_io::register_map::SEED004_EXAMPLE),
    ]
}
