//! The hash-consing program builder. Every node goes through a smart constructor that
//! applies the exact rewrites (when optimising) and then looks the node up, so equal
//! sub-formulas — within a spec and across the specs of a task — are computed once.
//!
//! Rewrites, each exact on finite traces with clipped windows (the property tests in
//! `tests/ir_equivalence.rs` check optimised = unoptimised = the naive semantics):
//! - constant folding;
//! - `--x → x`; negation pushed through `a − b`, min/max and the windowed operators
//!   (`−min = max −`, `−G φ = F −φ`, `−H φ = O −φ`), down to the predicates;
//! - n-ary min/max flattened, deduplicated and sorted; ±∞ operands absorbed;
//! - nested windows of the same kind fused: `G[a,b] G[c,d] φ = G[a+c, b+d] φ` (likewise
//!   F, H, O), since consecutive windows of width ≥ 1 overlap or touch;
//! - `G[0,0] φ = φ`; a window from 0 over a signal that is constant along the trace (a
//!   constant, `first_time(...)` and arithmetic on them) is that signal.
//!
//! Always applied (the runtime relies on it): `φ U[a,b] ψ = G[0,a−1] φ ∧ F[a,a](φ U[0,b−a] ψ)`
//! and its past mirror for since, which leaves only untils from 0, evaluated in O(N).

use std::collections::HashMap;
use std::hash::{Hash, Hasher};

use stlc_runtime::{arith, Input, NodeId, Op, Program, Root, Window};

/// Hash/Eq on ops with constants compared by bits (so `0.0` and `-0.0` stay apart).
#[derive(Clone)]
struct Key(Op);

impl PartialEq for Key {
    fn eq(&self, other: &Key) -> bool {
        match (&self.0, &other.0) {
            (Op::Const(a), Op::Const(b)) => a.to_bits() == b.to_bits(),
            (a, b) => a == b,
        }
    }
}

impl Eq for Key {}

impl Hash for Key {
    fn hash<H: Hasher>(&self, state: &mut H) {
        std::mem::discriminant(&self.0).hash(state);
        match &self.0 {
            Op::Const(c) => c.to_bits().hash(state),
            Op::Input(c) | Op::BoolInput(c) => c.hash(state),
            Op::Neg(a) | Op::Abs(a) | Op::FirstTime(a) => a.hash(state),
            Op::Add(a, b) | Op::Sub(a, b) | Op::Mul(a, b) | Op::Div(a, b) => (a, b).hash(state),
            Op::Min(v) | Op::Max(v) | Op::Norm(v) => v.hash(state),
            Op::Dot(a, b) => (a, b).hash(state),
            Op::Always(w, a) | Op::Eventually(w, a) | Op::Historically(w, a) | Op::Once(w, a) => {
                (w, a).hash(state)
            }
            Op::Until(h, a, b) | Op::Since(h, a, b) => (h, a, b).hash(state),
        }
    }
}

/// Which windowed operator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WindowOp {
    Always,
    Eventually,
    Historically,
    Once,
}

impl WindowOp {
    fn make(self, w: Window, a: NodeId) -> Op {
        match self {
            WindowOp::Always => Op::Always(w, a),
            WindowOp::Eventually => Op::Eventually(w, a),
            WindowOp::Historically => Op::Historically(w, a),
            WindowOp::Once => Op::Once(w, a),
        }
    }

    fn dual(self) -> WindowOp {
        match self {
            WindowOp::Always => WindowOp::Eventually,
            WindowOp::Eventually => WindowOp::Always,
            WindowOp::Historically => WindowOp::Once,
            WindowOp::Once => WindowOp::Historically,
        }
    }

    fn of(op: &Op) -> Option<(WindowOp, Window, NodeId)> {
        match op {
            Op::Always(w, a) => Some((WindowOp::Always, *w, *a)),
            Op::Eventually(w, a) => Some((WindowOp::Eventually, *w, *a)),
            Op::Historically(w, a) => Some((WindowOp::Historically, *w, *a)),
            Op::Once(w, a) => Some((WindowOp::Once, *w, *a)),
            _ => None,
        }
    }
}

pub struct Builder {
    nodes: Vec<Op>,
    memo: HashMap<Key, NodeId>,
    inputs: Vec<Input>,
    input_ids: HashMap<String, u32>,
    roots: Vec<Root>,
    optimize: bool,
    /// Keep nested windows apart (see [`Builder::for_timestamps`]).
    keep_nested_windows: bool,
}

impl Builder {
    pub fn new(optimize: bool) -> Builder {
        Builder {
            nodes: Vec::new(),
            memo: HashMap::new(),
            inputs: Vec::new(),
            input_ids: HashMap::new(),
            roots: Vec::new(),
            optimize,
            keep_nested_windows: false,
        }
    }

