//! Type checking of formulas and terms, and their translation into the checked tree.
//!
//! Formulas and terms come out of one expression grammar; this pass sorts them out, so
//! a term where a formula belongs (and the reverse) is a type error with a hint, not a
//! syntax error. Every error yields [`Checked::Error`], which silences follow-up errors
//! about the same expression.

use std::collections::HashMap;

use stlc_grammar::{
    BinaryOp, Bound, BoundValue, Expr, ExprKind, Interval, LogicOp, Span, TemporalOp, UnaryOp,
};

use crate::builtins::{self, Allowed, Builtin};
use crate::codes::Code;
use crate::diagnostic::{Diagnostic, Sink};
use crate::envs::EnvSchema;
use crate::hir::{ArithOp, Cmp, Formula, Term, Window};
use crate::suggest;
use crate::types::Ty;

/// The result of checking an expression.
#[derive(Debug, Clone)]
pub enum Checked {
    Term(Term, Ty),
    Formula(Formula),
    Error,
}

/// Most operators the specs of one task may copy in by naming other specs, all specs
/// together: ample for anything written by hand (the task files here copy in none), far
/// below what exhausts memory (the 24th spec of `sᵢ = sᵢ₋₁ && eventually sᵢ₋₁` alone
/// would be 2²⁵ nodes, gigabytes).
pub const MAX_COPIED_NODES: usize = 200_000;

/// Deepest a spec may nest once the specs it names are copied in: four times what one
/// expression may nest, and shallow enough for every recursive pass after checking
/// (lowering, showing, explaining) on a thread's default 2 MiB stack.
pub const MAX_SPEC_DEPTH: usize = 4 * stlc_grammar::MAX_NESTING as usize;

/// The specs checked so far, as later specs may name them. Naming a spec copies its
/// formula (lowering shares the copies again, hash-consed), so the table counts what
/// the copies cost.
#[derive(Debug, Default)]
pub struct SpecTable {
    /// Name → index into `specs`; `None` for a spec that did not check.
    ids: HashMap<String, Option<usize>>,
    specs: Vec<crate::hir::Spec>,
    sizes: Vec<usize>,
    /// Nodes copied in by references so far, all specs together.
    copied: usize,
}

impl SpecTable {
    /// A spec that checked; its formula must be no deeper than [`MAX_SPEC_DEPTH`].
    pub fn add(&mut self, spec: crate::hir::Spec, nodes: usize) {
        self.ids.insert(spec.name.clone(), Some(self.specs.len()));
        self.specs.push(spec);
        self.sizes.push(nodes);
    }

    /// A spec that did not check: naming it later is an error already reported.
    pub fn add_failed(&mut self, name: &str) {
        self.ids.entry(name.to_string()).or_insert(None);
    }

    pub fn into_specs(self) -> Vec<crate::hir::Spec> {
        self.specs
    }
}

/// The spec being checked and those declared after it, which it may not name yet.
#[derive(Debug, Clone, Copy, Default)]
pub struct LaterSpecs<'a> {
    /// Every spec's name → its place in the file (a map: 80 000 specs are 80 000 lookups,
    /// not 80 000 scans).
    pub order: Option<&'a HashMap<String, usize>>,
    /// The place of the spec being checked.
    pub current: usize,
}

impl LaterSpecs<'_> {
    /// 0 for the spec being checked, k for the k-th after it; `None` for earlier ones and
    /// names that are no spec.
    fn position(&self, name: &str) -> Option<usize> {
        let &j = self.order?.get(name)?;
        j.checked_sub(self.current)
    }
}

/// A name a formula can refer to.
#[derive(Debug, Clone)]
pub struct SignalEntry {
    pub name: String,
    pub ty: Ty,
    pub span: Span,
}

/// Where an expression stands, which decides what it may refer to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// The binding of signal number `index`: observations and earlier signals.
    Binding { index: usize },
    /// A spec: signals and earlier specs, no observations.
    Spec,
}

pub struct Scope<'a> {
    pub env: Option<&'a EnvSchema>,
    pub signals: &'a [SignalEntry],
    /// Signal name → index into `signals` (names are looked up for every use).
    pub signal_ids: &'a HashMap<String, usize>,
    /// Earlier specs, usable by name inside later ones.
    pub specs: &'a mut SpecTable,
    /// The spec being checked and those after it (not yet usable by name).
    pub later_specs: LaterSpecs<'a>,
    /// This spec has been refused for its size (E0015): its other references stay quiet.
    pub too_large: bool,
    pub mode: Mode,
    /// Seconds per sample, for durations.
    pub sample_period: Option<f64>,
    /// Set for each signal that is used.
    pub used: &'a mut [bool],
    pub sink: &'a mut Sink,
}

