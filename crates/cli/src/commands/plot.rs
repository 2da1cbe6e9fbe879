//! `tractive plot`.

use crate::args::PlotArgs;
use crate::report::say_written;
use tractive_io::output;

pub(crate) fn exec(args: PlotArgs, force: bool, out: &mut String) -> anyhow::Result<()> {
    let PlotArgs {
        path,
        out: out_dir,
        figures,
        x,
        y,
    } = args;
    let formats = figures.formats()?;
    let request = tractive_plot::PlotRequest { x, y };
    let (figures, default_dir) = tractive_plot::figures_for(&path, &request)?;
    let dir = out_dir.unwrap_or(default_dir);
    let inputs = tractive_plot::sources_of(&path);
    let written = tractive_plot::write(
        &figures,
        &dir,
        formats,
        &output::Overwrite::new(force, inputs),
    )?;
    say_written(out, &written);
    Ok(())
}
