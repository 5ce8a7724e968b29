//! The stlc task language: lexer, LR grammar and spanned AST.
//!
//! [`parse_file`], [`parse_formula`] and [`parse_value`] never fail: they return the best tree they could
//! build together with every syntax error, each with a span. Recovery happens at the
//! level of declarations, block entries and parenthesised sub-expressions.

pub mod ast;
pub mod lexer;
pub mod span;
pub mod syntax;

#[allow(clippy::all, unused_parens, dead_code)]
mod parser {
    lalrpop_util::lalrpop_mod!(pub grammar);
}

use lalrpop_util::{ErrorRecovery, ParseError};

pub use ast::*;
pub use lexer::{LexError, LexErrorKind, Tok};
pub use span::Span;

/// A syntax or lexical error.
#[derive(Debug, Clone, PartialEq)]
pub enum SyntaxError {
    Lex(LexError),
    /// A token that cannot stand here.
    Unexpected {
        found: String,
        span: Span,
        expected: Vec<String>,
    },
    /// The input stopped in the middle of something.
    UnexpectedEof {
        span: Span,
        expected: Vec<String>,
    },
}

impl SyntaxError {
    pub fn span(&self) -> Span {
        match self {
            SyntaxError::Lex(e) => e.span,
            SyntaxError::Unexpected { span, .. } | SyntaxError::UnexpectedEof { span, .. } => *span,
        }
    }
}

/// The result of parsing: a (possibly partial) tree and the errors met on the way.
#[derive(Debug, Clone)]
pub struct Parsed<T> {
    pub tree: T,
    pub errors: Vec<SyntaxError>,
}

/// Parses a whole `.task` file.
///
/// A file that stops in the middle (a file being typed, or one whose last `}` was lost)
/// is repaired at the end of input: the closing brackets still open there are supplied
/// as zero-width tokens after the last token and the file is parsed again, so every declaration
/// before the cut is in the tree and gets checked. The errors are those of the original
/// text (the unexpected end of file among them); all spans lie in the original text.
pub fn parse_file(src: &str) -> Parsed<File> {
    fn parse<'src>(
        tokens: Tokens<'src>,
        errors: &mut Recovered<'src>,
    ) -> Result<File, ParseError<usize, Tok<'src>, LexError>> {
        parser::grammar::FileParser::new().parse(errors, tokens)
    }
    let (tokens, lex_errors) = lexer::lex(src);
    let closers = unclosed(&tokens);
    let first = run_tokens(src, tokens.clone(), lex_errors.clone(), parse);
    let cut = first
        .errors
        .iter()
        .any(|e| matches!(e, SyntaxError::UnexpectedEof { .. }));
    let tasks = |t: &Option<File>| t.as_ref().map_or(0, |f| f.tasks.len());
    if cut && !closers.is_empty() {
        // Right after the last real token, so a node closed by them ends where the text
        // does (not on the blank lines after it).
        let end = tokens.last().map_or(src.len(), |t| t.2);
        let mut repaired = tokens;
        repaired.extend(closers.into_iter().rev().map(|t| (end, t, end)));
        let again = run_tokens(src, repaired, lex_errors, parse);
        if tasks(&again.tree) >= tasks(&first.tree) {
            return Parsed {
                tree: again.tree.unwrap_or_default(),
                errors: first.errors,
            };
        }
    }
    first.map_tree(Option::unwrap_or_default)
}

/// The closing tokens for the brackets still open at the end of `tokens`, innermost last.
fn unclosed<'src>(tokens: &[lexer::Spanned<'src>]) -> Vec<Tok<'src>> {
    let mut open = Vec::new();
    for (_, t, _) in tokens {
        match t {
            Tok::LBrace => open.push(Tok::RBrace),
            Tok::LParen => open.push(Tok::RParen),
            Tok::LBracket => open.push(Tok::RBracket),
            Tok::RBrace | Tok::RParen | Tok::RBracket => {
                open.pop();
            }
            _ => {}
        }
    }
    open
}

/// Parses a stand-alone formula such as `always[0,10](x > 0.1)`.
pub fn parse_formula(src: &str) -> Parsed<Option<Expr>> {
    run(src, |tokens, errors| {
        parser::grammar::FormulaParser::new().parse(errors, tokens)
    })
}

/// Parses one value as it stands right of `=` in a block or option list: `5e4`,
/// `[64, 64]`, `merge(mean)`, `"dense"` (the value of a `--set block.key=value` override).
pub fn parse_value(src: &str) -> Parsed<Option<Value>> {
    run(src, |tokens, errors| {
        parser::grammar::ValueParser::new().parse(errors, tokens)
    })
}

