//! Write every target's seeds into `DIR/NAME/seed-K` (default
//! `fuzz/corpus`), for cargo-fuzz to start from:
//! `cargo run -p tractive-fuzz --example seeds -- fuzz/corpus`.
fn main() {
    let dir = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "fuzz/corpus".into());
    for (name, _) in tractive_fuzz::TARGETS {
        let d = std::path::Path::new(&dir).join(name);
        std::fs::create_dir_all(&d).unwrap_or_else(|e| panic!("{}: {e}", d.display()));
        for (k, s) in tractive_fuzz::seeds::of(name).iter().enumerate() {
            let p = d.join(format!("seed-{k}"));
            std::fs::write(&p, s).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        }
    }
}
