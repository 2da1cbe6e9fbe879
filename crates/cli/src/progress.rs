//! The progress line and Ctrl-C handling for long batches (sweep, uncertainty).

use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use signal_hook::consts::SIGINT;
use tractive_studies::progress::Progress;

/// How long a batch runs before its progress line appears: short ones stay quiet.
const QUIET_FOR: Duration = Duration::from_millis(500);
const REFRESH: Duration = Duration::from_millis(200);

/// Run `batch` with a progress line on stderr (when stderr is a terminal) and
/// with Ctrl-C asking it to start no more runs; a second Ctrl-C exits at once.
/// Returns the batch's result and whether it was interrupted.
pub fn watched<T>(what: &str, total: usize, batch: impl FnOnce(&Progress) -> T) -> (T, bool) {
    let stop = Arc::new(AtomicBool::new(false));
    // Registered first, so it sees the flag as the previous Ctrl-C left it.
    let exit_id = signal_hook::flag::register_conditional_shutdown(SIGINT, 130, stop.clone()).ok();
    let flag_id = signal_hook::flag::register(SIGINT, stop.clone()).ok();
    let progress = Progress::new(stop.clone());
    let finished = AtomicBool::new(false);
    let t0 = Instant::now();
    let result = std::thread::scope(|s| {
        if std::io::stderr().is_terminal() {
            s.spawn(|| show(what, total, t0, &progress, &finished));
        }
        let r = batch(&progress);
        finished.store(true, Ordering::Relaxed);
        r
    });
    for id in [exit_id, flag_id].into_iter().flatten() {
        signal_hook::low_level::unregister(id);
    }
    (result, stop.load(Ordering::Relaxed))
}

fn show(what: &str, total: usize, t0: Instant, progress: &Progress, finished: &AtomicBool) {
    let mut shown = false;
    while !finished.load(Ordering::Relaxed) {
        std::thread::sleep(REFRESH);
        let elapsed = t0.elapsed();
        if elapsed < QUIET_FOR || finished.load(Ordering::Relaxed) {
            continue;
        }
        let done = progress.done().min(total);
        let left = if done == 0 {
            "estimating time left".to_string()
        } else {
            let s = elapsed.as_secs_f64() * (total - done) as f64 / done as f64;
            format!("about {} left", human_duration(s))
        };
        let note = if progress.stopped() {
            " (stopping: Ctrl-C again to quit now)"
        } else {
            ""
        };
        eprint!(
            "\r\x1b[2K{what}: {done}/{total} ({:.0} %), {left}{note}",
            100.0 * done as f64 / total.max(1) as f64
        );
        shown = true;
    }
    if shown {
        eprint!("\r\x1b[2K");
    }
}

fn human_duration(s: f64) -> String {
    if s < 60.0 {
        format!("{s:.0} s")
    } else if s < 3600.0 {
        format!("{:.0} min {:.0} s", (s / 60.0).floor(), s % 60.0)
    } else {
        format!(
            "{:.0} h {:.0} min",
            (s / 3600.0).floor(),
            (s % 3600.0) / 60.0
        )
    }
}
