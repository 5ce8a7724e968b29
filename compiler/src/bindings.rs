//! Signal bindings: computing a task's signals from environment observations, sample
//! by sample (vectorised over a whole episode). The Python adapters extract the
//! observation fields; this module applies the bindings the checker typed.
//!
//! Values are stored as one column per component (structure of arrays); `norm` and
//! `dot` go through nalgebra (`stlc_runtime::vector`).

use crate::hir::{ArithOp, Binding, Cmp, Formula, Task, Term};
use crate::types::Ty;

/// A value over T samples: one column per component (1 for scalars and booleans).
#[derive(Debug, Clone, PartialEq)]
pub struct Columns(pub Vec<Vec<f64>>);

/// Why signals could not be computed from the given observations.
#[derive(Debug, Clone, PartialEq)]
pub enum BindingError {
    MissingField(String),
    Shape {
        field: String,
        expected: usize,
        found: usize,
    },
    Length {
        field: String,
        expected: usize,
        found: usize,
    },
    NotFinite {
        field: String,
        index: usize,
    },
}

impl std::fmt::Display for BindingError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BindingError::MissingField(n) => write!(f, "observation field `{n}` is missing"),
            BindingError::Shape {
                field,
                expected,
                found,
            } => {
                write!(f, "observation field `{field}` has {found} components, the schema says {expected}")
            }
            BindingError::Length {
                field,
                expected,
                found,
            } => {
                write!(
                    f,
                    "observation field `{field}` has {found} samples, the others have {expected}"
                )
            }
            BindingError::NotFinite { field, index } => {
                write!(
                    f,
                    "observation field `{field}` is not finite at sample {index}"
                )
            }
        }
    }
}

impl std::error::Error for BindingError {}

/// The observation fields each signal binding reads, by field name (what an adapter
/// must extract).
pub fn fields_read(task: &Task) -> Vec<String> {
    fields_read_by(&task.signals, &task.env.schema)
}

/// [`fields_read`] for signals not yet assembled into a task (the checker's default
/// reward inputs).
pub fn fields_read_by(
    signals: &[crate::hir::Signal],
    schema: &crate::envs::EnvSchema,
) -> Vec<String> {
    fn term(t: &Term, out: &mut Vec<usize>) {
        match t {
            Term::Obs(i) => out.push(*i),
            Term::Index(a, _) | Term::Neg(a) | Term::Abs(a) | Term::Norm(a) => term(a, out),
            Term::Arith(_, a, b) | Term::Dot(a, b) => {
                term(a, out);
                term(b, out);
            }
            Term::Min(v) | Term::Max(v) => v.iter().for_each(|t| term(t, out)),
            Term::FirstTime(f) => formula(f, out),
            Term::Const(_) | Term::Signal(_) => {}
        }
    }
    fn formula(f: &Formula, out: &mut Vec<usize>) {
        match f {
            Formula::BoolObs(i) => out.push(*i),
            Formula::Pred(_, a, b) => {
                term(a, out);
                term(b, out);
            }
            Formula::Not(a) | Formula::Temporal(_, _, a) => formula(a, out),
            Formula::And(v) | Formula::Or(v) => v.iter().for_each(|g| formula(g, out)),
            Formula::Implies(a, b) | Formula::TemporalBinary(_, _, a, b) => {
                formula(a, out);
                formula(b, out);
            }
            Formula::Const(_) | Formula::BoolSignal(_) => {}
        }
    }
    let mut ids = Vec::new();
    for s in signals {
        match &s.binding {
            Binding::Term(t) => term(t, &mut ids),
            Binding::Condition(f) => formula(f, &mut ids),
            Binding::External => {}
        }
    }
    let mut seen = std::collections::HashSet::new();
    ids.into_iter()
        .filter(|i| seen.insert(*i))
        .map(|i| schema.fields[i].name.clone())
        .collect()
}

/// How many columns a value of type `ty` takes (its components; 1 for scalars and booleans).
pub fn width(ty: Ty) -> usize {
    match ty {
        Ty::Vec(n) => n,
        _ => 1,
    }
}

