//! Input traces: one contiguous f64 column per program input, validated once.

use std::fmt;

use crate::program::{InputKind, Program};

/// A validated trace, borrowing its columns (no copy).
#[derive(Debug, Clone)]
pub struct Trace<'a> {
    columns: Vec<&'a [f64]>,
    len: usize,
}

/// Why a trace cannot be evaluated. Every variant names the signal.
#[derive(Debug, Clone, PartialEq)]
pub enum TraceError {
    Empty,
    Missing {
        signal: String,
    },
    Length {
        signal: String,
        expected: usize,
        found: usize,
    },
    NotFinite {
        signal: String,
        index: usize,
        value: f64,
    },
    Columns {
        expected: usize,
        found: usize,
    },
}

impl fmt::Display for TraceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TraceError::Empty => write!(
                f,
                "the trace is empty: robustness needs at least one sample"
            ),
            TraceError::Missing { signal } => {
                write!(f, "signal `{signal}` is missing from the trace")
            }
            TraceError::Length {
                signal,
                expected,
                found,
            } => write!(
                f,
                "signal `{signal}` has {found} samples, but the other signals have {expected}"
            ),
            TraceError::NotFinite {
                signal,
                index,
                value,
            } => {
                write!(
                    f,
                    "signal `{signal}` is {value} at sample {index}; values must be finite numbers"
                )
            }
            TraceError::Columns { expected, found } => {
                write!(f, "expected {expected} input columns, found {found}")
            }
        }
    }
}

impl std::error::Error for TraceError {}

/// The index of the first NaN or ±∞.
pub fn first_non_finite(col: &[f64]) -> Option<usize> {
    const BLOCK: usize = 256;
    for (b, chunk) in col.chunks(BLOCK).enumerate() {
        if !chunk.iter().fold(true, |ok, v| ok & v.is_finite()) {
            return chunk
                .iter()
                .position(|v| !v.is_finite())
                .map(|i| b * BLOCK + i);
        }
    }
    None
}

impl<'a> Trace<'a> {
    /// Columns in the order of `program.inputs`.
    pub fn new(program: &Program, columns: Vec<&'a [f64]>) -> Result<Trace<'a>, TraceError> {
        if columns.len() != program.inputs.len() {
            return Err(TraceError::Columns {
                expected: program.inputs.len(),
                found: columns.len(),
            });
        }
        let len = columns.first().map_or(0, |c| c.len());
        for (input, col) in program.inputs.iter().zip(&columns) {
            if col.len() != len {
                return Err(TraceError::Length {
                    signal: input.name.clone(),
                    expected: len,
                    found: col.len(),
                });
            }
            // Booleans may be given as 0/1; they must still be numbers. The check runs in
            // blocks without an early exit so it vectorises; only a failing block is
            // searched for the index.
            if let Some(index) = first_non_finite(col) {
                if input.kind == InputKind::Real || col[index].is_nan() {
                    return Err(TraceError::NotFinite {
                        signal: input.name.clone(),
                        index,
                        value: col[index],
                    });
                }
            }
        }
        if len == 0 && !program.inputs.is_empty() {
            return Err(TraceError::Empty);
        }
        Ok(Trace { columns, len })
    }

    /// Looks each input up by name (`x`, `v[0]`).
    pub fn from_lookup(
        program: &Program,
        mut lookup: impl FnMut(&str) -> Option<&'a [f64]>,
    ) -> Result<Trace<'a>, TraceError> {
        let mut cols = Vec::with_capacity(program.inputs.len());
        for input in &program.inputs {
            match lookup(&input.name) {
                Some(c) => cols.push(c),
                None => {
                    return Err(TraceError::Missing {
                        signal: input.name.clone(),
                    })
                }
            }
        }
        Trace::new(program, cols)
    }

    /// A trace of `len` samples for a program without inputs.
    pub fn empty_columns(len: usize) -> Trace<'a> {
        Trace {
            columns: vec![],
            len,
        }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn column(&self, i: u32) -> &'a [f64] {
        self.columns[i as usize]
    }
}
