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

/// One kind of bundled preset: its files, how it is named in messages,
/// and its tables parsed once per process.
pub struct Catalogue {
    /// What the presets are, for messages ("vehicle preset", ...).
    pub kind: &'static str,
    /// (name, TOML text), sorted by name.
    pub entries: &'static [(&'static str, &'static str)],
    /// Said after the names when a name is not bundled.
    note: &'static str,
    tables: std::sync::OnceLock<Vec<toml::Table>>,
}

/// The bundled vehicles, battery packs and machines.
pub static VEHICLES: Catalogue = Catalogue::new(
    "vehicle preset",
    BUNDLED,
    " (a vehicle file's name ends in .toml)",
);
/// The bundled battery packs (`battery = { preset = "NAME" }`).
pub static BATTERY_PACKS: Catalogue = Catalogue::new("battery preset", BATTERIES, "");
/// The bundled machines (`machine = "NAME"`).
pub static MACHINE_FILES: Catalogue = Catalogue::new("machine", MACHINES, "");

impl Catalogue {
    const fn new(
        kind: &'static str,
        entries: &'static [(&'static str, &'static str)],
        note: &'static str,
    ) -> Self {
        Catalogue {
            kind,
            entries,
            note,
            tables: std::sync::OnceLock::new(),
        }
    }

    /// The entries' names, in their listed order.
    pub fn names(&self) -> impl Iterator<Item = &'static str> {
        self.entries.iter().map(|(n, _)| *n)
    }

    fn position(&self, name: &str) -> Option<usize> {
        let key = name.trim().to_ascii_lowercase().replace('-', "_");
        self.entries.iter().position(|(n, _)| *n == key)
    }

    /// The TOML text of a preset (case-insensitive name, `-` for `_`).
    pub fn text(&self, name: &str) -> Option<&'static str> {
        self.position(name).map(|i| self.entries[i].1)
    }

    /// The message for a name that is not bundled, with the nearest names.
    pub fn unknown(&self, name: &str) -> String {
        let hint = crate::suggest::hint(name, self.names(), 0.8, || {
            format!("available: {}", self.names().collect::<Vec<_>>().join(", "))
        });
        format!("unknown {} `{name}`; {hint}{}", self.kind, self.note)
    }

    /// A preset as a TOML table (the bundled files are parsed once, on first use).
    pub fn table(&self, name: &str) -> Option<toml::Table> {
        let i = self.position(name)?;
        let tables = self.tables.get_or_init(|| {
            self.entries
                .iter()
                .map(|(n, t)| {
                    toml::from_str(t).unwrap_or_else(|e| unreachable!("bundled preset {n}: {e}"))
                })
                .collect()
        });
        Some(tables[i].clone())
    }
}

/// The bundled machines' names.
pub fn machine_names() -> impl Iterator<Item = &'static str> {
    MACHINE_FILES.names()
}

/// The TOML text of a bundled machine (case-insensitive name).
pub fn machine_text(name: &str) -> Option<&'static str> {
    MACHINE_FILES.text(name)
}

/// The message for a machine name that is not bundled.
pub fn unknown_machine(name: &str) -> String {
    MACHINE_FILES.unknown(name)
}

/// A bundled machine as a `[vehicle.machine]` table (its file less the
/// map's `supply_v`).
pub(crate) fn machine_table(name: &str) -> Option<toml::Table> {
    let mut t = MACHINE_FILES.table(name)?;
    t.remove("supply_v");
    Some(t)
}

/// The bundled battery packs' names.
pub fn battery_names() -> impl Iterator<Item = &'static str> {
    BATTERY_PACKS.names()
}

/// The TOML text of a battery preset (case-insensitive name).
pub fn battery_text(name: &str) -> Option<&'static str> {
    BATTERY_PACKS.text(name)
}

/// The message for a battery preset name that is not bundled.
pub fn unknown_battery(name: &str) -> String {
    BATTERY_PACKS.unknown(name)
}

/// The bundled vehicle presets' names.
pub fn names() -> impl Iterator<Item = &'static str> {
    VEHICLES.names()
}

/// A bundled vehicle preset's name for titles and menus: its description up
/// to the first colon (`tesla_model3_rwd` -> "Tesla Model 3 RWD 2024");
/// None for any other name.
pub fn display_name(name: &str) -> Option<String> {
    let table = VEHICLES.table(name)?;
    let description = table.get("description")?.as_str()?;
    let short = description.split(':').next().unwrap_or(description).trim();
    (!short.is_empty()).then(|| short.to_string())
}

/// The TOML text of a preset (case-insensitive name).
pub fn text(name: &str) -> Option<&'static str> {
    VEHICLES.text(name)
}

/// The message for a preset name that is not bundled, with the nearest names.
pub fn unknown(name: &str) -> String {
    VEHICLES.unknown(name)
}

/// A bundled vehicle preset as a TOML table.
pub(crate) fn vehicle_table(name: &str) -> Option<toml::Table> {
    VEHICLES.table(name)
}

/// A bundled battery preset as a TOML table.
pub fn battery_table(name: &str) -> Option<toml::Table> {
    BATTERY_PACKS.table(name)
}
