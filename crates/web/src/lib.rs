#![warn(missing_docs)]
//! `tractive serve`: a local HTTP server (bound to 127.0.0.1) serving the
//! page (embedded in the binary, no internet needed) and a JSON API over the
//! engine: the bundled vehicles, batteries and cycles, scenario validation
//! with the CLI's located messages, runs queued fairly between clients with
//! their progress streamed (server-sent events), results, cancellation, case
//! studies and dynamometer profiles.
//!
//! The server reads no file (a scenario names bundled data or carries its
//! own inline) unless started with a data folder, answers only requests to
//! its own address that carry its token and come from no other web page
//! (`guard`), and bounds every request's body, every run's cost before it
//! starts, each client's share of the queue, connections and their idle
//! time; every refusal is a JSON error. The threat model and the endpoints
//! are in docs/web.md.
//!
//! A scenario in a request body is TOML text, or JSON of the same shape
//! (a body starting with `{`), as the page sends it.

mod assets;
mod bench;
mod guard;
mod live;
mod query;
mod queue;

use std::collections::{BTreeMap, VecDeque};
use std::convert::Infallible;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use axum::extract::{DefaultBodyLimit, Path as UrlPath, RawQuery, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use serde_json::{json, Value};
use tractive_io::files::FileAccess;

use guard::{Gate, Text};
pub use guard::{CLIENT_HEADER, TOKEN_HEADER};
pub use live::{Live, COLUMNS as LIVE_COLUMNS, POINTS as LIVE_POINTS};
use query::Query;
use queue::{Cost, Queue};

/// What the server accepts.
#[derive(Debug, Clone)]
pub struct Limits {
    /// The largest request body read, bytes; more get 413.
    pub max_body_bytes: usize,
    /// Jobs at once (runs, case studies, profiles; the rest wait in the queue).
    pub max_concurrent: usize,
    /// Runs queued or running at once; more get 503.
    pub max_pending: usize,
    /// Jobs one client (one page's tab) may have queued or running.
    pub max_pending_per_client: usize,
    /// CPU time one client's queued and running jobs may take, s (estimated).
    pub max_client_cpu_s: f64,
    /// Finished runs kept for download (the oldest are dropped).
    pub max_kept: usize,
    /// Bytes the kept runs' results may hold (the oldest are dropped first);
    /// running jobs' results are held within it too.
    pub max_kept_bytes: usize,
    /// Results one run may hold, bytes (estimated before it starts).
    pub max_run_bytes: usize,
    /// CPU time one run may take, s (estimated before it starts).
    pub max_run_cpu_s: f64,
    /// Longest cycle, s.
    pub max_duration_s: f64,
    /// Most inner steps of a dynamic run.
    pub max_inner_steps: f64,
    /// Connections open at once (the rest are closed as they arrive).
    pub max_connections: usize,
    /// A connection that sends no request (or no whole header) for this
    /// long is closed.
    pub idle_timeout: Duration,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_body_bytes: 1 << 20,
            max_concurrent: std::thread::available_parallelism().map_or(2, |n| n.get()),
            max_pending: 256,
            max_pending_per_client: 32,
            max_client_cpu_s: 600.0,
            max_kept: 512,
            max_kept_bytes: 256 << 20,
            max_run_bytes: 64 << 20,
            max_run_cpu_s: 120.0,
            max_duration_s: 86_400.0,
            max_inner_steps: 2e8,
            max_connections: 512,
            idle_timeout: Duration::from_secs(10),
        }
    }
}

/// How to start the server.
#[derive(Debug, Clone, Default)]
pub struct Config {
    /// Port on 127.0.0.1 (0: any free port).
    pub port: u16,
    /// Bounds on bodies, jobs and connections.
    pub limits: Limits,
    /// A folder whose files scenarios may name (`tractive serve --data-dir`);
    /// without one the server reads no file.
    pub data_dir: Option<PathBuf>,
    /// A bench the page may drive (`tractive serve --bench-target`);
    /// without one, the page drives only the virtual bench in the process.
    pub bench_target: Option<tractive_bench::link::Target>,
}

/// The server, once it listens.
#[derive(Debug, Clone)]
pub struct Ready {
    /// The address it listens on (127.0.0.1 and the port).
    pub addr: SocketAddr,
    /// The token every API request carries (the page has it).
    pub token: String,
}

