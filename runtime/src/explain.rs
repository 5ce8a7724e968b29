//! Why a spec has the robustness it has: the sub-formula and the sample that decide it.
//!
//! Min/max robustness is always one of its operands' values, never a blend, so the value
//! of a spec at t = 0 can be traced down the formula: a conjunction takes it from one
//! conjunct, `always[a,b]` from one sample of its window, an until from one sample of its
//! left or right side. Following that operand (the first one, in formula and time order,
//! when several tie) from the root down to an atomic predicate gives the *critical
//! predicate* and *critical sample*: the predicate's robustness there is the spec's
//! robustness, exactly (negated once per negation the path crosses). The rest of the
//! trace could change as long as that one value does not move, and the spec's robustness
//! would not either.
//!
//! The descent reads every node's signal ([`crate::clocked::node_signals`]) and the
//! windows of the same [`Clock`] the values were computed with.

use crate::arith;
use crate::clock::Clock;
use crate::clocked::node_signals;
use crate::kernels::{Agg, MinAgg};
use crate::program::{NodeId, Op, Program, Window};
use crate::trace::{Trace, TraceError};

/// One node on the path from a spec's root to its critical predicate, and the sample at
/// which its value is the one the node above it takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    pub node: NodeId,
    pub sample: usize,
    /// The node's value there.
    pub value: f64,
}

/// What the path ends in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cause {
    /// An atomic predicate (a comparison, a boolean signal, a constant); its value at the
    /// last step is the spec's robustness (negated when `negated`).
    Predicate,
    /// A temporal operator whose window holds no sample of the trace (it ends, or starts,
    /// too soon): its value is the empty aggregate, +∞ for always and −∞ for eventually.
    EmptyWindow,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Explanation {
    /// The spec (root) index and name.
    pub root: usize,
    pub spec: String,
    /// ρ(φ, τ, 0).
    pub robustness: f64,
    /// From the root (at sample 0) down to the critical node; never empty.
    pub path: Vec<Step>,
    pub cause: Cause,
    /// An odd number of negations lies on the path: the predicate's value is −ρ.
    pub negated: bool,
}

impl Explanation {
    /// The critical node and sample (the last step of the path).
    pub fn critical(&self) -> Step {
        *self.path.last().expect("a path has at least the root")
    }
}

/// Every root's explanation, from every node's signal under `clock`.
pub fn explain_signals(
    program: &Program,
    signals: &[Vec<f64>],
    clock: &Clock<'_>,
) -> Vec<Explanation> {
    program
        .roots
        .iter()
        .enumerate()
        .map(|(r, root)| {
            let mut e = Explanation {
                root: r,
                spec: root.name.clone(),
                robustness: signals[root.node as usize]
                    .first()
                    .copied()
                    .unwrap_or(f64::NAN),
                path: Vec::new(),
                cause: Cause::Predicate,
                negated: false,
            };
            descend(program, signals, clock, root.node, &mut e);
            e
        })
        .collect()
}

/// Every spec's explanation on `trace`.
pub fn explain(
    program: &Program,
    trace: &Trace<'_>,
    clock: &Clock<'_>,
) -> Result<(Vec<Explanation>, Vec<Vec<f64>>), TraceError> {
    let signals = node_signals(program, trace, clock)?;
    Ok((explain_signals(program, &signals, clock), signals))
}

/// Nodes whose value is taken from one of their operands' values (at some sample), and
/// negations of them.
fn selects(program: &Program, id: NodeId) -> bool {
    match &program.nodes[id as usize] {
        Op::Min(_)
        | Op::Max(_)
        | Op::Always(..)
        | Op::Eventually(..)
        | Op::Historically(..)
        | Op::Once(..)
        | Op::Until(..)
        | Op::Since(..) => true,
        Op::Neg(a) => selects(program, *a),
        _ => false,
    }
}

/// The first sample of `range` where `x` has the value `v`.
fn first_equal(x: &[f64], range: (usize, usize), v: f64) -> Option<usize> {
    (range.0..=range.1).find(|&k| x[k] == v)
}

