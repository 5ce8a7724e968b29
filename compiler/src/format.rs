//! The formatter shared by `stlc fmt` and the language server.
//!
//! It works on the token stream, not on the tree: every token is printed as it was
//! written (`G` stays `G`, `5e6` stays `5e6`), so the meaning cannot change, and every
//! comment is recovered from the source text between tokens. What it normalises:
//!
//! - indentation: two spaces per open brace or bracket, one more for a continuation line
//!   (a line inside a task or block that does not start a declaration or an entry);
//! - spacing within a line: one space around operators and `=`, after `,` and `:`; none
//!   inside brackets, before `,` `:` `)` `]`, around `.`, after a unary `-` or `!`,
//!   between a function or an indexed name and its `(` / `[`, between a temporal
//!   operator and its interval;
//! - line breaks: the author's are kept (runs of blank lines become one, and none follow
//!   an opening or precede a closing bracket); the task's braces and any brace whose
//!   contents span lines get their own lines, and each declaration starts a line;
//! - comments: a comment after code stays on its line, and the trailing comments of
//!   consecutive lines are aligned; a comment on its own line is indented like the code
//!   after it; trailing whitespace goes, and the file ends with one newline.
//!
//! A file with syntax errors is not formatted: its structure is a guess. As a last guard
//! the output is lexed again and must give the same tokens and comments.
//! Formatting is idempotent: `format(format(x)) == format(x)`.

use stlc_grammar::{lexer, parse_file, Tok};

#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FormatError {
    /// The source has this many syntax errors; it is left as it is.
    Syntax(usize),
    /// The formatted text would not be the same program (a bug in the formatter).
    Internal(String),
}

impl std::fmt::Display for FormatError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FormatError::Syntax(n) => write!(
                f,
                "{n} syntax error{} (`stlc check` shows {}); not formatted",
                if *n == 1 { "" } else { "s" },
                if *n == 1 { "it" } else { "them" }
            ),
            FormatError::Internal(m) => write!(f, "internal formatter error: {m}"),
        }
    }
}

impl std::error::Error for FormatError {}

const INDENT: &str = "  ";

/// What lies between two tokens: line breaks and comments.
#[derive(Debug, Clone, PartialEq)]
enum Gap<'s> {
    Newlines(usize),
    Comment(&'s str),
}

fn gap_items(text: &str) -> Vec<Gap<'_>> {
    let mut out = Vec::new();
    let mut newlines = 0;
    let mut rest = text;
    while !rest.is_empty() {
        if let Some(after) = rest.strip_prefix("//") {
            let len = after.find('\n').map_or(rest.len(), |i| i + 2);
            if newlines > 0 || !out.is_empty() {
                out.push(Gap::Newlines(newlines));
            }
            newlines = 0;
            out.push(Gap::Comment(rest[..len].trim_end()));
            rest = &rest[len..];
        } else {
            let c = rest.chars().next().expect("non-empty");
            if c == '\n' {
                newlines += 1;
            }
            rest = &rest[c.len_utf8()..];
        }
    }
    if newlines > 0 {
        out.push(Gap::Newlines(newlines));
    }
    out
}

#[derive(Debug, Clone)]
struct Line {
    level: usize,
    code: String,
    /// A comment after the code on the same line.
    comment: Option<String>,
}

#[derive(Debug, Clone)]
enum Out {
    Line(Line),
    Blank,
}

#[derive(Debug, Clone, Copy)]
struct Open {
    /// Level of the line the bracket was opened on.
    line_level: usize,
    /// `{` of the task or of a block / option list (entries or declarations inside).
    scope: Scope,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scope {
    Task,
    Entries,
    Bracket,
}

fn is_opener(t: &Tok<'_>) -> bool {
    matches!(t, Tok::LBrace | Tok::LParen | Tok::LBracket)
}

fn is_closer(t: &Tok<'_>) -> bool {
    matches!(t, Tok::RBrace | Tok::RParen | Tok::RBracket)
}

fn is_item_keyword(t: &Tok<'_>) -> bool {
    matches!(
        t,
        Tok::Env | Tok::Signal | Tok::Spec | Tok::Demos | Tok::Reward | Tok::Learn
    )
}

fn ends_operand(t: &Tok<'_>) -> bool {
    matches!(
        t,
        Tok::Ident(_)
            | Tok::Number(_)
            | Tok::Duration(_)
            | Tok::Str(_)
            | Tok::True
            | Tok::False
            | Tok::Inf
            | Tok::RParen
            | Tok::RBracket
    )
}

struct Tokens<'s> {
    toks: Vec<(usize, Tok<'s>, usize)>,
    src: &'s str,
}

impl<'s> Tokens<'s> {
    fn tok(&self, i: usize) -> Tok<'s> {
        self.toks[i].1
    }

