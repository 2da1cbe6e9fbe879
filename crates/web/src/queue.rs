//! The work queue: runs, case studies and profiles wait here for one of the
//! server's slots (one per core by default), taken in turn by client so one
//! tab's batch cannot starve another's run; each client's share of queued
//! work is bounded by count and by estimated CPU time, and every job's cost
//! is bounded before it is queued ([`Cost`]).

use std::collections::{BTreeMap, VecDeque};
use std::sync::{Arc, Mutex, MutexGuard};

use tractive_core::components::machine::MachineParams;
use tractive_core::engine::options::Mode;

use crate::Limits;

/// What a job will take, estimated before it starts.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Cost {
    /// Time series and results it will hold, bytes.
    pub bytes: f64,
    /// CPU time, s.
    pub cpu_s: f64,
}

/// Instructions per step of each engine, from callgrind on this project's
/// benchmarks (docs/performance.md), rounded up: a quasi-static step with
/// every optional model, and an inner step of each dynamic machine.
const QUASI_STATIC_STEP: f64 = 2_500.0;
const PMSM_INNER_STEP: f64 = 600.0;
const BLDC_INNER_STEP: f64 = 600.0;
const DC_INNER_STEP: f64 = 2_500.0;
/// Instructions per second assumed of one core: a slow one (these
/// machines do 2 to 4 x 10^9), so the estimate errs on the long side.
const INSTRUCTIONS_PER_S: f64 = 1e9;
/// Bytes a recorded row holds: 8 per stored value in the time series while
/// the run goes (24 standard values, the 9 others derived on reading), and
/// then about 13 per value of CSV text kept (11.9 measured on the default
/// run's 33 columns), both at once while the text is written.
fn bytes_per_row(extra_columns: f64) -> f64 {
    (24.0 + extra_columns) * 8.0 + (33.0 + extra_columns) * 13.0
}

impl Cost {
    /// The cost of running `sc`, or why it is more than `limits` allow.
    pub fn of(sc: &tractive_io::Scenario, limits: &Limits) -> Result<Cost, String> {
        let duration = sc.cycle.duration_s();
        let samples = sc.cycle.len() as f64;
        let dynamic = sc.options.mode == Mode::Dynamic;
        let rows = match (sc.options.record_timeseries, sc.options.record_interval_s) {
            (false, _) => 0.0,
            (true, Some(r)) if dynamic => duration / r + samples,
            (true, _) => samples,
        };
        let instructions = match (dynamic, &sc.vehicle.machine) {
            (true, Some(m)) => {
                let h = sc
                    .options
                    .inner_step_s
                    .unwrap_or_else(|| m.default_inner_step_s());
                let inner = duration / h;
                if inner > limits.max_inner_steps {
                    return Err(format!(
                        "options.inner_step_ms: {inner:.0} inner steps is more than this server runs (up to {:.0})",
                        limits.max_inner_steps
                    ));
                }
                inner
                    * match m {
                        MachineParams::SeparatelyExcitedDc { .. } => DC_INNER_STEP,
                        MachineParams::Pmsm { .. } => PMSM_INNER_STEP,
                        MachineParams::Bldc { .. } => BLDC_INNER_STEP,
                    }
            }
            _ => samples * QUASI_STATIC_STEP,
        };
        // The optional models' columns: the dynamic machine's and driver's,
        // the thermal network's, the cabin's and the tyres'.
        let v = &sc.vehicle;
        let extra = [
            (dynamic, 9.0),
            (v.thermal.is_some(), 10.0),
            (v.cabin.is_some(), 3.0),
            (v.tyres.is_some(), 3.0),
        ]
        .iter()
        .filter(|(has, _)| *has)
        .map(|(_, n)| n)
        .sum();
        let cost = Cost {
            bytes: rows * bytes_per_row(extra),
            cpu_s: instructions / INSTRUCTIONS_PER_S,
        };
        if cost.bytes > limits.max_run_bytes as f64 {
            return Err(format!(
                "options: this run would hold about {:.0} MiB of results; this server keeps up to {} MiB per run: record fewer rows (options.record_interval_s) or none (options.record_timeseries = false)",
                cost.bytes / 1048576.0,
                limits.max_run_bytes >> 20
            ));
        }
        if cost.cpu_s > limits.max_run_cpu_s {
            return Err(format!(
                "options: this run would take about {:.0} s of CPU; this server runs up to {} s per run: a longer inner step (options.inner_step_ms) or a shorter cycle",
                cost.cpu_s, limits.max_run_cpu_s
            ));
        }
        Ok(cost)
    }

    fn add(&mut self, other: Cost) {
        self.bytes += other.bytes;
        self.cpu_s += other.cpu_s;
    }

    fn sub(&mut self, other: Cost) {
        self.bytes = (self.bytes - other.bytes).max(0.0);
        self.cpu_s = (self.cpu_s - other.cpu_s).max(0.0);
    }
}

type Job = Box<dyn FnOnce() + Send>;

/// What one client has queued or running.
#[derive(Default)]
struct Load {
    jobs: usize,
    cost: Cost,
}

#[derive(Default)]
struct State {
    waiting: BTreeMap<String, VecDeque<(Cost, Job)>>,
    /// Clients with waiting jobs, in the order they take their turn.
    turns: VecDeque<String>,
    load: BTreeMap<String, Load>,
    running: usize,
    /// Results held by running jobs, bytes.
    running_bytes: f64,
}

