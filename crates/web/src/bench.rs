//! The page as the bench's HMI (seed 004's touch panel): the panel's
//! scenario run live through the road-load loop, on the virtual bench in
//! this process or, only when the user started the server with
//! `--bench-target`, on that bench; its progress streamed (the newest
//! reading, the link's health, the loop's lateness, a thinned log for the
//! plots), a stop that ramps the load down, and at the end the log, the
//! summary and the figures beside the offline run of the same scenario.
//!
//! One session runs at a time (one shaft). A request can choose only the
//! virtual bench or the one bench the command line named: no request
//! reaches an address the user did not give.

use std::convert::Infallible;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use axum::extract::{Path as UrlPath, RawQuery, State};
use axum::http::{header, StatusCode};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde_json::{json, Value};
use tractive_bench::compare::{self, Figure};
use tractive_bench::control::{self, BenchRun, InertiaFrom, LoopConfig, Pace, Tick, COLUMNS};
use tractive_bench::link::{Link, LocalLink, Target};
use tractive_bench::settings::BenchSettings;
use tractive_bench::virtual_bench::{VirtualBench, VirtualBenchParams};

use crate::guard::Text;
use crate::query::Query;
use crate::{bad_request, check_size, error, load, AppState, Loaded};

/// About this many rows of a session's log reach the page.
pub const POINTS: usize = 2000;

/// A log row's bytes while the run goes ([`COLUMNS`] as f64).
const ROW_BYTES: usize = COLUMNS.len() * 8;

/// The bench side of the server: the bench the command line named, if
/// any, and the latest session.
pub(crate) struct Bench {
    target: Option<Target>,
    session: Mutex<Option<Arc<Session>>>,
}

impl Bench {
    pub(crate) fn new(target: Option<Target>) -> Self {
        Bench {
            target,
            session: Mutex::new(None),
        }
    }