    fn text(&self, i: usize) -> &'s str {
        &self.src[self.toks[i].0..self.toks[i].2]
    }

    /// Whether a space goes between token `k - 1` and token `k` on one line.
    fn space_before(&self, k: usize) -> bool {
        let p = self.tok(k - 1);
        let t = self.tok(k);
        if matches!(
            t,
            Tok::RParen | Tok::RBracket | Tok::Comma | Tok::Colon | Tok::Dot
        ) {
            return false;
        }
        if matches!(p, Tok::LParen | Tok::LBracket | Tok::Dot) {
            return false;
        }
        if p == Tok::LBrace && t == Tok::RBrace {
            return false;
        }
        if p == Tok::Minus && (k < 2 || !ends_operand(&self.tok(k - 2))) {
            return false;
        }
        if p == Tok::Not && self.text(k - 1) == "!" {
            return false;
        }
        match t {
            // A call, unless it is a spec's attribute list: `spec s (scale = 1)`.
            Tok::LParen => !matches!(p, Tok::Ident(_)) || (k >= 2 && self.tok(k - 2) == Tok::Spec),
            // Indexing `v[0]`, `mlp[16, 16]`; intervals `always[0, 5]`.
            Tok::LBracket => !matches!(
                p,
                Tok::Ident(_)
                    | Tok::RParen
                    | Tok::RBracket
                    | Tok::Always
                    | Tok::Eventually
                    | Tok::Until
                    | Tok::Historically
                    | Tok::Once
                    | Tok::Since
            ),
            _ => true,
        }
    }
}

/// Formats a task file.
pub fn format_source(src: &str) -> Result<String, FormatError> {
    // Old Mac line endings (a lone `\r`) end lines and comments like `\n` does; the
    // layout works on `\n` only, so they become `\n` first (a byte for a byte).
    let normalised;
    let src = if src.contains('\r') {
        normalised = crate::source::normalise_line_breaks(src);
        normalised.as_str()
    } else {
        src
    };
    let parsed = parse_file(src);
    if !parsed.errors.is_empty() {
        return Err(FormatError::Syntax(parsed.errors.len()));
    }
    let (toks, lex_errors) = lexer::lex(src);
    if !lex_errors.is_empty() {
        return Err(FormatError::Syntax(lex_errors.len()));
    }
    let t = Tokens { toks, src };
    let out = layout(&t);
    verify(src, &out)?;
    Ok(out)
}