impl Scope<'_> {
    fn err(&mut self, d: Diagnostic) -> Checked {
        self.sink.push(d);
        Checked::Error
    }

    /// Checks `e` where a formula is required.
    pub fn formula(&mut self, e: &Expr) -> Option<Formula> {
        match self.check(e) {
            Checked::Formula(f) => Some(f),
            Checked::Term(_, ty) => {
                let hint = match ty {
                    Ty::Vec(_) => "compare a reduction of it, e.g. `norm(v) < 0.2`",
                    Ty::Time => "compare it with a bound, e.g. `first_time(d < 0.05) <= 50`",
                    _ => "compare it with a threshold, e.g. `x > 0.1`",
                };
                self.sink.push(
                    Diagnostic::error(
                        Code::ExpectedFormula,
                        e.span,
                        format!("expected a formula, found a {ty} term"),
                    )
                    .with_label("this has a value, not a truth value")
                    .with_hint(hint),
                );
                None
            }
            Checked::Error => None,
        }
    }

    /// Checks `e` where a numeric term is required.
    fn term(&mut self, e: &Expr, what: &str) -> Option<(Term, Ty)> {
        match self.check(e) {
            Checked::Term(t, ty) => Some((t, ty)),
            Checked::Formula(_) => {
                let bool_signal = matches!(&e.kind, ExprKind::Name(n)
                    if self.signal_ids.get(&n.name).is_some_and(|&i| self.signals[i].ty == Ty::Bool));
                let d = if bool_signal {
                    Diagnostic::error(Code::BoolArith, e.span, format!("boolean used in {what}"))
                        .with_label("this is a bool")
                        .with_hint("booleans combine with `!`, `&&` and `||`")
                } else {
                    Diagnostic::error(Code::ExpectedTerm, e.span, format!("expected a term in {what}, found a formula"))
                        .with_label("a formula has no numeric value")
                        .with_hint("compare the underlying terms instead, or combine formulas with `&&`, `||`, `->`")
                };
                self.sink.push(d);
                None
            }
            Checked::Error => None,
        }
    }

    pub fn check(&mut self, e: &Expr) -> Checked {
        match &e.kind {
            ExprKind::Number(n) => {
                if n.is_finite() {
                    Checked::Term(Term::Const(*n), Ty::Scalar)
                } else {
                    self.err(
                        Diagnostic::error(Code::BadNumber, e.span, "number literal is too large")
                            .with_label("does not fit in a 64-bit float"),
                    )
                }
            }
            ExprKind::Inf => Checked::Term(Term::Const(f64::INFINITY), Ty::Scalar),
            ExprKind::Duration(v, unit) => match self.sample_period {
                Some(dt) => Checked::Term(
                    Term::Const(duration_samples(v * unit.seconds(), dt)),
                    Ty::Time,
                ),
                None => self.no_sample_period(e.span),
            },
            ExprKind::Bool(b) => Checked::Formula(Formula::Const(*b)),
            ExprKind::Str(_) => self.err(
                Diagnostic::error(
                    Code::StringInFormula,
                    e.span,
                    "a string cannot appear in a formula or term",
                )
                .with_label("string literal"),
            ),
            ExprKind::Name(n) => self.name(&n.name, e.span),
            ExprKind::Field(base, field) => self.field(base, field, e.span),
            ExprKind::Index(base, idx) => self.index(base, idx, e.span),
            ExprKind::Call(f, args) => self.call(&f.name, f.span, args, e.span),
            ExprKind::Unary(UnaryOp::Neg, inner) => {
                let Some((t, ty)) = self.term(inner, "a negation") else {
                    return Checked::Error;
                };
                Checked::Term(Term::Neg(Box::new(t)), ty)
            }
            ExprKind::Unary(UnaryOp::Not, inner) => match self.formula(inner) {
                Some(f) => Checked::Formula(Formula::Not(Box::new(f))),
                None => Checked::Error,
            },
            ExprKind::Binary(op, a, b) => self.binary(*op, a, b, e.span),
            ExprKind::Logic(op, args) => {
                let mut out = Vec::with_capacity(args.len());
                let mut ok = true;
                for a in args {
                    match self.formula(a) {
                        Some(f) => out.push(f),
                        None => ok = false,
                    }
                }
                if !ok {
                    return Checked::Error;
                }
                Checked::Formula(match op {
                    LogicOp::And => Formula::And(out),
                    LogicOp::Or => Formula::Or(out),
                })
            }
            ExprKind::Temporal(op, interval, body) => {
                self.no_temporal_in_binding(e.span, op.keyword());
                let window = self.window(*op, interval.as_deref());
                let body = self.formula(body);
                match (window, body) {
                    (Some(w), Some(b)) => Checked::Formula(Formula::Temporal(*op, w, Box::new(b))),
                    _ => Checked::Error,
                }
            }
            ExprKind::TemporalBinary(op, interval, a, b) => {
                self.no_temporal_in_binding(e.span, op.keyword());
                let window = match interval {
                    Some(i) => self.interval(i),
                    None => Some(Window::UNBOUNDED),
                };
                let fa = self.formula(a);
                let fb = self.formula(b);
                match (window, fa, fb) {
                    (Some(w), Some(fa), Some(fb)) => Checked::Formula(Formula::TemporalBinary(
                        *op,
                        w,
                        Box::new(fa),
                        Box::new(fb),
                    )),
                    _ => Checked::Error,
                }
            }
            ExprKind::Error => Checked::Error,
            ExprKind::TooDeep => self.err(
                Diagnostic::error(Code::TooDeep, e.span, "expression nested too deeply")
                    .with_label(format!(
                        "more than {} levels of nesting",
                        stlc_grammar::MAX_NESTING
                    ))
                    .with_hint("split it into several specs or signals"),
            ),
        }
    }

    fn no_temporal_in_binding(&mut self, span: Span, kw: &str) {
        if let Mode::Binding { .. } = self.mode {
            self.sink.push(
                Diagnostic::error(
                    Code::SignalType,
                    span,
                    format!("`{kw}` in a signal binding"),
                )
                .with_label("a signal is a value per sample; temporal operators belong in specs")
                .with_hint("declare the signal from the observation and use it in a `spec`"),
            );
        }
    }

    fn no_sample_period(&mut self, span: Span) -> Checked {
        let env = self
            .env
            .map_or("these signals".to_string(), |e| format!("`{}`", e.id));
        self.err(
            Diagnostic::error(
                Code::NoSamplePeriod,
                span,
                format!("{env} has no sample period, so durations have no meaning"),
            )
            .with_label("a duration")
            .with_hint("write the bound in samples, without a unit"),
        )
    }

    /// The formula of spec `i`, copied in where its name stands, unless the copies
    /// would outgrow [`MAX_COPIED_NODES`].
    fn copy_spec(&mut self, i: usize, span: Span) -> Checked {
        if self.too_large {
            return Checked::Error;
        }
        let size = self.specs.sizes[i];
        let total = self.specs.copied.saturating_add(size);
        if total > MAX_COPIED_NODES {
            self.too_large = true;
            let name = &self.specs.specs[i].name;
            return self.err(
                Diagnostic::error(
                    Code::SpecTooLarge,
                    span,
                    format!("naming `{name}` here makes the specs too large"),
                )
                .with_label(format!("copies the {size} operators of `{name}` in"))
                .with_note(format!(
                    "a spec's name stands for its whole formula; the copies would pass {MAX_COPIED_NODES} operators"
                ))
                .with_hint(format!("name `{name}` fewer times, or write what it shares over signals")),
            );
        }
        self.specs.copied = total;
        Checked::Formula(self.specs.specs[i].formula.clone())
    }

    fn name(&mut self, name: &str, span: Span) -> Checked {
        if let Some(&i) = self.signal_ids.get(name) {
            if let Mode::Binding { index } = self.mode {
                if i >= index {
                    let decl = self.signals[i].span;
                    let msg = if i == index {
                        format!("signal `{name}` is defined in terms of itself")
                    } else {
                        format!("signal `{name}` is used before its declaration")
                    };
                    return self.err(
                        Diagnostic::error(Code::UseBeforeDecl, span, msg)
                            .with_label("used here")
                            .with_secondary(decl, "declared here")
                            .with_hint("a binding may only use signals declared above it"),
                    );
                }
            }
            self.used[i] = true;
            let ty = self.signals[i].ty;
            if ty.is_error() {
                // Its declaration was already reported.
                return Checked::Error;
            }
            return if ty == Ty::Bool {
                Checked::Formula(Formula::BoolSignal(i))
            } else {
                Checked::Term(Term::Signal(i), ty)
            };
        }
        if self.mode == Mode::Spec {
            if let Some(&entry) = self.specs.ids.get(name) {
                // A spec that did not check has had its error already.
                return entry.map_or(Checked::Error, |i| self.copy_spec(i, span));
            }
        }
        if let Some(pos) = self.later_specs.position(name) {
            let msg = if pos == 0 {
                format!("spec `{name}` refers to itself")
            } else {
                format!("spec `{name}` is used before its declaration")
            };
            return self.err(
                Diagnostic::error(Code::UseBeforeDecl, span, msg)
                    .with_label("not declared yet")
                    .with_hint("a spec may only use specs declared above it"),
            );
        }
        if name == "obs" {
            return self.err(
                Diagnostic::error(Code::UnknownName, span, "`obs` needs a field")
                    .with_label("write `obs.FIELD`"),
            );
        }
        let mut d = Diagnostic::error(Code::UnknownName, span, format!("unknown signal `{name}`"))
            .with_label("not declared");
        let mut candidates: Vec<&str> = self.signals.iter().map(|s| s.name.as_str()).collect();
        if self.mode == Mode::Spec {
            candidates.extend(self.specs.specs.iter().map(|s| s.name.as_str()));
        }
        if let Some(best) = suggest::closest(name, candidates) {
            d = d.with_suggestion(span, name, Some(best));
        } else if let Some(field) = self.env.and_then(|env| env.field(name)) {
            d = d.with_hint(format!(
                "`{name}` is an observation of `{}`; declare it: `signal {name}: {} = obs.{name}`",
                self.env.map_or("", |e| e.id.as_str()),
                field.ty
            ));
        } else if builtins::lookup(name).is_some() {
            d = d.with_hint(format!("`{name}` is a function: `{name}(...)`"));
        }
        self.err(d)
    }

    fn field(&mut self, base: &Expr, field: &stlc_grammar::Ident, span: Span) -> Checked {
        let is_obs = matches!(&base.kind, ExprKind::Name(n) if n.name == "obs");
        if !is_obs {
            let found = self.check(base);
            if matches!(found, Checked::Error) {
                return Checked::Error;
            }
            return self.err(
                Diagnostic::error(
                    Code::UnknownField,
                    field.span,
                    format!("no field `{}` here", field.name),
                )
                .with_label("only `obs` has fields")
                .with_hint("index vectors with `v[i]`"),
            );
        }
        let Some(env) = self.env else {
            return self.err(
                Diagnostic::error(Code::UnknownName, base.span, "there is no environment here")
                    .with_label("`obs` is only available in a task's signal bindings"),
            );
        };
        let Some(idx) = env.fields.iter().position(|f| f.name == field.name) else {
            let names = env.fields.iter().map(|f| f.name.as_str());
            let best = suggest::closest(&field.name, names);
            let mut d = Diagnostic::error(
                Code::UnknownField,
                field.span,
                format!("`{}` has no observation `{}`", env.id, field.name),
            )
            .with_label("unknown observation")
            .with_suggestion(field.span, &field.name, best);
            if field.name == "handle_qpos" && env.id == "Door" {
                d = d.with_note("`handle_qpos` exists only with `use_latch = true`");
            } else {
                let list: Vec<&str> = env.fields.iter().map(|f| f.name.as_str()).collect();
                d = d.with_note(format!("the observations are {}", list.join(", ")));
            }
            return self.err(d);
        };
        if self.mode == Mode::Spec {
            let f = &env.fields[idx];
            return self.err(
                Diagnostic::error(
                    Code::ObsInSpec,
                    span,
                    "specs read observations through signals",
                )
                .with_label("observation used in a formula")
                .with_hint(format!(
                    "declare `signal {}: {} = obs.{}` and use `{}` here",
                    f.name, f.ty, f.name, f.name
                )),
            );
        }
        let ty = env.fields[idx].ty;
        if ty == Ty::Bool {
            Checked::Formula(Formula::BoolObs(idx))
        } else {
            Checked::Term(Term::Obs(idx), ty)
        }
    }

    fn index(&mut self, base: &Expr, idx: &[Expr], span: Span) -> Checked {
        let Some((t, ty)) = self.term(base, "an index expression") else {
            return Checked::Error;
        };
        let Ty::Vec(width) = ty else {
            return self.err(
                Diagnostic::error(Code::BadIndex, span, format!("cannot index a {ty}"))
                    .with_label(format!("this is a {ty}"))
                    .with_secondary(base.span, "only vectors have components"),
            );
        };
        let [i] = idx else {
            return self.err(
                Diagnostic::error(
                    Code::BadIndex,
                    span,
                    "an index takes exactly one component number",
                )
                .with_label(format!("{} indices given", idx.len())),
            );
        };
        let number = match &i.kind {
            ExprKind::Number(n) => Some(*n),
            ExprKind::Unary(UnaryOp::Neg, inner) => match inner.kind {
                ExprKind::Number(n) => Some(-n),
                _ => None,
            },
            _ => None,
        };
        let Some(n) = number else {
            return self.err(
                Diagnostic::error(
                    Code::BadIndex,
                    i.span,
                    "an index must be an integer constant",
                )
                .with_label("not a constant"),
            );
        };
        let valid = format!("valid indices are 0 to {}", width - 1);
        if n.fract() != 0.0 {
            return self.err(
                Diagnostic::error(Code::BadIndex, i.span, "an index must be a whole number")
                    .with_label(valid),
            );
        }
        if n < 0.0 || n >= width as f64 {
            // A whole number in full (`{n}` would print 2⁶⁴ as 18446744073709552000).
            let shown = format!("{n:.0}");
            return self.err(
                Diagnostic::error(
                    Code::BadIndex,
                    i.span,
                    format!("index {shown} is out of range for a vec{width}"),
                )
                .with_label(valid)
                .with_hint_opt(
                    (n < 0.0).then(|| {
                        format!("components count from 0: the last one is `[{}]`", width - 1)
                    }),
                ),
            );
        }
        let t = Term::Index(Box::new(t), n as usize);
        Checked::Term(t, Ty::Scalar)
    }

    fn call(&mut self, name: &str, name_span: Span, args: &[Expr], span: Span) -> Checked {
        let Some(function) = builtins::lookup(name) else {
            return self.unknown_function(name, name_span);
        };
        if !function.arity.accepts(args.len()) {
            return self.err(
                Diagnostic::error(
                    Code::Arity,
                    span,
                    format!(
                        "`{name}` takes {}, found {}",
                        function.arguments,
                        args.len()
                    ),
                )
                .with_label("wrong number of arguments"),
            );
        }
        if function.allowed == Allowed::SpecsOnly {
            if let Mode::Binding { .. } = self.mode {
                self.no_temporal_in_binding(span, name);
                return Checked::Error;
            }
        }
        // The table fixed the name, the arity and the place; what is left is the typing.
        match function.builtin {
            Builtin::FirstTime => match self.formula(&args[0]) {
                Some(f) => Checked::Term(Term::FirstTime(Box::new(f)), Ty::Time),
                None => Checked::Error,
            },
            Builtin::Abs => {
                let Some((t, ty)) = self.scalar_arg(&args[0], name) else {
                    return Checked::Error;
                };
                Checked::Term(Term::Abs(Box::new(t)), ty)
            }
            Builtin::Min | Builtin::Max => {
                let mut terms = Vec::new();
                let mut tys = Vec::new();
                for a in args {
                    let Some((t, ty)) = self.scalar_arg(a, name) else {
                        return Checked::Error;
                    };
                    terms.push(t);
                    tys.push((ty, a));
                }
                let Some(ty) = self.unify_scalarish(&tys, name) else {
                    return Checked::Error;
                };
                let t = if function.builtin == Builtin::Min {
                    Term::Min(terms)
                } else {
                    Term::Max(terms)
                };
                Checked::Term(t, ty)
            }
            Builtin::Norm => {
                let Some((t, ty)) = self.term(&args[0], "`norm`") else {
                    return Checked::Error;
                };
                match ty {
                    Ty::Vec(_) => Checked::Term(Term::Norm(Box::new(t)), Ty::Scalar),
                    // The norm of a scalar is its absolute value; accept it.
                    Ty::Scalar => Checked::Term(Term::Abs(Box::new(t)), Ty::Scalar),
                    _ => self.err(
                        Diagnostic::error(
                            Code::UnitMismatch,
                            args[0].span,
                            format!("`norm` of a {ty}"),
                        )
                        .with_label("expected a vector"),
                    ),
                }
            }
            Builtin::Dot => {
                let a = self.term(&args[0], "`dot`");
                let b = self.term(&args[1], "`dot`");
                let (Some((ta, tya)), Some((tb, tyb))) = (a, b) else {
                    return Checked::Error;
                };
                match (tya, tyb) {
                    (Ty::Vec(n), Ty::Vec(m)) if n == m => {
                        Checked::Term(Term::Dot(Box::new(ta), Box::new(tb)), Ty::Scalar)
                    }
                    (Ty::Vec(n), Ty::Vec(m)) => self.err(
                        Diagnostic::error(
                            Code::WidthMismatch,
                            span,
                            format!("`dot` of a vec{n} and a vec{m}"),
                        )
                        .with_label("widths differ")
                        .with_secondary(args[0].span, format!("vec{n}"))
                        .with_secondary(args[1].span, format!("vec{m}")),
                    ),
                    _ => {
                        let bad = if matches!(tya, Ty::Vec(_)) {
                            &args[1]
                        } else {
                            &args[0]
                        };
                        let ty = if matches!(tya, Ty::Vec(_)) { tyb } else { tya };
                        self.err(
                            Diagnostic::error(
                                Code::VectorScalar,
                                bad.span,
                                format!("`dot` needs two vectors, found a {ty}"),
                            )
                            .with_label("not a vector")
                            .with_hint("for scalars use `*`"),
                        )
                    }
                }
            }
        }
    }

    fn unknown_function(&mut self, name: &str, name_span: Span) -> Checked {
        let temporal = [
            "always",
            "eventually",
            "globally",
            "finally",
            "until",
            "next",
            "once",
            "historically",
        ];
        let best = suggest::closest(name, builtins::names());
        let hint = if best.is_some() {
            None
        } else if name == "globally" || name == "finally" {
            Some(format!(
                "temporal operators are keywords: `{} (...)`",
                if name == "globally" {
                    "always"
                } else {
                    "eventually"
                }
            ))
        } else if temporal.contains(&name) {
            Some("temporal operators are keywords".to_string())
        } else {
            None
        };
        self.err(
            Diagnostic::error(
                Code::UnknownFunction,
                name_span,
                format!("unknown function `{name}`"),
            )
            .with_label("not a function")
            .with_suggestion(name_span, name, best)
            .with_hint_opt(hint)
            .with_note(format!("the functions are {}", builtins::names_text())),
        )
    }

    /// An argument that must be scalar-like (scalar or time).
    fn scalar_arg(&mut self, e: &Expr, f: &str) -> Option<(Term, Ty)> {
        let (t, ty) = self.term(e, &format!("`{f}`"))?;
        if let Ty::Vec(n) = ty {
            self.sink.push(
                Diagnostic::error(Code::VectorScalar, e.span, format!("`{f}` of a vec{n}"))
                    .with_label("expected a scalar")
                    .with_hint("reduce the vector first: `norm(v)` or `v[i]`"),
            );
            return None;
        }
        Some((t, ty))
    }

    /// Scalars and times may mix only where the scalar is a plain number (samples).
    fn unify_scalarish(&mut self, tys: &[(Ty, &Expr)], what: &str) -> Option<Ty> {
        let time = tys.iter().find(|(t, _)| *t == Ty::Time);
        let Some((_, te)) = time else {
            return Some(Ty::Scalar);
        };
        for (ty, e) in tys {
            if *ty == Ty::Scalar && !is_constant(e) {
                self.sink.push(
                    Diagnostic::error(
                        Code::UnitMismatch,
                        e.span,
                        format!("a scalar and a time in {what}"),
                    )
                    .with_label("this is not a time")
                    .with_secondary(te.span, "this is a time"),
                );
                return None;
            }
        }
        Some(Ty::Time)
    }

    fn binary(&mut self, op: BinaryOp, a: &Expr, b: &Expr, span: Span) -> Checked {
        match op {
            BinaryOp::Implies => {
                let fa = self.formula(a);
                let fb = self.formula(b);
                match (fa, fb) {
                    (Some(fa), Some(fb)) => {
                        Checked::Formula(Formula::Implies(Box::new(fa), Box::new(fb)))
                    }
                    _ => Checked::Error,
                }
            }
            BinaryOp::Eq | BinaryOp::Ne => {
                let _ = self.check(a);
                let _ = self.check(b);
                self.err(
                    Diagnostic::error(
                        Code::Equality,
                        span,
                        format!("`{}` has no robustness", op.symbol()),
                    )
                    .with_label("exact comparison of real numbers")
                    .with_hint(if op == BinaryOp::Eq {
                        "compare with a tolerance: `abs(a - b) < 0.01`"
                    } else {
                        "compare with a tolerance: `abs(a - b) > 0.01`"
                    }),
                )
            }
            BinaryOp::Lt | BinaryOp::Le | BinaryOp::Gt | BinaryOp::Ge => {
                let ta = self.term(a, "a comparison");
                let tb = self.term(b, "a comparison");
                let (Some((ta, tya)), Some((tb, tyb))) = (ta, tb) else {
                    return Checked::Error;
                };
                for (ty, e) in [(tya, a), (tyb, b)] {
                    if let Ty::Vec(n) = ty {
                        return self.err(
                            Diagnostic::error(
                                Code::VectorScalar,
                                e.span,
                                format!("cannot compare a vec{n}"),
                            )
                            .with_label(format!("this is a vec{n}"))
                            .with_hint("compare a scalar: `norm(v)`, `v[i]` or `dot(u, v)`"),
                        );
                    }
                }
                if self
                    .unify_scalarish(&[(tya, a), (tyb, b)], "a comparison")
                    .is_none()
                {
                    return Checked::Error;
                }
                let cmp = match op {
                    BinaryOp::Lt => Cmp::Lt,
                    BinaryOp::Le => Cmp::Le,
                    BinaryOp::Gt => Cmp::Gt,
                    _ => Cmp::Ge,
                };
                Checked::Formula(Formula::Pred(cmp, ta, tb))
            }
            BinaryOp::Add | BinaryOp::Sub | BinaryOp::Mul | BinaryOp::Div => {
                let what = format!("`{}`", op.symbol());
                let ta = self.term(a, &what);
                let tb = self.term(b, &what);
                let (Some((ta, tya)), Some((tb, tyb))) = (ta, tb) else {
                    return Checked::Error;
                };
                let arith = match op {
                    BinaryOp::Add => ArithOp::Add,
                    BinaryOp::Sub => ArithOp::Sub,
                    BinaryOp::Mul => ArithOp::Mul,
                    _ => ArithOp::Div,
                };
                let Some(ty) = self.arith_type(arith, (tya, a), (tyb, b), span) else {
                    return Checked::Error;
                };
                // Constant arithmetic must have a value: the runtime would read `0/0` as 0
                // (see stlc_runtime::arith), which is never what was meant.
                if let (Some(x), Some(y)) = (const_value(&ta), const_value(&tb)) {
                    let raw = match arith {
                        ArithOp::Add => x + y,
                        ArithOp::Sub => x - y,
                        ArithOp::Mul => x * y,
                        ArithOp::Div => x / y,
                    };
                    // NaN has no value; finite numbers that overflow (`1e308 * 10`,
                    // `1 / 0`) would become a threshold of ±inf, a robustness of ∓inf
                    // everywhere, not the number that was written.
                    let problem = if raw.is_nan() {
                        Some((
                            "has no value",
                            "undefined (not a number)",
                            "`0/0`, `inf - inf`, `0 * inf` and `inf / inf` are undefined",
                        ))
                    } else if raw.is_infinite() && x.is_finite() && y.is_finite() {
                        let label = if arith == ArithOp::Div && y == 0.0 {
                            "division by zero"
                        } else {
                            "overflows a 64-bit float"
                        };
                        let note = "write `inf` or `-inf` if an infinite bound is meant";
                        Some(("has no finite value", label, note))
                    } else {
                        None
                    };
                    if let Some((what, label, note)) = problem {
                        let (x, sym, y) = (crate::show::num(x), op.symbol(), crate::show::num(y));
                        self.sink.push(
                            Diagnostic::error(
                                Code::UndefinedConstant,
                                span,
                                format!("`{x} {sym} {y}` {what}"),
                            )
                            .with_label(label)
                            .with_note(note),
                        );
                        return Checked::Error;
                    }
                }
                Checked::Term(Term::Arith(arith, Box::new(ta), Box::new(tb)), ty)
            }
        }
    }

    fn arith_type(
        &mut self,
        op: ArithOp,
        (ta, a): (Ty, &Expr),
        (tb, b): (Ty, &Expr),
        span: Span,
    ) -> Option<Ty> {
        use Ty::*;
        let additive = matches!(op, ArithOp::Add | ArithOp::Sub);
        let sym = match op {
            ArithOp::Add => "+",
            ArithOp::Sub => "-",
            ArithOp::Mul => "*",
            ArithOp::Div => "/",
        };
        let out = match (ta, tb) {
            (Scalar, Scalar) => Some(Scalar),
            (Vec(n), Vec(m)) if additive => {
                if n == m {
                    Some(Vec(n))
                } else {
                    self.sink.push(
                        Diagnostic::error(
                            Code::WidthMismatch,
                            span,
                            format!("cannot apply `{sym}` to a vec{n} and a vec{m}"),
                        )
                        .with_label("widths differ")
                        .with_secondary(a.span, format!("vec{n}"))
                        .with_secondary(b.span, format!("vec{m}")),
                    );
                    return None;
                }
            }
            (Vec(_), Vec(_)) => {
                self.sink.push(
                    Diagnostic::error(Code::VectorScalar, span, format!("`{sym}` of two vectors"))
                        .with_label("vectors only add and subtract")
                        .with_hint("for the inner product use `dot(u, v)`"),
                );
                return None;
            }
            (Vec(n), Scalar) if !additive => Some(Vec(n)),
            (Scalar, Vec(n)) if op == ArithOp::Mul => Some(Vec(n)),
            (Vec(_), Scalar) | (Scalar, Vec(_)) => {
                let (ve, vt, se) = if matches!(ta, Vec(_)) {
                    (a, ta, b)
                } else {
                    (b, tb, a)
                };
                self.sink.push(
                    Diagnostic::error(
                        Code::VectorScalar,
                        span,
                        format!("cannot apply `{sym}` to a {vt} and a scalar"),
                    )
                    .with_label("vector and scalar mixed")
                    .with_secondary(ve.span, format!("{vt}"))
                    .with_secondary(se.span, "scalar")
                    .with_hint("use a component `v[i]` or the length `norm(v)`"),
                );
                return None;
            }
            (Time, Time) if additive => Some(Time),
            (Time, Scalar) | (Scalar, Time) => {
                let (se, te) = if ta == Scalar { (a, b) } else { (b, a) };
                if !is_constant(se) {
                    self.sink.push(
                        Diagnostic::error(
                            Code::UnitMismatch,
                            span,
                            format!("cannot apply `{sym}` to a time and a scalar signal"),
                        )
                        .with_label("units do not fit")
                        .with_secondary(te.span, "a time")
                        .with_secondary(se.span, "a scalar"),
                    );
                    return None;
                }
                if op == ArithOp::Div && ta == Scalar {
                    self.sink.push(
                        Diagnostic::error(
                            Code::UnitMismatch,
                            span,
                            "dividing by a time has no unit here",
                        )
                        .with_label("units do not fit"),
                    );
                    return None;
                }
                Some(Time)
            }
            (Time, _) | (_, Time) => {
                self.sink.push(
                    Diagnostic::error(
                        Code::UnitMismatch,
                        span,
                        format!(
                            "cannot apply `{sym}` to a time and a {}",
                            if ta == Time { tb } else { ta }
                        ),
                    )
                    .with_label("units do not fit"),
                );
                return None;
            }
            _ => Some(Scalar),
        };
        out
    }

    fn window(&mut self, op: TemporalOp, interval: Option<&Interval>) -> Option<Window> {
        match (op.takes_interval(), interval) {
            (true, Some(i)) => self.interval(i),
            (true, None) => Some(Window::UNBOUNDED),
            (false, None) => Some(Window { lo: 1, hi: Some(1) }),
            (false, Some(i)) => {
                let other = if op == TemporalOp::Next {
                    "eventually"
                } else {
                    "once"
                };
                self.sink.push(
                    Diagnostic::error(
                        Code::IntervalOnShift,
                        i.span,
                        format!("`{}` takes no interval", op.keyword()),
                    )
                    .with_label("remove this interval")
                    .with_hint(format!("for a shift by k samples write `{other}[k,k]`")),
                );
                None
            }
        }
    }

    /// Checks an interval and converts it to samples.
    pub fn interval(&mut self, i: &Interval) -> Option<Window> {
        let lo = self.bound(&i.lo)?;
        let hi = self.bound(&i.hi)?;
        let lo = match lo {
            Some(lo) => lo,
            None => {
                self.sink.push(
                    Diagnostic::error(
                        Code::BadInfBound,
                        i.lo.span,
                        "the lower bound cannot be `inf`",
                    )
                    .with_label("infinite lower bound")
                    .with_hint("only the upper bound may be infinite: `[a, inf)`"),
                );
                return None;
            }
        };
        if i.open_hi && hi.is_some() {
            self.sink.push(
                Diagnostic::error(
                    Code::BadInfBound,
                    i.span,
                    "a finite upper bound must be closed with `]`",
                )
                .with_label("`)` after a finite bound")
                .with_hint(format!(
                    "time is discrete: write `[{}, {}]`",
                    lo,
                    hi.unwrap_or(1).saturating_sub(1)
                )),
            );
            return None;
        }
        if let Some(h) = hi {
            if lo > h {
                self.sink.push(
                    Diagnostic::error(
                        Code::ReversedInterval,
                        i.span,
                        format!("interval [{lo}, {h}] is empty"),
                    )
                    .with_label("the lower bound is larger than the upper bound")
                    .with_secondary(i.lo.span, format!("lower bound {lo}"))
                    .with_secondary(i.hi.span, format!("upper bound {h}"))
                    .with_hint(format!("swap them: `[{h}, {lo}]`")),
                );
                return None;
            }
        }
        Some(Window { lo, hi })
    }

    /// `Some(None)` is `inf`; `None` is an error (reported).
    fn bound(&mut self, b: &Bound) -> Option<Option<u64>> {
        if b.negative {
            self.sink.push(
                Diagnostic::error(Code::NegativeBound, b.span, "interval bounds cannot be negative")
                    .with_label("negative bound")
                    .with_hint("bounds are offsets from now; past operators (`once`, `historically`, `since`) look backwards"),
            );
            return None;
        }
        let samples = match b.value {
            // `inf` is legal only as the upper bound; the caller reports a lower `inf`.
            BoundValue::Inf => return Some(None),
            BoundValue::Samples(n) => {
                if !n.is_finite() {
                    self.sink.push(Diagnostic::error(
                        Code::BadNumber,
                        b.span,
                        "number literal is too large",
                    ));
                    return None;
                }
                if n.fract() != 0.0 {
                    self.sink.push(
                        Diagnostic::error(
                            Code::FractionalBound,
                            b.span,
                            format!("bound {n} is not a whole number of samples"),
                        )
                        .with_label("not an integer")
                        .with_hint_opt(self.sample_period.map(|dt| {
                            format!(
                                "for a time in seconds add the unit: `{n}s` (one sample is {dt} s)"
                            )
                        })),
                    );
                    return None;
                }
                n
            }
            BoundValue::Time(v, unit) => {
                let Some(dt) = self.sample_period else {
                    self.no_sample_period(b.span);
                    return None;
                };
                let samples = v * unit.seconds() / dt;
                let whole = near_whole(samples);
                // A positive time that rounds to no samples at all is not "0 up to
                // rounding": it is shorter than one sample (or the period is huge).
                let below_one = samples.round() == 0.0 && v != 0.0;
                let Some(rounded) = whole.filter(|_| !below_one) else {
                    // Below one sample, 0 would make the operator look at one instant.
                    let whole = if below_one {
                        vec![1.0]
                    } else {
                        vec![samples.floor(), samples.ceil()]
                    };
                    let hint = whole
                        .iter()
                        .filter(|&&n| n * dt <= 1e15)
                        .map(|&n| format!("{}s", secs_for(n, dt)))
                        .collect::<Vec<_>>()
                        .join(" or ");
                    let label = if samples < 1e-4 {
                        format!("{samples:.3e} samples")
                    } else {
                        format!("{samples:.4} samples")
                    };
                    self.sink.push(
                        Diagnostic::error(
                            Code::FractionalBound,
                            b.span,
                            if below_one {
                                format!("{v}{} is shorter than one sample", unit.suffix())
                            } else {
                                format!("{v}{} is not a whole number of samples", unit.suffix())
                            },
                        )
                        .with_label(label)
                        .with_note(format!("one sample is {} s", fmt_period(dt)))
                        .with_hint_opt((!hint.is_empty()).then(|| format!("use {hint}"))),
                    );
                    return None;
                };
                rounded
            }
        };
        if samples > 1e15 {
            self.sink.push(Diagnostic::error(
                Code::BadNumber,
                b.span,
                "interval bound is too large",
            ));
            return None;
        }
        Some(Some(samples as u64))
    }
}

