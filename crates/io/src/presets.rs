//! Bundled vehicle presets (TOML files in the project's `data/vehicles`).

/// (name, TOML text) of every bundled vehicle.
pub const BUNDLED: &[(&str, &str)] = &[
    (
        "bench_light_ev",
        include_str!("../../../data/vehicles/bench_light_ev.toml"),
    ),
    (
        "bradley_muev",
        include_str!("../../../data/vehicles/bradley_muev.toml"),
    ),
    (
        "nissan_leaf_2013",
        include_str!("../../../data/vehicles/nissan_leaf_2013.toml"),
    ),
    (
        "seed002_pmsm_car",
        include_str!("../../../data/vehicles/seed002_pmsm_car.toml"),
    ),
    (
        "tesla_model3_rwd",
        include_str!("../../../data/vehicles/tesla_model3_rwd.toml"),
    ),
    (
        "vw_ecrafter_leaf",
        include_str!("../../../data/vehicles/vw_ecrafter_leaf.toml"),
    ),
];

pub fn names() -> impl Iterator<Item = &'static str> {
    BUNDLED.iter().map(|(n, _)| *n)
}

/// The TOML text of a preset (case-insensitive name).
pub fn text(name: &str) -> Option<&'static str> {
    let key = name.trim().to_ascii_lowercase().replace('-', "_");
    BUNDLED.iter().find(|(n, _)| *n == key).map(|(_, t)| *t)
}

/// The message for a preset name that is not bundled, with the nearest names.
pub fn unknown(name: &str) -> String {
    let hint = crate::suggest::hint(name, names(), 0.8, || {
        format!("available: {}", names().collect::<Vec<_>>().join(", "))
    });
    format!("unknown vehicle preset `{name}`; {hint}")
}
