//! Literal decoding shared by the grammar actions.

use crate::ast::TimeUnit;

/// Decodes a number token. The lexer's regex guarantees the shape; a value too large
/// for f64 comes back infinite and is reported by the checker with its span.
pub fn number(text: &str) -> f64 {
    text.parse().unwrap_or(f64::NAN)
}

/// Splits `2.5s` / `200ms` into value and unit.
pub fn duration(text: &str) -> (f64, TimeUnit) {
    if let Some(v) = text.strip_suffix("ms") {
        (number(v), TimeUnit::Millis)
    } else {
        (number(text.trim_end_matches('s')), TimeUnit::Seconds)
    }
}

/// Strips the quotes of a string token (strings have no escapes).
pub fn unquote(text: &str) -> &str {
    text.strip_prefix('"')
        .and_then(|t| t.strip_suffix('"'))
        .unwrap_or(text)
}
