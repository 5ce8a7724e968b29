//! Ad-hoc formulas over named signals, without a task file: the front end of
//! `stlc eval --formula` and `stlc.robustness(...)`.

use stlc_grammar::{parse_formula, Span};

use crate::check::expr::{Mode, Scope, SignalEntry};
use crate::codes::Code;
use crate::diagnostic::{Diagnostic, Sink};
use crate::hir::Formula;
use crate::syntax_errors::syntax_diagnostics;
use crate::types::Ty;

/// A formula checked against the caller's signals.
#[derive(Debug, Clone)]
pub struct AdHocFormula {
    pub formula: Formula,
    /// The signal names, indexed by `SignalId`.
    pub signals: Vec<(String, Ty)>,
    /// Which of them the formula reads.
    pub used: Vec<bool>,
    pub warnings: Vec<Diagnostic>,
}

/// Whether `name` can stand for a signal in a formula: one identifier token, not a
/// keyword (`a b`, `1x`, `é`, `""` and `and` would never be read as that signal).
pub fn is_signal_name(name: &str) -> bool {
    let (tokens, errors) = stlc_grammar::lexer::lex(name);
    errors.is_empty()
        && matches!(tokens.as_slice(), [(0, stlc_grammar::Tok::Ident(n), end)] if *n == name && *end == name.len())
}

/// Checks `src` as a formula over `signals` (name, type). `sample_period` converts
/// durations; `None` rejects them.
pub fn compile_formula(
    src: &str,
    signals: &[(String, Ty)],
    sample_period: Option<f64>,
) -> Result<AdHocFormula, Vec<Diagnostic>> {
    let mut sink = Sink::default();
    let parsed = parse_formula(src);
    for d in syntax_diagnostics(&parsed.errors, src) {
        sink.push(d);
    }
    let entries: Vec<SignalEntry> = signals
        .iter()
        .map(|(name, ty)| SignalEntry {
            name: name.clone(),
            ty: *ty,
            span: Span::default(),
        })
        .collect();
    let mut used = vec![false; entries.len()];
    let signal_ids = entries
        .iter()
        .enumerate()
        .map(|(i, e)| (e.name.clone(), i))
        .collect();
    let mut specs = crate::check::expr::SpecTable::default();
    let formula = match &parsed.tree {
        Some(tree) if parsed.errors.is_empty() => {
            let mut scope = Scope {
                env: None,
                signals: &entries,
                signal_ids: &signal_ids,
                specs: &mut specs,
                later_specs: Default::default(),
                too_large: false,
                mode: Mode::Spec,
                sample_period,
                used: &mut used,
                sink: &mut sink,
            };
            scope.formula(tree)
        }
        _ => None,
    };
    if src.trim().is_empty() {
        sink.push(
            Diagnostic::error(
                Code::UnexpectedEof,
                Span::new(0, src.len()),
                "empty formula",
            )
            .with_label("expected a formula"),
        );
    }
    let has_errors = sink.has_errors();
    let diags = sink.finish();
    match formula {
        Some(formula) if !has_errors => Ok(AdHocFormula {
            formula,
            signals: signals.to_vec(),
            used,
            warnings: diags,
        }),
        _ => Err(diags),
    }
}
