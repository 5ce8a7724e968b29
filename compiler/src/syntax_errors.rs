//! Syntax and lexical errors as diagnostics, with the hints a person needs.

use stlc_grammar::{lexer, LexErrorKind, Span, SyntaxError, Tok};

use crate::codes::Code;
use crate::diagnostic::Diagnostic;

/// The diagnostics of a text's syntax errors. The text is lexed once for all of them
/// (the hints look at the token before each error): a file with 20 000 syntax errors
/// used to be lexed 20 000 times.
pub fn syntax_diagnostics(errors: &[SyntaxError], src: &str) -> Vec<Diagnostic> {
    if errors.is_empty() {
        return Vec::new();
    }
    let tokens = lexer::lex(src).0;
    errors.iter().map(|e| diagnostic(e, src, &tokens)).collect()
}

/// The diagnostic of one syntax error.
pub fn syntax_diagnostic(e: &SyntaxError, src: &str) -> Diagnostic {
    diagnostic(e, src, &lexer::lex(src).0)
}

fn diagnostic(e: &SyntaxError, src: &str, tokens: &[lexer::Spanned<'_>]) -> Diagnostic {
    match e {
        SyntaxError::Lex(l) => match l.kind {
            LexErrorKind::UnexpectedChar(c) => {
                let text = &src[l.span.range()];
                let hint = match c {
                    '\'' => Some("strings use double quotes: \"...\""),
                    '#' => Some("comments start with `//`"),
                    '&' => Some("conjunction is `&&` or `and`"),
                    '|' => Some("disjunction is `||` or `or`"),
                    ';' => Some("declarations need no `;`"),
                    '~' | '¬' => Some("negation is `!` or `not`"),
                    '≤' => Some("write `<=`"),
                    '≥' => Some("write `>=`"),
                    _ => None,
                };
                // Control characters (a NUL, an escape) are shown escaped, not raw.
                let shown = if text.chars().count() == 1 {
                    format!("unexpected character `{}`", c.escape_debug())
                } else {
                    format!("unexpected characters `{}`", text.escape_debug())
                };
                Diagnostic::error(Code::UnexpectedChar, l.span, shown)
                    .with_label("not part of the language")
                    .with_hint_opt(hint.map(str::to_string))
            }
            LexErrorKind::NumberTooSmall => {
                Diagnostic::error(Code::BadNumber, l.span, "number literal is too small")
                    .with_label("rounds to 0 in a 64-bit float")
                    .with_hint(
                        "the smallest positive 64-bit float is about 5e-324; write 0 if you mean 0",
                    )
            }
            LexErrorKind::UnterminatedString => {
                Diagnostic::error(Code::UnterminatedString, l.span, "unterminated string")
                    .with_label("this string has no closing `\"`")
                    .with_hint("close it on the same line")
            }
        },
        SyntaxError::Unexpected {
            found,
            span,
            expected,
        } => {
            let mut d =
                Diagnostic::error(Code::UnexpectedToken, *span, format!("unexpected {found}"))
                    .with_label(expected_label(expected));
            let text = &src[span.range()];
            // The token just before the unexpected one, found once for every hint below.
            let before = previous_index(tokens, span.start as usize);
            let prev = before.map(|i| tokens[i].1);
            let prev_text = before.map_or("", |i| &src[tokens[i].0..tokens[i].2]);
            let found_keyword = lexer::lex(text)
                .0
                .first()
                .is_some_and(|(_, t, _)| t.is_keyword());
            if prev.is_some_and(is_temporal)
                && (matches!(text, "}" | "," | ")" | "]") || found_keyword)
            {
                // `refit = always }`: a keyword where a value or an operand ends.
                let setting = before
                    .and_then(|i| i.checked_sub(1))
                    .is_some_and(|i| matches!(tokens[i].1, Tok::Assign));
                let kw = before.map_or(*span, |i| Span::new(tokens[i].0, tokens[i].2));
                let (label, hint) = if setting {
                    (
                        "a reserved word",
                        format!(
                            "`{prev_text}` is a reserved word, so it cannot be a setting's value"
                        ),
                    )
                } else {
                    (
                        "an operator",
                        format!("`{prev_text}` needs a formula after it"),
                    )
                };
                d = d.with_secondary(kw, label).with_hint(hint);
            } else if (text == "s" || text == "ms") && matches!(prev, Some(Tok::Number(_))) {
                d = d.with_hint(format!(
                    "write the unit right after the number, without a space: `5{text}`"
                ));
            } else if found_keyword && expected.iter().any(|e| e == "a name") {
                d = d.with_hint(format!("`{text}` is a reserved word; pick another name"));
            } else if text == "=" && matches!(prev, Some(Tok::Lt | Tok::Gt | Tok::Assign)) {
                d = d.with_hint("comparisons are `<`, `<=`, `>`, `>=`");
            } else if text == "=" && expected.iter().any(|e| e == "`<=`") {
                d = d.with_hint("`=` binds a name; to compare use `<=`, `>=`, `<` or `>`");
            } else if matches!(prev, Some(Tok::Lt | Tok::Le | Tok::Gt | Tok::Ge))
                && matches!(text, "<" | "<=" | ">" | ">=")
            {
                d = d.with_hint(
                    "two comparison operators in a row; use one of `<`, `<=`, `>`, `>=`",
                );
            } else if matches!(text, "<" | "<=" | ">" | ">=")
                && expected.iter().any(|e| e == "`&&`")
            {
                d = d.with_hint("comparisons do not chain: write `a < x && x < b`");
            } else if expected.iter().any(|e| e == "`]`")
                && expected.iter().any(|e| e == "`)`")
                && text == ","
            {
                d = d.with_hint("an interval has two bounds: `[a, b]`");
            } else if text == ":" && expected.iter().any(|e| e == "`,`") {
                // RTAMT and Python slices write `[0:10]`.
                d = d.with_hint(
                    "intervals are written with a comma: `[a, b]`, e.g. `always[0, 10]`",
                );
            } else if let Some(full) = short_operator(prev_text).filter(|_| {
                matches!(
                    text,
                    "<" | "<=" | ">" | ">=" | "*" | "/" | "+" | ")" | "," | "]" | "["
                )
            }) {
                // `G < 1`: a signal (or trace column) named like an operator.
                d = d.with_hint(format!(
                    "`{prev_text}` is the operator `{full}`, so it cannot name a signal; rename the signal (or the trace column)"
                ));
            }
            d
        }
        SyntaxError::UnexpectedEof { span, expected } => {
            let mut d = Diagnostic::error(Code::UnexpectedEof, *span, "unexpected end of file")
                .with_label(expected_label(expected));
            if let Some((open, close)) = unclosed(tokens) {
                d = d
                    .with_secondary(
                        open,
                        format!("this `{}` is never closed", &src[open.range()]),
                    )
                    .with_hint(format!("add the missing `{close}`"));
            }
            d
        }
    }
}

fn expected_label(expected: &[String]) -> String {
    match expected {
        [] => "not expected here".to_string(),
        [one] => format!("expected {one}"),
        many if many.len() <= 6 => {
            let (last, rest) = many.split_last().unwrap_or((&many[0], &[]));
            format!("expected {} or {last}", rest.join(", "))
        }
        many => {
            if many.iter().any(|e| e == "`spec`") {
                "expected a declaration (`env`, `signal`, `spec`, `demos`, `reward`, `learn`) or `}`".to_string()
            } else if many.iter().any(|e| e == "`always`") {
                "expected a formula or a term".to_string()
            } else if many.iter().any(|e| e == "a number") && many.iter().any(|e| e == "a name") {
                "expected a term (a number, a name, `-`, `(`...)".to_string()
            } else {
                format!("expected one of {}", many.join(", "))
            }
        }
    }
}

/// A temporal operator: a word that needs a formula after it (or on both sides).
fn is_temporal(t: Tok<'_>) -> bool {
    matches!(
        t,
        Tok::Always
            | Tok::Eventually
            | Tok::Until
            | Tok::Next
            | Tok::Historically
            | Tok::Once
            | Tok::Since
            | Tok::Prev
    )
}

/// The index of the last token that ends at or before `offset`.
fn previous_index(tokens: &[lexer::Spanned<'_>], offset: usize) -> Option<usize> {
    tokens
        .partition_point(|&(_, _, r)| r <= offset)
        .checked_sub(1)
}

/// The one-letter spellings of temporal operators, which cannot be names.
fn short_operator(written: &str) -> Option<&'static str> {
    match written {
        "G" => Some("always"),
        "F" => Some("eventually"),
        "U" => Some("until"),
        _ => None,
    }
}

/// The innermost bracket still open at the end of the file.
fn unclosed(tokens: &[lexer::Spanned<'_>]) -> Option<(Span, char)> {
    let mut stack: Vec<(Span, char)> = Vec::new();
    for &(l, t, r) in tokens {
        match t {
            Tok::LBrace => stack.push((Span::new(l, r), '}')),
            Tok::LParen => stack.push((Span::new(l, r), ')')),
            Tok::LBracket => stack.push((Span::new(l, r), ']')),
            Tok::RBrace | Tok::RParen | Tok::RBracket => {
                stack.pop();
            }
            _ => {}
        }
    }
    stack.pop()
}
