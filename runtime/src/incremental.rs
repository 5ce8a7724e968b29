//! Incremental evaluation: the trace grows sample by sample (or chunk by chunk) and each
//! node recomputes only the times a new sample can change. Two users:
//!
//! - [`prefix_robustness`]: p_t = ρ(φ, τ[0..=t], 0) for every t — the value at time 0
//!   of the trace cut after sample t, as reward inference needs it;
//! - [`Monitor`]: an online monitor with `push` / `push_many`.
//!
//! Each node stores its values for the times its parents can read (`need`): a root read
//! only at time 0 needs one value, a bounded future window below it needs the next
//! `hi` samples, and so on. After an extension, node i's values changed from
//! `dirty[i]` on; the rules per operator follow from which samples each value reads
//! (for `G[lo,hi]` the values from `dirty(child) − hi`, for past windows from
//! `dirty(child) + lo`, ...). Unbounded future operators whose values are needed only at
//! a few times keep running aggregates over the part of the child that has settled, so
//! `eventually φ` costs O(1) per sample instead of O(t).

use crate::arith;
use crate::eval::bool_value;
use crate::kernels::{self, Agg, MaxAgg, MinAgg};
use crate::program::{NodeId, Op, Program};
use crate::trace::{Trace, TraceError};
use crate::vector;

const ALL: usize = usize::MAX;

/// Running aggregates of an unbounded future operator at the few times it is needed.
#[derive(Debug, Clone, Default)]
struct Running {
    /// Child samples before this have been absorbed.
    frontier: usize,
    /// Per needed time t: the aggregate (windows) or best-so-far (until) over
    /// `[t + lo, frontier)`.
    acc: Vec<f64>,
    /// Until only: min of φ over `[t, frontier)`.
    pm: Vec<f64>,
}

/// The incremental evaluator. See the module docs.
#[derive(Debug, Clone)]
pub struct Incremental {
    program: Program,
    cols: Vec<Vec<f64>>,
    vals: Vec<Vec<f64>>,
    /// Values of node i are kept for times `< need_end[i]` (`ALL`: every time).
    need_end: Vec<usize>,
    dirty: Vec<usize>,
    running: Vec<Running>,
    first: Vec<f64>,
    len: usize,
    scratch: Vec<f64>,
    until_scratch: Vec<f64>,
    /// Nodes computed only on demand ([`Incremental::materialize`]), not on every
    /// extension: an online monitor defers those with an unbounded future, whose values
    /// all change with every sample and are never final before the trace ends.
    deferred: Vec<bool>,
    /// The deferred nodes are up to date.
    materialized: bool,
}

impl Incremental {
    /// `root_need[r]`: how many leading times of root r the caller reads (`None`: all).
    pub fn new(program: Program, root_need: &[Option<usize>]) -> Incremental {
        let n = program.nodes.len();
        let mut need = vec![0usize; n];
        for (r, k) in program.roots.iter().zip(root_need) {
            let e = k.map_or(ALL, |k| k.max(1));
            need[r.node as usize] = need[r.node as usize].max(e);
        }
        let plus = |e: usize, h: Option<u64>| -> usize {
            match h {
                _ if e == ALL => ALL,
                None => ALL,
                Some(h) => e.saturating_add(usize::try_from(h).unwrap_or(ALL)),
            }
        };
        for i in (0..n).rev() {
            let e = need[i];
            if e == 0 {
                continue;
            }
            let op = &program.nodes[i];
            let child_need = match op {
                Op::FirstTime(_) => ALL,
                Op::Always(w, _) | Op::Eventually(w, _) => plus(e, w.hi),
                Op::Until(hi, _, _) => plus(e, *hi),
                _ => e,
            };
            for c in op.children() {
                need[c as usize] = need[c as usize].max(child_need);
            }
        }
        Incremental {
            cols: vec![Vec::new(); program.inputs.len()],
            vals: vec![Vec::new(); n],
            dirty: vec![0; n],
            running: vec![Running::default(); n],
            first: vec![f64::INFINITY; n],
            need_end: need,
            program,
            len: 0,
            scratch: Vec::new(),
            until_scratch: Vec::new(),
            deferred: vec![false; n],
            materialized: true,
        }
    }

