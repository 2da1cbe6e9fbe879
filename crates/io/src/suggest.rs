//! "Did you mean" hints for names typed by a user.

/// Names among `candidates` close to `typed` (Jaro-Winkler above `threshold`, or containing it).
pub fn similar<'a>(
    typed: &str,
    candidates: impl Iterator<Item = &'a str>,
    threshold: f64,
) -> Vec<&'a str> {
    let key = typed.trim().to_ascii_lowercase();
    candidates
        .filter(|c| {
            strsim::jaro_winkler(c, &key) > threshold || (!key.is_empty() && c.contains(&key))
        })
        .collect()
}

/// "did you mean `a` or `b`?" when some candidates are close, else `otherwise`.
pub fn hint<'a>(
    typed: &str,
    candidates: impl Iterator<Item = &'a str>,
    threshold: f64,
    otherwise: impl FnOnce() -> String,
) -> String {
    let close = similar(typed, candidates, threshold);
    if close.is_empty() {
        otherwise()
    } else {
        let names: Vec<String> = close.iter().map(|c| format!("`{c}`")).collect();
        format!("did you mean {}?", names.join(" or "))
    }
}