fn descend(
    program: &Program,
    sig: &[Vec<f64>],
    clock: &Clock<'_>,
    root: NodeId,
    e: &mut Explanation,
) {
    let (mut node, mut k) = (root, 0usize);
    let Some(&first) = sig[root as usize].first() else {
        return;
    };
    let mut value = first;
    loop {
        e.path.push(Step {
            node,
            sample: k,
            value,
        });
        let op = &program.nodes[node as usize];
        let at = |id: NodeId| sig[id as usize].as_slice();
        let next: Option<(NodeId, usize)> = match op {
            Op::Min(args) | Op::Max(args) => {
                args.iter().find(|&&c| at(c)[k] == value).map(|&c| (c, k))
            }
            Op::Always(w, a) | Op::Eventually(w, a) => match clock.future_range(k, *w) {
                None => {
                    e.cause = Cause::EmptyWindow;
                    return;
                }
                Some(r) => first_equal(at(*a), r, value).map(|j| (*a, j)),
            },
            Op::Historically(w, a) | Op::Once(w, a) => match clock.past_range(k, *w) {
                None => {
                    e.cause = Cause::EmptyWindow;
                    return;
                }
                // Latest first: the sample closest to now decides, as for since.
                Some((lo, hi)) => (lo..=hi)
                    .rev()
                    .find(|&j| at(*a)[j] == value)
                    .map(|j| (*a, j)),
            },
            Op::Until(hi, a, b) => {
                clock
                    .future_range(k, Window::new(0, *hi))
                    .and_then(|(_, last)| {
                        // max over t' of min(ψ(t'), min φ[k, t')): the first t' that gives it.
                        deciding_step(at(*a), at(*b), value, k, k..=last)
                            .map(|(left, t)| (if left { *a } else { *b }, t))
                    })
            }
            Op::Since(hi, a, b) => {
                clock
                    .past_range(k, Window::new(0, *hi))
                    .and_then(|(first, _)| {
                        // The mirror image of `until`, scanning back from k.
                        deciding_step(at(*a), at(*b), value, k, (first..=k).rev())
                            .map(|(left, t)| (if left { *a } else { *b }, t))
                    })
            }
            // A negated formula (`!(p until q)`, which the compiler cannot push inside):
            // its operand's value is −ρ.
            Op::Neg(a) if selects(program, *a) => {
                e.negated = !e.negated;
                value = -value;
                Some((*a, k))
            }
            // An atomic predicate: a comparison `a − b`, a boolean signal, a constant, or
            // a term compared with 0.
            _ => return,
        };
        match next {
            Some((c, j)) => {
                // Neg set `value` already; every other node passes its value on unchanged.
                debug_assert!(sig[c as usize][j] == value || value.is_nan());
                node = c;
                k = j;
            }
            // Not reached with signals from `node_signals` (the property tests check
            // it); should a value not be found, the path stops at the node, whose value
            // still is the spec's robustness.
            None => return,
        }
    }
}

/// The two sides of a comparison at the critical node, when it is one: `lhs ≥ rhs` with
/// robustness `lhs − rhs` (a predicate `x > 0` whose `− 0` was folded away is `x ≥ 0`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Comparison {
    pub lhs: Option<NodeId>,
    pub rhs: Option<NodeId>,
    pub lhs_value: f64,
    pub rhs_value: f64,
}

/// The sides of the predicate at `node` (a formula position), read at sample `k`.
pub fn comparison(
    program: &Program,
    sig: &[Vec<f64>],
    node: NodeId,
    k: usize,
) -> Option<Comparison> {
    match &program.nodes[node as usize] {
        Op::BoolInput(_) | Op::Const(_) => None,
        Op::Sub(a, b) => Some(Comparison {
            lhs: Some(*a),
            rhs: Some(*b),
            lhs_value: sig[*a as usize][k],
            rhs_value: sig[*b as usize][k],
        }),
        _ => Some(Comparison {
            lhs: Some(node),
            rhs: None,
            lhs_value: sig[node as usize][k],
            rhs_value: 0.0,
        }),
    }
}

/// `lhs − rhs` as the runtime computes it (for tests and callers that check a comparison).
pub fn margin(c: &Comparison) -> f64 {
    arith::sub(c.lhs_value, c.rhs_value)
}

/// The step that decides `until`/`since` at k: scanning `steps` outward from k, the first
/// t' where min(ψ(t'), min of φ over the steps before t') equals `value`. Returns whether
/// φ decides it (`true`, at the step of φ's running minimum) or ψ (`false`, at t').
fn deciding_step(
    phi: &[f64],
    psi: &[f64],
    value: f64,
    k: usize,
    steps: impl Iterator<Item = usize>,
) -> Option<(bool, usize)> {
    let mut run = (f64::INFINITY, k);
    for t in steps {
        if MinAgg::op(run.0, psi[t]) == value {
            return Some(if psi[t] == value {
                (false, t)
            } else {
                (true, run.1)
            });
        }
        if phi[t] < run.0 {
            run = (phi[t], t);
        }
    }
    None
}
