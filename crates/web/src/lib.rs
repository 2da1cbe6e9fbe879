//! `tractive serve`: a local HTTP server (bound to 127.0.0.1) serving the
//! page (embedded in the binary, no internet needed) and a JSON API over the
//! engine: the bundled vehicles, batteries and cycles, scenario validation
//! with the CLI's located messages, runs queued behind a limit on concurrent
//! runs with their progress streamed (server-sent events), results,
//! cancellation, case studies and dynamometer profiles. Request bodies, run
//! lengths and the memory kept for finished runs are bounded; bad input gets
//! a 4xx with the field and message and never takes the server down. The
//! endpoints are listed in docs/web.md.
//!
//! A scenario in a request body is TOML text, or JSON of the same shape
//! (a body starting with `{`), as the page sends it.

mod assets;
mod live;

use std::collections::{BTreeMap, VecDeque};
use std::convert::Infallible;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use axum::extract::{DefaultBodyLimit, Path as UrlPath, Query, State};
use axum::http::{header, StatusCode};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use serde_json::{json, Value};
use tokio::sync::Semaphore;

pub use live::{Live, COLUMNS as LIVE_COLUMNS, POINTS as LIVE_POINTS};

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
    /// Bytes the kept runs' results may hold (the oldest are dropped first).
    pub max_kept_bytes: usize,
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
            max_kept_bytes: 256 << 20,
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
        summary: Arc<str>,
        timeseries: Option<Arc<str>>,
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
    fn bytes(&self) -> usize {
        match self {
            RunState::Done {
                summary,
                timeseries,
            } => summary.len() + timeseries.as_ref().map_or(0, |t| t.len()),
            RunState::Failed(e) => e.len(),
            _ => 0,
        }
    }
}

/// A run as its worker and its watchers share it.
struct Run {
    state: RunState,
    live: Arc<LiveRun>,
}

/// What a running run publishes as it goes.
struct LiveRun {
    series: Mutex<Live>,
    /// Set by a cancel: the run stops at its next cycle step.
    cancel: AtomicBool,
}

impl LiveRun {
    fn series(&self) -> MutexGuard<'_, Live> {
        // The series is plain data, consistent after every update.
        self.series.lock().unwrap_or_else(|e| e.into_inner())
    }
}

struct Runs {
    next_id: u64,
    by_id: BTreeMap<u64, Run>,
    /// Finished runs, oldest first.
    finished: VecDeque<u64>,
    /// Bytes held by the finished runs' results.
    kept_bytes: usize,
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
                kept_bytes: 0,
            }),
        })
    }

    fn runs(&self) -> MutexGuard<'_, Runs> {
        // A panic while holding the lock would poison it; the map is still
        // consistent (every update is one insert), so keep serving.
        self.runs.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn set(&self, id: u64, state: RunState) {
        let mut runs = self.runs();
        let Some(run) = runs.by_id.get_mut(&id) else {
            return;
        };
        // A cancelled run stays cancelled.
        if matches!(run.state, RunState::Cancelled) {
            return;
        }
        let finished = state.finished();
        let bytes = if finished {
            state.bytes() + run.live.series().bytes()
        } else {
            0
        };
        run.state = state;
        if finished {
            runs.finished.push_back(id);
            runs.kept_bytes += bytes;
            while runs.finished.len() > self.limits.max_kept
                || (runs.kept_bytes > self.limits.max_kept_bytes && runs.finished.len() > 1)
            {
                let Some(old) = runs.finished.pop_front() else {
                    break;
                };
                if let Some(run) = runs.by_id.remove(&old) {
                    let freed = run.state.bytes() + run.live.series().bytes();
                    runs.kept_bytes = runs.kept_bytes.saturating_sub(freed);
                }
            }
        }
    }
}