impl Ready {
    /// The page's address.
    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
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
    queue: Arc<Queue>,
    gate: Gate,
    access: FileAccess,
    bench: bench::Bench,
}

impl AppState {
    /// For a server at `addr` with `token`, reading files as `access`
    /// allows; within a Tokio runtime (its blocking pool runs the jobs).
    /// `bench_target`: a bench the page may drive besides the virtual one.
    pub fn new(
        limits: Limits,
        addr: SocketAddr,
        token: String,
        access: FileAccess,
        bench_target: Option<tractive_bench::link::Target>,
    ) -> Arc<Self> {
        Arc::new(AppState {
            queue: Queue::new(&limits, tokio::runtime::Handle::current()),
            limits,
            runs: Mutex::new(Runs {
                next_id: 1,
                by_id: BTreeMap::new(),
                finished: VecDeque::new(),
                kept_bytes: 0,
            }),
            gate: Gate::new(addr, token),
            access,
            bench: bench::Bench::new(bench_target),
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
        .route("/api/bench", get(bench::status).post(bench::start))
        .route("/api/bench/{id}", axum::routing::delete(bench::stop))
        .route("/api/bench/{id}/events", get(bench::events))
        .route("/api/bench/{id}/log.csv", get(bench::log_csv))
        .route("/api/bench/{id}/summary.json", get(bench::summary_json))
        .fallback(|| async {
            error(
                StatusCode::NOT_FOUND,
                "no such path; the page is at / and the API under /api (see docs/web.md)",
            )
        })
        .method_not_allowed_fallback(|| async {
            error(
                StatusCode::METHOD_NOT_ALLOWED,
                "this path does not take that method (see docs/web.md)",
            )
        })
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            guard::guard,
        ))
        .layer(DefaultBodyLimit::max(limit))
        .with_state(state)
}

/// Why the server could not start.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// The data folder (`--data-dir`) cannot be opened.
    #[error(transparent)]
    DataDir(#[from] tractive_io::files::FileError),
    /// The port cannot be listened on.
    #[error("cannot listen on 127.0.0.1:{port}: {error}")]
    Listen {
        /// The port asked for.
        port: u16,
        /// What the operating system said.
        error: std::io::Error,
    },
    /// No random numbers for the session's token.
    #[error("{0}")]
    Token(String),
}

/// Serve on 127.0.0.1 until the process ends; `ready` gets the address
/// bound and the token.
pub async fn serve(config: Config, ready: impl FnOnce(&Ready)) -> Result<(), ServeError> {
    serve_until(config, ready, std::future::pending()).await
}

/// [`serve`] until `shutdown` completes (the CLI's Ctrl-C); a bench session
/// then running is stopped first, its load ramped to zero, so that leaving
/// the server never leaves a bench loaded.
pub async fn serve_until(
    config: Config,
    ready: impl FnOnce(&Ready),
    shutdown: impl std::future::Future<Output = ()>,
) -> Result<(), ServeError> {
    let port = config.port;
    let access = match &config.data_dir {
        Some(dir) => FileAccess::within(dir)?,
        None => FileAccess::None,
    };
    let listen = |error| ServeError::Listen { port, error };
    let listener = tokio::net::TcpListener::bind(("127.0.0.1", port))
        .await
        .map_err(listen)?;
    let addr = listener.local_addr().map_err(listen)?;
    let token = guard::new_token().map_err(ServeError::Token)?;
    let limits = config.limits.clone();
    let state = AppState::new(
        limits.clone(),
        addr,
        token.clone(),
        access,
        config.bench_target.clone(),
    );
    let app = router(state.clone());
    ready(&Ready { addr, token });
    tokio::select! {
        served = accept(listener, app, &limits) => served,
        () = shutdown => {
            state.bench.stop_and_wait().await;
            Ok(())
        }
    }
}

/// Accept connections: at most `max_connections` at once (more are closed
/// as they arrive), each closed when idle for `idle_timeout`.
async fn accept(
    listener: tokio::net::TcpListener,
    app: Router,
    limits: &Limits,
) -> Result<(), ServeError> {
    use hyper_util::rt::{TokioIo, TokioTimer};
    let open = Arc::new(tokio::sync::Semaphore::new(limits.max_connections.max(1)));
    let idle = limits.idle_timeout;
    loop {
        let stream = match listener.accept().await {
            Ok((stream, _)) => stream,
            // Out of descriptors or a connection reset before it was
            // accepted: wait a moment rather than spin.
            Err(_) => {
                tokio::time::sleep(Duration::from_millis(50)).await;
                continue;
            }
        };
        let Ok(permit) = open.clone().try_acquire_owned() else {
            drop(stream);
            continue;
        };
        let service = hyper_util::service::TowerToHyperService::new(app.clone());
        tokio::spawn(async move {
            // The header timeout also closes a kept-alive connection that
            // sends no next request.
            let _ = hyper::server::conn::http1::Builder::new()
                .timer(TokioTimer::new())
                .header_read_timeout(idle)
                .serve_connection(TokioIo::new(stream), service)
                .await;
            drop(permit);
        });
    }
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
            tractive_io::preset(n).ok().map(|v| {
                let display =
                    tractive_io::presets::display_name(n).unwrap_or_else(|| n.to_string());
                json!({ "name": n, "display_name": display, "description": v.description })
            })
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
            let display = tractive_io::cycles::display_name(n).unwrap_or(n);
            Some(json!({ "name": n, "display_name": display, "stats": s }))
        })
        .collect();
    Json(list).into_response()
}