/// Every signal of the task over T samples, in declaration order. `field(name)` returns
/// an observation field's columns (only the fields [`fields_read`] lists are asked for).
pub fn compute_signals<'a>(
    task: &Task,
    mut field: impl FnMut(&str) -> Option<&'a Columns>,
) -> Result<Vec<Columns>, BindingError> {
    let schema = &task.env.schema;
    let mut obs: Vec<Option<&Columns>> = vec![None; schema.fields.len()];
    let mut len: Option<(usize, String)> = None;
    for name in fields_read(task) {
        let i = schema
            .fields
            .iter()
            .position(|f| f.name == name)
            .expect("field of the schema");
        let cols = field(&name).ok_or_else(|| BindingError::MissingField(name.clone()))?;
        let expected = width(schema.fields[i].ty);
        if cols.0.len() != expected {
            return Err(BindingError::Shape {
                field: name,
                expected,
                found: cols.0.len(),
            });
        }
        let n = cols.0.first().map_or(0, Vec::len);
        if let Some((l, _)) = &len {
            if *l != n {
                return Err(BindingError::Length {
                    field: name,
                    expected: *l,
                    found: n,
                });
            }
        }
        for c in &cols.0 {
            if let Some(index) = stlc_runtime::trace::first_non_finite(c) {
                return Err(BindingError::NotFinite { field: name, index });
            }
        }
        len = Some((n, name));
        obs[i] = Some(cols);
    }
    let n = len.map_or(0, |l| l.0);
    let mut signals: Vec<Columns> = Vec::with_capacity(task.signals.len());
    for s in &task.signals {
        let value = match &s.binding {
            Binding::Term(t) => term(t, &obs, &signals, n),
            Binding::Condition(f) => {
                let rho = formula(f, &obs, &signals, n);
                Columns(vec![rho
                    .into_iter()
                    .map(|r| f64::from(u8::from(r >= 0.0)))
                    .collect()])
            }
            Binding::External => Columns(vec![vec![0.0; n]; width(s.ty)]),
        };
        signals.push(value);
    }
    Ok(signals)
}

