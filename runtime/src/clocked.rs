//! Every node's signal under a [`Clock`]: the evaluator for traces with timestamps, and
//! the one explanations read (they need the signals of the sub-formulas, which the
//! optimised evaluator fuses away or frees).
//!
//! One plain pass per node in topological order, with the same arithmetic as
//! [`crate::eval`] (so on a regular trace the values are those of [`crate::evaluate`],
//! which the property tests check) and windows as sliding aggregates over the ranges
//! the clock gives: O(N log N) per node with timestamps, O(N) without.

use std::collections::VecDeque;

use crate::arith;
use crate::clock::Clock;
use crate::eval::bool_value;
use crate::kernels::{self, Agg, MaxAgg, MinAgg};
use crate::program::{NodeId, Op, Program, Window};
use crate::trace::{Trace, TraceError};
use crate::vector;

/// The signal of every node of `program` (index = node id) over `trace`. `clock` must
/// have as many samples as the trace.
pub fn node_signals(
    program: &Program,
    trace: &Trace<'_>,
    clock: &Clock<'_>,
) -> Result<Vec<Vec<f64>>, TraceError> {
    if trace.has_pending() {
        trace.check(program)?;
    }
    let n = trace.len();
    debug_assert_eq!(clock.len(), n);
    let mut out: Vec<Vec<f64>> = Vec::with_capacity(program.nodes.len());
    for op in &program.nodes {
        let v = node(op, &out, trace, clock, n);
        out.push(v);
    }
    Ok(out)
}

/// Each root's signal under `clock` (the robustness of a trace with timestamps).
pub fn evaluate_clocked(
    program: &Program,
    trace: &Trace<'_>,
    clock: &Clock<'_>,
) -> Result<Vec<Vec<f64>>, TraceError> {
    let all = node_signals(program, trace, clock)?;
    Ok(program
        .roots
        .iter()
        .map(|r| all[r.node as usize].clone())
        .collect())
}

fn node(op: &Op, done: &[Vec<f64>], trace: &Trace<'_>, clock: &Clock<'_>, n: usize) -> Vec<f64> {
    let s = |id: &NodeId| done[*id as usize].as_slice();
    let map1 = |a: &NodeId, f: fn(f64) -> f64| s(a).iter().map(|&x| f(x)).collect();
    let map2 = |a: &NodeId, b: &NodeId, f: fn(f64, f64) -> f64| {
        s(a).iter().zip(s(b)).map(|(&x, &y)| f(x, y)).collect()
    };
    match op {
        Op::Const(c) => vec![*c; n],
        Op::Input(c) => trace.column(*c).to_vec(),
        Op::BoolInput(c) => trace.column(*c).iter().map(|&v| bool_value(v)).collect(),
        Op::Neg(a) => map1(a, |x| -x),
        Op::Abs(a) => map1(a, f64::abs),
        Op::Add(a, b) => map2(a, b, arith::add),
        Op::Sub(a, b) => map2(a, b, arith::sub),
        Op::Mul(a, b) => map2(a, b, arith::mul),
        Op::Div(a, b) => map2(a, b, arith::div),
        Op::Min(args) => fold::<MinAgg>(args, done, n),
        Op::Max(args) => fold::<MaxAgg>(args, done, n),
        Op::Norm(args) => {
            let cols: Vec<&[f64]> = args.iter().map(s).collect();
            let mut out = vec![0.0; n];
            vector::norm_rows(&cols, 0..n, &mut out);
            out
        }
        Op::Dot(a, b) => {
            let ca: Vec<&[f64]> = a.iter().map(s).collect();
            let cb: Vec<&[f64]> = b.iter().map(s).collect();
            let mut out = vec![0.0; n];
            vector::dot_rows(&ca, &cb, 0..n, &mut out);
            out
        }
        Op::FirstTime(a) => {
            let t = s(a)
                .iter()
                .position(|&v| v >= 0.0)
                .map_or(f64::INFINITY, |k| clock.tick(k));
            vec![t; n]
        }
        Op::Always(w, a) => windowed::<MinAgg>(s(a), |i| clock.future_range(i, *w)),
        Op::Eventually(w, a) => windowed::<MaxAgg>(s(a), |i| clock.future_range(i, *w)),
        Op::Historically(w, a) => windowed::<MinAgg>(s(a), |i| clock.past_range(i, *w)),
        Op::Once(w, a) => windowed::<MaxAgg>(s(a), |i| clock.past_range(i, *w)),
        Op::Until(hi, a, b) => {
            let mut out = vec![0.0; n];
            kernels::until(s(a), s(b), None, &mut out, &mut Vec::new());
            if hi.is_some() {
                let w = Window::new(0, *hi);
                let reach = windowed::<MaxAgg>(s(b), |i| clock.future_range(i, w));
                for (o, r) in out.iter_mut().zip(reach) {
                    *o = MinAgg::op(*o, r);
                }
            }
            out
        }
        Op::Since(hi, a, b) => {
            let mut out = vec![0.0; n];
            kernels::since(s(a), s(b), None, &mut out, &mut Vec::new());
            if hi.is_some() {
                let w = Window::new(0, *hi);
                let reach = windowed::<MaxAgg>(s(b), |i| clock.past_range(i, w));
                for (o, r) in out.iter_mut().zip(reach) {
                    *o = MinAgg::op(*o, r);
                }
            }
            out
        }
    }
}

fn fold<A: Agg>(args: &[NodeId], done: &[Vec<f64>], n: usize) -> Vec<f64> {
    let mut out = vec![A::ID; n];
    for a in args {
        for (o, &v) in out.iter_mut().zip(&done[*a as usize]) {
            *o = A::op(*o, v);
        }
    }
    out
}

/// `out[i] = agg x[range(i)]` (the identity where the range is `None`), for ranges
/// whose ends never decrease with i: a monotone deque, O(N) plus the ranges' cost.
fn windowed<A: Agg>(x: &[f64], range: impl Fn(usize) -> Option<(usize, usize)>) -> Vec<f64> {
    let n = x.len();
    let mut out = vec![A::ID; n];
    let mut q: VecDeque<usize> = VecDeque::new();
    let mut next = 0;
    for (i, o) in out.iter_mut().enumerate() {
        let Some((a, b)) = range(i) else { continue };
        while next <= b {
            // A sample at least as good as the ones before it outlives them in every
            // later window, so they can never be the aggregate again.
            while q.back().is_some_and(|&k| A::op(x[k], x[next]) == x[next]) {
                q.pop_back();
            }
            q.push_back(next);
            next += 1;
        }
        while q.front().is_some_and(|&k| k < a) {
            q.pop_front();
        }
        if let Some(&k) = q.front() {
            *o = x[k];
        }
    }
    out
}