    /// Computes the deferred nodes for the trace so far (one full pass each).
    pub fn materialize(&mut self) {
        if self.materialized {
            return;
        }
        for i in 0..self.program.nodes.len() {
            if self.deferred[i] && self.need_end[i] > 0 {
                self.vals[i].clear();
                self.first[i] = f64::INFINITY;
                self.running[i] = Running::default();
                self.update(i, 0, self.len);
            }
        }
        self.materialized = true;
    }

    pub fn program(&self) -> &Program {
        &self.program
    }

    /// Samples so far.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The current values of node `n` (for the trace so far, windows clipped at its end).
    pub fn values(&self, n: NodeId) -> &[f64] {
        &self.vals[n as usize]
    }

    /// Appends `rows` samples; `chunk[i]` holds the new samples of input i.
    pub fn extend(&mut self, chunk: &[&[f64]]) -> Result<(), TraceError> {
        let inputs = &self.program.inputs;
        if chunk.len() != inputs.len() {
            return Err(TraceError::Columns {
                expected: inputs.len(),
                found: chunk.len(),
            });
        }
        let rows = chunk.first().map_or(0, |c| c.len());
        for (input, col) in inputs.iter().zip(chunk) {
            if col.len() != rows {
                return Err(TraceError::Length {
                    signal: input.name.clone(),
                    expected: rows,
                    found: col.len(),
                });
            }
            if let Some(k) = crate::trace::first_non_finite(col) {
                if input.kind == crate::InputKind::Real || col[k].is_nan() {
                    return Err(TraceError::NotFinite {
                        signal: input.name.clone(),
                        index: self.len + k,
                        value: col[k],
                    });
                }
            }
        }
        self.extend_unchecked(chunk, rows);
        Ok(())
    }

    /// Forgets the first `k` samples (times shift down by k). Only sound when no value at
    /// a time ≥ k will ever be recomputed from samples before k: the caller ([`Monitor`])
    /// keeps the formulas' future and past horizons.
    fn trim(&mut self, k: usize) {
        let k = k.min(self.len);
        if k == 0 {
            return;
        }
        for c in &mut self.cols {
            c.drain(..k);
        }
        for v in &mut self.vals {
            let n = k.min(v.len());
            v.drain(..n);
        }
        for d in &mut self.dirty {
            *d = d.saturating_sub(k);
        }
        self.len -= k;
    }

    /// Appends `rows` samples without a program input (constant formulas).
    pub fn extend_empty(&mut self, rows: usize) {
        self.extend_unchecked(&[], rows);
    }

    fn extend_unchecked(&mut self, chunk: &[&[f64]], rows: usize) {
        if rows == 0 {
            return;
        }
        for (col, new) in self.cols.iter_mut().zip(chunk) {
            col.extend_from_slice(new);
        }
        let old = self.len;
        let new = old + rows;
        self.len = new;
        for i in 0..self.program.nodes.len() {
            if self.need_end[i] == 0 || self.deferred[i] {
                continue;
            }
            self.update(i, old, new);
        }
        if self.deferred.iter().any(|d| *d) {
            self.materialized = false;
        }
    }

