//! Offline evaluation: every node's whole signal, node by node in topological order,
//! over reused buffers. Constants and inputs are never materialised unless a kernel
//! needs a buffer.

use crate::arith;
use crate::kernels::{self, Agg, MaxAgg, MinAgg};
use crate::program::{InputKind, NodeId, Op, Program};
use crate::trace::{first_non_finite, Trace, TraceError};
use crate::vector;

/// A node's value during evaluation.
enum Val {
    Const(f64),
    Input(u32),
    Buf(Vec<f64>),
    Freed,
}

/// Where to read a value from.
#[derive(Clone, Copy)]
enum Src<'v> {
    Scalar(f64),
    Slice(&'v [f64]),
}

/// Reusable evaluation state: a buffer pool and scratch space. Keep one per thread and
/// call [`Evaluator::run`] repeatedly to avoid allocation.
#[derive(Default)]
pub struct Evaluator {
    pool: Vec<Vec<f64>>,
    until_scratch: Vec<f64>,
    window_scratch: Vec<f64>,
    /// Per input column: its values are known to be finite (checked by the trace, or
    /// verified by a kernel that read it during this run).
    verified: Vec<bool>,
    /// A kernel found a NaN or ±∞ in a column it verified.
    bad: bool,
}

/// Evaluates every root of `program` over `trace`: one robustness signal per root.
///
/// Buffers are pooled per thread, so repeated calls (one per trajectory, one per
/// Python call) do not allocate or fault in fresh pages.
///
/// # Panics
///
/// If `trace` was built by [`Trace::deferred`] and holds a NaN or ±∞; use
/// [`try_evaluate`] for those.
pub fn evaluate(program: &Program, trace: &Trace<'_>) -> Vec<Vec<f64>> {
    try_evaluate(program, trace).unwrap_or_else(|e| panic!("evaluate: {e}"))
}

/// [`evaluate`] for any trace: the values of a [`Trace::deferred`] trace are checked
/// while the kernels read them, and a NaN or ±∞ is reported as the error
/// [`Trace::new`] would have given.
pub fn try_evaluate(program: &Program, trace: &Trace<'_>) -> Result<Vec<Vec<f64>>, TraceError> {
    let roots: Vec<NodeId> = program.roots.iter().map(|r| r.node).collect();
    with_evaluator(|e| e.try_run(program, trace, &roots))
}

/// [`try_evaluate`], handing the signals to `f` and keeping their buffers for the next
/// call on this thread (for callers that only read the signals, such as ρ at t = 0).
pub fn try_evaluate_with<R>(
    program: &Program,
    trace: &Trace<'_>,
    f: impl FnOnce(&[Vec<f64>]) -> R,
) -> Result<R, TraceError> {
    let roots: Vec<NodeId> = program.roots.iter().map(|r| r.node).collect();
    with_evaluator(|e| {
        let signals = e.try_run(program, trace, &roots)?;
        let r = f(&signals);
        e.recycle(signals);
        Ok(r)
    })
}

thread_local! {
    static EVALUATOR: std::cell::RefCell<Evaluator> = std::cell::RefCell::new(Evaluator::default());
}

/// This thread's evaluator (a fresh one when it is in use further up the stack).
fn with_evaluator<R>(f: impl FnOnce(&mut Evaluator) -> R) -> R {
    EVALUATOR.with(|e| match e.try_borrow_mut() {
        Ok(mut e) => f(&mut e),
        Err(_) => f(&mut Evaluator::default()),
    })
}

impl Evaluator {
    /// Gives signals returned by [`Evaluator::run`] back to the pool.
    pub fn recycle(&mut self, signals: Vec<Vec<f64>>) {
        for v in signals {
            self.give(v);
        }
    }

    /// A buffer of length n. Its contents are unspecified: every kernel writes all of
    /// it. Reused buffers keep their pages, which matters more than anything else at
    /// large N.
    fn take(&mut self, n: usize) -> Vec<f64> {
        match self.pool.pop() {
            Some(mut v) => {
                if v.len() != n {
                    v.resize(n, 0.0);
                }
                v
            }
            // A fresh buffer comes zeroed from the allocator (calloc): no extra pass.
            None => vec![0.0; n],
        }
    }

