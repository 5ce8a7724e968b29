//! How serious a diagnostic is. Its own module so that the code table (`codes`), which
//! gives every code its severity, and the diagnostics, which carry a code, do not import
//! each other.

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Severity {
    Warning,
    Error,
}

impl Severity {
    pub fn as_str(self) -> &'static str {
        match self {
            Severity::Warning => "warning",
            Severity::Error => "error",
        }
    }
}