#[allow(clippy::needless_range_loop)] // `k` indexes tokens, gaps and flags alike
fn layout(t: &Tokens<'_>) -> String {
    let n = t.toks.len();
    let src = t.src;
    // Matching brackets, and which braces span lines (they get broken open).
    let mut mate = vec![usize::MAX; n];
    let mut stack = Vec::new();
    for (i, (_, tok, _)) in t.toks.iter().enumerate() {
        if is_opener(tok) {
            stack.push(i);
        } else if is_closer(tok) {
            if let Some(o) = stack.pop() {
                mate[o] = i;
                mate[i] = o;
            }
        }
    }
    let mut multiline = vec![false; n];
    let mut depth = 0usize;
    for i in 0..n {
        match t.tok(i) {
            Tok::LBrace => {
                let m = mate[i];
                multiline[i] =
                    depth == 0 || (m != usize::MAX && src[t.toks[i].2..t.toks[m].0].contains('\n'));
                if m != usize::MAX {
                    multiline[m] = multiline[i];
                }
                depth += 1;
            }
            Tok::RBrace => depth = depth.saturating_sub(1),
            _ => {}
        }
    }

    let mut lines: Vec<Out> = Vec::new();
    let mut cur: Option<Line> = None;
    let mut opens: Vec<Open> = Vec::new();
    let mut pending_blank = false;
    let mut break_next = false;

    // Where the line starting with token `k` is indented.
    let level_of = |opens: &[Open], k: usize| -> usize {
        let tok = t.tok(k);
        let Some(top) = opens.last() else {
            return if tok == Tok::Task { 0 } else { 1 };
        };
        let base = top.line_level + 1;
        let starts_item = match top.scope {
            Scope::Task => is_item_keyword(&tok),
            Scope::Entries => {
                matches!(tok, Tok::Ident(_)) && k + 1 < n && t.tok(k + 1) == Tok::Assign
            }
            Scope::Bracket => true,
        };
        if starts_item {
            base
        } else {
            base + 1
        }
    };

    fn push_line(lines: &mut Vec<Out>, cur: &mut Option<Line>) {
        if let Some(l) = cur.take() {
            lines.push(Out::Line(l));
        }
    }
    // A blank line, unless it would open the file, double up or follow an opener.
    fn push_blank(lines: &mut Vec<Out>, pending: &mut bool, before_closer: bool) {
        if std::mem::take(pending) && !before_closer {
            match lines.last() {
                None | Some(Out::Blank) => {}
                Some(Out::Line(l)) => {
                    let opener = l.comment.is_none()
                        && l.code.ends_with(['{', '(', '['])
                        && !l.code.starts_with("//");
                    if !opener {
                        lines.push(Out::Blank);
                    }
                }
            }
        }
    }

    for k in 0..=n {
        let gap_start = if k == 0 { 0 } else { t.toks[k - 1].2 };
        let gap_end = if k == n { src.len() } else { t.toks[k].0 };
        let items = gap_items(&src[gap_start..gap_end]);
        let mut newline = false;
        let mut first = true;
        for item in &items {
            match item {
                Gap::Comment(c) if first && cur.is_some() => {
                    if let Some(l) = cur.as_mut() {
                        l.comment = Some(c.to_string());
                    }
                }
                Gap::Comment(c) => {
                    push_line(&mut lines, &mut cur);
                    push_blank(&mut lines, &mut pending_blank, false);
                    let level = if k == n {
                        0
                    } else if is_closer(&t.tok(k)) {
                        opens.last().map_or(0, |o| o.line_level + 1)
                    } else {
                        level_of(&opens, k)
                    };
                    lines.push(Out::Line(Line {
                        level,
                        code: c.to_string(),
                        comment: None,
                    }));
                    newline = true;
                }
                Gap::Newlines(m) => {
                    if *m >= 1 {
                        newline = true;
                    }
                    if *m >= 2 {
                        pending_blank = true;
                    }
                }
            }
            first = false;
        }
        if k == n {
            break;
        }
        let tok = t.tok(k);
        let forced = break_next
            || (k > 0 && tok == Tok::RBrace && multiline[k])
            || (is_item_keyword(&tok) && opens.last().is_some_and(|o| o.scope == Scope::Task))
            || (tok == Tok::Task && k > 0);
        break_next = false;
        let closed = if is_closer(&tok) { opens.pop() } else { None };
        let same_line = !newline && !forced;
        if let (true, Some(l)) = (same_line, cur.as_mut()) {
            pending_blank = false;
            if t.space_before(k) {
                l.code.push(' ');
            }
            l.code.push_str(t.text(k));
        } else {
            push_line(&mut lines, &mut cur);
            push_blank(&mut lines, &mut pending_blank, is_closer(&tok));
            cur = Some(Line {
                level: match closed {
                    Some(o) => o.line_level,
                    None => level_of(&opens, k),
                },
                code: t.text(k).to_string(),
                comment: None,
            });
        }
        if is_opener(&tok) {
            let line_level = cur.as_ref().map_or(0, |l| l.level);
            let scope = match tok {
                Tok::LBrace if opens.is_empty() => Scope::Task,
                Tok::LBrace => Scope::Entries,
                _ => Scope::Bracket,
            };
            opens.push(Open { line_level, scope });
            if tok == Tok::LBrace && multiline[k] {
                break_next = true;
            }
        }
    }
    push_line(&mut lines, &mut cur);
    render(&lines)
}