    /// Stop a running session and wait for its ramp and stop to go out
    /// (at most a few seconds: the ramp is 0.5 s, a lost link ends sooner).
    pub(crate) async fn stop_and_wait(&self) {
        let Some(session) = self.session().clone() else {
            return;
        };
        session.stop.store(true, Ordering::Relaxed);
        for _ in 0..250 {
            if session.view().end.is_some() {
                return;
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }

    /// The 409 a new session gets while one runs.
    fn running(&self) -> Option<Response> {
        Self::refuse_while_running(&self.session())
    }

    fn refuse_while_running(slot: &Option<Arc<Session>>) -> Option<Response> {
        slot.as_ref().filter(|s| s.view().end.is_none()).map(|s| {
            error(
                StatusCode::CONFLICT,
                format!(
                    "bench session {} is running; stop it (DELETE /api/bench/{}) or let it finish first",
                    s.id, s.id
                ),
            )
        })
    }

    fn session(&self) -> MutexGuard<'_, Option<Arc<Session>>> {
        // One assignment per update: consistent after a panic too.
        self.session.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// One live run.
struct Session {
    id: u64,
    /// What it runs, for the page: vehicle, cycle, bench, rate, pace.
    about: Value,
    /// Set by the page's Stop: the loop ramps the load down and stops.
    stop: AtomicBool,
    view: Mutex<View>,
}

impl Session {
    fn view(&self) -> MutexGuard<'_, View> {
        // Plain data, consistent after every update.
        self.view.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// What the loop has published.
struct View {
    /// Every `stride`-th row of the log (and the newest at the end).
    rows: Vec<[f64; 13]>,
    stride: usize,
    /// The newest period's report.
    latest: Option<Latest>,
    /// The worst lateness over the last second of periods, and the one
    /// being gathered, s.
    late_max_s: f64,
    late_gathering_s: f64,
    window: usize,
    end: Option<End>,
}

#[derive(Clone, Copy)]
struct Latest {
    row: [f64; 13],
    done: usize,
    of: usize,
    missed_deadlines: usize,
    heard_s: f64,
    energy_out_j: f64,
    energy_in_j: f64,
}

enum End {
    Done {
        run: Arc<BenchRun>,
        /// The figures beside the offline run's, or why there is no offline run.
        comparison: Result<Vec<Figure>, String>,
    },
    Failed(String),
}

impl View {
    fn absorb(&mut self, t: &Tick<'_>) {
        if (t.done - 1) % self.stride == 0 {
            self.rows.push(*t.row);
        }
        self.late_gathering_s = self.late_gathering_s.max(t.late_s);
        if t.done % self.window == 0 {
            self.late_max_s = self.late_gathering_s;
            self.late_gathering_s = 0.0;
        }
        self.latest = Some(Latest {
            row: *t.row,
            done: t.done,
            of: t.of,
            missed_deadlines: t.missed_deadlines,
            heard_s: t.heard_s,
            energy_out_j: t.energy_out_j,
            energy_in_j: t.energy_in_j,
        });
    }

    fn state(&self) -> &'static str {
        match &self.end {
            None => "running",
            Some(End::Done { .. }) => "done",
            Some(End::Failed(_)) => "failed",
        }
    }
}

/// The session's settings from the query: `target` (`virtual` or
/// `hardware`) and the bench's settings by the CLI's names
/// ([`BenchSettings::KEYS`]).
struct Settings {
    config: LoopConfig,
    bench: OnBench,
}

/// Which bench a session runs on.
enum OnBench {
    /// The virtual bench in this process, with its hardware's settings.
    Virtual(VirtualBenchParams),
    /// The bench the command line named.
    Hardware,
}

/// The largest seed a query's number carries exactly (2^53).
const MAX_SEED: f64 = 9_007_199_254_740_992.0;

impl Settings {
    fn parse(raw: Option<&str>, sc: &tractive_io::Scenario) -> Result<Settings, Response> {
        let mut keys = vec!["target"];
        keys.extend(BenchSettings::KEYS);
        let q = Query::parse(raw, &keys)?;
        let hardware = q.choice("target", &["virtual", "hardware"])? == Some("hardware");
        let settings = BenchSettings {
            rate_hz: q.number("rate_hz", "Hz")?,
            pace: q.choice("pace", &Pace::NAMES)?.and_then(control::named),
            inertia: q
                .choice("inertia", &InertiaFrom::NAMES)?
                .and_then(control::named),
            bench_inertia_kgm2: q.number("bench_inertia_kgm2", "kg m^2")?,
            max_torque_nm: q.number("max_torque_nm", "N m")?,
            max_speed_rpm: q.number("max_speed_rpm", "rpm")?,
            stale_ms: q.number("stale_ms", "ms")?,
            speed_noise_rpm: q.number("speed_noise_rpm", "rpm")?,
            torque_noise_nm: q.number("torque_noise_nm", "N m")?,
            delay_ms: q.number("delay_ms", "ms")?,
            seed: match q.number("seed", "a whole number")? {
                None => None,
                Some(s) if (0.0..=MAX_SEED).contains(&s) && s.fract() == 0.0 => Some(s as u64),
                Some(s) => {
                    return Err(bad_request(format!(
                        "seed: {s}; allowed: a whole number from 0 to {MAX_SEED}"
                    )))
                }
            },
        };
        let invalid = |e: tractive_bench::BenchError| bad_request(e.to_string());
        let config = settings.loop_config(sc).map_err(invalid)?;
        let bench = if hardware {
            OnBench::Hardware
        } else {
            OnBench::Virtual(
                settings
                    .virtual_bench(config.bench_inertia_kg_m2)
                    .map_err(invalid)?,
            )
        };
        Ok(Settings { config, bench })
    }
}

/// `GET /api/bench`: the benches a session may run on, and the latest
/// session's state.
pub(crate) async fn status(State(state): State<Arc<AppState>>) -> Response {
    let session = state.bench.session().clone();
    Json(json!({
        "targets": targets(&state),
        "session": session.map(|s| state_json(&s)),
    }))
    .into_response()
}

fn targets(state: &AppState) -> Value {
    let mut t =
        vec![json!({ "target": "virtual", "label": "the virtual bench (in this process)" })];
    if let Some(hw) = &state.bench.target {
        t.push(json!({ "target": "hardware", "label": format!("the bench at {hw} (tractive serve --bench-target)") }));
    }
    Value::Array(t)
}

fn state_json(s: &Session) -> Value {
    let v = s.view();
    let mut j = json!({ "id": s.id, "state": v.state(), "about": s.about });
    match &v.end {
        Some(End::Done { run, comparison }) => {
            j["summary"] = json!(run.summary);
            match comparison {
                Ok(c) => j["comparison"] = json!(c),
                Err(e) => j["comparison_error"] = json!(e),
            }
        }
        Some(End::Failed(e)) => j["error"] = json!({ "message": e }),
        None => {}
    }
    j
}

/// `POST /api/bench?SETTINGS` with the panel's scenario: start a session.
pub(crate) async fn start(
    State(state): State<Arc<AppState>>,
    RawQuery(query): RawQuery,
    Text(body): Text,
) -> Response {
    let Loaded { sc, .. } = match load(&state, body).await {
        Ok(loaded) => loaded,
        Err(r) => return r,
    };
    let settings = match Settings::parse(query.as_deref(), &sc) {
        Ok(s) => s,
        Err(r) => return r,
    };
    // The offline run at the end is within the server's bounds, and so is
    // the log the loop keeps.
    if let Err(r) = check_size(&state.limits, &sc) {
        return r;
    }
    let ticks = (sc.cycle.duration_s() * settings.config.rate_hz).ceil() + 1.0;
    if ticks * ROW_BYTES as f64 > state.limits.max_run_bytes as f64 {
        return bad_request(format!(
            "rate_hz: {} Hz over {:.0} s logs {ticks:.0} rows ({:.0} MB), more than this server keeps for one run ({} MB); lower the rate or run `tractive bench run`",
            settings.config.rate_hz,
            sc.cycle.duration_s(),
            ticks * ROW_BYTES as f64 / 1e6,
            state.limits.max_run_bytes / 1_000_000
        ));
    }
    // One shaft: a running session is refused before a second link to its
    // bench is opened (checked again below, where the new one takes the slot).
    if let Some(r) = state.bench.running() {
        return r;
    }
    let (link, bench_label): (Box<dyn Link + Send>, String) = match &settings.bench {
        OnBench::Hardware => {
            let Some(target) = state.bench.target.clone() else {
                return bad_request(
                    "target: hardware needs the server started with --bench-target HOST:PORT; allowed here: virtual",
                );
            };
            if settings.config.pace == Pace::Lockstep {
                return bad_request(
                    "pace: lockstep is for the virtual bench; a real bench runs in real_time",
                );
            }
            let label = target.to_string();
            // Connecting is quick (UDP) or bounded by the lost-link time (Modbus).
            let config = settings.config.clone();
            match tokio::task::spawn_blocking(move || target.connect(&config)).await {
                Ok(Ok(link)) => (link, label),
                Ok(Err(e)) => return bad_request(e.to_string()),
                Err(e) => {
                    return error(
                        StatusCode::INTERNAL_SERVER_ERROR,
                        format!("connecting stopped: {e}"),
                    )
                }
            }
        }
        OnBench::Virtual(params) => match VirtualBench::new(&sc, params) {
            Ok(b) => (Box::new(LocalLink::new(b)), "virtual bench".to_string()),
            Err(e) => return bad_request(e.to_string()),
        },
    };
    let config = settings.config;
    let session = {
        let mut slot = state.bench.session();
        if let Some(r) = Bench::refuse_while_running(&slot) {
            return r;
        }
        let id = slot.as_ref().map_or(1, |s| s.id + 1);
        let session = Arc::new(Session {
            id,
            about: json!({
                "vehicle": sc.vehicle.name,
                "cycle": sc.cycle.name,
                "bench": bench_label,
                "rate_hz": config.rate_hz,
                "pace": config.pace,
                "inertia_from": config.inertia_from,
                "duration_s": sc.cycle.duration_s(),
                "columns": COLUMNS,
            }),
            stop: AtomicBool::new(false),
            view: Mutex::new(View {
                rows: Vec::new(),
                stride: (ticks as usize).div_ceil(POINTS).max(1),
                latest: None,
                late_max_s: 0.0,
                late_gathering_s: 0.0,
                window: (config.rate_hz.round() as usize).max(1),
                end: None,
            }),
        });
        *slot = Some(session.clone());
        session
    };
    let (id, about) = (session.id, session.about.clone());
    // Its own thread: the loop sleeps to its deadlines for the cycle's
    // whole length and must not wait behind the queue's runs.
    let worker = session.clone();
    let spawned = std::thread::Builder::new()
        .name(format!("bench-{id}"))
        .spawn(move || drive(&worker, &sc, &config, link));
    if let Err(e) = spawned {
        let why = format!("cannot start the bench's thread: {e}");
        // Ended, so that the next Start is not refused as "running".
        session.view().end = Some(End::Failed(why.clone()));
        return error(StatusCode::SERVICE_UNAVAILABLE, why);
    }
    (
        StatusCode::ACCEPTED,
        Json(json!({ "id": id, "state": "running", "about": about })),
    )
        .into_response()
}

/// The session's loop, then the offline run beside it.
fn drive(
    session: &Session,
    sc: &tractive_io::Scenario,
    config: &LoopConfig,
    mut link: Box<dyn Link + Send>,
) {
    let result = control::run_watched(link.as_mut(), sc, config, Some(&session.stop), &mut |t| {
        session.view().absorb(t)
    });
    let end = match result {
        Ok(run) => {
            let comparison = compare::offline(sc)
                .map(|offline| compare::compare(&run.summary, &offline))
                .map_err(|e| e.to_string());
            End::Done {
                run: Arc::new(run),
                comparison,
            }
        }
        Err(e) => End::Failed(e.to_string()),
    };
    let mut view = session.view();
    // The newest row closes the plotted log.
    if let Some(last) = view.latest.map(|l| l.row) {
        if view.rows.last().map(|r| r[0]) != Some(last[0]) {
            view.rows.push(last);
        }
    }
    view.end = Some(end);
}

/// The session `id` names (the latest one only is kept).
fn find(state: &AppState, id: &str) -> Result<Arc<Session>, Response> {
    let session = state.bench.session().clone();
    match (session, id.parse::<u64>()) {
        (Some(s), Ok(n)) if s.id == n => Ok(s),
        (Some(s), _) => Err(error(
            StatusCode::NOT_FOUND,
            format!(
                "no bench session `{id}`; the server keeps the latest, {}",
                s.id
            ),
        )),
        (None, _) => Err(error(
            StatusCode::NOT_FOUND,
            format!("no bench session `{id}`; none has run"),
        )),
    }
}

/// `DELETE /api/bench/{id}`: stop the session (the load ramps to zero).
pub(crate) async fn stop(
    State(state): State<Arc<AppState>>,
    UrlPath(id): UrlPath<String>,
) -> Response {
    match find(&state, &id) {
        Ok(s) if s.view().end.is_some() => error(
            StatusCode::CONFLICT,
            format!("bench session {} has already ended", s.id),
        ),
        Ok(s) => {
            s.stop.store(true, Ordering::Relaxed);
            Json(json!({ "id": s.id, "state": "stopping" })).into_response()
        }
        Err(r) => r,
    }
}

/// How often the event stream reports, s: ten times a second is what a
/// person reads; the log's rows come thinned.
const REPORT_EVERY: Duration = Duration::from_millis(100);

/// `GET /api/bench/{id}/events`: `tick` (the newest reading and the link's
/// health, with the new rows of the thinned log) about ten times a second,
/// then `done` (the summary and the comparison) or `failed`, and the end.
pub(crate) async fn events(
    State(state): State<Arc<AppState>>,
    UrlPath(id): UrlPath<String>,
) -> Response {
    let session = match find(&state, &id) {
        Ok(s) => s,
        Err(r) => return r,
    };
    struct Cursor {
        session: Arc<Session>,
        sent_rows: usize,
        sent_done: usize,
        ended: bool,
    }
    let start = Cursor {
        session,
        sent_rows: 0,
        sent_done: 0,
        ended: false,
    };
    let stream = futures_util::stream::unfold(start, |mut c| async move {
        if c.ended {
            return None;
        }
        loop {
            // Copied out under the lock, formatted after it: the loop takes
            // that lock every period.
            let (tick, finished) = {
                let v = c.session.view();
                let finished = v.end.is_some();
                let tick = v
                    .latest
                    .filter(|l| l.done > c.sent_done || (finished && v.rows.len() > c.sent_rows))
                    .map(|l| (l, v.late_max_s, v.rows[c.sent_rows..].to_vec()));
                (tick, finished)
            };
            if let Some((l, late_max_s, rows)) = tick {
                let data = json!({
                    "done": l.done,
                    "of": l.of,
                    "fraction": l.done as f64 / l.of.max(1) as f64,
                    "latest": l.row,
                    "heard_ms": l.heard_s * 1e3,
                    "late_max_ms": late_max_s * 1e3,
                    "missed_deadlines": l.missed_deadlines,
                    "energy_out_j": l.energy_out_j,
                    "energy_in_j": l.energy_in_j,
                    "rows": rows,
                })
                .to_string();
                c.sent_rows += rows.len();
                c.sent_done = l.done;
                return Some((
                    Ok::<_, Infallible>(Event::default().event("tick").data(data)),
                    c,
                ));
            }
            if finished {
                c.ended = true;
                let s = state_json(&c.session);
                let name = if s["state"] == "done" {
                    "done"
                } else {
                    "failed"
                };
                return Some((Ok(Event::default().event(name).data(s.to_string())), c));
            }
            tokio::time::sleep(REPORT_EVERY).await;
        }
    });
    Sse::new(stream)
        .keep_alive(KeepAlive::default())
        .into_response()
}

/// A finished session's run, or why there is none.
fn finished(state: &AppState, id: &str) -> Result<(Arc<BenchRun>, Value), Response> {
    let s = find(state, id)?;
    let run = match &s.view().end {
        Some(End::Done { run, .. }) => run.clone(),
        Some(End::Failed(e)) => {
            return Err(error(
                StatusCode::CONFLICT,
                format!("bench session {} failed: {e}", s.id),
            ))
        }
        None => {
            return Err(error(
                StatusCode::CONFLICT,
                format!("bench session {} is running", s.id),
            ))
        }
    };
    Ok((run, state_json(&s)))
}

/// `GET /api/bench/{id}/log.csv`: the whole log, [`COLUMNS`].
pub(crate) async fn log_csv(
    State(state): State<Arc<AppState>>,
    UrlPath(id): UrlPath<String>,
) -> Response {
    let run = match finished(&state, &id) {
        Ok((run, _)) => run,
        Err(r) => return r,
    };
    // Up to the run budget's rows: formatted on the blocking pool.
    match tokio::task::spawn_blocking(move || control::csv(&run)).await {
        Ok(csv) => ([(header::CONTENT_TYPE, "text/csv")], csv).into_response(),
        Err(e) => error(
            StatusCode::INTERNAL_SERVER_ERROR,
            format!("the log's CSV stopped: {e}"),
        ),
    }
}

/// `GET /api/bench/{id}/summary.json`: what it ran, the summary and the
/// comparison with the offline run.
pub(crate) async fn summary_json(
    State(state): State<Arc<AppState>>,
    UrlPath(id): UrlPath<String>,
) -> Response {
    match finished(&state, &id) {
        Ok((_, s)) => Json(s).into_response(),
        Err(r) => r,
    }
}