/// A request body read as a scenario document: TOML as sent, or JSON of the
/// same shape (a key given twice is refused, as in TOML), its files read as
/// the server allows.
fn request_document(
    loader: &tractive_io::scenario::Loader,
    body: &str,
) -> Result<tractive_io::scenario::Document, Response> {
    use tractive_io::scenario::Source;
    let label = "<request>";
    let source = if body.trim_start().starts_with('{') {
        Source::Json { label, text: body }
    } else {
        Source::Toml {
            label,
            text: body,
            base_dir: Path::new("."),
        }
    };
    loader.document(source).map_err(|e| scenario_error(&e))
}

/// The longest a body's scenario may take to load (parsing, an inline GPS
/// trace's cleaning).
const LOAD_TIME: Duration = Duration::from_secs(10);

/// Blocking work on the runtime's blocking pool, within [`LOAD_TIME`].
async fn off_workers<T: Send + 'static>(
    work: impl FnOnce() -> Result<T, Response> + Send + 'static,
) -> Result<T, Response> {
    match tokio::time::timeout(LOAD_TIME, tokio::task::spawn_blocking(work)).await {
        Ok(Ok(done)) => done,
        Ok(Err(e)) => Err(error(
            StatusCode::INTERNAL_SERVER_ERROR,
            format!("the loading stopped: {e}"),
        )),
        Err(_) => Err(error(
            StatusCode::REQUEST_TIMEOUT,
            format!(
                "the scenario took longer than {} s to load",
                LOAD_TIME.as_secs()
            ),
        )),
    }
}

/// A scenario from a request body, loaded and costed.
struct Loaded {
    sc: tractive_io::Scenario,
    /// Its TOML text (as sent, or written from JSON).
    text: String,
    cost: Cost,
}

/// Bodies up to this size load on the async worker (tens of microseconds);
/// larger ones (an inline GPS trace to clean) off it, within [`LOAD_TIME`].
const INLINE_LOAD_BYTES: usize = 64 << 10;

/// The scenario in a request body, loaded (reading files only as the
/// server allows) and checked against the limits.
async fn load(state: &Arc<AppState>, body: String) -> Result<Loaded, Response> {
    let (body_len, reads_files) = (body.len(), state.access.reads_files());
    let state = state.clone();
    let work = move || {
        let loader = tractive_io::scenario::Loader {
            access: state.access.clone(),
            ..Default::default()
        };
        let doc = request_document(&loader, &body)?;
        let text = doc.text.clone();
        let sc = loader
            .load_document(doc, &[], None)
            .map_err(|e| scenario_error(&e))?;
        let cost = check_size(&state.limits, &sc)?;
        Ok(Loaded { sc, text, cost })
    };
    // With a data folder a load reads files: always off the workers.
    if body_len <= INLINE_LOAD_BYTES && !reads_files {
        work()
    } else {
        off_workers(work).await
    }
}

/// A scenario within the server's bounds on cycle length and run cost.
fn check_size(limits: &Limits, sc: &tractive_io::Scenario) -> Result<Cost, Response> {
    let duration = sc.cycle.duration_s();
    if duration > limits.max_duration_s {
        return Err(bad_request(format!(
            "cycle: {duration} s is longer than this server runs (up to {} s)",
            limits.max_duration_s
        )));
    }
    Cost::of(sc, limits).map_err(bad_request)
}