    /// A builder for traces with timestamps: every rewrite but the fusion of nested
    /// windows, which relies on the inner window being evaluated at every sample
    /// (`O[0,1] O[3,7] φ = O[3,8] φ` needs the inner value at each time in [t − 1, t];
    /// with timestamps it is only known at the sample times).
    pub fn for_timestamps(mut self) -> Builder {
        self.keep_nested_windows = true;
        self
    }

    pub fn finish(self) -> Program {
        Program {
            inputs: self.inputs,
            nodes: self.nodes,
            roots: self.roots,
        }
    }

    pub fn root(&mut self, name: &str, node: NodeId) {
        self.roots.push(Root {
            name: name.to_string(),
            node,
        });
    }

    fn op(&self, id: NodeId) -> &Op {
        &self.nodes[id as usize]
    }

    fn intern(&mut self, op: Op) -> NodeId {
        let key = Key(op);
        if let Some(&id) = self.memo.get(&key) {
            return id;
        }
        let id = self.nodes.len() as NodeId;
        self.nodes.push(key.0.clone());
        self.memo.insert(key, id);
        id
    }

    /// The node has the same value at every sample of a trace.
    fn trace_constant(&self, id: NodeId) -> bool {
        match self.op(id) {
            Op::Const(_) | Op::FirstTime(_) => true,
            Op::Neg(a) | Op::Abs(a) => self.trace_constant(*a),
            Op::Add(a, b) | Op::Sub(a, b) | Op::Mul(a, b) | Op::Div(a, b) => {
                self.trace_constant(*a) && self.trace_constant(*b)
            }
            Op::Min(v) | Op::Max(v) | Op::Norm(v) => v.iter().all(|x| self.trace_constant(*x)),
            _ => false,
        }
    }

    fn as_const(&self, id: NodeId) -> Option<f64> {
        match self.op(id) {
            Op::Const(c) => Some(*c),
            _ => None,
        }
    }

    /// The input column of a signal (component), created on first use.
    pub fn input(&mut self, input: Input) -> NodeId {
        let col = match self.input_ids.get(&input.name) {
            Some(&c) => c,
            None => {
                let c = self.inputs.len() as u32;
                self.input_ids.insert(input.name.clone(), c);
                self.inputs.push(input.clone());
                c
            }
        };
        match input.kind {
            stlc_runtime::InputKind::Real => self.intern(Op::Input(col)),
            stlc_runtime::InputKind::Bool => self.intern(Op::BoolInput(col)),
        }
    }

    pub fn konst(&mut self, c: f64) -> NodeId {
        self.intern(Op::Const(c))
    }

    pub fn neg(&mut self, a: NodeId) -> NodeId {
        if self.optimize {
            match self.op(a).clone() {
                Op::Const(c) => return self.konst(-c),
                Op::Neg(x) => return x,
                Op::Sub(x, y) => return self.sub(y, x),
                Op::Min(xs) => {
                    let ns: Vec<NodeId> = xs.iter().map(|&x| self.neg(x)).collect();
                    return self.max(ns);
                }
                Op::Max(xs) => {
                    let ns: Vec<NodeId> = xs.iter().map(|&x| self.neg(x)).collect();
                    return self.min(ns);
                }
                op => {
                    if let Some((kind, w, x)) = WindowOp::of(&op) {
                        let nx = self.neg(x);
                        return self.window(kind.dual(), w, nx);
                    }
                }
            }
        }
        self.intern(Op::Neg(a))
    }

    fn arith(
        &mut self,
        a: NodeId,
        b: NodeId,
        f: fn(f64, f64) -> f64,
        make: fn(NodeId, NodeId) -> Op,
    ) -> NodeId {
        if self.optimize {
            if let (Some(x), Some(y)) = (self.as_const(a), self.as_const(b)) {
                return self.konst(f(x, y));
            }
        }
        self.intern(make(a, b))
    }

    pub fn add(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.arith(a, b, arith::add, Op::Add)
    }

    pub fn sub(&mut self, a: NodeId, b: NodeId) -> NodeId {
        if self.optimize && self.as_const(b) == Some(0.0) && self.as_const(a).is_none() {
            return a;
        }
        self.arith(a, b, arith::sub, Op::Sub)
    }

    pub fn mul(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.arith(a, b, arith::mul, Op::Mul)
    }

    pub fn div(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.arith(a, b, arith::div, Op::Div)
    }

    pub fn abs(&mut self, a: NodeId) -> NodeId {
        if self.optimize {
            if let Some(c) = self.as_const(a) {
                return self.konst(c.abs());
            }
        }
        self.intern(Op::Abs(a))
    }