    /// An empty buffer with room for n values, for kernels that append (no zero-fill).
    fn take_empty(&mut self, n: usize) -> Vec<f64> {
        match self.pool.pop() {
            Some(mut v) => {
                v.clear();
                v.reserve(n);
                v
            }
            None => Vec::with_capacity(n),
        }
    }

    fn give(&mut self, v: Vec<f64>) {
        if v.capacity() > 0 {
            self.pool.push(v);
        }
    }

    /// The signals of `wanted` (node ids), in that order.
    ///
    /// # Panics
    ///
    /// Like [`evaluate`], on a [`Trace::deferred`] trace that holds a NaN or ±∞.
    pub fn run(
        &mut self,
        program: &Program,
        trace: &Trace<'_>,
        wanted: &[NodeId],
    ) -> Vec<Vec<f64>> {
        self.try_run(program, trace, wanted)
            .unwrap_or_else(|e| panic!("evaluate: {e}"))
    }

    /// [`Evaluator::run`], reporting a NaN or ±∞ in a [`Trace::deferred`] trace.
    pub fn try_run(
        &mut self,
        program: &Program,
        trace: &Trace<'_>,
        wanted: &[NodeId],
    ) -> Result<Vec<Vec<f64>>, TraceError> {
        self.verified.clear();
        self.verified
            .extend((0..program.inputs.len() as u32).map(|c| !trace.is_pending(c)));
        self.bad = false;
        let out = self.run_unchecked(program, trace, wanted);
        // Columns no kernel verified are checked now; a failure is reported as Trace::new
        // reports it (the first bad value of the first bad column).
        let unverified = (0..program.inputs.len() as u32)
            .filter(|&c| !self.verified[c as usize])
            .any(|c| first_non_finite(trace.column(c)).is_some());
        if self.bad || unverified {
            if let Err(e) = trace.check(program) {
                for v in out {
                    self.give(v);
                }
                return Err(e);
            }
        }
        Ok(out)
    }

