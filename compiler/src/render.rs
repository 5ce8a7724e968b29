//! Renderers: rustc-style terminal text (codespan-reporting) and JSON for tools.

use std::borrow::Cow;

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

    fn files(&self) -> SimpleFiles<&'a str, Cow<'a, str>> {
        let mut files = SimpleFiles::new();
        files.add(self.file.name.as_str(), printable(&self.file.text));
        if let Some(o) = self.overrides {
            files.add(o.file.name.as_str(), printable(&o.file.text));
        }
        files
    }
}

/// The text as it may be echoed to a terminal: control characters other than tab and the
/// line breaks (a NUL, an ESC starting an escape sequence that would clear the screen or
/// recolour it, DEL, the C1 controls) become `?` (or `¿` for the two-byte C1 controls),
/// so every byte offset, and so every span, stays where it was.
fn printable(text: &str) -> Cow<'_, str> {
    let unsafe_char = |c: char| c.is_control() && !matches!(c, '\t' | '\n' | '\r');
    if !text.chars().any(unsafe_char) {
        return Cow::Borrowed(text);
    }
    Cow::Owned(
        text.chars()
            .map(|c| match c {
                c if !unsafe_char(c) => c,
                c if c.len_utf8() == 1 => '?',
                _ => '¿',
            })
            .collect(),
    )
}

impl<'a> From<&'a SourceFile> for Sources<'a> {
    fn from(file: &'a SourceFile) -> Sources<'a> {
        Sources::new(file, None)
    }
}

/// Source lines longer than this many characters are not echoed whole: a generated
/// file with one 600 KB line would otherwise print all of it for every label.
pub const MAX_LINE_CHARS: usize = 240;
/// Characters of context shown on each side of a label on such a line.
const EXCERPT_CONTEXT: usize = 40;

/// Whether the line around `range` is too long to show whole, and if so an excerpt of
/// it with a caret line under the label, for a note.
fn long_line_excerpt(
    file: &SourceFile,
    range: std::ops::Range<usize>,
    what: &str,
) -> Option<String> {
    let text = file.text.as_str();
    let starts = file.line_starts();
    let line = file.line_index(range.start);
    let line_start = starts[line];
    let line_end = starts
        .get(line + 1)
        .map_or(text.len(), |&e| e.saturating_sub(1))
        .max(line_start);
    let line_text = &text[line_start..line_end];
    if line_text.len() <= MAX_LINE_CHARS || line_text.chars().count() <= MAX_LINE_CHARS {
        return None;
    }
    let (lno, col) = file.line_col(range.start);
    let before: Vec<char> = text[line_start..range.start].chars().collect();
    let shown_before: String = before[before.len().saturating_sub(EXCERPT_CONTEXT)..]
        .iter()
        .collect();
    let label_chars = text[range.start..range.end.min(line_end).max(range.start)]
        .chars()
        .count();
    let marked: String = text[range.start..line_end]
        .chars()
        .take(label_chars.clamp(1, EXCERPT_CONTEXT) + EXCERPT_CONTEXT)
        .collect();
    let lead = if before.len() > EXCERPT_CONTEXT {
        "…"
    } else {
        ""
    };
    let tail = if range.start + marked.len() < line_end {
        "…"
    } else {
        ""
    };
    let caret_at = lead.chars().count() + shown_before.chars().count();
    let (shown_before, marked) = (printable(&shown_before), printable(&marked));
    Some(format!(
        "{}:{lno}:{col}: {what} (a line of {} characters, shown in part)\n{lead}{shown_before}{marked}{tail}\n{}{}",
        file.name,
        line_text.chars().count(),
        " ".repeat(caret_at),
        "^".repeat(label_chars.clamp(1, EXCERPT_CONTEXT))
    ))
}

fn to_codespan(d: &Diagnostic, sources: &Sources<'_>) -> cs::Diagnostic<usize> {
    let severity = match d.severity {
        Severity::Error => cs::Severity::Error,
        Severity::Warning => cs::Severity::Warning,
    };
    // A label on an over-long line becomes a note with an excerpt instead.
    let mut excerpts = Vec::new();
    let mut label = |s: stlc_grammar::Span, message: &str, primary: bool| {
        let (id, file, range) = sources.locate(s);
        let what = if message.is_empty() { "here" } else { message };
        match long_line_excerpt(file, range.clone(), what) {
            Some(excerpt) => {
                excerpts.push(excerpt);
                None
            }
            None if primary => Some(cs::Label::primary(id, range).with_message(message)),
            None => Some(cs::Label::secondary(id, range).with_message(message)),
        }
    };
    let mut labels: Vec<_> = label(d.span, &d.label, true).into_iter().collect();
    labels.extend(
        d.secondary
            .iter()
            .filter_map(|l| label(l.span, &l.message, false)),
    );
    let notes = excerpts
        .into_iter()
        .chain(d.notes.iter().map(|n| format!("note: {n}")))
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