/// A duration in samples. Within rounding of a whole number it is that number, as an
/// interval bound is: 0.3 s at 0.1 s a sample is sample 3, not 2.9999999999999996, so
/// `first_time(φ) <= 0.3s` holds when φ first holds at sample 3.
fn duration_samples(seconds: f64, dt: f64) -> f64 {
    let samples = seconds / dt;
    near_whole(samples).unwrap_or(samples)
}

/// The whole number `samples` is up to rounding (0.3 / 0.1 = 2.9999999999999996 is 3),
/// relative to its size; `None` when it is not one.
fn near_whole(samples: f64) -> Option<f64> {
    let rounded = samples.round();
    ((samples - rounded).abs() <= 1e-9 * rounded.abs().max(1.0)).then_some(rounded)
}

/// `n` samples in seconds, written as briefly as reads back as exactly `n` samples: a
/// period such as float32's 0.1 (0.100000001490116…) needs more digits than `0.9`.
fn secs_for(n: f64, dt: f64) -> String {
    let exact = n * dt;
    for digits in 1..=17 {
        let text = trim_decimals(&format!("{exact:.digits$}"));
        let back: f64 = text.parse().unwrap_or(f64::NAN);
        let samples = back / dt;
        if (samples - n).abs() <= 1e-9 * n.max(1.0) {
            return text;
        }
    }
    format!("{exact}")
}

