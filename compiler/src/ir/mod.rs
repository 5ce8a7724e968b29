//! Lowering of checked specs to the runtime's program: a hash-consed DAG shared by all
//! specs of a task, intervals in samples, optimised by exact rewrites ([`builder`]).

pub mod builder;

use stlc_runtime::{Input, InputKind, NodeId, Program, Window as RtWindow};

use crate::formula::AdHocFormula;
use crate::hir::{ArithOp, Binding, Cmp, Formula, Task, TemporalBinOp, TemporalOp, Term, Window};
use crate::types::Ty;
use builder::{Builder, WindowOp};

/// A signal as the lowering sees it: name and type.
struct SignalInfo<'a> {
    name: &'a str,
    ty: Ty,
}

struct Lowerer<'a> {
    b: Builder,
    signals: Vec<SignalInfo<'a>>,
}

/// Lowers every spec of a checked task into one program (one root per spec).
pub fn lower_task(task: &Task, optimize: bool) -> Program {
    lower_task_with(task, Builder::new(optimize))
}

/// [`lower_task`] for evaluation on a trace with timestamps
/// ([`Builder::for_timestamps`]).
pub fn lower_task_for_timestamps(task: &Task) -> Program {
    lower_task_with(task, Builder::new(true).for_timestamps())
}

fn lower_task_with(task: &Task, b: Builder) -> Program {
    let signals = task
        .signals
        .iter()
        .map(|s| SignalInfo {
            name: &s.name,
            ty: if matches!(s.binding, Binding::Condition(_)) {
                Ty::Bool
            } else {
                s.ty
            },
        })
        .collect();
    let mut l = Lowerer { b, signals };
    for spec in &task.specs {
        let root = l.formula(&spec.formula);
        l.b.root(&spec.name, root);
    }
    l.b.finish()
}

/// Lowers an ad-hoc formula into a program with one root named `formula`.
pub fn lower_formula(f: &AdHocFormula, optimize: bool) -> Program {
    lower_formula_with(f, Builder::new(optimize))
}

/// [`lower_formula`] for evaluation on a trace with timestamps
/// ([`Builder::for_timestamps`]).
pub fn lower_formula_for_timestamps(f: &AdHocFormula) -> Program {
    lower_formula_with(f, Builder::new(true).for_timestamps())
}

fn lower_formula_with(f: &AdHocFormula, b: Builder) -> Program {
    let signals = f
        .signals
        .iter()
        .map(|(name, ty)| SignalInfo { name, ty: *ty })
        .collect();
    let mut l = Lowerer { b, signals };
    let root = l.formula(&f.formula);
    l.b.root("formula", root);
    l.b.finish()
}