fn term(t: &Term, obs: &[Option<&Columns>], sig: &[Columns], n: usize) -> Columns {
    let map2 = |a: Columns, b: Columns, f: &dyn Fn(f64, f64) -> f64| -> Columns {
        let (a, b) = (a.0, b.0);
        let pairs: Vec<(&Vec<f64>, &Vec<f64>)> = match (a.len(), b.len()) {
            (x, y) if x == y => a.iter().zip(b.iter()).collect(),
            (1, _) => b.iter().map(|c| (&a[0], c)).collect(),
            _ => a.iter().map(|c| (c, &b[0])).collect(),
        };
        Columns(
            pairs
                .into_iter()
                .map(|(x, y)| x.iter().zip(y).map(|(u, v)| f(*u, *v)).collect())
                .collect(),
        )
    };
    match t {
        Term::Const(c) => Columns(vec![vec![*c; n]]),
        Term::Obs(i) => obs[*i]
            .cloned()
            .unwrap_or_else(|| Columns(vec![vec![0.0; n]])),
        Term::Signal(i) => sig[*i].clone(),
        Term::Index(a, k) => {
            let mut v = term(a, obs, sig, n);
            Columns(vec![std::mem::take(&mut v.0[*k])])
        }
        Term::Neg(a) => Columns(
            term(a, obs, sig, n)
                .0
                .into_iter()
                .map(|c| c.into_iter().map(|v| -v).collect())
                .collect(),
        ),
        Term::Abs(a) => Columns(
            term(a, obs, sig, n)
                .0
                .into_iter()
                .map(|c| c.into_iter().map(f64::abs).collect())
                .collect(),
        ),
        Term::Arith(op, a, b) => {
            let (x, y) = (term(a, obs, sig, n), term(b, obs, sig, n));
            match op {
                ArithOp::Add => map2(x, y, &|u, v| u + v),
                ArithOp::Sub => map2(x, y, &|u, v| u - v),
                ArithOp::Mul => map2(x, y, &|u, v| u * v),
                ArithOp::Div => map2(x, y, &|u, v| u / v),
            }
        }
        Term::Min(v) | Term::Max(v) => {
            let is_min = matches!(t, Term::Min(_));
            let mut acc = vec![
                if is_min {
                    f64::INFINITY
                } else {
                    f64::NEG_INFINITY
                };
                n
            ];
            for x in v {
                let c = term(x, obs, sig, n);
                for (a, b) in acc.iter_mut().zip(&c.0[0]) {
                    *a = if is_min { a.min(*b) } else { a.max(*b) };
                }
            }
            Columns(vec![acc])
        }
        Term::Norm(a) => {
            let c = term(a, obs, sig, n);
            let cols: Vec<&[f64]> = c.0.iter().map(|v| v.as_slice()).collect();
            let mut out = vec![0.0; n];
            stlc_runtime::vector::norm_rows(&cols, 0..n, &mut out);
            Columns(vec![out])
        }
        Term::Dot(a, b) => {
            let (x, y) = (term(a, obs, sig, n), term(b, obs, sig, n));
            let xs: Vec<&[f64]> = x.0.iter().map(|v| v.as_slice()).collect();
            let ys: Vec<&[f64]> = y.0.iter().map(|v| v.as_slice()).collect();
            let mut out = vec![0.0; n];
            stlc_runtime::vector::dot_rows(&xs, &ys, 0..n, &mut out);
            Columns(vec![out])
        }
        // Bindings have no temporal operators (the checker rejects `first_time` there).
        Term::FirstTime(_) => Columns(vec![vec![f64::NAN; n]]),
    }
}

/// Per-sample robustness of a condition (no temporal operators in bindings).
fn formula(f: &Formula, obs: &[Option<&Columns>], sig: &[Columns], n: usize) -> Vec<f64> {
    let bool_col = |c: &Columns| -> Vec<f64> {
        c.0[0]
            .iter()
            .map(|&v| {
                if v != 0.0 {
                    f64::INFINITY
                } else {
                    f64::NEG_INFINITY
                }
            })
            .collect()
    };
    match f {
        Formula::Const(b) => vec![if *b { f64::INFINITY } else { f64::NEG_INFINITY }; n],
        Formula::Pred(cmp, a, b) => {
            let (x, y) = (
                term(a, obs, sig, n).0.remove(0),
                term(b, obs, sig, n).0.remove(0),
            );
            x.iter()
                .zip(&y)
                .map(|(u, v)| match cmp {
                    Cmp::Gt | Cmp::Ge => u - v,
                    Cmp::Lt | Cmp::Le => v - u,
                })
                .collect()
        }
        Formula::BoolObs(i) => obs[*i]
            .map(bool_col)
            .unwrap_or_else(|| vec![f64::NEG_INFINITY; n]),
        Formula::BoolSignal(i) => bool_col(&sig[*i]),
        Formula::Not(a) => formula(a, obs, sig, n).into_iter().map(|v| -v).collect(),
        Formula::And(v) | Formula::Or(v) => {
            let is_and = matches!(f, Formula::And(_));
            let mut acc = vec![
                if is_and {
                    f64::INFINITY
                } else {
                    f64::NEG_INFINITY
                };
                n
            ];
            for g in v {
                for (a, b) in acc.iter_mut().zip(formula(g, obs, sig, n)) {
                    *a = if is_and { a.min(b) } else { a.max(b) };
                }
            }
            acc
        }
        Formula::Implies(a, b) => formula(a, obs, sig, n)
            .into_iter()
            .zip(formula(b, obs, sig, n))
            .map(|(x, y)| (-x).max(y))
            .collect(),
        Formula::Temporal(..) | Formula::TemporalBinary(..) => vec![f64::NAN; n],
    }
}
