//! `tractive serve`: a local HTTP server (bound to 127.0.0.1) with a JSON
//! API over the engine: the bundled vehicles and cycles, scenario
//! validation with the CLI's located messages, runs queued behind a limit
//! on concurrent runs, their state, summary and time series, and
//! cancellation. Request bodies and run lengths are bounded; bad input gets
//! a 4xx with the field and message and never takes the server down.
//!
//! | method and path | what |
//! |---|---|
//! | `GET /api/vehicles` | the presets: name, description |
//! | `GET /api/cycles` | the bundled cycles with their statistics |
//! | `POST /api/validate` | a scenario (TOML text): 200 with its vehicle and cycle, or 400 with the error |
//! | `POST /api/runs` | a scenario: 202 with the run's id, queued (503 when the queue is full) |
//! | `GET /api/runs/{id}` | its state: queued, running, done (with the summary), failed (with the error) or cancelled |
//! | `GET /api/runs/{id}/summary.json`, `/timeseries.csv` | a finished run's results |
//! | `DELETE /api/runs/{id}` | cancel: a queued run never starts; a running one's result is dropped |

use std::collections::{BTreeMap, VecDeque};
use std::path::Path;
use std::sync::{Arc, Mutex};

use axum::extract::{DefaultBodyLimit, Path as UrlPath, State};
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use serde_json::{json, Value};
use tokio::sync::Semaphore;

/// What the server accepts.
#[derive(Debug, Clone)]
pub struct Limits {
    pub max_body_bytes: usize,
    /// Runs at once (the rest wait in the queue).
    pub max_concurrent: usize,
    /// Runs queued or running at once; more get 503.
    pub max_pending: usize,
    /// Finished runs kept for download (the oldest are dropped).
    pub max_kept: usize,
    /// Longest cycle, s.
    pub max_duration_s: f64,
    /// Most inner steps of a dynamic run.
    pub max_inner_steps: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_body_bytes: 1 << 20,
            max_concurrent: std::thread::available_parallelism().map_or(2, |n| n.get()),
            max_pending: 256,
            max_kept: 512,
            max_duration_s: 86_400.0,
            max_inner_steps: 2e8,
        }
    }
}

#[derive(Debug, Clone)]
enum RunState {
    Queued,
    Running,
    Done {
        summary: String,
        timeseries: Option<String>,
    },
    Failed(String),
    Cancelled,
}

impl RunState {
    fn name(&self) -> &'static str {
        match self {
            RunState::Queued => "queued",
            RunState::Running => "running",
            RunState::Done { .. } => "done",
            RunState::Failed(_) => "failed",
            RunState::Cancelled => "cancelled",
        }
    }
    fn finished(&self) -> bool {
        !matches!(self, RunState::Queued | RunState::Running)
    }
}

struct Runs {
    next_id: u64,
    by_id: BTreeMap<u64, RunState>,
    /// Finished runs, oldest first.
    finished: VecDeque<u64>,
}

/// The server's shared state.
pub struct AppState {
    limits: Limits,
    runs: Mutex<Runs>,
    permits: Semaphore,
}

impl AppState {
    pub fn new(limits: Limits) -> Arc<Self> {
        Arc::new(AppState {
            permits: Semaphore::new(limits.max_concurrent.max(1)),
            limits,
            runs: Mutex::new(Runs {
                next_id: 1,
                by_id: BTreeMap::new(),
                finished: VecDeque::new(),
            }),
        })
    }

    fn runs(&self) -> std::sync::MutexGuard<'_, Runs> {
        // A panic while holding the lock would poison it; the map is still
        // consistent (every update is one insert), so keep serving.
        self.runs.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn set(&self, id: u64, state: RunState) {
        let mut runs = self.runs();
        // A cancelled run stays cancelled.
        if matches!(runs.by_id.get(&id), Some(RunState::Cancelled)) {
            return;
        }
        let finished = state.finished();
        runs.by_id.insert(id, state);
        if finished {
            runs.finished.push_back(id);
            while runs.finished.len() > self.limits.max_kept {
                if let Some(old) = runs.finished.pop_front() {
                    runs.by_id.remove(&old);
                }
            }
        }
    }
}

