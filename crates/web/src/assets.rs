//! The page's files, embedded in the binary: the page works offline. uPlot
//! (MIT) is vendored from npm; `crates/web/ui/vendor.sh` copies it from
//! `node_modules` (the versions in crates/web/ui/package-lock.json) and the
//! browser tests check the copy is that one.

use std::sync::Arc;

use axum::extract::{Path, State};
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};

use crate::AppState;

const INDEX: &str = include_str!("../assets/index.html");

/// (name, content type, bytes).
const FILES: &[(&str, &str, &str)] = &[
    (
        "app.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/app.js"),
    ),
    (
        "app.css",
        "text/css; charset=utf-8",
        include_str!("../assets/app.css"),
    ),
    (
        "uPlot.iife.min.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/vendor/uPlot.iife.min.js"),
    ),
    (
        "uPlot.min.css",
        "text/css; charset=utf-8",
        include_str!("../assets/vendor/uPlot.min.css"),
    ),
];

/// The page, carrying the server's token (another web page cannot read
/// it: no cross-origin read is allowed, and a foreign Host is refused).
pub async fn index(State(state): State<Arc<AppState>>) -> Response {
    (
        [
            (header::CONTENT_TYPE, "text/html; charset=utf-8"),
            (header::CACHE_CONTROL, "no-store"),
        ],
        INDEX.replace("{{token}}", state.gate.token()),
    )
        .into_response()
}

pub async fn file(Path(name): Path<String>) -> Response {
    match FILES.iter().find(|(n, _, _)| *n == name) {
        Some((_, kind, body)) => ([(header::CONTENT_TYPE, *kind)], *body).into_response(),
        None => super::error(StatusCode::NOT_FOUND, format!("no asset `{name}`")),
    }
}
