//! The program the runtime executes: a DAG of nodes, each producing one f64 signal
//! (a value per sample). Formulas and terms are the same thing here: a predicate
//! `a > b` is the signal `a − b`, `&&` is `min`, `||` is `max`. Node ids are in
//! topological order (children before parents), which the evaluators rely on.
//!
//! The compiler builds programs (hash-consed and optimised); the runtime never checks
//! types, only the structural invariants [`Program::validate`] lists.

use std::fmt;

pub type NodeId = u32;

/// A temporal window in samples, `lo..=hi`; `hi = None` is unbounded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Window {
    pub lo: u64,
    pub hi: Option<u64>,
}

impl Window {
    pub fn new(lo: u64, hi: Option<u64>) -> Window {
        Window { lo, hi }
    }
}

impl fmt::Display for Window {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.hi {
            Some(hi) => write!(f, "[{}, {hi}]", self.lo),
            None => write!(f, "[{}, inf)", self.lo),
        }
    }
}

/// What an input column holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum InputKind {
    Real,
    /// 0 is false, anything else true; as a formula ⊤ = +∞, ⊥ = −∞.
    Bool,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Input {
    /// `x`, or `v[1]` for a component of a vector signal.
    pub name: String,
    /// The declared signal this column belongs to, and the component (vectors).
    pub signal: String,
    pub component: Option<usize>,
    pub kind: InputKind,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Op {
    Const(f64),
    Input(u32),
    /// ±∞ from a boolean column.
    BoolInput(u32),
    Neg(NodeId),
    Add(NodeId, NodeId),
    Sub(NodeId, NodeId),
    Mul(NodeId, NodeId),
    Div(NodeId, NodeId),
    Abs(NodeId),
    Min(Vec<NodeId>),
    Max(Vec<NodeId>),
    /// Euclidean norm of the components.
    Norm(Vec<NodeId>),
    /// Inner product of two component lists of equal length.
    Dot(Vec<NodeId>, Vec<NodeId>),
    /// The first sample k with x(k) ≥ 0, as a constant signal; +∞ if none.
    FirstTime(NodeId),
    /// min over t + w (clipped at the trace end; +∞ when empty).
    Always(Window, NodeId),
    /// max over t + w (clipped; −∞ when empty).
    Eventually(Window, NodeId),
    /// min over t − w (clipped at 0; +∞ when empty).
    Historically(Window, NodeId),
    /// max over t − w (clipped; −∞ when empty).
    Once(Window, NodeId),
    /// `lhs U[0,hi] rhs` with the strict semantics; bounded untils with lo > 0 are
    /// rewritten by the compiler into this form (see `stlc_compiler::ir`).
    Until(Option<u64>, NodeId, NodeId),
    /// `lhs S[0,hi] rhs`, the past mirror of `Until`.
    Since(Option<u64>, NodeId, NodeId),
}

impl Op {
    pub fn children(&self) -> Vec<NodeId> {
        match self {
            Op::Const(_) | Op::Input(_) | Op::BoolInput(_) => vec![],
            Op::Neg(a)
            | Op::Abs(a)
            | Op::FirstTime(a)
            | Op::Always(_, a)
            | Op::Eventually(_, a)
            | Op::Historically(_, a)
            | Op::Once(_, a) => vec![*a],
            Op::Add(a, b) | Op::Sub(a, b) | Op::Mul(a, b) | Op::Div(a, b) => vec![*a, *b],
            Op::Until(_, a, b) | Op::Since(_, a, b) => vec![*a, *b],
            Op::Min(v) | Op::Max(v) | Op::Norm(v) => v.clone(),
            Op::Dot(a, b) => a.iter().chain(b).copied().collect(),
        }
    }
}

/// A named output of the program (one per spec).
#[derive(Debug, Clone, PartialEq)]
pub struct Root {
    pub name: String,
    pub node: NodeId,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct Program {
    pub inputs: Vec<Input>,
    pub nodes: Vec<Op>,
    pub roots: Vec<Root>,
}

/// The program is malformed (a compiler bug, or a hand-built program).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InvalidProgram(pub String);

impl fmt::Display for InvalidProgram {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "invalid program: {}", self.0)
    }
}

impl std::error::Error for InvalidProgram {}