    fn update(&mut self, i: usize, old: usize, new: usize) {
        let end = new.min(self.need_end[i]);
        let (left, right) = self.vals.split_at_mut(i);
        let out = &mut right[0];
        let prev = out.len();
        let dirty = &self.dirty;
        let op = &self.program.nodes[i];
        let dc = |c: &NodeId| dirty[*c as usize];
        let d = match op {
            Op::Const(c) => {
                out.resize(end, *c);
                prev.min(end)
            }
            Op::Input(col) | Op::BoolInput(col) => {
                let is_bool = matches!(op, Op::BoolInput(_));
                let src = &self.cols[*col as usize];
                let d = old.min(end);
                out.truncate(d);
                out.extend(
                    src[d..end]
                        .iter()
                        .map(|&v| if is_bool { bool_value(v) } else { v }),
                );
                d
            }
            Op::Neg(a) | Op::Abs(a) => {
                let d = dc(a).min(prev).min(end);
                out.resize(end, 0.0);
                let x = &left[*a as usize];
                let neg = matches!(op, Op::Neg(_));
                for t in d..end {
                    out[t] = if neg { -x[t] } else { x[t].abs() };
                }
                d
            }
            Op::Add(a, b) | Op::Sub(a, b) | Op::Mul(a, b) | Op::Div(a, b) => {
                let d = dc(a).min(dc(b)).min(prev).min(end);
                out.resize(end, 0.0);
                let (x, y) = (&left[*a as usize], &left[*b as usize]);
                for t in d..end {
                    out[t] = match op {
                        Op::Add(..) => arith::add(x[t], y[t]),
                        Op::Sub(..) => arith::sub(x[t], y[t]),
                        Op::Mul(..) => arith::mul(x[t], y[t]),
                        _ => arith::div(x[t], y[t]),
                    };
                }
                d
            }
            Op::Min(args) | Op::Max(args) => {
                let d = args.iter().map(dc).min().unwrap_or(prev).min(prev).min(end);
                out.resize(end, 0.0);
                let is_min = matches!(op, Op::Min(_));
                for t in d..end {
                    let mut acc = if is_min {
                        f64::INFINITY
                    } else {
                        f64::NEG_INFINITY
                    };
                    for a in args {
                        let v = left[*a as usize][t];
                        acc = if is_min {
                            MinAgg::op(acc, v)
                        } else {
                            MaxAgg::op(acc, v)
                        };
                    }
                    out[t] = acc;
                }
                d
            }
            Op::Norm(args) => {
                let d = args.iter().map(dc).min().unwrap_or(prev).min(prev).min(end);
                out.resize(end, 0.0);
                let cols: Vec<&[f64]> = args.iter().map(|a| left[*a as usize].as_slice()).collect();
                vector::norm_rows(&cols, d..end, out);
                d
            }
            Op::Dot(a, b) => {
                let d = a
                    .iter()
                    .chain(b)
                    .map(dc)
                    .min()
                    .unwrap_or(prev)
                    .min(prev)
                    .min(end);
                out.resize(end, 0.0);
                let xs: Vec<&[f64]> = a.iter().map(|c| left[*c as usize].as_slice()).collect();
                let ys: Vec<&[f64]> = b.iter().map(|c| left[*c as usize].as_slice()).collect();
                vector::dot_rows(&xs, &ys, d..end, out);
                d
            }
            Op::FirstTime(a) => {
                let x = &left[*a as usize];
                let k_old = self.first[i];
                // No values yet (first extension, or recomputed from scratch): search all.
                let from = if prev == 0 { 0 } else { dc(a) };
                let k_new = if k_old.is_finite() && (k_old as usize) < from {
                    k_old
                } else {
                    x[from.min(x.len())..]
                        .iter()
                        .position(|&v| v >= 0.0)
                        .map_or(f64::INFINITY, |k| (from + k) as f64)
                };
                self.first[i] = k_new;
                let d = if k_new.to_bits() != k_old.to_bits() {
                    0
                } else {
                    prev.min(end)
                };
                out.resize(end, 0.0);
                out[d..end].fill(k_new);
                d
            }
            Op::Always(w, a) | Op::Eventually(w, a) => {
                let is_min = matches!(op, Op::Always(..));
                let x = &left[*a as usize];
                let lo = to_usize(w.lo);
                match w.hi {
                    Some(hi)
                        if self.need_end[i] == ALL
                            && dc(a) >= old
                            && prev == old
                            && new - old <= 8 =>
                    {
                        // Streaming: only the new samples changed below, so each one
                        // extends the windows that reach it — O(w) per sample, no pass
                        // over a window's worth of values.
                        let hi = to_usize(hi);
                        let id = if is_min { MinAgg::ID } else { MaxAgg::ID };
                        out.resize(end, id);
                        for s in old..new.min(x.len()) {
                            if s < lo {
                                continue;
                            }
                            let v = x[s];
                            let to = (s - lo).min(end.saturating_sub(1));
                            for t in s.saturating_sub(hi)..=to {
                                out[t] = if is_min {
                                    MinAgg::op(out[t], v)
                                } else {
                                    MaxAgg::op(out[t], v)
                                };
                            }
                        }
                        old.saturating_sub(hi).min(end)
                    }
                    Some(hi) => {
                        let hi = to_usize(hi);
                        let d = dc(a).saturating_sub(hi).min(prev).min(end);
                        out.resize(end, 0.0);
                        let slice_end = x.len().min(end.saturating_add(hi));
                        let base = d.saturating_add(lo);
                        let id = if is_min { MinAgg::ID } else { MaxAgg::ID };
                        if base >= slice_end {
                            out[d..end].fill(id);
                        } else {
                            let xs = &x[base..slice_end];
                            self.scratch.clear();
                            self.scratch.resize(xs.len(), 0.0);
                            if is_min {
                                kernels::future_window::<MinAgg, _>(
                                    xs,
                                    0,
                                    Some((hi - lo) as u64),
                                    &mut self.scratch,
                                );
                            } else {
                                kernels::future_window::<MaxAgg, _>(
                                    xs,
                                    0,
                                    Some((hi - lo) as u64),
                                    &mut self.scratch,
                                );
                            }
                            for t in d..end {
                                out[t] = self.scratch.get(t - d).copied().unwrap_or(id);
                            }
                        }
                        d
                    }
                    None => {
                        out.resize(end, 0.0);
                        if self.need_end[i] == ALL {
                            // Needed everywhere: one suffix scan over the whole child.
                            let id = if is_min { MinAgg::ID } else { MaxAgg::ID };
                            let mut acc = id;
                            for s in (0..x.len()).rev() {
                                acc = if is_min {
                                    MinAgg::op(acc, x[s])
                                } else {
                                    MaxAgg::op(acc, x[s])
                                };
                                if s >= lo && s - lo < end {
                                    out[s - lo] = acc;
                                }
                            }
                            for v in out.iter_mut().skip(x.len().saturating_sub(lo)) {
                                *v = id;
                            }
                            0
                        } else {
                            let r = &mut self.running[i];
                            running_window(r, x, dc(a), lo, end, is_min, out);
                            0
                        }
                    }
                }
            }
            Op::Historically(w, a) | Op::Once(w, a) => {
                let is_min = matches!(op, Op::Historically(..));
                let x = &left[*a as usize];
                let lo = to_usize(w.lo);
                let d = dc(a).saturating_add(lo).min(prev).min(end);
                out.resize(end, 0.0);
                let id = if is_min { MinAgg::ID } else { MaxAgg::ID };
                match w.hi {
                    Some(hi) => {
                        let hi = to_usize(hi);
                        let base = d.saturating_sub(hi);
                        let xs = &x[base..end];
                        self.scratch.clear();
                        self.scratch.resize(xs.len(), 0.0);
                        if is_min {
                            kernels::past_window::<MinAgg>(
                                xs,
                                lo as u64,
                                Some(hi as u64),
                                &mut self.scratch,
                            );
                        } else {
                            kernels::past_window::<MaxAgg>(
                                xs,
                                lo as u64,
                                Some(hi as u64),
                                &mut self.scratch,
                            );
                        }
                        out[d..end].copy_from_slice(&self.scratch[d - base..end - base]);
                    }
                    None => {
                        let mut acc = if d == 0 { id } else { out[d - 1] };
                        for t in d..end {
                            if t >= lo {
                                let v = x[t - lo];
                                acc = if is_min {
                                    MinAgg::op(acc, v)
                                } else {
                                    MaxAgg::op(acc, v)
                                };
                            }
                            out[t] = acc;
                        }
                    }
                }
                d
            }
            Op::Until(hi, a, b) => {
                let (x, y) = (&left[*a as usize], &left[*b as usize]);
                match hi {
                    Some(hi) => {
                        let hi = to_usize(*hi);
                        let d = dc(a).min(dc(b)).saturating_sub(hi).min(prev).min(end);
                        out.resize(end, 0.0);
                        let slice_end = x.len().min(y.len()).min(end.saturating_add(hi));
                        if d < slice_end {
                            self.scratch.clear();
                            self.scratch.resize(slice_end - d, 0.0);
                            kernels::until(
                                &x[d..slice_end],
                                &y[d..slice_end],
                                Some(hi as u64),
                                &mut self.scratch,
                                &mut self.until_scratch,
                            );
                            out[d..end].copy_from_slice(&self.scratch[..end - d]);
                        }
                        d
                    }
                    None => {
                        out.resize(end, 0.0);
                        if self.need_end[i] == ALL {
                            let mut u = f64::NEG_INFINITY;
                            for s in (0..x.len()).rev() {
                                u = MaxAgg::op(y[s], MinAgg::op(x[s], u));
                                if s < end {
                                    out[s] = u;
                                }
                            }
                        } else {
                            running_until(&mut self.running[i], x, y, dc(a).min(dc(b)), end, out);
                        }
                        0
                    }
                }
            }
            Op::Since(hi, a, b) => {
                let (x, y) = (&left[*a as usize], &left[*b as usize]);
                let d = dc(a).min(dc(b)).min(prev).min(end);
                out.resize(end, 0.0);
                match hi {
                    Some(hi) => {
                        let hi = to_usize(*hi);
                        let base = d.saturating_sub(hi);
                        if base < end {
                            self.scratch.clear();
                            self.scratch.resize(end - base, 0.0);
                            kernels::since(
                                &x[base..end],
                                &y[base..end],
                                Some(hi as u64),
                                &mut self.scratch,
                                &mut self.until_scratch,
                            );
                            out[d..end].copy_from_slice(&self.scratch[d - base..]);
                        }
                    }
                    None => {
                        let mut s = if d == 0 {
                            f64::NEG_INFINITY
                        } else {
                            out[d - 1]
                        };
                        for t in d..end {
                            s = MaxAgg::op(y[t], MinAgg::op(x[t], s));
                            out[t] = s;
                        }
                    }
                }
                d
            }
        };
        self.dirty[i] = d;
    }
}