    fn run_unchecked(
        &mut self,
        program: &Program,
        trace: &Trace<'_>,
        wanted: &[NodeId],
    ) -> Vec<Vec<f64>> {
        let n = trace.len();
        let nodes = &program.nodes;
        // Only what the wanted nodes depend on, and when each value is last read.
        let mut needed = vec![false; nodes.len()];
        for &w in wanted {
            needed[w as usize] = true;
        }
        for i in (0..nodes.len()).rev() {
            if needed[i] {
                for c in nodes[i].children() {
                    needed[c as usize] = true;
                }
            }
        }
        let mut keep = vec![false; nodes.len()];
        for &w in wanted {
            keep[w as usize] = true;
        }
        // A predicate `a − b` read only by one future window is fused into the window's
        // kernel instead of being written out.
        let mut uses = vec![0u32; nodes.len()];
        for (i, op) in nodes.iter().enumerate() {
            if needed[i] {
                for c in op.children() {
                    uses[c as usize] += 1;
                }
            }
        }
        // Likewise a bounded future window read only by another one is computed inside
        // the outer window's tiles (`F[0,50] G[0,20] (x < y)` becomes one kernel).
        let mut fused = vec![false; nodes.len()];
        let bounded =
            |op: &Op| matches!(op, Op::Always(w, _) | Op::Eventually(w, _) if w.hi.is_some());
        for (i, op) in nodes.iter().enumerate() {
            if let Op::Always(_, c) | Op::Eventually(_, c) = op {
                let c = *c as usize;
                let single = needed[i] && uses[c] == 1 && !keep[c];
                if single && matches!(nodes[c], Op::Sub(..)) {
                    fused[c] = true;
                }
                // One level only: an inner window that already absorbed a window of its
                // own stays a separate node.
                let (Op::Always(_, d) | Op::Eventually(_, d)) = nodes[c] else {
                    continue;
                };
                let d = d as usize;
                let inner_absorbed = fused[d] && bounded(&nodes[d]);
                if single && bounded(op) && bounded(&nodes[c]) && !inner_absorbed {
                    fused[c] = true;
                    // The inner window's own predicate is fused into it.
                    if uses[d] == 1 && !keep[d] && matches!(nodes[d], Op::Sub(..)) {
                        fused[d] = true;
                    }
                }
            }
        }
        // When each value is read last (a fused node's operands are read by the node that
        // absorbed it).
        let expand = |id: NodeId| -> Vec<NodeId> {
            let mut out = Vec::new();
            let mut stack = vec![id];
            while let Some(x) = stack.pop() {
                if fused[x as usize] {
                    stack.extend(nodes[x as usize].children());
                } else {
                    out.push(x);
                }
            }
            out
        };
        let reads = |i: usize| -> Vec<NodeId> {
            nodes[i].children().into_iter().flat_map(expand).collect()
        };
        let mut last_use = vec![0usize; nodes.len()];
        for i in 0..nodes.len() {
            if needed[i] && !fused[i] {
                for c in reads(i) {
                    last_use[c as usize] = last_use[c as usize].max(i);
                }
            }
        }
        let mut vals: Vec<Val> = (0..nodes.len()).map(|_| Val::Freed).collect();
        for i in 0..nodes.len() {
            if !needed[i] || fused[i] {
                continue;
            }
            let v = match &nodes[i] {
                Op::Always(w, c) | Op::Eventually(w, c) if fused[*c as usize] => {
                    let is_min = matches!(nodes[i], Op::Always(..));
                    match &nodes[*c as usize] {
                        Op::Sub(a, b) => {
                            self.fused_window(w, is_min, None, (*a, *b), &vals, trace, n)
                        }
                        Op::Always(w2, d) | Op::Eventually(w2, d) => {
                            let inner_min = matches!(nodes[*c as usize], Op::Always(..));
                            let pred = match nodes[*d as usize] {
                                Op::Sub(a, b) if fused[*d as usize] => (a, b),
                                // A plain operand: read it as `d − 0`.
                                _ => (*d, NodeId::MAX),
                            };
                            self.fused_window(
                                w,
                                is_min,
                                Some((inner_min, *w2)),
                                pred,
                                &vals,
                                trace,
                                n,
                            )
                        }
                        _ => unreachable!("only predicates and windows are fused"),
                    }
                }
                // A bounded future window over a buffer or an input: the tiled kernel
                // (its operand read as `c − 0`).
                Op::Always(w, c) | Op::Eventually(w, c) if w.hi.is_some() => {
                    let is_min = matches!(nodes[i], Op::Always(..));
                    self.fused_window(w, is_min, None, (*c, NodeId::MAX), &vals, trace, n)
                }
                op => self.node(op, &vals, trace, program, n),
            };
            vals[i] = v;
            for c in reads(i) {
                let c = c as usize;
                if last_use[c] == i && !keep[c] {
                    if let Val::Buf(b) = std::mem::replace(&mut vals[c], Val::Freed) {
                        self.give(b);
                    }
                }
            }
        }
        let mut out = Vec::with_capacity(wanted.len());
        for (k, &w) in wanted.iter().enumerate() {
            let again = wanted[k + 1..].contains(&w);
            out.push(match &mut vals[w as usize] {
                Val::Const(c) => vec![*c; n],
                Val::Input(col) => self.bool_or_real(program, trace, *col),
                // Hand the buffer over unless the same root is asked for again.
                Val::Buf(b) if !again => std::mem::take(b),
                Val::Buf(b) => b.clone(),
                Val::Freed => vec![],
            });
        }
        // Whatever is left goes back to the pool for the next run.
        for v in vals {
            if let Val::Buf(b) = v {
                self.give(b);
            }
        }
        out
    }

    fn bool_or_real(&self, program: &Program, trace: &Trace<'_>, col: u32) -> Vec<f64> {
        let data = trace.column(col);
        match program.inputs[col as usize].kind {
            InputKind::Real => data.to_vec(),
            InputKind::Bool => data.iter().map(|&v| bool_value(v)).collect(),
        }
    }

