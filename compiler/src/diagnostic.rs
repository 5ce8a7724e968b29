//! One diagnostic model for every front end: the terminal renderer, `--format json`,
//! the Python `CompileError` and the language server all read these values.

use stlc_grammar::Span;

use crate::codes::Code;
pub use crate::severity::Severity;

/// A secondary label: another place in the file that explains the error.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Label {
    pub span: Span,
    pub message: String,
}

/// A "did you mean" fix an editor can apply: the name `name`, written inside `span`,
/// becomes `replacement`. `span` is the diagnostic's span, which may cover more than the
/// name (`merge(median)`, a quoted `"PandaReach-v2"`); the name locates the edit in it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Suggestion {
    pub span: Span,
    pub name: String,
    pub replacement: String,
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Diagnostic {
    pub code: Code,
    pub severity: Severity,
    pub message: String,
    /// Where the mistake is; the label text says what is wrong there.
    pub span: Span,
    pub label: String,
    pub secondary: Vec<Label>,
    /// Background facts (`note:` lines).
    pub notes: Vec<String>,
    /// How to fix it (`help:` lines).
    pub hints: Vec<String>,
    /// The fixes among the hints that are a replacement of a misspelt name (the language
    /// server's quick fixes).
    pub suggestions: Vec<Suggestion>,
}

/// Longest message, label, note or hint, in characters. Messages quote names and values
/// from the source, and a generated file can hold a 100 000-character identifier: the
/// quote is cut, the diagnostic stays readable.
pub const MAX_TEXT_CHARS: usize = 1000;

fn capped(text: impl Into<String>) -> String {
    let mut text = text.into();
    // A quoted string or name may hold control characters (an ESC that would recolour or
    // clear the terminal): they are shown escaped, as `\u{1b}`.
    if text
        .chars()
        .any(|c| c.is_control() && !matches!(c, '\n' | '\t'))
    {
        text = text
            .chars()
            .map(|c| match c {
                '\n' | '\t' => c.to_string(),
                c if c.is_control() => c.escape_debug().to_string(),
                c => c.to_string(),
            })
            .collect();
    }
    match text.char_indices().nth(MAX_TEXT_CHARS) {
        Some((cut, _)) => format!("{}…", &text[..cut]),
        None => text,
    }
}

impl Diagnostic {
    pub fn error(code: Code, span: Span, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            code,
            severity: code.severity(),
            message: capped(message),
            span,
            label: String::new(),
            secondary: vec![],
            notes: vec![],
            hints: vec![],
            suggestions: vec![],
        }
    }

    /// The text under the primary caret.
    pub fn with_label(mut self, label: impl Into<String>) -> Self {
        self.label = capped(label);
        self
    }

    pub fn with_secondary(mut self, span: Span, message: impl Into<String>) -> Self {
        self.secondary.push(Label {
            span,
            message: capped(message),
        });
        self
    }

    pub fn with_note(mut self, note: impl Into<String>) -> Self {
        self.notes.push(capped(note));
        self
    }

    pub fn with_hint(mut self, hint: impl Into<String>) -> Self {
        self.hints.push(capped(hint));
        self
    }

    pub fn with_hint_opt(self, hint: Option<String>) -> Self {
        match hint {
            Some(h) => self.with_hint(h),
            None => self,
        }
    }

    /// "did you mean `best`?" as a hint, and the fix that replaces `name`, written inside
    /// `span`, with `best` ([`crate::suggest::closest`]). Nothing when `best` is `None`.
    pub fn with_suggestion(mut self, span: Span, name: &str, best: Option<&str>) -> Self {
        if let Some(best) = best {
            self.hints.push(capped(format!("did you mean `{best}`?")));
            self.suggestions.push(Suggestion {
                span,
                name: name.to_string(),
                replacement: best.to_string(),
            });
        }
        self
    }

    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
}

/// Collects diagnostics while checking.
#[derive(Debug, Default)]
pub struct Sink {
    diags: Vec<Diagnostic>,
    errors: usize,
}

impl Sink {
    pub fn push(&mut self, d: Diagnostic) {
        self.errors += usize::from(d.is_error());
        self.diags.push(d);
    }

    pub fn has_errors(&self) -> bool {
        self.errors > 0
    }

    pub fn error_count(&self) -> usize {
        self.errors
    }

    /// Sorted by position so output reads top to bottom.
    pub fn finish(mut self) -> Vec<Diagnostic> {
        self.diags
            .sort_by_key(|d| (d.span.start, d.span.end, std::cmp::Reverse(d.severity)));
        self.diags
    }
}
