//! A request's query string as settings: `key=value` pairs, each key once
//! and among those the endpoint takes (the token may travel here too), its
//! values numbers or one of a few words. Every refusal names the key and
//! what is allowed.

use axum::response::Response;

use crate::bad_request;

/// The pairs of a checked query.
pub(crate) struct Query<'a> {
    pairs: Vec<(&'a str, &'a str)>,
}

impl<'a> Query<'a> {
    /// `raw`'s pairs, every key among `allowed` and given once.
    pub(crate) fn parse(raw: Option<&'a str>, allowed: &[&str]) -> Result<Self, Response> {
        let mut pairs: Vec<(&str, &str)> = Vec::new();
        for pair in raw.unwrap_or("").split('&').filter(|p| !p.is_empty()) {
            let (key, value) = pair.split_once('=').unwrap_or((pair, ""));
            if pairs.iter().any(|(k, _)| *k == key) {
                return Err(bad_request(format!("`{key}` is given twice")));
            }
            if key != "token" && !allowed.contains(&key) {
                return Err(bad_request(format!(
                    "unknown query key `{key}`; allowed: {}",
                    allowed.join(", ")
                )));
            }
            pairs.push((key, value));
        }
        Ok(Query { pairs })
    }

    fn get(&self, key: &str) -> Option<&'a str> {
        self.pairs.iter().find(|(k, _)| *k == key).map(|(_, v)| *v)
    }

    /// The number `key` gives (in `unit`), if given; a finite one.
    pub(crate) fn number(&self, key: &str, unit: &str) -> Result<Option<f64>, Response> {
        let Some(value) = self.get(key) else {
            return Ok(None);
        };
        match value.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(Some(x)),
            _ => Err(bad_request(format!(
                "{key}: `{value}` is not a number ({unit})"
            ))),
        }
    }

    /// Which of `allowed` `key` names, if given.
    pub(crate) fn choice(
        &self,
        key: &str,
        allowed: &[&'static str],
    ) -> Result<Option<&'static str>, Response> {
        let Some(value) = self.get(key) else {
            return Ok(None);
        };
        match allowed.iter().find(|a| **a == value) {
            Some(a) => Ok(Some(*a)),
            None => Err(bad_request(format!(
                "{key}: `{value}`; allowed: {}",
                allowed.join(", ")
            ))),
        }
    }
}
