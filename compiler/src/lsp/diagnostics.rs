//! The compiler's diagnostics as LSP diagnostics: the same code and message as
//! `stlc check`, the primary label and the `note:` / `help:` lines below the message,
//! secondary labels as related information.

use lsp_types::{
    Diagnostic as LspDiagnostic, DiagnosticRelatedInformation, DiagnosticSeverity, DiagnosticTag,
    Location, NumberOrString, Uri,
};

use crate::codes::Code;
use crate::diagnostic::{Diagnostic, Severity};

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
