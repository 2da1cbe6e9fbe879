//! Malformed input never panics: mutated scenarios and cycle files are either
//! loaded and run, or rejected with an error. A small deterministic mutator
//! stands in for a fuzzer so the test runs in CI in well under a second.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

use tractive_io::{cycles, load_str, Overrides};

/// xorshift64*: deterministic, no dependency.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

const TOKENS: &[&str] = &[
    "-",
    "0",
    "-1e308",
    "1e308",
    "nan",
    "inf",
    "\"",
    "[",
    "]",
    "{",
    "}",
    "=",
    "\n",
    ",",
    ".",
    "#",
    "x",
    "\"\"",
    "[vehicle]",
    "[[vehicle.aux_loads]]",
    "preset = \"bench_light_ev\"",
    "kind = \"coastdown\"",
    "model = \"rint\"",
    "ocv_soc = []",
    "ocv_v = [1]",
    "gear_ratio = 0",
    "efficiency = [[0.5]]",
    "cycle = \"nope.csv\"",
    "\u{feff}",
    "é",
];

fn mutate(rng: &mut Rng, text: &str) -> String {
    let mut s: Vec<char> = text.chars().collect();
    for _ in 0..1 + rng.below(4) {
        let at = rng.below(s.len() + 1);
        match rng.below(3) {
            0 if !s.is_empty() => {
                let end = (at + 1 + rng.below(8)).min(s.len());
                s.drain(at.min(s.len())..end);
            }
            1 => {
                let t = TOKENS[rng.below(TOKENS.len())];
                for (i, c) in t.chars().enumerate() {
                    s.insert(at + i, c);
                }
            }
            _ => {
                if at < s.len() {
                    s[at] = TOKENS[rng.below(TOKENS.len())]
                        .chars()
                        .next()
                        .unwrap_or('x');
                }
            }
        }
    }
    s.into_iter().collect()
}

/// A scenario on ECE-15 whose vehicle is preset `name` written out in full,
/// with `extra` (TOML of vehicle keys) merged in: table headers nest under
/// `[vehicle...]`, so the unmutated text loads.
fn scenario_with(name: &str, extra: &str) -> String {
    let mut vehicle: toml::Table =
        toml::from_str(tractive_io::presets::text(name).unwrap()).unwrap();
    let more: toml::Table = toml::from_str(extra).unwrap();
    for (k, v) in more {
        vehicle.insert(k, v);
    }
    let mut scenario = toml::Table::new();
    scenario.insert("cycle".into(), toml::Value::String("ece15".into()));
    scenario.insert("vehicle".into(), toml::Value::Table(vehicle));
    let text = toml::to_string(&scenario).unwrap();
    assert!(
        load_str("seed.toml", &text, Path::new("."), &Overrides::default()).is_ok(),
        "the unmutated seed must load:\n{text}"
    );
    text
}

#[test]
fn mutated_scenarios_never_panic() {
    let seeds = [
        tractive_io::scenario::DEFAULT_SCENARIO.to_string(),
        format!("cycle = \"ece15\"\nvehicle = {}\n", {
            // A full inline vehicle table, taken from a preset.
            let t: toml::Table =
                toml::from_str(tractive_io::presets::text("bradley_muev").unwrap()).unwrap();
            toml::Value::Table(t).to_string().replace('\n', " ")
        }),
        scenario_with("bench_light_ev", ""),
        // The cooling loop, the cabin and a schedule, so mutants reach them.
        scenario_with(
            "seed002_pmsm_car",
            "[cabin]\nheat_capacity_j_per_k = 7e4\nua_w_per_k = 80\nglazing_area_m2 = 3\n\
             [cabin.heating]\nmax_power_w = 6000\ncop = 2\n\
             [cabin.cooling]\nmax_power_w = 3000\ncop = 2.5\n\
             [[aux_loads]]\nname = \"logger\"\nschedule = { time_s = [0, 60], power_w = [10, 50] }\n",
        ),
    ];
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let mut ran = 0;
    for i in 0..2000 {
        let text = mutate(&mut rng, &seeds[i % seeds.len()]);
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            load_str("fuzz.toml", &text, Path::new("."), &Overrides::default()).map(|s| {
                let mut s = s;
                s.cycle = cycles::bundled("ece15").unwrap();
                s.run().map(|r| r.summary.final_soc)
            })
        }));
        match outcome {
            Ok(Ok(Ok(soc))) => {
                assert!(soc.is_finite(), "non-finite SOC for:\n{text}");
                ran += 1;
            }
            Ok(_) => {}
            Err(_) => panic!("panicked on input:\n{text}"),
        }
    }
    assert!(
        ran > 50,
        "too few mutants ran ({ran}); the mutator is not exercising the engine"
    );
}

#[test]
fn mutated_cycle_files_never_panic() {
    let seed = "time_s,speed_kmh,grade_pct\n0,0,0\n1,5,1\n2,12.5,2\n3,20,-3\n4,10,0\n5,0,0\n";
    let mut rng = Rng(42);
    for _ in 0..3000 {
        let text = mutate(&mut rng, seed);
        let r = catch_unwind(|| cycles::parse_csv("fuzz.csv", &text).map(|c| c.stats()));
        assert!(r.is_ok(), "panicked on:\n{text}");
    }
}
