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
}

impl Diagnostic {
    pub fn error(code: Code, span: Span, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            code,
            severity: code.severity(),
            message: message.into(),
            span,
            label: String::new(),
            secondary: vec![],
            notes: vec![],
            hints: vec![],
        }
    }

    /// The text under the primary caret.
    pub fn with_label(mut self, label: impl Into<String>) -> Self {
        self.label = label.into();
        self
    }

    pub fn with_secondary(mut self, span: Span, message: impl Into<String>) -> Self {
        self.secondary.push(Label {
            span,
            message: message.into(),
        });
        self
    }

    pub fn with_note(mut self, note: impl Into<String>) -> Self {
        self.notes.push(note.into());
        self
    }

    pub fn with_hint(mut self, hint: impl Into<String>) -> Self {
        self.hints.push(hint.into());
        self
    }

    pub fn with_hint_opt(self, hint: Option<String>) -> Self {
        match hint {
            Some(h) => self.with_hint(h),
            None => self,
        }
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