fn to_usize(x: u64) -> usize {
    usize::try_from(x).unwrap_or(usize::MAX)
}

/// `out[t] = agg x[t+lo ..]` for t < end, with the part of x before `settled` absorbed
/// once into running aggregates.
fn running_window(
    r: &mut Running,
    x: &[f64],
    settled: usize,
    lo: usize,
    end: usize,
    is_min: bool,
    out: &mut [f64],
) {
    let id = if is_min { MinAgg::ID } else { MaxAgg::ID };
    let op = |a: f64, b: f64| {
        if is_min {
            MinAgg::op(a, b)
        } else {
            MaxAgg::op(a, b)
        }
    };
    let settled = settled.min(x.len());
    if settled < r.frontier || r.acc.len() != end {
        r.frontier = 0;
        r.acc.clear();
        r.acc.resize(end, id);
    }
    for s in r.frontier..settled {
        for t in 0..end.min((s + 1).saturating_sub(lo)) {
            r.acc[t] = op(r.acc[t], x[s]);
        }
    }
    r.frontier = settled;
    for t in 0..end {
        let mut acc = r.acc[t];
        for &v in &x[settled.max(t.saturating_add(lo)).min(x.len())..] {
            acc = op(acc, v);
        }
        out[t] = acc;
    }
}

