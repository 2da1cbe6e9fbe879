//! Progress and cancellation shared between long work (a sweep, an
//! uncertainty study, a tuning search, one long run) and whoever watches it
//! (the CLI's progress line and Ctrl-C handler).

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

/// Runs finished so far, and a flag that asks the batch to start no more.
#[derive(Debug, Default)]
pub struct Progress {
    done: AtomicUsize,
    stop: Arc<AtomicBool>,
}

impl Progress {
    /// Progress whose batch stops when `stop` becomes true (e.g. set by a signal handler).
    pub fn new(stop: Arc<AtomicBool>) -> Self {
        Progress {
            done: AtomicUsize::new(0),
            stop,
        }
    }

    /// Whether the work was asked to stop.
    pub fn stopped(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    /// Count one finished item.
    pub fn finish_one(&self) {
        self.done.fetch_add(1, Ordering::Relaxed);
    }

    /// Set how far the work has come, in its own units (a run's whole
    /// seconds of cycle time); never moves backwards.
    pub fn reached(&self, done: usize) {
        self.done.fetch_max(done, Ordering::Relaxed);
    }

    /// Items finished so far.
    pub fn done(&self) -> usize {
        self.done.load(Ordering::Relaxed)
    }
}