/// The API on `state`.
pub fn router(state: Arc<AppState>) -> Router {
    let limit = state.limits.max_body_bytes;
    Router::new()
        .route("/api/vehicles", get(vehicles))
        .route("/api/cycles", get(cycles))
        .route("/api/validate", post(validate))
        .route("/api/runs", post(start_run))
        .route("/api/runs/{id}", get(run_state).delete(cancel_run))
        .route("/api/runs/{id}/summary.json", get(run_summary))
        .route("/api/runs/{id}/timeseries.csv", get(run_timeseries))
        .fallback(|| async {
            error(
                StatusCode::NOT_FOUND,
                "no such path; the API is under /api (see docs/web.md)",
            )
        })
        .layer(DefaultBodyLimit::max(limit))
        .with_state(state)
}

/// Serve on 127.0.0.1:`port` (0: any free port) until the process ends;
/// `ready` gets the address bound.
pub async fn serve(
    port: u16,
    limits: Limits,
    ready: impl FnOnce(std::net::SocketAddr),
) -> Result<(), String> {
    let listener = tokio::net::TcpListener::bind(("127.0.0.1", port))
        .await
        .map_err(|e| format!("cannot listen on 127.0.0.1:{port}: {e}"))?;
    let addr = listener.local_addr().map_err(|e| e.to_string())?;
    ready(addr);
    axum::serve(listener, router(AppState::new(limits)))
        .await
        .map_err(|e| e.to_string())
}

fn error(status: StatusCode, message: impl Into<String>) -> Response {
    (
        status,
        Json(json!({ "error": { "message": message.into() } })),
    )
        .into_response()
}

fn scenario_error(e: &tractive_io::ScenarioError) -> Response {
    (
        StatusCode::BAD_REQUEST,
        Json(json!({ "error": {
            "message": e.message, "field": e.field, "line": e.line, "column": e.column,
            "text": e.to_string(),
        }})),
    )
        .into_response()
}

async fn vehicles() -> Response {
    let list: Vec<Value> = tractive_io::presets::names()
        .filter_map(|n| {
            tractive_io::preset(n)
                .ok()
                .map(|v| json!({ "name": n, "description": v.description }))
        })
        .collect();
    Json(list).into_response()
}

async fn cycles() -> Response {
    let list: Vec<Value> = tractive_io::cycles::bundled_names()
        .filter_map(|n| {
            let c = tractive_io::cycles::bundled(n)?;
            let s = tractive_io::cycles::stats(&c);
            Some(json!({ "name": n, "stats": s }))
        })
        .collect();
    Json(list).into_response()
}

/// The scenario in a request body, loaded and checked against the limits.
fn load(limits: &Limits, body: &str) -> Result<tractive_io::Scenario, Response> {
    let sc = tractive_io::load_str(
        "<request>",
        body,
        Path::new("."),
        &tractive_io::Overrides::default(),
    )
    .map_err(|e| scenario_error(&e))?;
    let duration = sc.cycle.duration_s();
    if duration > limits.max_duration_s {
        return Err(error(
            StatusCode::BAD_REQUEST,
            format!(
                "cycle: {duration} s is longer than this server runs (up to {} s)",
                limits.max_duration_s
            ),
        ));
    }
    if sc.options.mode == tractive_core::dynamic::Mode::Dynamic {
        let h = sc.options.inner_step_s.or_else(|| {
            sc.vehicle
                .machine
                .as_ref()
                .map(|m| m.default_inner_step_s())
        });
        if let Some(h) = h {
            if duration / h > limits.max_inner_steps {
                return Err(error(
                    StatusCode::BAD_REQUEST,
                    format!(
                        "options.inner_step_ms: {:.0} inner steps is more than this server runs (up to {:.0})",
                        duration / h,
                        limits.max_inner_steps
                    ),
                ));
            }
        }
    }
    Ok(sc)
}

async fn validate(State(state): State<Arc<AppState>>, body: String) -> Response {
    match load(&state.limits, &body) {
        Ok(sc) => Json(
            json!({ "ok": true, "vehicle": sc.vehicle.name, "cycle": sc.cycle.name,
                               "duration_s": sc.cycle.duration_s() }),
        )
        .into_response(),
        Err(r) => r,
    }
}