/// The unbounded until at times t < end, with running (best, prefix-min) pairs over the
/// settled part of the children.
fn running_until(
    r: &mut Running,
    phi: &[f64],
    psi: &[f64],
    settled: usize,
    end: usize,
    out: &mut [f64],
) {
    let settled = settled.min(phi.len()).min(psi.len());
    if settled < r.frontier || r.acc.len() != end {
        r.frontier = 0;
        r.acc.clear();
        r.acc.resize(end, f64::NEG_INFINITY);
        r.pm.clear();
        r.pm.resize(end, f64::INFINITY);
    }
    for s in r.frontier..settled {
        for t in 0..end.min(s + 1) {
            r.acc[t] = MaxAgg::op(r.acc[t], MinAgg::op(psi[s], r.pm[t]));
            r.pm[t] = MinAgg::op(r.pm[t], phi[s]);
        }
    }
    r.frontier = settled;
    let n = phi.len().min(psi.len());
    for t in 0..end {
        let (mut best, mut pm) = (r.acc[t], r.pm[t]);
        for s in settled.max(t)..n {
            best = MaxAgg::op(best, MinAgg::op(psi[s], pm));
            pm = MinAgg::op(pm, phi[s]);
        }
        out[t] = best;
    }
}

/// p_t = ρ(φ, τ[0..=t], 0) for every root and every t.
pub fn prefix_robustness(program: &Program, trace: &Trace<'_>) -> Vec<Vec<f64>> {
    let roots = program.roots.len();
    let mut inc = Incremental::new(program.clone(), &vec![Some(1); roots]);
    let n = trace.len();
    let mut out = vec![Vec::with_capacity(n); roots];
    let k = program.inputs.len();
    let mut row: Vec<&[f64]> = Vec::with_capacity(k);
    for t in 0..n {
        row.clear();
        row.extend((0..k).map(|c| &trace.column(c as u32)[t..t + 1]));
        inc.extend_unchecked(&row, 1);
        for (o, r) in out.iter_mut().zip(&program.roots) {
            o.push(inc.vals[r.node as usize][0]);
        }
    }
    out
}

