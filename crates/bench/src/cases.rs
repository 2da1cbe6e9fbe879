//! A case study live: each case on its own virtual bench served over UDP
//! on the loopback (the datagrams a real bench gets), one after the other,
//! beside the study's offline rows (`tractive cases`). Seed 004's five
//! cases are the bundled `bench` study.

use std::net::UdpSocket;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use serde::Serialize;
use tractive_studies::cases::{CaseRow, CaseStudy};

use crate::control::{self, BenchSummary, Pace};
use crate::link::{serve_udp, UdpLink};
use crate::settings::BenchSettings;
use crate::virtual_bench::VirtualBench;
use crate::BenchError;

/// One case live beside its offline row.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LiveCase {
    /// The case's name.
    pub case: String,
    /// The live run's summary.
    pub live: BenchSummary,
    /// The offline run's row.
    pub offline: CaseRow,
}

/// Run every case of `study` live with `settings`; `stop` (Ctrl-C) ends
/// the case running, as a fault does, and the rest are not run. `watch`
/// sees every period of every case ([`control::run_watched`]).
pub fn run(
    study: &CaseStudy,
    settings: &BenchSettings,
    stop: Option<&AtomicBool>,
    watch: &mut dyn FnMut(&control::Tick<'_>),
) -> Result<Vec<LiveCase>, BenchError> {
    let offline = tractive_studies::cases::run(study)
        .map_err(|e| BenchError::setting("cases", e.to_string()))?;
    let io = |what: &str, e: std::io::Error| {
        BenchError::setting("virtual bench", format!("{what}: {e}"))
    };
    let mut rows = Vec::new();
    for ((name, sc), row) in study.cases.iter().zip(offline) {
        let mut cfg = settings.loop_config(sc)?;
        if cfg.pace == Pace::Lockstep {
            // The loopback answers within microseconds; a loaded machine
            // may still pause a thread for longer than a real bench's limit.
            cfg.stale_after_s = cfg.stale_after_s.max(2.0);
        }
        let bench = VirtualBench::new(sc, &settings.virtual_bench(cfg.bench_inertia_kg_m2)?)
            .map_err(|e| BenchError::setting(e.key, format!("case {name}: {}", e.message)))?;
        let socket = UdpSocket::bind("127.0.0.1:0").map_err(|e| io("a loopback port", e))?;
        let addr = socket.local_addr().map_err(|e| io("a loopback port", e))?;
        let server = std::thread::spawn(move || serve_udp(&socket, bench, Duration::from_secs(5)));
        let mut link = UdpLink::connect(addr).map_err(|e| io("the loopback link", e))?;
        let live = control::run_watched(&mut link, sc, &cfg, stop, watch)?;
        server
            .join()
            .map_err(|_| {
                BenchError::setting("virtual bench", format!("case {name}: its thread failed"))
            })?
            .map_err(|e| io(&format!("case {name}"), e))?;
        let stopped = stop.is_some_and(|s| s.load(std::sync::atomic::Ordering::Relaxed));
        rows.push(LiveCase {
            case: name.clone(),
            live: live.summary,
            offline: row,
        });
        if stopped {
            break;
        }
    }
    Ok(rows)
}
