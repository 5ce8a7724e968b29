//! The compiler's diagnostics as LSP diagnostics: the same code and message as
//! `stlc check`, the primary label and the `note:` / `help:` lines below the message,
//! secondary labels as related information.

use lsp_types::{
    Diagnostic as LspDiagnostic, DiagnosticRelatedInformation, DiagnosticSeverity, DiagnosticTag,
    Location, NumberOrString, Uri,
};

use stlc_compiler::codes::Code;
use stlc_compiler::diagnostic::{Diagnostic, Severity};

use super::document::LineIndex;

/// Converts one diagnostic. With `related` false (a client that cannot show related
/// information) the secondary labels become lines of the message instead.
pub fn to_lsp(
    d: &Diagnostic,
    uri: &Uri,
    text: &str,
    index: &LineIndex,
    related: bool,
) -> LspDiagnostic {
    let mut message = d.message.clone();
    if !d.label.is_empty() {
        message.push('\n');
        message.push_str(&d.label);
    }
    if !related {
        for l in &d.secondary {
            let p = index.position(text, l.span.start as usize);
            message.push_str(&format!(
                "\n{}:{}: {}",
                p.line + 1,
                p.character + 1,
                l.message
            ));
        }
    }
    for n in &d.notes {
        message.push_str("\nnote: ");
        message.push_str(n);
    }
    for h in &d.hints {
        message.push_str("\nhelp: ");
        message.push_str(h);
    }
    let related_information = (related && !d.secondary.is_empty()).then(|| {
        d.secondary
            .iter()
            .map(|l| DiagnosticRelatedInformation {
                location: Location::new(uri.clone(), index.range(text, l.span)),
                message: l.message.clone(),
            })
            .collect()
    });
    let tags = match d.code {
        Code::UnusedSignal => Some(vec![DiagnosticTag::UNNECESSARY]),
        _ => None,
    };
    LspDiagnostic {
        range: index.range(text, d.span),
        severity: Some(match d.severity {
            Severity::Error => DiagnosticSeverity::ERROR,
            Severity::Warning => DiagnosticSeverity::WARNING,
        }),
        code: Some(NumberOrString::String(d.code.as_str().to_string())),
        code_description: None,
        source: Some("stlc".to_string()),
        message,
        related_information,
        tags,
        data: None,
    }
}

pub fn all(
    diags: &[Diagnostic],
    uri: &Uri,
    text: &str,
    index: &LineIndex,
    related: bool,
) -> Vec<LspDiagnostic> {
    diags
        .iter()
        .map(|d| to_lsp(d, uri, text, index, related))
        .collect()
}

/// The most diagnostics published for one document. Editors slow down long before a
/// few thousand squiggles are useful; `stlc check` still lists them all.
pub const MAX_DIAGNOSTICS: usize = 1000;

/// What is published for a document: every diagnostic when there are at most `max`,
/// else `max` of them — errors before warnings, each kind from the top of the file —
/// in the order of the file, and one information diagnostic, where the first left-out
/// one is, saying how many more `stlc check` would show.
pub fn published(
    diags: &[Diagnostic],
    uri: &Uri,
    text: &str,
    index: &LineIndex,
    related: bool,
    max: usize,
) -> Vec<LspDiagnostic> {
    if diags.len() <= max {
        return all(diags, uri, text, index, related);
    }
    let mut order: Vec<usize> = (0..diags.len()).collect();
    let errors_first = |&i: &usize| {
        let d = &diags[i];
        (d.severity != Severity::Error, d.span.start, i)
    };
    order.sort_by_key(errors_first);
    let (kept, left) = order.split_at_mut(max);
    kept.sort_by_key(|&i| (diags[i].span.start, i));
    let first_left = left
        .iter()
        .copied()
        .min_by_key(|&i| (diags[i].span.start, i))
        .expect("more diagnostics than the cap");
    let errors = left
        .iter()
        .filter(|&&i| diags[i].severity == Severity::Error)
        .count();
    let mut out: Vec<LspDiagnostic> = kept
        .iter()
        .map(|&i| to_lsp(&diags[i], uri, text, index, related))
        .collect();
    let plural = |n: usize, word: &str| format!("{n} {word}{}", if n == 1 { "" } else { "s" });
    out.push(LspDiagnostic {
        range: index.range(text, diags[first_left].span),
        severity: Some(DiagnosticSeverity::INFORMATION),
        code: None,
        code_description: None,
        source: Some("stlc".to_string()),
        message: format!(
            "{} more {} not shown ({}, {}): the editor shows the first {max} of {}; \
             `stlc check` lists them all",
            left.len(),
            if left.len() == 1 {
                "diagnostic"
            } else {
                "diagnostics"
            },
            plural(errors, "error"),
            plural(left.len() - errors, "warning"),
            diags.len()
        ),
        related_information: None,
        tags: None,
        data: None,
    });
    out
}