/// Why [`Monitor::push`] / [`Monitor::push_many`] refused a sample.
#[derive(Debug, Clone, PartialEq)]
pub enum MonitorError {
    /// The sample itself is bad (column count, lengths, NaN or ±∞).
    Trace(TraceError),
    /// [`Monitor::finish`] closed the trace after `samples` samples.
    Finished { samples: usize },
}

impl From<TraceError> for MonitorError {
    fn from(e: TraceError) -> Self {
        MonitorError::Trace(e)
    }
}

impl std::fmt::Display for MonitorError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MonitorError::Trace(e) => e.fmt(f),
            MonitorError::Finished { samples } => write!(
                f,
                "the monitor is finished: finish() closed its trace after {samples} samples \
                 and its verdicts are final; start a new monitor for a new trace"
            ),
        }
    }
}

impl std::error::Error for MonitorError {}

/// An online monitor. Samples arrive with [`Monitor::push`] / [`Monitor::push_many`];
/// the robustness at time t is *final* once every sample it depends on has arrived, i.e.
/// after sample t + H for a formula with future horizon H (0 for past-time formulas,
/// which are therefore exact at once). [`Monitor::verdicts`] returns the final values
/// not yet returned; [`Monitor::current`] the values for the trace so far (windows
/// clipped at its end, as offline), final or not. Formulas with an unbounded future
/// have no final values before [`Monitor::finish`].
#[derive(Debug, Clone)]
pub struct Monitor {
    inc: Incremental,
    horizons: Vec<Option<u64>>,
    reported: Vec<usize>,
    finished: bool,
    /// Samples to keep for recomputation (future plus past horizon of the whole
    /// program); `None` when a horizon is unbounded, so the whole trace is kept.
    retention: Option<usize>,
    /// Samples forgotten so far: value k of `current()` is time `offset + k`.
    offset: usize,
    /// Final values moved out of forgotten samples before they were asked for.
    pending: Vec<Vec<f64>>,
}

