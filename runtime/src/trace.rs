//! Input traces: one contiguous f64 column per program input, validated once: up front
//! ([`Trace::new`]) or, for the values, by the evaluator's kernels as they read them
//! ([`Trace::deferred`]).

use std::fmt;

use crate::program::{InputKind, Program};

/// A validated trace, borrowing its columns (no copy).
///
/// [`Trace::new`] checks everything up front. [`Trace::deferred`] checks the shape and
/// leaves the finiteness of the real columns to the evaluator
/// ([`crate::eval::try_evaluate`]), which verifies each value as its kernels read it, so
/// the check costs no pass of its own.
#[derive(Debug, Clone)]
pub struct Trace<'a> {
    columns: Vec<&'a [f64]>,
    len: usize,
    /// Columns whose finiteness has not been checked yet.
    pending: Vec<bool>,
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
        let pending = vec![false; columns.len()];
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
        Ok(Trace {
            columns,
            len,
            pending,
        })
    }

    /// Like [`Trace::new`], but the real columns' values are checked for NaN and ±∞ by
    /// the evaluator while it reads them ([`crate::eval::try_evaluate`]), which then
    /// reports exactly the error [`Trace::new`] would have. Column count, lengths, empty
    /// traces and boolean columns are checked here.
    pub fn deferred(program: &Program, columns: Vec<&'a [f64]>) -> Result<Trace<'a>, TraceError> {
        let len = columns.first().map_or(0, |c| c.len());
        let shape_ok = columns.len() == program.inputs.len()
            && columns.iter().all(|c| c.len() == len)
            && (len > 0 || program.inputs.is_empty());
        let bools_ok = program
            .inputs
            .iter()
            .zip(&columns)
            .all(|(i, c)| i.kind == InputKind::Real || c.iter().all(|v| !v.is_nan()));
        if !(shape_ok && bools_ok) {
            // The error, in the order Trace::new finds it.
            return Trace::new(program, columns);
        }
        let pending = program
            .inputs
            .iter()
            .map(|i| i.kind == InputKind::Real)
            .collect();
        Ok(Trace {
            columns,
            len,
            pending,
        })
    }

    /// [`Trace::from_lookup`] with [`Trace::deferred`]'s checks.
    pub fn from_lookup_deferred(
        program: &Program,
        lookup: impl FnMut(&str) -> Option<&'a [f64]>,
    ) -> Result<Trace<'a>, TraceError> {
        let cols = Self::lookup(program, lookup)?;
        Trace::deferred(program, cols)
    }

    /// Whether column `i`'s finiteness is still to be checked.
    pub fn is_pending(&self, i: u32) -> bool {
        self.pending[i as usize]
    }

    /// Whether any column's finiteness is still to be checked.
    pub fn has_pending(&self) -> bool {
        self.pending.iter().any(|&p| p)
    }

    /// The error [`Trace::new`] reports for these columns, if any.
    pub fn check(&self, program: &Program) -> Result<(), TraceError> {
        Trace::new(program, self.columns.clone()).map(|_| ())
    }

    /// Looks each input up by name (`x`, `v[0]`).
    pub fn from_lookup(
        program: &Program,
        lookup: impl FnMut(&str) -> Option<&'a [f64]>,
    ) -> Result<Trace<'a>, TraceError> {
        let cols = Self::lookup(program, lookup)?;
        Trace::new(program, cols)
    }

    fn lookup(
        program: &Program,
        mut lookup: impl FnMut(&str) -> Option<&'a [f64]>,
    ) -> Result<Vec<&'a [f64]>, TraceError> {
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
        Ok(cols)
    }

    /// A trace of `len` samples for a program without inputs.
    pub fn empty_columns(len: usize) -> Trace<'a> {
        Trace {
            columns: vec![],
            len,
            pending: vec![],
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