/// Prints the lines, aligning the trailing comments of consecutive lines.
fn render(lines: &[Out]) -> String {
    let width = |l: &Line| l.level * INDENT.len() + l.code.chars().count();
    let mut out = String::new();
    let mut i = 0;
    while i < lines.len() {
        match &lines[i] {
            Out::Blank => {
                out.push('\n');
                i += 1;
            }
            Out::Line(l) if l.comment.is_some() => {
                let mut j = i;
                let mut col = 0;
                while let Some(Out::Line(m)) = lines.get(j) {
                    if m.comment.is_none() {
                        break;
                    }
                    col = col.max(width(m));
                    j += 1;
                }
                for line in &lines[i..j] {
                    let Out::Line(m) = line else { unreachable!() };
                    let pad = col - width(m) + 1;
                    out.push_str(&INDENT.repeat(m.level));
                    out.push_str(&m.code);
                    out.push_str(&" ".repeat(pad));
                    out.push_str(m.comment.as_deref().unwrap_or(""));
                    out.push('\n');
                }
                i = j;
            }
            Out::Line(l) => {
                if !l.code.is_empty() {
                    out.push_str(&INDENT.repeat(l.level));
                    out.push_str(&l.code);
                }
                out.push('\n');
                i += 1;
            }
        }
    }
    out
}

/// The tokens (as written) and comments of a text.
fn fingerprint(src: &str) -> (Vec<(Tok<'_>, &str)>, Vec<&str>) {
    let (toks, _) = lexer::lex(src);
    let mut comments = Vec::new();
    let mut prev = 0;
    let ends = toks
        .iter()
        .map(|&(s, _, e)| (s, e))
        .chain(std::iter::once((src.len(), src.len())));
    for (s, e) in ends {
        for g in gap_items(&src[prev..s]) {
            if let Gap::Comment(c) = g {
                comments.push(c);
            }
        }
        prev = e;
    }
    let toks = toks.iter().map(|&(s, t, e)| (t, &src[s..e])).collect();
    (toks, comments)
}

fn verify(src: &str, out: &str) -> Result<(), FormatError> {
    let (a_toks, a_comments) = fingerprint(src);
    let (b_toks, b_comments) = fingerprint(out);
    if a_toks != b_toks {
        let at = a_toks
            .iter()
            .zip(&b_toks)
            .position(|(a, b)| a != b)
            .unwrap_or(a_toks.len().min(b_toks.len()));
        return Err(FormatError::Internal(format!(
            "the tokens changed at token {at}"
        )));
    }
    if a_comments != b_comments {
        return Err(FormatError::Internal("the comments changed".into()));
    }
    if !parse_file(out).errors.is_empty() {
        return Err(FormatError::Internal("the output does not parse".into()));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fmt(s: &str) -> String {
        let once = format_source(s).unwrap();
        assert_eq!(format_source(&once).unwrap(), once, "not idempotent");
        once
    }

    #[test]
    fn normalises_spacing_and_indentation() {
        let src = "task t{env robosuite \"Door\"{horizon=500}\nsignal h :scalar=obs . hinge_qpos\n      spec s( scale = 0.5 )=always[ 0 , 5 ]( h>=0.3&&!( h< -1))  // c\n\n\n\nspec q = G F h > 1 // d\ndemos{}\nlearn { algo = tqc, timesteps = 5e6 net = [ 64,64 ] }}";
        let out = fmt(src);
        assert_eq!(
            out,
            "task t {\n  env robosuite \"Door\" { horizon = 500 }\n  signal h: scalar = obs.hinge_qpos\n  spec s (scale = 0.5) = always[0, 5] (h >= 0.3 && !(h < -1)) // c\n\n  spec q = G F h > 1 // d\n  demos {}\n  learn { algo = tqc, timesteps = 5e6 net = [64, 64] }\n}\n"
        );
    }

    #[test]
    fn keeps_comments_everywhere() {
        let src = "// head\n\ntask t { // after brace\n  learn {\n    // inside\n    algo = sac, // trailing\n    timesteps = 10\n    // before close\n  }\n  spec a = x &&\n  // mid\n  y\n} // end\n// eof";
        let out = fmt(src);
        assert_eq!(
            out,
            "// head\n\ntask t { // after brace\n  learn {\n    // inside\n    algo = sac, // trailing\n    timesteps = 10\n    // before close\n  }\n  spec a = x &&\n    // mid\n    y\n} // end\n// eof\n"
        );
    }

    #[test]
    fn refuses_syntax_errors() {
        assert_eq!(
            format_source("task t { spec = }"),
            Err(FormatError::Syntax(1))
        );
    }

    #[test]
    fn unary_minus_and_calls() {
        let out =
            fmt("task t { spec s = norm (v) - -x < max( 1,2 ) - 3 && eventually[-1, inf) (a) }");
        assert!(
            out.contains("spec s = norm(v) - -x < max(1, 2) - 3 && eventually[-1, inf) (a)"),
            "{out}"
        );
    }
}