/// The page and the API on `state`.
pub fn router(state: Arc<AppState>) -> Router {
    let limit = state.limits.max_body_bytes;
    Router::new()
        .route("/", get(assets::index))
        .route("/assets/{file}", get(assets::file))
        .route("/api/status", get(status))
        .route("/api/vehicles", get(vehicles))
        .route("/api/vehicles/{name}", get(vehicle))
        .route("/api/batteries", get(batteries))
        .route("/api/batteries/{name}", get(battery))
        .route("/api/cycles", get(cycles))
        .route("/api/validate", post(validate))
        .route("/api/scenario", post(scenario_json))
        .route("/api/scenario.toml", post(scenario_toml))
        .route("/api/runs", post(start_run))
        .route("/api/runs/{id}", get(run_state).delete(cancel_run))
        .route("/api/runs/{id}/events", get(run_events))
        .route("/api/runs/{id}/summary.json", get(run_summary))
        .route("/api/runs/{id}/timeseries.csv", get(run_timeseries))
        .route("/api/cases", post(case_study))
        .route("/api/dyno", post(dyno))
        .fallback(|| async {
            error(
                StatusCode::NOT_FOUND,
                "no such path; the page is at / and the API under /api (see docs/web.md)",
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

fn bad_request(message: impl Into<String>) -> Response {
    error(StatusCode::BAD_REQUEST, message)
}

async fn status(State(state): State<Arc<AppState>>) -> Response {
    let runs = state.runs();
    let pending = runs.by_id.values().filter(|r| !r.state.finished()).count();
    Json(json!({
        "pending": pending,
        "kept": runs.finished.len(),
        "kept_bytes": runs.kept_bytes,
        "max_kept_bytes": state.limits.max_kept_bytes,
    }))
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

/// A preset's parameters, keyed as in a vehicle file.
async fn vehicle(UrlPath(name): UrlPath<String>) -> Response {
    match tractive_io::preset(&name) {
        Ok(v) => Json(v).into_response(),
        Err(_) => error(StatusCode::NOT_FOUND, tractive_io::presets::unknown(&name)),
    }
}

async fn batteries() -> Response {
    Json(tractive_io::presets::battery_names().collect::<Vec<_>>()).into_response()
}

/// A battery preset's table (to replace a vehicle's `battery`).
async fn battery(UrlPath(name): UrlPath<String>) -> Response {
    match tractive_io::presets::battery_table(&name) {
        Some(t) => Json(t).into_response(),
        None => error(
            StatusCode::NOT_FOUND,
            tractive_io::presets::unknown_battery(&name),
        ),
    }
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

/// A request body as scenario TOML text: TOML as sent, or JSON of the same
/// shape written as TOML.
fn toml_text(body: &str) -> Result<String, Response> {
    if !body.trim_start().starts_with('{') {
        return Ok(body.to_string());
    }
    let v: Value = serde_json::from_str(body)
        .map_err(|e| bad_request(format!("the body is not valid JSON: {e}")))?;
    let t = tractive_io::scenario::toml_of_json(&v).map_err(bad_request)?;
    toml::to_string(&t).map_err(|e| bad_request(format!("cannot write the scenario as TOML: {e}")))
}

/// The scenario in a request body, loaded and checked against the limits.
fn load(limits: &Limits, body: &str) -> Result<tractive_io::Scenario, Response> {
    load_with_text(limits, body).map(|(sc, _)| sc)
}

/// [`load`], with the scenario's TOML text (as sent, or written from JSON).
fn load_with_text(
    limits: &Limits,
    body: &str,
) -> Result<(tractive_io::Scenario, String), Response> {
    let text = toml_text(body)?;
    let sc = tractive_io::load_str(
        "<request>",
        &text,
        Path::new("."),
        &tractive_io::Overrides::default(),
    )
    .map_err(|e| scenario_error(&e))?;
    check_size(limits, &sc)?;
    Ok((sc, text))
}

/// A scenario within the server's bounds on cycle length and inner steps.
fn check_size(limits: &Limits, sc: &tractive_io::Scenario) -> Result<(), Response> {
    let duration = sc.cycle.duration_s();
    if duration > limits.max_duration_s {
        return Err(bad_request(format!(
            "cycle: {duration} s is longer than this server runs (up to {} s)",
            limits.max_duration_s
        )));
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
                return Err(bad_request(format!(
                    "options.inner_step_ms: {:.0} inner steps is more than this server runs (up to {:.0})",
                    duration / h,
                    limits.max_inner_steps
                )));
            }
        }
    }
    Ok(())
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

/// A scenario (TOML) as the page's JSON: the loaded vehicle in full, the
/// cycle's name, the environment and options as their TOML tables.
async fn scenario_json(State(state): State<Arc<AppState>>, body: String) -> Response {
    let (sc, text) = match load_with_text(&state.limits, &body) {
        Ok(loaded) => loaded,
        Err(r) => return r,
    };
    // The loader has read this text: it parses.
    let table: toml::Table = toml::from_str(&text).unwrap_or_default();
    let section = |key: &str| {
        table
            .get(key)
            .cloned()
            .unwrap_or(toml::Value::Table(Default::default()))
    };
    Json(json!({
        "name": sc.name,
        "description": sc.description,
        "cycle": sc.cycle.name,
        "vehicle": sc.vehicle,
        "environment": section("environment"),
        "options": section("options"),
    }))
    .into_response()
}

/// A scenario (JSON) as TOML text, checked first.
async fn scenario_toml(State(state): State<Arc<AppState>>, body: String) -> Response {
    match load_with_text(&state.limits, &body) {
        Ok((_, text)) => ([(header::CONTENT_TYPE, "application/toml")], text).into_response(),
        Err(r) => r,
    }
}

async fn start_run(State(state): State<Arc<AppState>>, body: String) -> Response {
    let sc = match load(&state.limits, &body) {
        Ok(sc) => sc,
        Err(r) => return r,
    };
    let time = sc.cycle.time_s();
    let (start, end) = (time[0], time[time.len() - 1]);
    let expected_rows = match (sc.options.mode, sc.options.record_interval_s) {
        (tractive_core::dynamic::Mode::Dynamic, Some(r)) => ((end - start) / r) as usize + 1,
        _ => time.len(),
    };
    let live = Arc::new(LiveRun {
        series: Mutex::new(Live::new(start, end, expected_rows)),
        cancel: AtomicBool::new(false),
    });
    let id = {
        let mut runs = state.runs();
        let pending = runs.by_id.values().filter(|r| !r.state.finished()).count();
        if pending >= state.limits.max_pending {
            return error(
                StatusCode::SERVICE_UNAVAILABLE,
                format!("{pending} runs are waiting or running; try again when some have finished"),
            );
        }
        let id = runs.next_id;
        runs.next_id += 1;
        runs.by_id.insert(
            id,
            Run {
                state: RunState::Queued,
                live: live.clone(),
            },
        );
        id
    };
    let worker = state.clone();
    tokio::spawn(async move {
        let Ok(_permit) = worker.permits.acquire().await else {
            return;
        };
        if live.cancel.load(Ordering::Relaxed) {
            return;
        }
        worker.set(id, RunState::Running);
        let watched = live.clone();
        let outcome = tokio::task::spawn_blocking(move || {
            let result = sc.run_watched(&mut |t, ts| {
                watched.series().absorb(t, ts);
                !watched.cancel.load(Ordering::Relaxed)
            });
            if result.is_ok() {
                watched.series().finish();
            }
            result.map(|r| RunState::Done {
                summary: tractive_io::output::summary_json(&r.summary).into(),
                timeseries: r
                    .timeseries
                    .as_ref()
                    .map(|ts| tractive_io::output::timeseries_csv(ts).into()),
            })
        })
        .await;
        let state = match outcome {
            Ok(Ok(done)) => done,
            Ok(Err(tractive_core::SimError::Stopped { .. })) => RunState::Cancelled,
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

/// A run's id from the path (a JSON 400 when it is not a number).
struct RunId(u64);

impl<S: Send + Sync> axum::extract::FromRequestParts<S> for RunId {
    type Rejection = Response;

    async fn from_request_parts(
        parts: &mut axum::http::request::Parts,
        state: &S,
    ) -> Result<Self, Response> {
        let UrlPath(text) = UrlPath::<String>::from_request_parts(parts, state)
            .await
            .map_err(IntoResponse::into_response)?;
        text.parse().map(RunId).map_err(|_| {
            bad_request(format!(
                "run id `{text}`: allowed: the number POST /api/runs answered with"
            ))
        })
    }
}

fn find(state: &AppState, id: u64) -> Result<(RunState, Arc<LiveRun>), Response> {
    state
        .runs()
        .by_id
        .get(&id)
        .map(|r| (r.state.clone(), r.live.clone()))
        .ok_or_else(|| {
            error(
                StatusCode::NOT_FOUND,
                format!(
                    "no run {id} (finished runs are kept until {} newer ones finish)",
                    state.limits.max_kept
                ),
            )
        })
}

/// A finished run's state with its summary as the engine wrote it (parsing
/// it again could move a number by one unit in the last place).
fn done_json(id: u64, summary: &str) -> String {
    format!("{{\"id\":{id},\"state\":\"done\",\"summary\":{summary}}}")
}

fn state_json(id: u64, s: &RunState) -> String {
    match s {
        RunState::Done { summary, .. } => done_json(id, summary),
        RunState::Failed(e) => {
            json!({ "id": id, "state": "failed", "error": { "message": e } }).to_string()
        }
        _ => json!({ "id": id, "state": s.name() }).to_string(),
    }
}

async fn run_state(State(state): State<Arc<AppState>>, RunId(id): RunId) -> Response {
    match find(&state, id) {
        Ok((s, _)) => (
            [(header::CONTENT_TYPE, "application/json")],
            state_json(id, &s),
        )
            .into_response(),
        Err(r) => r,
    }
}

/// A run's progress as server-sent events: `state` (queued, running),
/// `series` (new rows of the thinned plotting series with the progress),
/// then one of `done` (the summary), `failed` or `cancelled`, and the end.
async fn run_events(State(state): State<Arc<AppState>>, RunId(id): RunId) -> Response {
    if let Err(r) = find(&state, id) {
        return r;
    }
    struct Cursor {
        state: Arc<AppState>,
        id: u64,
        sent_rows: usize,
        sent_state: &'static str,
        ended: bool,
    }
    let start = Cursor {
        state,
        id,
        sent_rows: 0,
        sent_state: "",
        ended: false,
    };
    let events = futures_util::stream::unfold(start, |mut c| async move {
        if c.ended {
            return None;
        }
        loop {
            // The state is read before the series: a finished state means
            // every row is already in the series.
            let Ok((s, live)) = find(&c.state, c.id) else {
                c.ended = true;
                let gone = json!({ "id": c.id, "state": "failed",
                    "error": { "message": "the run was dropped from the server" } });
                return Some((
                    Ok::<_, Infallible>(Event::default().event("failed").data(gone.to_string())),
                    c,
                ));
            };
            if s.name() != c.sent_state && !s.finished() {
                c.sent_state = s.name();
                let event = Event::default().event(s.name()).data(state_json(c.id, &s));
                return Some((Ok(event), c));
            }
            let new_rows = {
                let l = live.series();
                (l.rows.len() > c.sent_rows).then(|| {
                    let rows = &l.rows[c.sent_rows..];
                    let data = json!({
                        "columns": l.columns(),
                        "rows": rows,
                        "t_s": l.t_s,
                        "fraction": l.fraction(),
                    });
                    (l.rows.len(), data.to_string())
                })
            };
            if let Some((n, data)) = new_rows {
                c.sent_rows = n;
                return Some((Ok(Event::default().event("series").data(data)), c));
            }
            if s.finished() {
                c.ended = true;
                let event = Event::default().event(s.name()).data(state_json(c.id, &s));
                return Some((Ok(event), c));
            }
            tokio::time::sleep(Duration::from_millis(40)).await;
        }
    });
    Sse::new(events)
        .keep_alive(KeepAlive::default())
        .into_response()
}

/// A finished run's result, or why there is none.
fn result(
    state: &AppState,
    id: u64,
    pick: impl Fn(&str, Option<&str>) -> Option<(String, &'static str)>,
) -> Response {
    match find(state, id) {
        Ok((
            RunState::Done {
                summary,
                timeseries,
            },
            _,
        )) => match pick(&summary, timeseries.as_deref()) {
            Some((body, kind)) => ([(header::CONTENT_TYPE, kind)], body).into_response(),
            None => error(
                StatusCode::NOT_FOUND,
                "the run recorded no time series (options.record_timeseries = false)",
            ),
        },
        Ok((s, _)) => error(StatusCode::CONFLICT, format!("run {id} is {}", s.name())),
        Err(r) => r,
    }
}

async fn run_summary(State(state): State<Arc<AppState>>, RunId(id): RunId) -> Response {
    result(&state, id, |s, _| Some((s.to_string(), "application/json")))
}

async fn run_timeseries(State(state): State<Arc<AppState>>, RunId(id): RunId) -> Response {
    result(&state, id, |_, ts| ts.map(|t| (t.to_string(), "text/csv")))
}

async fn cancel_run(State(state): State<Arc<AppState>>, RunId(id): RunId) -> Response {
    match find(&state, id) {
        Ok((s, _)) if s.finished() => error(
            StatusCode::CONFLICT,
            format!("run {id} is already {}", s.name()),
        ),
        Ok((_, live)) => {
            live.cancel.store(true, Ordering::Relaxed);
            state.set(id, RunState::Cancelled);
            Json(json!({ "id": id, "state": "cancelled" })).into_response()
        }
        Err(r) => r,
    }
}

/// Blocking work (a case study, a profile) under the server's run limit.
async fn blocking<T: Send + 'static>(
    state: &AppState,
    work: impl FnOnce() -> T + Send + 'static,
) -> Result<T, Response> {
    let _permit = state
        .permits
        .acquire()
        .await
        .map_err(|_| error(StatusCode::SERVICE_UNAVAILABLE, "the server is stopping"))?;
    tokio::task::spawn_blocking(work).await.map_err(|e| {
        error(
            StatusCode::INTERNAL_SERVER_ERROR,
            format!("the work stopped: {e}"),
        )
    })
}

/// A case study (TOML, or JSON of the same shape; an empty body: seed 004's
/// five cases) run side by side: its title and rows.
async fn case_study(State(state): State<Arc<AppState>>, body: String) -> Response {
    let study = if body.trim().is_empty() {
        tractive_io::cases::load_str(
            "<example bench>",
            tractive_io::cases::BENCH_EXAMPLE,
            Path::new("."),
        )
    } else {
        match toml_text(&body) {
            Ok(text) => tractive_io::cases::load_str("<request>", &text, Path::new(".")),
            Err(r) => return r,
        }
    };
    let study = match study {
        Ok(s) => s,
        Err(e) => return scenario_error(&e),
    };
    const MAX_CASES: usize = 32;
    if study.cases.len() > MAX_CASES {
        return bad_request(format!(
            "{} cases; this server runs up to {MAX_CASES} at once",
            study.cases.len()
        ));
    }
    for (_, sc) in &study.cases {
        if let Err(r) = check_size(&state.limits, sc) {
            return r;
        }
    }
    let title = study.title().to_string();
    let reference = study.cases[study.reference].0.clone();
    match blocking(&state, move || tractive_io::cases::run(&study)).await {
        Ok(Ok(rows)) => {
            Json(json!({ "title": title, "reference": reference, "rows": rows })).into_response()
        }
        Ok(Err(e)) => bad_request(e),
        Err(r) => r,
    }
}

#[derive(serde::Deserialize)]
struct DynoQuery {
    #[serde(default)]
    bench_inertia_kgm2: f64,
    #[serde(default)]
    format: Option<String>,
}

/// The dynamometer's references for a scenario (`?bench_inertia_kgm2=J`,
/// `&format=csv` for the CSV).
async fn dyno(
    State(state): State<Arc<AppState>>,
    Query(q): Query<DynoQuery>,
    body: String,
) -> Response {
    let sc = match load(&state.limits, &body) {
        Ok(sc) => sc,
        Err(r) => return r,
    };
    let csv = match q.format.as_deref() {
        None | Some("json") => false,
        Some("csv") => true,
        Some(other) => return bad_request(format!("format: `{other}`; allowed: json, csv")),
    };
    let j = q.bench_inertia_kgm2;
    match blocking(&state, move || tractive_io::dyno::profile(&sc, j)).await {
        Ok(Ok(p)) if csv => (
            [(header::CONTENT_TYPE, "text/csv")],
            tractive_io::dyno::csv(&p),
        )
            .into_response(),
        Ok(Ok(p)) => Json(p).into_response(),
        Ok(Err(e)) => bad_request(e),
        Err(r) => r,
    }
}