impl Monitor {
    pub fn new(program: Program) -> Monitor {
        let roots = program.roots.len();
        let horizons = program
            .roots
            .iter()
            .map(|r| program.future_horizon(r.node))
            .collect();
        let future = program
            .horizons()
            .into_iter()
            .try_fold(0u64, |m, h| h.map(|h| m.max(h)));
        let past = program
            .past_horizons()
            .into_iter()
            .try_fold(0u64, |m, h| h.map(|h| m.max(h)));
        let retention = match (future, past) {
            (Some(f), Some(p)) => usize::try_from(f.saturating_add(p).saturating_add(1)).ok(),
            _ => None,
        };
        let mut inc = Incremental::new(program, &vec![None; roots]);
        inc.deferred = inc.program.horizons().iter().map(Option::is_none).collect();
        Monitor {
            inc,
            horizons,
            reported: vec![0; roots],
            finished: false,
            retention,
            offset: 0,
            pending: vec![Vec::new(); roots],
        }
    }

    pub fn program(&self) -> &Program {
        self.inc.program()
    }

    /// The future horizon (delay) of each root in samples; `None` when unbounded.
    pub fn delays(&self) -> &[Option<u64>] {
        &self.horizons
    }

    /// One sample: a value per input, in the program's input order.
    pub fn push(&mut self, sample: &[f64]) -> Result<(), MonitorError> {
        if sample.is_empty() && self.inc.program().inputs.is_empty() {
            // Specs that read no signal: the sample has no columns to count rows by.
            if self.finished {
                return Err(MonitorError::Finished {
                    samples: self.len(),
                });
            }
            self.inc.extend_empty(1);
            self.forget_settled();
            return Ok(());
        }
        let cols: Vec<&[f64]> = sample.iter().map(std::slice::from_ref).collect();
        self.push_many(&cols)
    }

    /// A chunk of samples: one slice per input, all of the same length. After
    /// [`Monitor::finish`] the trace is closed and every push is
    /// [`MonitorError::Finished`]: values reported as final would otherwise change.
    pub fn push_many(&mut self, chunk: &[&[f64]]) -> Result<(), MonitorError> {
        if self.finished {
            return Err(MonitorError::Finished {
                samples: self.len(),
            });
        }
        self.inc.extend(chunk)?;
        self.forget_settled();
        Ok(())
    }

    /// Whether [`Monitor::finish`] closed the trace.
    pub fn is_finished(&self) -> bool {
        self.finished
    }

    /// Memory stays bounded for formulas with bounded horizons: samples older than the
    /// horizons, whose values are final and reported, are dropped in large batches.
    fn forget_settled(&mut self) {
        let Some(keep) = self.retention else { return };
        let len = self.inc.len();
        if len < 2 * keep + 65_536 {
            return;
        }
        // Everything before len − keep is final for every root (keep ≥ each delay).
        let k = len - keep;
        for r in 0..self.reported.len() {
            let node = self.inc.program().roots[r].node;
            let from = self.reported[r].min(k);
            let values = &self.inc.values(node)[from..k];
            self.pending[r].extend_from_slice(values);
            self.reported[r] = self.reported[r].saturating_sub(k);
        }
        self.inc.trim(k);
        self.offset += k;
    }

    /// Time of the first value `current()` returns (older samples were forgotten).
    pub fn offset(&self) -> usize {
        self.offset
    }