impl<T> Parsed<T> {
    fn map_tree<U>(self, f: impl FnOnce(T) -> U) -> Parsed<U> {
        Parsed {
            tree: f(self.tree),
            errors: self.errors,
        }
    }
}

type Recovered<'src> = Vec<ErrorRecovery<usize, Tok<'src>, LexError>>;
type Tokens<'src> = std::iter::Map<
    std::vec::IntoIter<lexer::Spanned<'src>>,
    fn(lexer::Spanned<'src>) -> Result<lexer::Spanned<'src>, LexError>,
>;

fn run<'src, T>(
    src: &'src str,
    parse: impl FnOnce(
        Tokens<'src>,
        &mut Recovered<'src>,
    ) -> Result<T, ParseError<usize, Tok<'src>, LexError>>,
) -> Parsed<Option<T>> {
    let (tokens, lex_errors) = lexer::lex(src);
    run_tokens(src, tokens, lex_errors, parse)
}

fn run_tokens<'src, T>(
    src: &'src str,
    tokens: Vec<lexer::Spanned<'src>>,
    lex_errors: Vec<LexError>,
    parse: impl FnOnce(
        Tokens<'src>,
        &mut Recovered<'src>,
    ) -> Result<T, ParseError<usize, Tok<'src>, LexError>>,
) -> Parsed<Option<T>> {
    let mut errors: Vec<SyntaxError> = lex_errors.into_iter().map(SyntaxError::Lex).collect();
    let mut recovered = Vec::new();
    let stream: Tokens<'src> = tokens.into_iter().map(Ok);
    let result = parse(stream, &mut recovered);
    let eof = Span::new(src.len(), src.len());
    for r in recovered {
        errors.extend(convert(r.error, eof, src));
    }
    let tree = match result {
        Ok(t) => Some(t),
        Err(e) => {
            errors.extend(convert(e, eof, src));
            None
        }
    };
    // Report in source order, and drop errors that merely restate an earlier one at the
    // same place (lalrpop can report the same token twice while recovering).
    errors.sort_by_key(|e| (e.span().start, e.span().end));
    errors.dedup_by(|a, b| a.span() == b.span());
    Parsed { tree, errors }
}

/// How a token was written (`G`, not its canonical `always`).
fn describe(tok: &Tok<'_>, src: &str, l: usize, r: usize) -> String {
    match tok {
        Tok::Ident(_) | Tok::Number(_) | Tok::Duration(_) | Tok::Str(_) | Tok::Error => {
            tok.describe()
        }
        _ => format!("`{}`", src.get(l..r).unwrap_or(tok.text())),
    }
}

fn convert(e: ParseError<usize, Tok<'_>, LexError>, eof: Span, src: &str) -> Option<SyntaxError> {
    match e {
        // Already reported by the lexer; a second error at the same place is noise.
        ParseError::UnrecognizedToken {
            token: (_, Tok::Error, _),
            ..
        }
        | ParseError::InvalidToken { .. } => None,
        ParseError::UnrecognizedToken {
            token: (l, tok, r),
            expected,
        } => Some(SyntaxError::Unexpected {
            found: describe(&tok, src, l, r),
            span: Span::new(l, r),
            expected: tidy_expected(expected),
        }),
        ParseError::ExtraToken { token: (l, tok, r) } => Some(SyntaxError::Unexpected {
            found: describe(&tok, src, l, r),
            span: Span::new(l, r),
            expected: vec![],
        }),
        ParseError::UnrecognizedEof { location, expected } => Some(SyntaxError::UnexpectedEof {
            span: Span::new(location.min(eof.start as usize), eof.end as usize),
            expected: tidy_expected(expected),
        }),
        ParseError::User { error } => Some(SyntaxError::Lex(error)),
    }
}

/// lalrpop lists terminals as they appear in the grammar (`"\"}\""`, `ident`); turn them
/// into what a user would write, and drop the internal error terminal.
fn tidy_expected(expected: Vec<String>) -> Vec<String> {
    let mut out: Vec<String> = expected
        .into_iter()
        .filter(|e| e != "\"<error>\"")
        .map(|e| match e.as_str() {
            "ident" => "a name".to_string(),
            "number" => "a number".to_string(),
            "duration" => "a duration".to_string(),
            "string" => "a string".to_string(),
            _ => format!("`{}`", e.trim_matches('"')),
        })
        .collect();
    out.sort();
    out.dedup();
    out
}
