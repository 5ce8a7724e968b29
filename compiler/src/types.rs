//! The types of the task language.

use std::fmt;

/// Most components of a vector signal, wherever vectors come from (task files, trace
/// files, Python arrays): the environments' widest observation is 7.
pub const MAX_VECTOR_WIDTH: usize = 64;

/// The type of an expression or a signal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Ty {
    /// A real number per sample.
    Scalar,
    /// A vector of reals per sample (`vec3`).
    Vec(usize),
    /// A boolean per sample; as a formula, ⊤ where true and ⊥ where false.
    Bool,
    /// A time quantity, counted in samples (`first_time(φ)`, `2.5s`).
    Time,
    /// Something with robustness: a comparison or a formula built from them.
    Formula,
    /// Only as option values.
    Str,
    /// The expression had an error that was already reported; silences follow-ups.
    Error,
}

impl Ty {
    /// Parses a written type name.
    pub fn parse(name: &str) -> Option<Ty> {
        match name {
            "scalar" => Some(Ty::Scalar),
            "bool" => Some(Ty::Bool),
            "time" => Some(Ty::Time),
            _ => {
                // As the lexer reads a width: digits, no sign, no leading zero (`vec03`).
                let digits = name.strip_prefix("vec")?;
                if digits.starts_with('0') || !digits.bytes().all(|b| b.is_ascii_digit()) {
                    return None;
                }
                let n: usize = digits.parse().ok()?;
                (1..=MAX_VECTOR_WIDTH).contains(&n).then_some(Ty::Vec(n))
            }
        }
    }

    pub fn is_error(self) -> bool {
        self == Ty::Error
    }

    /// Numeric per sample (can stand in arithmetic).
    pub fn is_numeric(self) -> bool {
        matches!(self, Ty::Scalar | Ty::Vec(_) | Ty::Time)
    }
}

impl fmt::Display for Ty {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Ty::Scalar => f.write_str("scalar"),
            Ty::Vec(n) => write!(f, "vec{n}"),
            Ty::Bool => f.write_str("bool"),
            Ty::Time => f.write_str("time"),
            Ty::Formula => f.write_str("formula"),
            Ty::Str => f.write_str("string"),
            Ty::Error => f.write_str("{error}"),
        }
    }
}
