//! `tractive serve`.

use crate::args::ServeArgs;

pub(crate) fn exec(args: ServeArgs, _force: bool, _out: &mut String) -> anyhow::Result<()> {
    let ServeArgs { port, data_dir } = args;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| anyhow::anyhow!("cannot start the server's runtime: {e}"))?;
    let files = match &data_dir {
        Some(d) => format!("files from {} only", d.display()),
        None => "no files (scenarios carry their data inline)".into(),
    };
    let config = tractive_web::Config {
        port,
        data_dir,
        ..Default::default()
    };
    Ok(runtime.block_on(tractive_web::serve(config, |ready| {
        eprintln!(
            "tractive serving on {} (the page; Ctrl-C stops it; see docs/web.md)\n  \
                 reads {files}\n  API token for scripts: {} (header {})",
            ready.url(),
            ready.token,
            tractive_web::TOKEN_HEADER
        );
    }))?)
}