async fn validate(State(state): State<Arc<AppState>>, Text(body): Text) -> Response {
    match load(&state, body).await {
        Ok(Loaded { sc, .. }) => Json(
            json!({ "ok": true, "vehicle": sc.vehicle.name, "cycle": sc.cycle.name,
                               "duration_s": sc.cycle.duration_s() }),
        )
        .into_response(),
        Err(r) => r,
    }
}

/// A scenario (TOML) as the page's JSON: the loaded vehicle in full, the
/// cycle's name, the environment and options as their TOML tables.
async fn scenario_json(State(state): State<Arc<AppState>>, Text(body): Text) -> Response {
    let Loaded { sc, text, .. } = match load(&state, body).await {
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
    // A cycle carried inline goes back as it came (the page keeps it);
    // a named one by its name.
    let cycle = match table.get("cycle") {
        Some(inline @ toml::Value::Table(_)) => json!(inline),
        _ => json!(sc.cycle.name),
    };
    Json(json!({
        "name": sc.name,
        "description": sc.description,
        "cycle": cycle,
        "vehicle": sc.vehicle,
        "environment": section("environment"),
        "options": section("options"),
    }))
    .into_response()
}

/// A scenario (JSON) as TOML text, checked first.
async fn scenario_toml(State(state): State<Arc<AppState>>, Text(body): Text) -> Response {
    match load(&state, body).await {
        Ok(Loaded { text, .. }) => {
            ([(header::CONTENT_TYPE, "application/toml")], text).into_response()
        }
        Err(r) => r,
    }
}

async fn start_run(
    State(state): State<Arc<AppState>>,
    headers: HeaderMap,
    Text(body): Text,
) -> Response {
    let Loaded { sc, cost, .. } = match load(&state, body).await {
        Ok(loaded) => loaded,
        Err(r) => return r,
    };
    let time = sc.cycle.time_s();
    let (start, end) = (time[0], time[time.len() - 1]);
    let expected_rows = match (sc.options.mode, sc.options.record_interval_s) {
        (tractive_core::engine::options::Mode::Dynamic, Some(r)) => {
            ((end - start) / r) as usize + 1
        }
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
    let job = move || {
        if live.cancel.load(Ordering::Relaxed) {
            return;
        }
        worker.set(id, RunState::Running);
        let result = sc.run_watched(&mut |t, ts| {
            live.series().absorb(t, ts);
            !live.cancel.load(Ordering::Relaxed)
        });
        if result.is_ok() {
            live.series().finish();
        }
        let state = match result {
            Ok(r) => RunState::Done {
                summary: tractive_io::output::summary_json(&r.summary).into(),
                timeseries: r
                    .timeseries
                    .as_ref()
                    .map(|ts| tractive_io::output::timeseries_csv(ts).into()),
            },
            Err(tractive_core::SimError::Stopped { .. }) => RunState::Cancelled,
            Err(e) => RunState::Failed(e.to_string()),
        };
        worker.set(id, state);
    };
    if let Err(why) = state.queue.submit(&guard::client_of(&headers), cost, job) {
        state.set(id, RunState::Failed(why.clone()));
        return error(StatusCode::SERVICE_UNAVAILABLE, why);
    }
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
                        "start_s": l.start_s,
                        "end_s": l.end_s,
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

/// A job (a case study, a profile) through the queue, for the client
/// `headers` name; its result.
async fn queued<T: Send + 'static>(
    state: &AppState,
    headers: &HeaderMap,
    cost: Cost,
    work: impl FnOnce() -> T + Send + 'static,
) -> Result<T, Response> {
    let (tx, rx) = tokio::sync::oneshot::channel();
    state
        .queue
        .submit(&guard::client_of(headers), cost, move || {
            let _ = tx.send(work());
        })
        .map_err(|why| error(StatusCode::SERVICE_UNAVAILABLE, why))?;
    rx.await
        .map_err(|_| error(StatusCode::INTERNAL_SERVER_ERROR, "the work stopped"))
}

/// A case study (TOML, or JSON of the same shape; an empty body: a bundled
/// one, `?example=bench` (seed 004's five cases, the default) or `roads`)
/// run side by side: its title, rows and each case's run overlaid
/// (`overlays`, at most 600 points a case).
async fn case_study(
    State(state): State<Arc<AppState>>,
    RawQuery(query): RawQuery,
    headers: HeaderMap,
    Text(body): Text,
) -> Response {
    let example = match query.as_deref().unwrap_or("") {
        "" => "bench".to_string(),
        q => match q.strip_prefix("example=") {
            Some(name) if !name.contains('&') => name.to_string(),
            _ => {
                return bad_request(format!(
                    "the only query is `example=NAME` (bench or roads); got `{q}`"
                ))
            }
        },
    };
    let loading = state.clone();
    let study = off_workers(move || {
        let study = if body.trim().is_empty() {
            tractive_studies::cases::load_example(&example)
        } else {
            let loader = tractive_io::scenario::Loader {
                access: loading.access.clone(),
                ..Default::default()
            };
            let doc = request_document(&loader, &body)?;
            tractive_studies::cases::load_str_in(
                &doc.label,
                &doc.text,
                &doc.base_dir,
                &loading.access,
            )
        };
        study.map_err(|e| scenario_error(&e))
    })
    .await;
    let study = match study {
        Ok(s) => s,
        Err(r) => return r,
    };
    const MAX_CASES: usize = 32;
    if study.cases.len() > MAX_CASES {
        return bad_request(format!(
            "{} cases; this server runs up to {MAX_CASES} at once",
            study.cases.len()
        ));
    }
    let mut cost = Cost::default();
    for (_, sc) in &study.cases {
        match check_size(&state.limits, sc) {
            Ok(c) => {
                // Every case's run is held until the overlays are drawn.
                cost.bytes += c.bytes;
                cost.cpu_s += c.cpu_s;
            }
            Err(r) => return r,
        }
    }
    if cost.cpu_s > state.limits.max_run_cpu_s {
        return bad_request(format!(
            "the cases would take about {:.0} s of CPU together; this server runs up to {} s per job",
            cost.cpu_s, state.limits.max_run_cpu_s
        ));
    }
    let title = study.title().to_string();
    let reference = study.cases[study.reference].0.clone();
    match queued(&state, &headers, cost, move || {
        tractive_studies::cases::run_all(&study).map(|(rows, results)| {
            (
                rows,
                tractive_studies::cases::overlays(&study, &results, 600),
            )
        })
    })
    .await
    {
        Ok(Ok((rows, overlays))) => Json(json!({
            "title": title,
            "reference": reference,
            "rows": rows,
            "overlays": overlays,
            "signals": tractive_studies::cases::SIGNALS,
        }))
        .into_response(),
        Ok(Err(e)) => bad_request(e.to_string()),
        Err(r) => r,
    }
}

/// The dynamometer's query: `bench_inertia_kgm2` and `format`, each once.
struct DynoQuery {
    bench_inertia_kgm2: f64,
    csv: bool,
}

impl DynoQuery {
    fn parse(raw: Option<&str>) -> Result<DynoQuery, Response> {
        let q = Query::parse(raw, &["bench_inertia_kgm2", "format"])?;
        Ok(DynoQuery {
            bench_inertia_kgm2: q.number("bench_inertia_kgm2", "kg m^2")?.unwrap_or(0.0),
            csv: q.choice("format", &["json", "csv"])? == Some("csv"),
        })
    }
}

/// The dynamometer's references for a scenario (`?bench_inertia_kgm2=J`,
/// `&format=csv` for the CSV).
async fn dyno(
    State(state): State<Arc<AppState>>,
    RawQuery(query): RawQuery,
    headers: HeaderMap,
    Text(body): Text,
) -> Response {
    let q = match DynoQuery::parse(query.as_deref()) {
        Ok(q) => q,
        Err(r) => return r,
    };
    let Loaded { sc, cost, .. } = match load(&state, body).await {
        Ok(loaded) => loaded,
        Err(r) => return r,
    };
    let j = q.bench_inertia_kgm2;
    match queued(&state, &headers, cost, move || {
        tractive_studies::dyno::profile(&sc, j)
    })
    .await
    {
        Ok(Ok(p)) if q.csv => (
            [(header::CONTENT_TYPE, "text/csv")],
            tractive_studies::dyno::csv(&p),
        )
            .into_response(),
        Ok(Ok(p)) => Json(p).into_response(),
        Ok(Err(e)) => bad_request(e.to_string()),
        Err(r) => r,
    }
}
