//! Renderers: rustc-style terminal text (codespan-reporting) and JSON for tools.

use codespan_reporting::diagnostic as cs;
use codespan_reporting::files::SimpleFiles;
use codespan_reporting::term;
use serde_json::json;

use crate::diagnostic::{Diagnostic, Severity};
use crate::overrides::OverrideSource;
use crate::source::SourceFile;

/// The texts a file's diagnostics point into: the file itself and, when the check had
/// overrides, their text (spans from `OverrideSource::base` on).
#[derive(Debug, Clone, Copy)]
pub struct Sources<'a> {
    pub file: &'a SourceFile,
    pub overrides: Option<&'a OverrideSource>,
}

impl<'a> Sources<'a> {
    pub fn new(file: &'a SourceFile, overrides: Option<&'a OverrideSource>) -> Sources<'a> {
        Sources { file, overrides }
    }

    /// Which text a span points into (0: the file, 1: the overrides), and the span
    /// within that text, clamped to it.
    pub fn locate(
        &self,
        span: stlc_grammar::Span,
    ) -> (usize, &'a SourceFile, std::ops::Range<usize>) {
        match self.overrides {
            Some(o) if o.contains(span) => (1, &o.file, o.local(span).range()),
            _ => {
                let len = self.file.text.len();
                let r = (span.start as usize).min(len)..(span.end as usize).min(len);
                (0, self.file, r)
            }
        }
    }

    fn files(&self) -> SimpleFiles<&'a str, &'a str> {
        let mut files = SimpleFiles::new();
        files.add(self.file.name.as_str(), self.file.text.as_str());
        if let Some(o) = self.overrides {
            files.add(o.file.name.as_str(), o.file.text.as_str());
        }
        files
    }
}

impl<'a> From<&'a SourceFile> for Sources<'a> {
    fn from(file: &'a SourceFile) -> Sources<'a> {
        Sources::new(file, None)
    }
}

fn to_codespan(d: &Diagnostic, sources: &Sources<'_>) -> cs::Diagnostic<usize> {
    let at = |s: stlc_grammar::Span| {
        let (id, _, range) = sources.locate(s);
        (id, range)
    };
    let severity = match d.severity {
        Severity::Error => cs::Severity::Error,
        Severity::Warning => cs::Severity::Warning,
    };
    let (id, range) = at(d.span);
    let mut labels = vec![cs::Label::primary(id, range).with_message(&d.label)];
    labels.extend(d.secondary.iter().map(|l| {
        let (id, range) = at(l.span);
        cs::Label::secondary(id, range).with_message(&l.message)
    }));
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
pub fn render_plain<'a>(sources: impl Into<Sources<'a>>, diags: &[Diagnostic]) -> String {
    let sources = sources.into();
    let files = sources.files();
    let config = term::Config::default();
    let mut out = String::new();
    for d in diags {
        let cd = to_codespan(d, &sources);
        let _ = term::emit_to_string(&mut out, &config, &files, &cd);
    }
    out
}

/// Writes diagnostics to a colour-capable stream.
pub fn render_to<'a>(
    stream: &mut dyn codespan_reporting::term::WriteStyle,
    sources: impl Into<Sources<'a>>,
    diags: &[Diagnostic],
) {
    let sources = sources.into();
    let files = sources.files();
    let config = term::Config::default();
    for d in diags {
        let cd = to_codespan(d, &sources);
        let _ = term::emit_to_write_style(stream, &config, &files, &cd);
    }
}

fn range_json(file: &SourceFile, range: std::ops::Range<usize>) -> serde_json::Value {
    let (sl, sc) = file.line_col(range.start);
    let (el, ec) = file.line_col(range.end);
    json!({
        "start": { "line": sl, "column": sc, "offset": range.start },
        "end": { "line": el, "column": ec, "offset": range.end },
    })
}

/// One diagnostic as a JSON object (the `--format json` schema, see docs/language.md).
/// `file` is the text the primary span points into (`--set` for an override); a secondary
/// label in another text names it in its own `file`.
pub fn diagnostic_json<'a>(sources: impl Into<Sources<'a>>, d: &Diagnostic) -> serde_json::Value {
    let sources = sources.into();
    let (id, file, range) = sources.locate(d.span);
    json!({
        "code": d.code.as_str(),
        "severity": d.severity.as_str(),
        "message": d.message,
        "file": file.name,
        "range": range_json(file, range),
        "label": d.label,
        "labels": d.secondary.iter().map(|l| {
            let (lid, lfile, lrange) = sources.locate(l.span);
            let mut j = json!({
                "message": l.message,
                "range": range_json(lfile, lrange),
            });
            if lid != id {
                j["file"] = json!(lfile.name);
            }
            j
        }).collect::<Vec<_>>(),
        "notes": d.notes,
        "hints": d.hints,
    })
}
