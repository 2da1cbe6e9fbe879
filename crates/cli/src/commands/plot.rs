//! `tractive plot`.

use crate::args::PlotArgs;
use crate::report::say_written;
use std::path::PathBuf;
use tractive_io::output;

pub(crate) fn exec(args: PlotArgs, force: bool, out: &mut String) -> anyhow::Result<()> {
    let PlotArgs {
        path,
        out: out_dir,
        format,
        x,
        y,
    } = args;
    let formats = tractive_plot::Formats::parse(&format)?;
    let request = tractive_plot::PlotRequest { x, y };
    let (figures, default_dir) = tractive_plot::figures_for(&path, &request)?;
    let dir = out_dir.unwrap_or(default_dir);
    // What it drew from: the file, or every file of the folder.
    let inputs: Vec<PathBuf> = if path.is_dir() {
        std::fs::read_dir(&path)
            .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
            .unwrap_or_default()
    } else {
        vec![path.clone()]
    };
    let written = tractive_plot::write(
        &figures,
        &dir,
        formats,
        &output::Overwrite::new(force, inputs),
    )?;
    say_written(out, &written);
    Ok(())
}