    /// Samples pushed so far.
    pub fn len(&self) -> usize {
        self.offset + self.inc.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// How many leading retained values of root `r` are final.
    pub fn settled(&self, r: usize) -> usize {
        if self.finished {
            return self.inc.len();
        }
        match self.horizons[r] {
            Some(h) => self.inc.len().saturating_sub(to_usize(h)),
            None => 0,
        }
    }

    /// The final values of root `r` that were not returned before.
    ///
    /// `reported ≤ settled` holds because the settled prefix only grows (a finished
    /// monitor takes no more samples); the `min` keeps a broken invariant an empty
    /// answer rather than an out-of-bounds slice.
    pub fn verdicts(&mut self, r: usize) -> Vec<f64> {
        let upto = self.settled(r);
        if upto > self.reported[r] {
            self.inc.materialize();
        }
        let node = self.inc.program().roots[r].node;
        let mut v = std::mem::take(&mut self.pending[r]);
        let values = self.inc.values(node);
        let upto = upto.min(values.len());
        let from = self.reported[r].min(upto);
        v.extend_from_slice(&values[from..upto]);
        self.reported[r] = upto.max(self.reported[r]);
        v
    }

    /// The values of root `r` for the retained part of the trace, from time
    /// [`Monitor::offset`] on (the last ones may still change).
    pub fn current(&mut self, r: usize) -> &[f64] {
        self.inc.materialize();
        let node = self.inc.program().roots[r].node;
        self.inc.values(node)
    }

    /// Declares the trace complete: every value is final (windows clipped at the end).
    /// Later pushes are refused ([`MonitorError::Finished`]); finishing twice is harmless.
    pub fn finish(&mut self) {
        self.finished = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::program::{Input, InputKind, Root, Window};

    /// `eventually[0,2](x)` (a delay of 2) and `eventually (x)` (unbounded) over one input.
    fn program() -> Program {
        Program {
            inputs: vec![Input {
                name: "x".into(),
                signal: "x".into(),
                component: None,
                kind: InputKind::Real,
            }],
            nodes: vec![
                Op::Input(0),
                Op::Eventually(Window::new(0, Some(2)), 0),
                Op::Eventually(Window::new(0, None), 0),
            ],
            roots: vec![
                Root {
                    name: "bounded".into(),
                    node: 1,
                },
                Root {
                    name: "unbounded".into(),
                    node: 2,
                },
            ],
        }
    }

    /// A push after `finish()` panicked in `verdicts` (slice index starts at 1 but ends
    /// at 0): finish reported every value, the push un-finished the trace, and the
    /// settled prefix shrank below what had been reported.
    #[test]
    fn push_after_finish_is_an_error_and_verdicts_stay_final() {
        let mut m = Monitor::new(program());
        m.push(&[0.3]).unwrap();
        m.finish();
        assert_eq!(m.verdicts(0), vec![0.3]);
        assert_eq!(m.verdicts(1), vec![0.3]);
        let err = m.push(&[0.9]).unwrap_err();
        assert_eq!(err, MonitorError::Finished { samples: 1 });
        assert!(err.to_string().contains("finished"), "{err}");
        assert_eq!(
            m.push_many(&[&[1.0, 2.0]]),
            Err(MonitorError::Finished { samples: 1 })
        );
        // Nothing changed: no new verdicts, the same trace.
        assert!(m.verdicts(0).is_empty() && m.verdicts(1).is_empty());
        assert_eq!(m.len(), 1);
        assert_eq!(m.current(0), &[0.3]);
        assert!(m.is_finished());
        m.finish();
        assert!(m.verdicts(0).is_empty());
    }

    #[test]
    fn bad_samples_are_trace_errors() {
        let mut m = Monitor::new(program());
        assert!(matches!(
            m.push(&[f64::NAN]),
            Err(MonitorError::Trace(TraceError::NotFinite { index: 0, .. }))
        ));
        assert!(matches!(
            m.push(&[1.0, 2.0]),
            Err(MonitorError::Trace(TraceError::Columns {
                expected: 1,
                found: 2
            }))
        ));
        // A refused sample leaves the monitor as it was.
        assert!(m.is_empty());
        m.push(&[0.5]).unwrap();
        assert_eq!(m.len(), 1);
    }

    /// A sample of a program without inputs used to add nothing (no column to count
    /// rows by): the monitor stayed empty whatever was pushed.
    #[test]
    fn a_program_without_inputs_still_counts_samples() {
        let program = Program {
            inputs: vec![],
            nodes: vec![Op::Const(1.0)],
            roots: vec![Root {
                name: "c".into(),
                node: 0,
            }],
        };
        let mut m = Monitor::new(program);
        m.push(&[]).unwrap();
        m.push(&[]).unwrap();
        assert_eq!(m.len(), 2);
        assert_eq!(m.verdicts(0), vec![1.0, 1.0]);
        m.finish();
        assert!(matches!(
            m.push(&[]),
            Err(MonitorError::Finished { samples: 2 })
        ));
    }
}
