//! `tractive import`.

use std::fmt::Write as _;

use crate::args::ImportFastsimArgs;
use tractive_io::output;

pub(crate) fn fastsim(
    args: ImportFastsimArgs,
    force: bool,
    out: &mut String,
) -> anyhow::Result<()> {
    let ImportFastsimArgs { file, out: target } = args;
    let imported = tractive_io::fastsim::import_file(&file)?;
    for item in &imported.approximated {
        eprintln!("approximated: {item}");
    }
    for item in &imported.not_imported {
        eprintln!("not imported: {item}");
    }
    match target {
        Some(path) => {
            output::write_file(
                &path,
                imported.toml.as_bytes(),
                &output::Overwrite::new(force, [file.clone()]),
            )?;
            say!(out, "wrote {}", path.display());
        }
        None => out.push_str(&imported.toml),
    }
    Ok(())
}
