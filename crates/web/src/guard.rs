//! Who may use the server, and what a request may carry (the threat model
//! is in docs/web.md).
//!
//! - The `Host` must be the address the server is bound to (127.0.0.1,
//!   localhost or [::1], with its port): a page whose own name was made to
//!   resolve to 127.0.0.1 (DNS rebinding) is refused.
//! - A request from another web page (an `Origin` other than the server's
//!   own) is refused, whatever its method.
//! - Every `/api` request carries the process's token (header
//!   `X-Tractive-Token`, or `?token=` where a browser cannot set headers, as
//!   for an event stream). The page the server serves carries it; another
//!   page cannot read it.
//! - A body comes as `application/json` or `application/toml` (never
//!   `text/plain`, the type a cross-site form may send without asking),
//!   at most `max_body_bytes`, within a time limit, as UTF-8.
//!
//! Every refusal is the API's JSON error.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use axum::body::Bytes;
use axum::extract::{FromRequest, Request, State};
use axum::http::{header, Method, StatusCode};
use axum::middleware::Next;
use axum::response::Response;

use crate::{error, AppState};

/// The header a script passes the token in.
pub const TOKEN_HEADER: &str = "x-tractive-token";
/// The header the page names its tab in (the queue is fair between them).
pub const CLIENT_HEADER: &str = "x-tractive-client";

/// What requests must match.
#[derive(Debug, Clone)]
pub struct Gate {
    hosts: Vec<String>,
    origins: Vec<String>,
    token: String,
}

impl Gate {
    /// For a server bound to `addr` with `token`.
    pub fn new(addr: SocketAddr, token: String) -> Gate {
        let port = addr.port();
        let names = ["127.0.0.1".to_string(), "localhost".into(), "[::1]".into()];
        Gate {
            hosts: names.iter().map(|n| format!("{n}:{port}")).collect(),
            origins: names.iter().map(|n| format!("http://{n}:{port}")).collect(),
            token,
        }
    }

    pub fn token(&self) -> &str {
        &self.token
    }
}

/// A token of 128 random bits from the operating system, as hex.
pub fn new_token() -> Result<String, String> {
    let mut bytes = [0u8; 16];
    getrandom::fill(&mut bytes).map_err(|e| format!("no random numbers for the token: {e}"))?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// Equal without a timing that tells how much of it matched.
fn same(a: &str, b: &str) -> bool {
    a.len() == b.len()
        && a.bytes()
            .zip(b.bytes())
            .fold(0u8, |acc, (x, y)| acc | (x ^ y))
            == 0
}

/// The `token=` of a query string.
fn query_token(query: Option<&str>) -> Option<&str> {
    query?
        .split('&')
        .find_map(|pair| pair.strip_prefix("token="))
}

/// The checks above, before any handler runs.
pub async fn guard(State(state): State<Arc<AppState>>, req: Request, next: Next) -> Response {
    let gate = &state.gate;
    let headers = req.headers();
    let host = headers
        .get(header::HOST)
        .and_then(|h| h.to_str().ok())
        .map(str::to_ascii_lowercase);
    match host {
        Some(h) if gate.hosts.contains(&h) => {}
        other => {
            return error(
                StatusCode::FORBIDDEN,
                format!(
                    "Host {}: this server answers requests to its own address only ({}); a page reaching it under another name is refused",
                    other.map_or("missing".to_string(), |h| format!("`{h}`")),
                    gate.hosts[0]
                ),
            )
        }
    }
    if let Some(origin) = headers.get(header::ORIGIN) {
        let ok = origin
            .to_str()
            .is_ok_and(|o| gate.origins.iter().any(|g| g.eq_ignore_ascii_case(o)));
        if !ok {
            return error(
                StatusCode::FORBIDDEN,
                "a request from another web page (its Origin is not this server's) is refused",
            );
        }
    }
    if req.uri().path().starts_with("/api/") {
        let given = headers
            .get(TOKEN_HEADER)
            .and_then(|t| t.to_str().ok())
            .or_else(|| query_token(req.uri().query()));
        if !given.is_some_and(|t| same(t, &gate.token)) {
            return error(
                StatusCode::FORBIDDEN,
                format!(
                    "the API needs this server's token: the page it serves carries it; a script passes the token `tractive serve` printed in the {TOKEN_HEADER} header (or ?token=)"
                ),
            );
        }
    }
    if req.method() == Method::POST {
        let kind = headers
            .get(header::CONTENT_TYPE)
            .and_then(|c| c.to_str().ok())
            .map(|c| {
                c.split(';')
                    .next()
                    .unwrap_or("")
                    .trim()
                    .to_ascii_lowercase()
            });
        if !matches!(
            kind.as_deref(),
            Some("application/json") | Some("application/toml")
        ) {
            return error(
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                format!(
                    "Content-Type {}: a body is application/json or application/toml",
                    kind.map_or("missing".to_string(), |k| format!("`{k}`"))
                ),
            );
        }
    }
    next.run(req).await
}

/// The longest a client may take to send a body.
const BODY_TIME: Duration = Duration::from_secs(30);

/// A request body as text: within the body limit and [`BODY_TIME`], UTF-8;
/// otherwise the API's JSON error (413, 408, 400 with the byte's place).
pub struct Text(pub String);

impl<S: Send + Sync> FromRequest<S> for Text {
    type Rejection = Response;

    async fn from_request(req: Request, state: &S) -> Result<Self, Response> {
        let bytes = match tokio::time::timeout(BODY_TIME, Bytes::from_request(req, state)).await {
            Err(_) => {
                return Err(error(
                    StatusCode::REQUEST_TIMEOUT,
                    format!(
                        "the body took longer than {} s to arrive",
                        BODY_TIME.as_secs()
                    ),
                ))
            }
            Ok(Err(rejection)) => {
                let status = rejection.status();
                let message = if status == StatusCode::PAYLOAD_TOO_LARGE {
                    "the body is larger than this server accepts (see docs/web.md for the limit)"
                        .to_string()
                } else {
                    rejection.body_text()
                };
                return Err(error(status, message));
            }
            Ok(Ok(bytes)) => bytes,
        };
        tractive_io::files::utf8("the body", bytes.to_vec())
            .map(Text)
            .map_err(|e| error(StatusCode::BAD_REQUEST, e.to_string()))
    }
}

/// The client a request comes from, for the queue's fairness: the page's
/// tab (its `X-Tractive-Client`), else one shared name.
pub fn client_of(headers: &axum::http::HeaderMap) -> String {
    headers
        .get(CLIENT_HEADER)
        .and_then(|c| c.to_str().ok())
        .filter(|c| !c.is_empty() && c.len() <= 64)
        .unwrap_or("anonymous")
        .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_are_random_and_compared_whole() {
        let (a, b) = (new_token().unwrap(), new_token().unwrap());
        assert_eq!(a.len(), 32);
        assert_ne!(a, b);
        assert!(same(&a, &a.clone()));
        assert!(!same(&a, &b) && !same(&a, &a[..31]));
        assert_eq!(query_token(Some("x=1&token=abc")), Some("abc"));
        assert_eq!(query_token(None), None);
    }
}
