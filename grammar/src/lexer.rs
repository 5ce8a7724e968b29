//! The lexer: source text to `(start, token, end)` triples.
//!
//! The lexer never fails. A character it cannot read becomes [`Tok::Error`] and a
//! [`LexError`] in a side list, so the parser can recover past it and the checker can
//! report it once (the parser skips syntax errors whose token is `Tok::Error`, which
//! would otherwise cascade). Keeping the lexer independent of lalrpop means the language
//! server and formatter can reuse it as it is.

use logos::Logos;

use crate::span::Span;

/// A token. Tokens that carry text borrow it from the source.
#[derive(Logos, Debug, Clone, Copy, PartialEq, Eq)]
// U+FEFF is the byte-order mark some editors put at the start of a UTF-8 file: it is
// invisible, so it counts as whitespace. A comment ends at `\r` as well as `\n`, so a
// file with old Mac (CR-only) line endings does not become one long comment.
#[logos(skip r"[ \t\r\n\f\u{FEFF}]+")]
#[logos(skip(r"//[^\r\n]*", allow_greedy = true))]
pub enum Tok<'src> {
    // ---- declarations
    #[token("task")]
    Task,
    #[token("env")]
    Env,
    #[token("signal")]
    Signal,
    #[token("spec")]
    Spec,
    #[token("demos")]
    Demos,
    #[token("reward")]
    Reward,
    #[token("learn")]
    Learn,

    // ---- logic
    #[token("&&")]
    #[token("and")]
    And,
    #[token("||")]
    #[token("or")]
    Or,
    #[token("!")]
    #[token("not")]
    Not,
    #[token("->")]
    #[token("implies")]
    Implies,
    #[token("true")]
    True,
    #[token("false")]
    False,

    // ---- temporal operators
    #[token("always")]
    #[token("G", priority = 10)]
    Always,
    #[token("eventually")]
    #[token("F", priority = 10)]
    Eventually,
    #[token("until")]
    #[token("U", priority = 10)]
    Until,
    #[token("next")]
    Next,
    #[token("historically")]
    Historically,
    #[token("once")]
    Once,
    #[token("since")]
    Since,
    #[token("prev")]
    Prev,
    #[token("inf")]
    Inf,

    // ---- punctuation
    #[token("{")]
    LBrace,
    #[token("}")]
    RBrace,
    #[token("(")]
    LParen,
    #[token(")")]
    RParen,
    #[token("[")]
    LBracket,
    #[token("]")]
    RBracket,
    #[token(",")]
    Comma,
    #[token(":")]
    Colon,
    #[token("=")]
    Assign,
    #[token(".")]
    Dot,

    // ---- arithmetic and comparison
    #[token("+")]
    Plus,
    #[token("-")]
    Minus,
    #[token("*")]
    Star,
    #[token("/")]
    Slash,
    #[token("<")]
    Lt,
    #[token("<=")]
    Le,
    #[token(">")]
    Gt,
    #[token(">=")]
    Ge,
    #[token("==")]
    EqEq,
    #[token("!=")]
    NotEq,

    // ---- literals
    #[regex(r"[A-Za-z_][A-Za-z0-9_]*")]
    Ident(&'src str),
    #[regex(r"[0-9]+(\.[0-9]+)?([eE][+-]?[0-9]+)?")]
    Number(&'src str),
    /// A number with a time unit glued to it: `2.5s`, `200ms`. Gluing the unit makes
    /// `horizon = 500 control_freq = 20` unambiguous without commas.
    #[regex(r"[0-9]+(\.[0-9]+)?([eE][+-]?[0-9]+)?(s|ms)")]
    Duration(&'src str),
    #[regex(r#""[^"\r\n]*""#)]
    Str(&'src str),

    /// Something the lexer could not read; the reason is in the side list.
    Error,
}

/// Why a piece of the source is not a token.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LexErrorKind {
    UnexpectedChar(char),
    UnterminatedString,
    /// A number literal that is not zero but rounds to zero in 64-bit floating point
    /// (`1e-400`): taken silently, `x > 1e-400` would be `x > 0`.
    NumberTooSmall,
}

/// Whether a number literal (with or without a time unit) names a non-zero value that
/// rounds to zero.
fn underflows(text: &str) -> bool {
    let digits = text.trim_end_matches(|c: char| c.is_ascii_alphabetic() && c != 'e' && c != 'E');
    let digits = digits.strip_suffix("ms").unwrap_or(digits);
    let mantissa = digits.split(['e', 'E']).next().unwrap_or("");
    mantissa.chars().any(|c| matches!(c, '1'..='9'))
        && digits.parse::<f64>().is_ok_and(|v| v == 0.0)
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LexError {
    pub kind: LexErrorKind,
    pub span: Span,
}

/// A token with its byte range.
pub type Spanned<'src> = (usize, Tok<'src>, usize);

/// Tokenises all of `src`. Lexical errors become [`Tok::Error`] tokens plus an entry in
/// the returned error list.
pub fn lex(src: &str) -> (Vec<Spanned<'_>>, Vec<LexError>) {
    let mut tokens = Vec::with_capacity(src.len() / 3);
    let mut errors = Vec::new();
    let mut lexer = Tok::lexer(src);
    while let Some(res) = lexer.next() {
        let range = lexer.span();
        match res {
            Ok(Tok::Number(text) | Tok::Duration(text)) if underflows(text) => {
                errors.push(LexError {
                    kind: LexErrorKind::NumberTooSmall,
                    span: Span::new(range.start, range.end),
                });
                tokens.push((range.start, Tok::Error, range.end));
            }
            Ok(tok) => tokens.push((range.start, tok, range.end)),
            Err(()) => {
                let text = &src[range.clone()];
                let kind = if text.starts_with('"') {
                    LexErrorKind::UnterminatedString
                } else {
                    LexErrorKind::UnexpectedChar(text.chars().next().unwrap_or('\0'))
                };
                // An unterminated string runs to the end of its line: swallow it whole so
                // its contents do not lex as a stream of bogus tokens.
                let end = if kind == LexErrorKind::UnterminatedString {
                    let line_end = src[range.start..]
                        .find(['\r', '\n'])
                        .map_or(src.len(), |i| range.start + i);
                    lexer.bump(line_end.saturating_sub(range.end));
                    line_end
                } else {
                    range.end
                };
                // Merge runs of unreadable characters into one error.
                if let (Some(last), LexErrorKind::UnexpectedChar(_)) = (errors.last_mut(), &kind) {
                    let last: &mut LexError = last;
                    if matches!(last.kind, LexErrorKind::UnexpectedChar(_))
                        && last.span.end as usize == range.start
                    {
                        last.span.end = end as u32;
                        if let Some((_, Tok::Error, e)) = tokens.last_mut() {
                            *e = end;
                        }
                        continue;
                    }
                }
                errors.push(LexError {
                    kind,
                    span: Span::new(range.start, end),
                });
                tokens.push((range.start, Tok::Error, end));
            }
        }
    }
    (tokens, errors)
}

impl Tok<'_> {
    /// How the token is written, for messages.
    pub fn describe(&self) -> String {
        match self {
            Tok::Ident(s) => format!("identifier `{s}`"),
            Tok::Number(s) => format!("number `{s}`"),
            Tok::Duration(s) => format!("duration `{s}`"),
            Tok::Str(s) => format!("string {s}"),
            Tok::Error => "unreadable input".to_string(),
            other => format!("`{}`", other.text()),
        }
    }

    /// The canonical spelling of a fixed token.
    pub fn text(&self) -> &str {
        match self {
            Tok::Task => "task",
            Tok::Env => "env",
            Tok::Signal => "signal",
            Tok::Spec => "spec",
            Tok::Demos => "demos",
            Tok::Reward => "reward",
            Tok::Learn => "learn",
            Tok::And => "&&",
            Tok::Or => "||",
            Tok::Not => "!",
            Tok::Implies => "->",
            Tok::True => "true",
            Tok::False => "false",
            Tok::Always => "always",
            Tok::Eventually => "eventually",
            Tok::Until => "until",
            Tok::Next => "next",
            Tok::Historically => "historically",
            Tok::Once => "once",
            Tok::Since => "since",
            Tok::Prev => "prev",
            Tok::Inf => "inf",
            Tok::LBrace => "{",
            Tok::RBrace => "}",
            Tok::LParen => "(",
            Tok::RParen => ")",
            Tok::LBracket => "[",
            Tok::RBracket => "]",
            Tok::Comma => ",",
            Tok::Colon => ":",
            Tok::Assign => "=",
            Tok::Dot => ".",
            Tok::Plus => "+",
            Tok::Minus => "-",
            Tok::Star => "*",
            Tok::Slash => "/",
            Tok::Lt => "<",
            Tok::Le => "<=",
            Tok::Gt => ">",
            Tok::Ge => ">=",
            Tok::EqEq => "==",
            Tok::NotEq => "!=",
            Tok::Ident(s) | Tok::Number(s) | Tok::Duration(s) | Tok::Str(s) => s,
            Tok::Error => "<error>",
        }
    }

    /// Whether the token is a reserved word (so a "did you mean" can say so).
    pub fn is_keyword(&self) -> bool {
        self.text().chars().all(|c| c.is_ascii_alphabetic()) && !matches!(self, Tok::Ident(_))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toks(src: &str) -> Vec<Tok<'_>> {
        lex(src).0.into_iter().map(|(_, t, _)| t).collect()
    }

    #[test]
    fn numbers_and_durations() {
        assert_eq!(
            toks("5e6 2.5s 200ms 1e-3 3"),
            vec![
                Tok::Number("5e6"),
                Tok::Duration("2.5s"),
                Tok::Duration("200ms"),
                Tok::Number("1e-3"),
                Tok::Number("3")
            ]
        );
    }

    #[test]
    fn aliases_and_comments() {
        assert_eq!(
            toks("a and b // comment\n || not c -> G F"),
            vec![
                Tok::Ident("a"),
                Tok::And,
                Tok::Ident("b"),
                Tok::Or,
                Tok::Not,
                Tok::Ident("c"),
                Tok::Implies,
                Tok::Always,
                Tok::Eventually
            ]
        );
    }

    #[test]
    fn errors_are_tokens_and_merged() {
        let (t, e) = lex("x @@@ y \"open\nz");
        assert_eq!(e.len(), 2);
        assert_eq!(e[0].kind, LexErrorKind::UnexpectedChar('@'));
        assert_eq!((e[0].span.start, e[0].span.end), (2, 5));
        assert_eq!(e[1].kind, LexErrorKind::UnterminatedString);
        let kinds: Vec<_> = t.iter().map(|(_, t, _)| *t).collect();
        assert_eq!(
            kinds,
            vec![
                Tok::Ident("x"),
                Tok::Error,
                Tok::Ident("y"),
                Tok::Error,
                Tok::Ident("z")
            ]
        );
    }
}