    fn node(
        &mut self,
        op: &Op,
        vals: &[Val],
        trace: &Trace<'_>,
        program: &Program,
        n: usize,
    ) -> Val {
        let src = |id: NodeId| -> Src<'_> {
            match &vals[id as usize] {
                Val::Const(c) => Src::Scalar(*c),
                Val::Input(col) => Src::Slice(trace.column(*col)),
                Val::Buf(b) => Src::Slice(b),
                Val::Freed => unreachable!("node {id} read after it was freed"),
            }
        };
        match op {
            Op::Const(c) => Val::Const(*c),
            Op::Input(col) => Val::Input(*col),
            Op::BoolInput(col) => {
                let mut out = self.take(n);
                for (o, &v) in out.iter_mut().zip(trace.column(*col)) {
                    *o = bool_value(v);
                }
                let _ = program;
                Val::Buf(out)
            }
            Op::Neg(a) => self.map1(src(*a), n, |x| -x),
            Op::Abs(a) => self.map1(src(*a), n, f64::abs),
            Op::Add(a, b) => self.map2(
                src(*a),
                src(*b),
                self.pending(vals, [*a, *b]),
                n,
                arith::add,
            ),
            Op::Sub(a, b) => self.map2(
                src(*a),
                src(*b),
                self.pending(vals, [*a, *b]),
                n,
                arith::sub,
            ),
            Op::Mul(a, b) => self.map2(
                src(*a),
                src(*b),
                self.pending(vals, [*a, *b]),
                n,
                arith::mul,
            ),
            Op::Div(a, b) => self.map2(
                src(*a),
                src(*b),
                self.pending(vals, [*a, *b]),
                n,
                arith::div,
            ),
            Op::Min(args) => self.fold::<MinAgg>(args, &src, n),
            Op::Max(args) => self.fold::<MaxAgg>(args, &src, n),
            Op::Norm(args) | Op::Dot(args, _) => {
                let mut out = self.take(n);
                // Constants are broadcast into scratch columns.
                let owned: Vec<Option<Vec<f64>>> = op
                    .children()
                    .iter()
                    .map(|&c| match src(c) {
                        Src::Scalar(v) => Some(vec![v; n]),
                        Src::Slice(_) => None,
                    })
                    .collect();
                let cols: Vec<&[f64]> = op
                    .children()
                    .iter()
                    .zip(&owned)
                    .map(|(&c, o)| match (o, src(c)) {
                        (Some(v), _) => v.as_slice(),
                        (None, Src::Slice(s)) => s,
                        (None, Src::Scalar(_)) => unreachable!(),
                    })
                    .collect();
                if matches!(op, Op::Norm(_)) {
                    vector::norm_rows(&cols, 0..n, &mut out);
                } else {
                    let k = args.len();
                    vector::dot_rows(&cols[..k], &cols[k..], 0..n, &mut out);
                }
                Val::Buf(out)
            }
            Op::FirstTime(a) => Val::Const(match src(*a) {
                Src::Scalar(c) => {
                    if c >= 0.0 && n > 0 {
                        0.0
                    } else {
                        f64::INFINITY
                    }
                }
                Src::Slice(s) => kernels::first_time(s),
            }),
            Op::Always(w, a) => self.window(src(*a), n, |x, out| {
                kernels::future_window::<MinAgg, _>(x, w.lo, w.hi, out)
            }),
            Op::Eventually(w, a) => self.window(src(*a), n, |x, out| {
                kernels::future_window::<MaxAgg, _>(x, w.lo, w.hi, out)
            }),
            Op::Historically(w, a) => self.window(src(*a), n, |x, out| {
                kernels::past_window::<MinAgg>(x, w.lo, w.hi, out)
            }),
            Op::Once(w, a) => self.window(src(*a), n, |x, out| {
                kernels::past_window::<MaxAgg>(x, w.lo, w.hi, out)
            }),
            Op::Until(hi, a, b) | Op::Since(hi, a, b) => {
                let is_until = matches!(op, Op::Until(..));
                let (sa, sb) = (src(*a), src(*b));
                let mut tmp_a = None;
                let mut tmp_b = None;
                let pa: &[f64] = match sa {
                    Src::Slice(s) => s,
                    Src::Scalar(c) => tmp_a.insert(vec![c; n]),
                };
                let pb: &[f64] = match sb {
                    Src::Slice(s) => s,
                    Src::Scalar(c) => tmp_b.insert(vec![c; n]),
                };
                let mut out = self.take(n);
                if is_until {
                    kernels::until(pa, pb, *hi, &mut out, &mut self.until_scratch);
                } else {
                    kernels::since(pa, pb, *hi, &mut out, &mut self.until_scratch);
                }
                Val::Buf(out)
            }
        }
    }

    /// A future window over `a − b` (`b = NodeId::MAX`: over `a`), optionally over an
    /// inner bounded window first, in one kernel.
    #[allow(clippy::too_many_arguments)]
    fn fused_window(
        &mut self,
        w: &crate::Window,
        is_min: bool,
        inner: Option<(bool, crate::Window)>,
        (a, b): (NodeId, NodeId),
        vals: &[Val],
        trace: &Trace<'_>,
        n: usize,
    ) -> Val {
        // Each side, and its column when it is an input still to be verified.
        let verified = &self.verified;
        let side = |id: NodeId| -> (kernels::Side<'_>, Option<u32>) {
            if id == NodeId::MAX {
                return (kernels::Side::Scalar(0.0), None);
            }
            match &vals[id as usize] {
                Val::Const(c) => (kernels::Side::Scalar(*c), None),
                Val::Input(col) => (
                    kernels::Side::Slice(trace.column(*col)),
                    (!verified[*col as usize]).then_some(*col),
                ),
                Val::Buf(b) => (kernels::Side::Slice(b), None),
                Val::Freed => unreachable!("node {id} read after it was freed"),
            }
        };
        let ((sa, ca), (sb, cb)) = (side(a), side(b));
        if let Some(hi) = w.hi {
            let outer = (w.lo, hi);
            let inner_w = inner.map(|(_, iw)| (iw.lo, iw.hi.expect("inner window is bounded")));
            if kernels::window_diff_fits(inner_w, outer) {
                let pred = kernels::Diff {
                    a: sa,
                    b: sb,
                    check: [ca.is_some(), cb.is_some()],
                };
                let mut out = self.take_empty(n);
                let mut scratch = std::mem::take(&mut self.window_scratch);
                let s = &mut scratch;
                use kernels::window_diff as wd;
                // Outer aggregate first, then the inner one.
                let ok = match (inner.map(|(im, _)| im), is_min) {
                    (None, true) => wd::<MinAgg, MinAgg>(pred, n, None, outer, &mut out, s),
                    (None, false) => wd::<MaxAgg, MaxAgg>(pred, n, None, outer, &mut out, s),
                    (Some(true), true) => {
                        wd::<MinAgg, MinAgg>(pred, n, inner_w, outer, &mut out, s)
                    }
                    (Some(true), false) => {
                        wd::<MaxAgg, MinAgg>(pred, n, inner_w, outer, &mut out, s)
                    }
                    (Some(false), true) => {
                        wd::<MinAgg, MaxAgg>(pred, n, inner_w, outer, &mut out, s)
                    }
                    (Some(false), false) => {
                        wd::<MaxAgg, MaxAgg>(pred, n, inner_w, outer, &mut out, s)
                    }
                };
                self.window_scratch = scratch;
                if ok {
                    for c in [ca, cb].into_iter().flatten() {
                        self.verified[c as usize] = true;
                    }
                } else {
                    self.bad = true;
                }
                return Val::Buf(out);
            }
        }
        let mut out = self.take(n);
        // One kernel instance per shape of the predicate, so the inner loops do not
        // branch on it.
        let outer = (w.lo, w.hi.unwrap_or(u64::MAX));
        macro_rules! run {
            ($src:expr) => {
                match (inner, is_min) {
                    (None, true) => kernels::future_window::<MinAgg, _>($src, w.lo, w.hi, &mut out),
                    (None, false) => {
                        kernels::future_window::<MaxAgg, _>($src, w.lo, w.hi, &mut out)
                    }
                    (Some((im, iw)), om) => {
                        let iw = (iw.lo, iw.hi.unwrap_or(u64::MAX));
                        match (im, om) {
                            (true, true) => kernels::chained_future::<MinAgg, MinAgg, _>(
                                $src, iw, outer, &mut out,
                            ),
                            (true, false) => kernels::chained_future::<MinAgg, MaxAgg, _>(
                                $src, iw, outer, &mut out,
                            ),
                            (false, true) => kernels::chained_future::<MaxAgg, MinAgg, _>(
                                $src, iw, outer, &mut out,
                            ),
                            (false, false) => kernels::chained_future::<MaxAgg, MaxAgg, _>(
                                $src, iw, outer, &mut out,
                            ),
                        }
                    }
                }
            };
        }
        use kernels::{FnSource, Side};
        match (sa, sb) {
            (Side::Slice(x), Side::Scalar(c)) => run!(FnSource(|i| arith::sub(x[i], c), n)),
            (Side::Scalar(c), Side::Slice(x)) => run!(FnSource(|i| arith::sub(c, x[i]), n)),
            (Side::Slice(x), Side::Slice(y)) => run!(FnSource(|i| arith::sub(x[i], y[i]), n)),
            (Side::Scalar(c), Side::Scalar(d)) => run!(FnSource(|_| arith::sub(c, d), n)),
        }
        Val::Buf(out)
    }

    fn map1(&mut self, a: Src<'_>, n: usize, f: impl Fn(f64) -> f64) -> Val {
        match a {
            Src::Scalar(c) => Val::Const(f(c)),
            Src::Slice(s) => {
                let mut out = self.take(n);
                for (o, &v) in out.iter_mut().zip(s) {
                    *o = f(v);
                }
                Val::Buf(out)
            }
        }
    }

    /// For each operand, its column when it is an input still to be verified.
    fn pending(&self, vals: &[Val], ids: [NodeId; 2]) -> [Option<u32>; 2] {
        ids.map(|id| match vals[id as usize] {
            Val::Input(col) if !self.verified[col as usize] => Some(col),
            _ => None,
        })
    }

    /// A pointwise map of two operands; the inputs in `check` are verified finite in
    /// the same pass, chunk by chunk while they are in cache.
    fn map2(
        &mut self,
        a: Src<'_>,
        b: Src<'_>,
        check: [Option<u32>; 2],
        n: usize,
        f: impl Fn(f64, f64) -> f64,
    ) -> Val {
        const CHUNK: usize = 2048;
        let finite = |s: &[f64]| s.iter().fold(true, |ok, v| ok & v.is_finite());
        let mut ok = true;
        let out = match (a, b) {
            (Src::Scalar(x), Src::Scalar(y)) => return Val::Const(f(x, y)),
            (Src::Slice(x), Src::Scalar(y)) => {
                let mut out = self.take_empty(n);
                for c in x.chunks(CHUNK) {
                    out.extend(c.iter().map(|&v| f(v, y)));
                    if check[0].is_some() {
                        ok &= finite(c);
                    }
                }
                out
            }
            (Src::Scalar(x), Src::Slice(y)) => {
                let mut out = self.take_empty(n);
                for c in y.chunks(CHUNK) {
                    out.extend(c.iter().map(|&v| f(x, v)));
                    if check[1].is_some() {
                        ok &= finite(c);
                    }
                }
                out
            }
            (Src::Slice(x), Src::Slice(y)) => {
                let mut out = self.take_empty(n);
                for (cx, cy) in x.chunks(CHUNK).zip(y.chunks(CHUNK)) {
                    out.extend(cx.iter().zip(cy).map(|(&u, &v)| f(u, v)));
                    if check[0].is_some() {
                        ok &= finite(cx);
                    }
                    if check[1].is_some() {
                        ok &= finite(cy);
                    }
                }
                out
            }
        };
        if ok {
            for c in check.into_iter().flatten() {
                self.verified[c as usize] = true;
            }
        } else {
            self.bad = true;
        }
        Val::Buf(out)
    }

    fn fold<'v, A: Agg>(
        &mut self,
        args: &[NodeId],
        src: &dyn Fn(NodeId) -> Src<'v>,
        n: usize,
    ) -> Val {
        let mut constant = A::ID;
        let mut slices = Vec::new();
        for &a in args {
            match src(a) {
                Src::Scalar(c) => constant = A::op(constant, c),
                Src::Slice(s) => slices.push(s),
            }
        }
        let Some((first, rest)) = slices.split_first() else {
            return Val::Const(constant);
        };
        let mut out = self.take(n);
        for (o, &v) in out.iter_mut().zip(*first) {
            *o = A::op(v, constant);
        }
        for s in rest {
            for (o, &v) in out.iter_mut().zip(*s) {
                *o = A::op(*o, v);
            }
        }
        Val::Buf(out)
    }

    fn window(&mut self, a: Src<'_>, n: usize, kernel: impl FnOnce(&[f64], &mut [f64])) -> Val {
        let mut out = self.take(n);
        match a {
            Src::Slice(s) => kernel(s, &mut out),
            Src::Scalar(c) => {
                let x = vec![c; n];
                kernel(&x, &mut out);
            }
        }
        Val::Buf(out)
    }
}

/// A boolean column's robustness: ⊤ = +∞ where nonzero, ⊥ = −∞ where zero.
#[inline]
pub fn bool_value(v: f64) -> f64 {
    if v != 0.0 {
        f64::INFINITY
    } else {
        f64::NEG_INFINITY
    }
}
