//! `tractive serve`.

use anyhow::Context as _;

use crate::args::{BenchTransportArgs, ServeArgs};

pub(crate) fn exec(args: ServeArgs, _force: bool, _out: &mut String) -> anyhow::Result<()> {
    let ServeArgs {
        port,
        data_dir,
        bench_target,
        bench_protocol,
        bench_registers,
    } = args;
    let transport = BenchTransportArgs {
        protocol: bench_protocol,
        registers: bench_registers,
    };
    let bench_target = bench_target
        .map(|t| super::bench::target(&t, &transport))
        .transpose()
        .context("--bench-target")?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| anyhow::anyhow!("cannot start the server's runtime: {e}"))?;
    let files = match &data_dir {
        Some(d) => format!("files from {} only", d.display()),
        None => "no files (scenarios carry their data inline)".into(),
    };
    let bench = match &bench_target {
        Some(t) => format!("the virtual bench or {t} (Bench tab)"),
        None => "the virtual bench only (Bench tab)".into(),
    };
    let config = tractive_web::Config {
        port,
        data_dir,
        bench_target: bench_target.clone(),
        ..Default::default()
    };
    // Ctrl-C first stops a bench session the page runs (its load ramped
    // to zero), then the server.
    let interrupted = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    Ok(runtime.block_on(tractive_web::serve_until(
        config,
        |ready| {
            eprintln!(
                "tractive serving on {} (the page; Ctrl-C stops it; see docs/web.md)\n  \
                 reads {files}\n  drives {bench}\n  API token for scripts: {} (header {})",
                ready.url(),
                ready.token,
                tractive_web::TOKEN_HEADER
            );
        },
        interrupted,
    ))?)
}