/// The sample period as a person reads it; full precision when six decimals would show
/// 0 or hide digits.
fn fmt_period(dt: f64) -> String {
    let short = fmt_secs(dt);
    if short.parse::<f64>().ok() == Some(dt) {
        short
    } else {
        format!("{dt}")
    }
}

fn trim_decimals(s: &str) -> String {
    if s.contains('.') {
        let t = s.trim_end_matches('0').trim_end_matches('.');
        if t.is_empty() || t == "-" {
            "0".into()
        } else {
            t.to_string()
        }
    } else {
        s.to_string()
    }
}

fn fmt_secs(x: f64) -> String {
    let s = format!("{x:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s.is_empty() {
        "0".into()
    } else {
        s.to_string()
    }
}

/// An expression of plain numbers (`50`, `-1`, `2 * 25`): mixes with times as a count
/// of samples.
/// The value of a constant term (numbers, `inf`, and arithmetic, `abs`, `min`, `max` of
/// them), with IEEE semantics; `None` when it reads a signal.
fn const_value(t: &Term) -> Option<f64> {
    match t {
        Term::Const(c) => Some(*c),
        Term::Neg(a) => const_value(a).map(|v| -v),
        Term::Abs(a) => const_value(a).map(f64::abs),
        Term::Arith(op, a, b) => {
            let (x, y) = (const_value(a)?, const_value(b)?);
            Some(match op {
                ArithOp::Add => x + y,
                ArithOp::Sub => x - y,
                ArithOp::Mul => x * y,
                ArithOp::Div => x / y,
            })
        }
        Term::Min(v) => v
            .iter()
            .try_fold(f64::INFINITY, |m, t| Some(m.min(const_value(t)?))),
        Term::Max(v) => v
            .iter()
            .try_fold(f64::NEG_INFINITY, |m, t| Some(m.max(const_value(t)?))),
        _ => None,
    }
}

fn is_constant(e: &Expr) -> bool {
    match &e.kind {
        ExprKind::Number(_) | ExprKind::Inf => true,
        ExprKind::Unary(UnaryOp::Neg, inner) => is_constant(inner),
        ExprKind::Binary(BinaryOp::Add | BinaryOp::Sub | BinaryOp::Mul | BinaryOp::Div, a, b) => {
            is_constant(a) && is_constant(b)
        }
        ExprKind::Call(f, args)
            if builtins::lookup(&f.name).is_some_and(|f| f.constant_of_constants) =>
        {
            args.iter().all(is_constant)
        }
        _ => false,
    }
}
