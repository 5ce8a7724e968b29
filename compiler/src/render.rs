//! Renderers: rustc-style terminal text (codespan-reporting) and JSON for tools.

use codespan_reporting::diagnostic as cs;
use codespan_reporting::files::SimpleFile;
use codespan_reporting::term;
use serde_json::json;

use crate::diagnostic::{Diagnostic, Severity};
use crate::source::SourceFile;

fn to_codespan(d: &Diagnostic, len: usize) -> cs::Diagnostic<()> {
    let clamp = |s: stlc_grammar::Span| (s.start as usize).min(len)..(s.end as usize).min(len);
    let severity = match d.severity {
        Severity::Error => cs::Severity::Error,
        Severity::Warning => cs::Severity::Warning,
    };
    let mut labels = vec![cs::Label::primary((), clamp(d.span)).with_message(&d.label)];
    labels.extend(
        d.secondary
            .iter()
            .map(|l| cs::Label::secondary((), clamp(l.span)).with_message(&l.message)),
    );
    let notes = d
        .notes
        .iter()
        .map(|n| format!("note: {n}"))
        .chain(d.hints.iter().map(|h| format!("help: {h}")))
        .collect();
    cs::Diagnostic::new(severity)
        .with_code(d.code.as_str())
        .with_message(&d.message)
        .with_labels(labels)
        .with_notes(notes)
}

/// Renders diagnostics as plain text (no colour), as `stlc check` prints them off a
/// terminal and as snapshot tests record them.
pub fn render_plain(file: &SourceFile, diags: &[Diagnostic]) -> String {
    let simple = SimpleFile::new(file.name.as_str(), file.text.as_str());
    let config = term::Config::default();
    let mut out = String::new();
    for d in diags {
        let cd = to_codespan(d, file.text.len());
        let _ = term::emit_to_string(&mut out, &config, &simple, &cd);
    }
    out
}

/// Writes diagnostics to a colour-capable stream.
pub fn render_to(
    stream: &mut dyn codespan_reporting::term::WriteStyle,
    file: &SourceFile,
    diags: &[Diagnostic],
) {
    let simple = SimpleFile::new(file.name.as_str(), file.text.as_str());
    let config = term::Config::default();
    for d in diags {
        let cd = to_codespan(d, file.text.len());
        let _ = term::emit_to_write_style(stream, &config, &simple, &cd);
    }
}

fn range_json(file: &SourceFile, span: stlc_grammar::Span) -> serde_json::Value {
    let (sl, sc) = file.line_col(span.start as usize);
    let (el, ec) = file.line_col(span.end as usize);
    json!({
        "start": { "line": sl, "column": sc, "offset": span.start },
        "end": { "line": el, "column": ec, "offset": span.end },
    })
}

/// One diagnostic as a JSON object (the `--format json` schema, see docs/language.md).
pub fn diagnostic_json(file: &SourceFile, d: &Diagnostic) -> serde_json::Value {
    json!({
        "code": d.code.as_str(),
        "severity": d.severity.as_str(),
        "message": d.message,
        "file": file.name,
        "range": range_json(file, d.span),
        "label": d.label,
        "labels": d.secondary.iter().map(|l| json!({
            "message": l.message,
            "range": range_json(file, l.span),
        })).collect::<Vec<_>>(),
        "notes": d.notes,
        "hints": d.hints,
    })
}