/// The queue and its slots.
pub struct Queue {
    slots: usize,
    max_jobs_per_client: usize,
    max_cpu_per_client_s: f64,
    max_running_bytes: f64,
    state: Mutex<State>,
    runtime: tokio::runtime::Handle,
}

impl Queue {
    pub fn new(limits: &Limits, runtime: tokio::runtime::Handle) -> Arc<Queue> {
        Arc::new(Queue {
            slots: limits.max_concurrent.max(1),
            max_jobs_per_client: limits.max_pending_per_client.max(1),
            max_cpu_per_client_s: limits.max_client_cpu_s,
            max_running_bytes: limits.max_kept_bytes as f64,
            state: Mutex::new(State::default()),
            runtime,
        })
    }

    fn state(&self) -> MutexGuard<'_, State> {
        // Every update leaves the queue consistent: keep serving after a panic.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Queue `job` for `client`, or say why it cannot be queued.
    pub fn submit(
        self: &Arc<Self>,
        client: &str,
        cost: Cost,
        job: impl FnOnce() + Send + 'static,
    ) -> Result<(), String> {
        {
            let mut s = self.state();
            let load = s.load.entry(client.to_string()).or_default();
            if load.jobs >= self.max_jobs_per_client {
                return Err(format!(
                    "{} jobs of this page are waiting or running (up to {} each); try again when some have finished",
                    load.jobs, self.max_jobs_per_client
                ));
            }
            if load.cost.cpu_s + cost.cpu_s > self.max_cpu_per_client_s {
                return Err(format!(
                    "this page's queued work would take about {:.0} s of CPU (up to {} s each); try again when some has finished",
                    load.cost.cpu_s + cost.cpu_s,
                    self.max_cpu_per_client_s
                ));
            }
            load.jobs += 1;
            load.cost.add(cost);
            let queue = s.waiting.entry(client.to_string()).or_default();
            queue.push_back((cost, Box::new(job)));
            if queue.len() == 1 {
                s.turns.push_back(client.to_string());
            }
        }
        self.dispatch();
        Ok(())
    }

    /// Start waiting jobs while slots are free, one client's turn at a time.
    fn dispatch(self: &Arc<Self>) {
        let mut s = self.state();
        while s.running < self.slots {
            let Some((client, cost, job)) = next_turn(&mut s, self.max_running_bytes) else {
                break;
            };
            s.running += 1;
            s.running_bytes += cost.bytes;
            let queue = self.clone();
            self.runtime.spawn_blocking(move || {
                // A job that panics still gives its slot back.
                let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(job));
                queue.finished(&client, cost);
            });
        }
    }

    fn finished(self: &Arc<Self>, client: &str, cost: Cost) {
        {
            let mut s = self.state();
            s.running -= 1;
            s.running_bytes = (s.running_bytes - cost.bytes).max(0.0);
            if let Some(load) = s.load.get_mut(client) {
                load.jobs -= 1;
                load.cost.sub(cost);
                if load.jobs == 0 {
                    s.load.remove(client);
                }
            }
        }
        self.dispatch();
    }
}

/// The next client's next job, if its results fit beside the running ones
/// (a job bigger than the whole budget runs alone).
fn next_turn(s: &mut State, max_running_bytes: f64) -> Option<(String, Cost, Job)> {
    let client = s.turns.front()?.clone();
    let fits = {
        let (cost, _) = s.waiting.get(&client)?.front()?;
        s.running == 0 || s.running_bytes + cost.bytes <= max_running_bytes
    };
    if !fits {
        return None;
    }
    s.turns.pop_front();
    let queue = s.waiting.get_mut(&client)?;
    let (cost, job) = queue.pop_front()?;
    if queue.is_empty() {
        s.waiting.remove(&client);
    } else {
        s.turns.push_back(client.clone());
    }
    Some((client, cost, job))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::mpsc;

    #[test]
    fn clients_take_turns_and_their_share_is_bounded() {
        let rt = tokio::runtime::Runtime::new().unwrap();
        let limits = Limits {
            max_concurrent: 1,
            max_pending_per_client: 4,
            ..Default::default()
        };
        let q = Queue::new(&limits, rt.handle().clone());
        let (tx, rx) = mpsc::channel();
        // A job that holds the one slot until told to go.
        let (go, wait) = mpsc::channel::<()>();
        q.submit("a", Cost::default(), move || {
            let _ = wait.recv();
        })
        .unwrap();
        for (client, k) in [("a", 1), ("a", 2), ("a", 3), ("b", 1)] {
            let tx = tx.clone();
            q.submit(client, Cost::default(), move || {
                tx.send(format!("{client}{k}")).unwrap()
            })
            .unwrap();
        }
        // a's fifth job is one too many; b still gets in.
        assert!(q.submit("a", Cost::default(), || {}).is_err());
        go.send(()).unwrap();
        let order: Vec<String> = (0..4).map(|_| rx.recv().unwrap()).collect();
        assert_eq!(order, ["a1", "b1", "a2", "a3"]);
        let heavy = Cost {
            bytes: 0.0,
            cpu_s: limits.max_client_cpu_s + 1.0,
        };
        assert!(q.submit("c", heavy, || {}).unwrap_err().contains("CPU"));
    }
}