impl Program {
    /// Children come before parents, inputs exist, n-ary ops are non-empty, `Dot`
    /// operands have equal length.
    pub fn validate(&self) -> Result<(), InvalidProgram> {
        for (i, op) in self.nodes.iter().enumerate() {
            for c in op.children() {
                if c as usize >= i {
                    return Err(InvalidProgram(format!(
                        "node {i} uses node {c}, which is not before it"
                    )));
                }
            }
            match op {
                Op::Input(c) | Op::BoolInput(c) if *c as usize >= self.inputs.len() => {
                    return Err(InvalidProgram(format!(
                        "node {i} reads input {c}, which does not exist"
                    )));
                }
                Op::Min(v) | Op::Max(v) | Op::Norm(v) if v.is_empty() => {
                    return Err(InvalidProgram(format!("node {i} has no operands")));
                }
                Op::Dot(a, b) if a.len() != b.len() || a.is_empty() => {
                    return Err(InvalidProgram(format!("node {i}: dot of unequal lengths")));
                }
                Op::Always(w, _)
                | Op::Eventually(w, _)
                | Op::Historically(w, _)
                | Op::Once(w, _)
                    if w.hi.is_some_and(|h| h < w.lo) =>
                {
                    return Err(InvalidProgram(format!("node {i}: empty window {w}")));
                }
                _ => {}
            }
        }
        for r in &self.roots {
            if r.node as usize >= self.nodes.len() {
                return Err(InvalidProgram(format!(
                    "root `{}` is node {}, which does not exist",
                    r.name, r.node
                )));
            }
        }
        Ok(())
    }

    pub fn root(&self, name: &str) -> Option<&Root> {
        self.roots.iter().find(|r| r.name == name)
    }

    /// How many samples past t node `n`'s value at t depends on (`None`: all of them).
    pub fn future_horizon(&self, n: NodeId) -> Option<u64> {
        self.horizons()[n as usize]
    }

    /// [`Program::future_horizon`] of every node.
    pub fn horizons(&self) -> Vec<Option<u64>> {
        self.reach(|op| match op {
            Op::Always(w, _) | Op::Eventually(w, _) => Some(w.hi),
            Op::Until(hi, _, _) => Some(*hi),
            _ => None,
        })
    }

    /// How many samples before t node `n`'s value at t depends on (`None`: all).
    pub fn past_horizons(&self) -> Vec<Option<u64>> {
        self.reach(|op| match op {
            Op::Historically(w, _) | Op::Once(w, _) => Some(w.hi),
            Op::Since(hi, _, _) => Some(*hi),
            _ => None,
        })
    }

    /// How far each node's value reaches in one direction of time: the children's reach
    /// plus the window's upper bound for the operators `window` picks (`Some(None)`: an
    /// unbounded window); `first_time` reads the whole trace.
    fn reach(&self, window: impl Fn(&Op) -> Option<Option<u64>>) -> Vec<Option<u64>> {
        let mut h: Vec<Option<u64>> = Vec::with_capacity(self.nodes.len());
        for op in &self.nodes {
            let children = op
                .children()
                .iter()
                .try_fold(0u64, |acc, c| h[*c as usize].map(|x| acc.max(x)));
            let v = match (op, window(op)) {
                (Op::FirstTime(_), _) => None,
                (_, Some(hi)) => hi.zip(children).map(|(hi, x)| hi + x),
                (_, None) => children,
            };
            h.push(v);
        }
        h
    }
}

fn name(inputs: &[Input], c: u32) -> &str {
    inputs.get(c as usize).map_or("?", |i| i.name.as_str())
}

/// `stlc check --emit ir`: one node per line, `%n = op ...`.
impl fmt::Display for Program {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let list = |v: &[NodeId]| {
            v.iter()
                .map(|c| format!("%{c}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let bound = |h: &Option<u64>| h.map_or("inf".to_string(), |h| h.to_string());
        for (i, op) in self.nodes.iter().enumerate() {
            let text = match op {
                Op::Const(c) => format!("const {c}"),
                Op::Input(c) => format!("input {}", name(&self.inputs, *c)),
                Op::BoolInput(c) => format!("bool {}", name(&self.inputs, *c)),
                Op::Neg(a) => format!("neg %{a}"),
                Op::Add(a, b) => format!("add %{a}, %{b}"),
                Op::Sub(a, b) => format!("sub %{a}, %{b}"),
                Op::Mul(a, b) => format!("mul %{a}, %{b}"),
                Op::Div(a, b) => format!("div %{a}, %{b}"),
                Op::Abs(a) => format!("abs %{a}"),
                Op::Min(v) => format!("min {}", list(v)),
                Op::Max(v) => format!("max {}", list(v)),
                Op::Norm(v) => format!("norm {}", list(v)),
                Op::Dot(a, b) => format!("dot ({}), ({})", list(a), list(b)),
                Op::FirstTime(a) => format!("first_time %{a}"),
                Op::Always(w, a) => format!("always{w} %{a}"),
                Op::Eventually(w, a) => format!("eventually{w} %{a}"),
                Op::Historically(w, a) => format!("historically{w} %{a}"),
                Op::Once(w, a) => format!("once{w} %{a}"),
                Op::Until(h, a, b) => format!("until[0, {}] %{a}, %{b}", bound(h)),
                Op::Since(h, a, b) => format!("since[0, {}] %{a}, %{b}", bound(h)),
            };
            writeln!(f, "  %{i} = {text}")?;
        }
        for r in &self.roots {
            writeln!(f, "  spec {} = %{}", r.name, r.node)?;
        }
        Ok(())
    }
}