async fn start_run(State(state): State<Arc<AppState>>, body: String) -> Response {
    let sc = match load(&state.limits, &body) {
        Ok(sc) => sc,
        Err(r) => return r,
    };
    let id = {
        let mut runs = state.runs();
        let pending = runs.by_id.values().filter(|s| !s.finished()).count();
        if pending >= state.limits.max_pending {
            return error(
                StatusCode::SERVICE_UNAVAILABLE,
                format!("{pending} runs are waiting or running; try again when some have finished"),
            );
        }
        let id = runs.next_id;
        runs.next_id += 1;
        runs.by_id.insert(id, RunState::Queued);
        id
    };
    let worker = state.clone();
    tokio::spawn(async move {
        let Ok(_permit) = worker.permits.acquire().await else {
            return;
        };
        if matches!(
            worker.runs().by_id.get(&id),
            Some(RunState::Cancelled) | None
        ) {
            return;
        }
        worker.set(id, RunState::Running);
        let outcome = tokio::task::spawn_blocking(move || {
            sc.run().map(|r| RunState::Done {
                summary: tractive_io::output::summary_json(&r.summary),
                timeseries: r
                    .timeseries
                    .as_ref()
                    .map(tractive_io::output::timeseries_csv),
            })
        })
        .await;
        let state = match outcome {
            Ok(Ok(done)) => done,
            Ok(Err(e)) => RunState::Failed(e.to_string()),
            Err(e) => RunState::Failed(format!("the run stopped: {e}")),
        };
        worker.set(id, state);
    });
    (
        StatusCode::ACCEPTED,
        Json(json!({ "id": id, "state": "queued" })),
    )
        .into_response()
}

fn find(state: &AppState, id: u64) -> Result<RunState, Response> {
    state.runs().by_id.get(&id).cloned().ok_or_else(|| {
        error(
            StatusCode::NOT_FOUND,
            format!(
                "no run {id} (finished runs are kept until {} newer ones finish)",
                state.limits.max_kept
            ),
        )
    })
}

async fn run_state(State(state): State<Arc<AppState>>, UrlPath(id): UrlPath<u64>) -> Response {
    match find(&state, id) {
        Ok(RunState::Done { summary, .. }) => {
            // The summary as the engine wrote it (parsing it again could move
            // a number by one unit in the last place).
            let body = format!("{{\"id\":{id},\"state\":\"done\",\"summary\":{summary}}}");
            ([(header::CONTENT_TYPE, "application/json")], body).into_response()
        }
        Ok(s) => {
            let mut v = json!({ "id": id, "state": s.name() });
            if let RunState::Failed(e) = &s {
                v["error"] = json!({ "message": e });
            }
            Json(v).into_response()
        }
        Err(r) => r,
    }
}

/// A finished run's result, or why there is none.
fn result(
    state: &AppState,
    id: u64,
    pick: impl Fn(&str, Option<&str>) -> Option<(String, &'static str)>,
) -> Response {
    match find(state, id) {
        Ok(RunState::Done {
            summary,
            timeseries,
        }) => match pick(&summary, timeseries.as_deref()) {
            Some((body, kind)) => ([(header::CONTENT_TYPE, kind)], body).into_response(),
            None => error(
                StatusCode::NOT_FOUND,
                "the run recorded no time series (options.record_timeseries = false)",
            ),
        },
        Ok(s) => error(StatusCode::CONFLICT, format!("run {id} is {}", s.name())),
        Err(r) => r,
    }
}

async fn run_summary(State(state): State<Arc<AppState>>, UrlPath(id): UrlPath<u64>) -> Response {
    result(&state, id, |s, _| Some((s.to_string(), "application/json")))
}

async fn run_timeseries(State(state): State<Arc<AppState>>, UrlPath(id): UrlPath<u64>) -> Response {
    result(&state, id, |_, ts| ts.map(|t| (t.to_string(), "text/csv")))
}

async fn cancel_run(State(state): State<Arc<AppState>>, UrlPath(id): UrlPath<u64>) -> Response {
    match find(&state, id) {
        Ok(s) if s.finished() => error(
            StatusCode::CONFLICT,
            format!("run {id} is already {}", s.name()),
        ),
        Ok(_) => {
            state.set(id, RunState::Cancelled);
            Json(json!({ "id": id, "state": "cancelled" })).into_response()
        }
        Err(r) => r,
    }
}