    pub fn min(&mut self, args: Vec<NodeId>) -> NodeId {
        self.nary(args, true)
    }

    pub fn max(&mut self, args: Vec<NodeId>) -> NodeId {
        self.nary(args, false)
    }

    fn nary(&mut self, args: Vec<NodeId>, is_min: bool) -> NodeId {
        if !self.optimize {
            return if args.len() == 1 {
                args[0]
            } else if is_min {
                self.intern(Op::Min(args))
            } else {
                self.intern(Op::Max(args))
            };
        }
        let (identity, absorbing) = if is_min {
            (f64::INFINITY, f64::NEG_INFINITY)
        } else {
            (f64::NEG_INFINITY, f64::INFINITY)
        };
        let mut flat = Vec::with_capacity(args.len());
        let mut constant: Option<f64> = None;
        let mut stack = args;
        while let Some(a) = stack.pop() {
            match self.op(a) {
                Op::Min(xs) if is_min => stack.extend(xs.iter().copied()),
                Op::Max(xs) if !is_min => stack.extend(xs.iter().copied()),
                Op::Const(c) => {
                    let c = *c;
                    constant = Some(match constant {
                        None => c,
                        Some(k) => {
                            if is_min {
                                k.min(c)
                            } else {
                                k.max(c)
                            }
                        }
                    });
                }
                _ => flat.push(a),
            }
        }
        if constant == Some(absorbing) {
            return self.konst(absorbing);
        }
        flat.sort_unstable();
        flat.dedup();
        if let Some(c) = constant {
            if c != identity || flat.is_empty() {
                flat.push(self.konst(c));
            }
        }
        match flat.len() {
            0 => self.konst(identity),
            1 => flat[0],
            _ => {
                flat.sort_unstable();
                if is_min {
                    self.intern(Op::Min(flat))
                } else {
                    self.intern(Op::Max(flat))
                }
            }
        }
    }

    pub fn norm(&mut self, args: Vec<NodeId>) -> NodeId {
        self.intern(Op::Norm(args))
    }

    pub fn dot(&mut self, a: Vec<NodeId>, b: Vec<NodeId>) -> NodeId {
        self.intern(Op::Dot(a, b))
    }

    pub fn first_time(&mut self, a: NodeId) -> NodeId {
        if self.optimize {
            if let Some(c) = self.as_const(a) {
                return self.konst(if c >= 0.0 { 0.0 } else { f64::INFINITY });
            }
        }
        self.intern(Op::FirstTime(a))
    }

    pub fn window(&mut self, kind: WindowOp, w: Window, a: NodeId) -> NodeId {
        if self.optimize {
            if w.lo == 0 && w.hi == Some(0) {
                return a;
            }
            // A window that starts now is never empty, so over a signal that is the same
            // at every sample (a constant, `first_time`) it is that signal; a later start
            // can run off the trace end and give the identity.
            if w.lo == 0 && self.trace_constant(a) {
                return a;
            }
            if let Some((inner, w2, x)) = WindowOp::of(self.op(a)) {
                if inner == kind && !self.keep_nested_windows {
                    let fused = Window {
                        lo: w.lo + w2.lo,
                        hi: match (w.hi, w2.hi) {
                            (Some(a), Some(b)) => Some(a + b),
                            _ => None,
                        },
                    };
                    return self.window(kind, fused, x);
                }
            }
        }
        self.intern(kind.make(w, a))
    }

    /// `a U[lo,hi] b`, rewritten to `G[0,lo−1] a ∧ F[lo,lo] (a U[0,hi−lo] b)`.
    pub fn until(&mut self, w: Window, a: NodeId, b: NodeId) -> NodeId {
        let rest = w.hi.map(|h| h - w.lo);
        let base = self.intern(Op::Until(rest, a, b));
        if w.lo == 0 {
            return base;
        }
        let shifted = self.window(WindowOp::Eventually, Window::new(w.lo, Some(w.lo)), base);
        let guard = self.window(WindowOp::Always, Window::new(0, Some(w.lo - 1)), a);
        self.min(vec![guard, shifted])
    }

    /// `a S[lo,hi] b`, rewritten to `H[0,lo−1] a ∧ O[lo,lo] (a S[0,hi−lo] b)`.
    pub fn since(&mut self, w: Window, a: NodeId, b: NodeId) -> NodeId {
        let rest = w.hi.map(|h| h - w.lo);
        let base = self.intern(Op::Since(rest, a, b));
        if w.lo == 0 {
            return base;
        }
        let shifted = self.window(WindowOp::Once, Window::new(w.lo, Some(w.lo)), base);
        let guard = self.window(WindowOp::Historically, Window::new(0, Some(w.lo - 1)), a);
        self.min(vec![guard, shifted])
    }
}
