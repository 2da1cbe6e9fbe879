//! Bundled presets: vehicles (TOML files in the project's `data/vehicles`)
//! and battery packs (`data/batteries`), usable as `vehicle = "NAME"` or
//! `[vehicle] preset = "NAME"`, and `[vehicle.battery] preset = "NAME"`.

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

/// (name, TOML text) of every bundled battery pack.
pub const BATTERIES: &[(&str, &str)] = &[
    (
        "gel_12v60ah_6s",
        include_str!("../../../data/batteries/gel_12v60ah_6s.toml"),
    ),
    (
        "interstate_sla1161_3s",
        include_str!("../../../data/batteries/interstate_sla1161_3s.toml"),
    ),
    (
        "nissan_leaf_2011_24kwh",
        include_str!("../../../data/batteries/nissan_leaf_2011_24kwh.toml"),
    ),
];

/// (name, TOML text) of every bundled machine (`[vehicle.machine] preset = ...`
/// and `tractive motor map`).
pub const MACHINES: &[(&str, &str)] = &[
    (
        "bench_bldc_hub",
        include_str!("../../../data/machines/bench_bldc_hub.toml"),
    ),
    (
        "dd_es10e33",
        include_str!("../../../data/machines/dd_es10e33.toml"),
    ),
    (
        "ecrafter_pmsm",
        include_str!("../../../data/machines/ecrafter_pmsm.toml"),
    ),
];

pub fn machine_names() -> impl Iterator<Item = &'static str> {
    MACHINES.iter().map(|(n, _)| *n)
}

/// The TOML text of a bundled machine (case-insensitive name).
pub fn machine_text(name: &str) -> Option<&'static str> {
    find(MACHINES, name)
}

/// The message for a machine name that is not bundled.
pub fn unknown_machine(name: &str) -> String {
    let hint = crate::suggest::hint(name, machine_names(), 0.8, || {
        format!(
            "available: {}",
            machine_names().collect::<Vec<_>>().join(", ")
        )
    });
    format!("unknown machine `{name}`; {hint}")
}

/// A bundled machine as a `[vehicle.machine]` table (its file less the
/// map's `supply_v`; parsed once per process).
pub(crate) fn machine_table(name: &str) -> Option<toml::Table> {
    static CACHE: std::sync::OnceLock<Vec<toml::Table>> = std::sync::OnceLock::new();
    let mut t = cached(&CACHE, MACHINES, name)?;
    t.remove("supply_v");
    Some(t)
}

fn find(list: &'static [(&'static str, &'static str)], name: &str) -> Option<&'static str> {
    let key = name.trim().to_ascii_lowercase().replace('-', "_");
    list.iter().find(|(n, _)| *n == key).map(|(_, t)| *t)
}

pub fn battery_names() -> impl Iterator<Item = &'static str> {
    BATTERIES.iter().map(|(n, _)| *n)
}

/// The TOML text of a battery preset (case-insensitive name).
pub fn battery_text(name: &str) -> Option<&'static str> {
    find(BATTERIES, name)
}

/// The message for a battery preset name that is not bundled.
pub fn unknown_battery(name: &str) -> String {
    let hint = crate::suggest::hint(name, battery_names(), 0.8, || {
        format!(
            "available: {}",
            battery_names().collect::<Vec<_>>().join(", ")
        )
    });
    format!("unknown battery preset `{name}`; {hint}")
}

pub fn names() -> impl Iterator<Item = &'static str> {
    BUNDLED.iter().map(|(n, _)| *n)
}

/// The TOML text of a preset (case-insensitive name).
pub fn text(name: &str) -> Option<&'static str> {
    find(BUNDLED, name)
}

/// The message for a preset name that is not bundled, with the nearest names.
pub fn unknown(name: &str) -> String {
    let hint = crate::suggest::hint(name, names(), 0.8, || {
        format!("available: {}", names().collect::<Vec<_>>().join(", "))
    });
    format!("unknown vehicle preset `{name}`; {hint} (a vehicle file's name ends in .toml)")
}

/// A bundled vehicle preset as a TOML table (parsed once per process).
pub(crate) fn vehicle_table(name: &str) -> Option<toml::Table> {
    static CACHE: std::sync::OnceLock<Vec<toml::Table>> = std::sync::OnceLock::new();
    cached(&CACHE, BUNDLED, name)
}

/// A bundled battery preset as a TOML table (parsed once per process).
pub fn battery_table(name: &str) -> Option<toml::Table> {
    static CACHE: std::sync::OnceLock<Vec<toml::Table>> = std::sync::OnceLock::new();
    cached(&CACHE, BATTERIES, name)
}

fn cached(
    cache: &std::sync::OnceLock<Vec<toml::Table>>,
    list: &[(&str, &str)],
    name: &str,
) -> Option<toml::Table> {
    let key = name.trim().to_ascii_lowercase().replace('-', "_");
    let i = list.iter().position(|(n, _)| *n == key)?;
    let tables = cache.get_or_init(|| {
        list.iter()
            .map(|(n, t)| {
                toml::from_str(t).unwrap_or_else(|e| unreachable!("bundled preset {n}: {e}"))
            })
            .collect()
    });
    Some(tables[i].clone())
}
