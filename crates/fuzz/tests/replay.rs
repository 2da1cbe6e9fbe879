//! Every fuzz target over its seeds, its corpus (`fuzz/corpus/NAME`, what
//! the fuzzers found worth keeping) and its regression inputs
//! (`fuzz/regressions/NAME`, each input that once crashed, minimised): on
//! the stable toolchain, so CI checks what the fuzzers found without them.

use std::path::PathBuf;

fn inputs(dir: &str, name: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz")
        .join(dir)
        .join(name);
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return Vec::new();
    };
    let mut files: Vec<_> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    // (A file a running fuzzer has just replaced is skipped.)
    files
        .into_iter()
        .filter_map(|p| std::fs::read(&p).ok().map(|bytes| (p, bytes)))
        .collect()
}

#[test]
fn every_target_takes_its_seeds_corpus_and_regressions() {
    for (name, target) in tractive_fuzz::TARGETS {
        let seeds = tractive_fuzz::seeds::of(name);
        assert!(!seeds.is_empty(), "{name} has no seeds");
        for s in &seeds {
            target(s);
        }
        let mut replayed = 0;
        for dir in ["corpus", "regressions"] {
            for (path, bytes) in inputs(dir, name) {
                // A panic names the input that caused it.
                let r = std::panic::catch_unwind(|| target(&bytes));
                assert!(r.is_ok(), "{name}: {} panicked", path.display());
                replayed += 1;
            }
        }
        eprintln!(
            "{name}: {} seeds, {replayed} corpus and regression inputs",
            seeds.len()
        );
    }
}

#[test]
fn seeds_fit_the_fuzzers_input_length() {
    for (name, _) in tractive_fuzz::TARGETS {
        for s in tractive_fuzz::seeds::of(name) {
            assert!(
                s.len() <= tractive_fuzz::seeds::MAX_SEED_BYTES,
                "{name}: {}",
                s.len()
            );
        }
    }
}