/// The robustness expression of one node as text (a tree: shared nodes print at each
/// use). Predicates show as their robustness, e.g. `eventually (0.2 - d)`.
pub fn node_text(p: &Program, n: NodeId) -> String {
    use stlc_runtime::Op;
    let t = |c: &NodeId| node_text(p, *c);
    let list = |v: &[NodeId]| {
        v.iter()
            .map(|c| node_text(p, *c))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let num = |x: f64| {
        if x.is_infinite() {
            if x > 0.0 {
                "inf".to_string()
            } else {
                "-inf".to_string()
            }
        } else {
            format!("{x}")
        }
    };
    let bound = |h: &Option<u64>| h.map_or("inf)".to_string(), |h| format!("{h}]"));
    match &p.nodes[n as usize] {
        Op::Const(c) => num(*c),
        Op::Input(c) | Op::BoolInput(c) => p.inputs[*c as usize].name.clone(),
        Op::Neg(a) => format!("-{}", t(a)),
        Op::Add(a, b) => format!("({} + {})", t(a), t(b)),
        Op::Sub(a, b) => format!("({} - {})", t(a), t(b)),
        Op::Mul(a, b) => format!("({} * {})", t(a), t(b)),
        Op::Div(a, b) => format!("({} / {})", t(a), t(b)),
        Op::Abs(a) => format!("abs({})", t(a)),
        Op::Min(v) => format!("min({})", list(v)),
        Op::Max(v) => format!("max({})", list(v)),
        Op::Norm(v) => format!("norm({})", list(v)),
        Op::Dot(a, b) => format!("dot(({}), ({}))", list(a), list(b)),
        Op::FirstTime(a) => format!("first_time({} >= 0)", t(a)),
        Op::Always(w, a) => format!("always{w} {}", t(a)),
        Op::Eventually(w, a) => format!("eventually{w} {}", t(a)),
        Op::Historically(w, a) => format!("historically{w} {}", t(a)),
        Op::Once(w, a) => format!("once{w} {}", t(a)),
        Op::Until(h, a, b) => format!("({} until[0, {} {})", t(a), bound(h), t(b)),
        Op::Since(h, a, b) => format!("({} since[0, {} {})", t(a), bound(h), t(b)),
    }
}

fn window(w: &Window) -> RtWindow {
    RtWindow::new(w.lo, w.hi)
}

impl Lowerer<'_> {
    /// The components of a term (one for scalars).
    fn term(&mut self, t: &Term) -> Vec<NodeId> {
        match t {
            Term::Const(c) => vec![self.b.konst(*c)],
            Term::Signal(i) => {
                let s = &self.signals[*i];
                match s.ty {
                    Ty::Vec(n) => (0..n)
                        .map(|k| {
                            self.b.input(Input {
                                name: format!("{}[{k}]", s.name),
                                signal: s.name.to_string(),
                                component: Some(k),
                                kind: InputKind::Real,
                            })
                        })
                        .collect(),
                    _ => vec![self.b.input(Input {
                        name: s.name.to_string(),
                        signal: s.name.to_string(),
                        component: None,
                        kind: InputKind::Real,
                    })],
                }
            }
            Term::Obs(_) => unreachable!("the checker rejects observations in specs (E0029)"),
            Term::Index(v, k) => {
                let comps = self.term(v);
                vec![comps[*k]]
            }
            Term::Neg(a) => {
                let comps = self.term(a);
                comps.into_iter().map(|c| self.b.neg(c)).collect()
            }
            Term::Arith(op, a, b) => {
                let x = self.term(a);
                let y = self.term(b);
                let pairs: Vec<(NodeId, NodeId)> = match (x.len(), y.len()) {
                    (n, m) if n == m => x.into_iter().zip(y).collect(),
                    (1, _) => y.iter().map(|&v| (x[0], v)).collect(),
                    _ => x.iter().map(|&u| (u, y[0])).collect(),
                };
                pairs
                    .into_iter()
                    .map(|(u, v)| match op {
                        ArithOp::Add => self.b.add(u, v),
                        ArithOp::Sub => self.b.sub(u, v),
                        ArithOp::Mul => self.b.mul(u, v),
                        ArithOp::Div => self.b.div(u, v),
                    })
                    .collect()
            }
            Term::Abs(a) => {
                let x = self.term(a)[0];
                vec![self.b.abs(x)]
            }
            Term::Min(v) => {
                let xs = v.iter().map(|t| self.term(t)[0]).collect();
                vec![self.b.min(xs)]
            }
            Term::Max(v) => {
                let xs = v.iter().map(|t| self.term(t)[0]).collect();
                vec![self.b.max(xs)]
            }
            Term::Norm(a) => {
                let xs = self.term(a);
                vec![self.b.norm(xs)]
            }
            Term::Dot(a, b) => {
                let xs = self.term(a);
                let ys = self.term(b);
                vec![self.b.dot(xs, ys)]
            }
            Term::FirstTime(f) => {
                let x = self.formula(f);
                vec![self.b.first_time(x)]
            }
        }
    }

    fn formula(&mut self, f: &Formula) -> NodeId {
        match f {
            Formula::Const(true) => self.b.konst(f64::INFINITY),
            Formula::Const(false) => self.b.konst(f64::NEG_INFINITY),
            Formula::Pred(cmp, a, b) => {
                let x = self.term(a)[0];
                let y = self.term(b)[0];
                match cmp {
                    Cmp::Gt | Cmp::Ge => self.b.sub(x, y),
                    Cmp::Lt | Cmp::Le => self.b.sub(y, x),
                }
            }
            Formula::BoolSignal(i) => {
                let name = self.signals[*i].name;
                self.b.input(Input {
                    name: name.to_string(),
                    signal: name.to_string(),
                    component: None,
                    kind: InputKind::Bool,
                })
            }
            Formula::BoolObs(_) => {
                unreachable!("the checker rejects observations in specs (E0029)")
            }
            Formula::Not(a) => {
                let x = self.formula(a);
                self.b.neg(x)
            }
            Formula::And(v) => {
                let xs = v.iter().map(|g| self.formula(g)).collect();
                self.b.min(xs)
            }
            Formula::Or(v) => {
                let xs = v.iter().map(|g| self.formula(g)).collect();
                self.b.max(xs)
            }
            Formula::Implies(a, b) => {
                let x = self.formula(a);
                let nx = self.b.neg(x);
                let y = self.formula(b);
                self.b.max(vec![nx, y])
            }
            Formula::Temporal(op, w, a) => {
                let x = self.formula(a);
                let (kind, w) = match op {
                    TemporalOp::Always => (WindowOp::Always, window(w)),
                    TemporalOp::Eventually => (WindowOp::Eventually, window(w)),
                    TemporalOp::Historically => (WindowOp::Historically, window(w)),
                    TemporalOp::Once => (WindowOp::Once, window(w)),
                    // One sample ahead / back. Past the trace ends the window is empty and
                    // `always` gives +∞: a weak next, as RTAMT defines it.
                    TemporalOp::Next => (WindowOp::Always, RtWindow::new(1, Some(1))),
                    TemporalOp::Prev => (WindowOp::Historically, RtWindow::new(1, Some(1))),
                };
                self.b.window(kind, w, x)
            }
            Formula::TemporalBinary(op, w, a, b) => {
                let x = self.formula(a);
                let y = self.formula(b);
                match op {
                    TemporalBinOp::Until => self.b.until(window(w), x, y),
                    TemporalBinOp::Since => self.b.since(window(w), x, y),
                }
            }
        }
    }
}
