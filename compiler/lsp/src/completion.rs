//! Completion. The context comes from the tokens before the cursor, not from the tree,
//! so a half-typed declaration still gets sensible items: declaration keywords at the
//! task level, env kinds and ids after `env`, signal types after `:`, observation fields
//! after `obs.`, names, functions and operators in expressions, keys and their values
//! inside `demos` / `reward` / `learn`, the env options and spec attributes.

use stlc_grammar::{lexer, BlockKind, Tok};

use stlc_compiler::builtins::{self, Allowed};
use stlc_compiler::config::{KeySpec, ValueKind, DEMOS_KEYS, LEARN_KEYS, REWARD_KEYS, SPEC_ATTRS};
use stlc_compiler::envs;

use super::analysis::Analysis;
use super::hover::{key_doc, keyword_doc};

/// What kind of thing an item is (mapped to LSP completion kinds by the server).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ItemKind {
    Keyword,
    Signal,
    Spec,
    Function,
    Field,
    Key,
    Value,
    Env,
    Type,
    Snippet,
}

/// One completion, independent of the protocol types.
#[derive(Debug, Clone, PartialEq)]
pub struct Item {
    pub label: String,
    pub kind: ItemKind,
    pub detail: Option<String>,
    pub doc: Option<String>,
    /// A snippet with `$1`-style tab stops, when the client takes snippets.
    pub snippet: Option<String>,
    /// Replace this byte range instead of the word at the cursor (inside strings).
    pub replace: Option<(usize, usize)>,
}

impl Item {
    fn new(label: impl Into<String>, kind: ItemKind) -> Item {
        Item {
            label: label.into(),
            kind,
            detail: None,
            doc: None,
            snippet: None,
            replace: None,
        }
    }

    fn detail(mut self, d: impl Into<String>) -> Item {
        self.detail = Some(d.into());
        self
    }

    fn doc(mut self, d: impl Into<String>) -> Item {
        self.doc = Some(d.into());
        self
    }

    fn snippet(mut self, s: impl Into<String>) -> Item {
        self.snippet = Some(s.into());
        self
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Frame {
    Task,
    Block(BlockKind),
    EnvOptions,
    SpecAttrs,
    Paren,
    Bracket,
    Brace,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ItemKw {
    Env,
    Signal,
    Spec,
    Block,
}

/// The declarations found by scanning tokens: (is a signal, name, written type).
struct Declared<'s> {
    names: Vec<(bool, &'s str, Option<&'s str>, usize)>,
}

fn declared<'s>(tokens: &[lexer::Spanned<'s>]) -> Declared<'s> {
    let mut names = Vec::new();
    for (i, w) in tokens.windows(2).enumerate() {
        match (&w[0].1, &w[1].1) {
            (Tok::Signal, Tok::Ident(n)) => {
                let ty = match (tokens.get(i + 2), tokens.get(i + 3)) {
                    (Some((_, Tok::Colon, _)), Some((_, Tok::Ident(t), _))) => Some(*t),
                    _ => None,
                };
                names.push((true, *n, ty, i));
            }
            (Tok::Spec, Tok::Ident(n)) => names.push((false, *n, None, i)),
            _ => {}
        }
    }
    Declared { names }
}

fn is_word_byte(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_'
}

pub fn complete(a: &Analysis, src: &str, offset: usize, snippets: bool) -> Vec<Item> {
    let mut offset = offset.min(src.len());
    while !src.is_char_boundary(offset) {
        offset -= 1;
    }
    let (tokens, _) = lexer::lex(src);
    // Inside a comment: nothing.
    let line_start = src[..offset].rfind('\n').map_or(0, |i| i + 1);
    if in_comment(&src[line_start..offset]) {
        return vec![];
    }
    // The word being typed.
    let bytes = src.as_bytes();
    let mut word_start = offset;
    while word_start > 0 && is_word_byte(bytes[word_start - 1]) {
        word_start -= 1;
    }
    // Inside a string (closed or not): env ids.
    let in_string = tokens
        .iter()
        .find(|(s, t, e)| {
            *s < offset
                && offset <= *e
                && matches!(t, Tok::Str(_) | Tok::Error)
                && src[*s..].starts_with('"')
                && !(matches!(t, Tok::Str(_)) && offset == *e)
        })
        .copied();
    let before: Vec<lexer::Spanned<'_>> = match in_string {
        Some((s, _, _)) => tokens.iter().filter(|t| t.2 <= s).copied().collect(),
        None => tokens
            .iter()
            .filter(|t| t.2 <= word_start)
            .copied()
            .collect(),
    };
    let decls = declared(&tokens);

    // The frames open at the cursor and the current declaration at task level.
    let mut frames: Vec<(Frame, usize)> = Vec::new();
    let mut item: Option<(ItemKw, usize)> = None;
    for (i, (_, tok, _)) in before.iter().enumerate() {
        let top = frames.last().map(|f| f.0);
        match tok {
            Tok::Env | Tok::Signal | Tok::Spec | Tok::Demos | Tok::Reward | Tok::Learn
                if top == Some(Frame::Task) =>
            {
                let kw = match tok {
                    Tok::Env => ItemKw::Env,
                    Tok::Signal => ItemKw::Signal,
                    Tok::Spec => ItemKw::Spec,
                    _ => ItemKw::Block,
                };
                item = Some((kw, i));
            }
            Tok::LBrace => {
                let prev = i.checked_sub(1).map(|j| before[j].1);
                let frame = match (top, prev) {
                    (None, Some(Tok::Ident(_))) => Frame::Task,
                    (Some(Frame::Task), Some(Tok::Demos)) => Frame::Block(BlockKind::Demos),
                    (Some(Frame::Task), Some(Tok::Reward)) => Frame::Block(BlockKind::Reward),
                    (Some(Frame::Task), Some(Tok::Learn)) => Frame::Block(BlockKind::Learn),
                    (Some(Frame::Task), _) if matches!(item, Some((ItemKw::Env, _))) => {
                        Frame::EnvOptions
                    }
                    _ => Frame::Brace,
                };
                frames.push((frame, i));
            }
            Tok::LParen => {
                let attrs = top == Some(Frame::Task)
                    && i >= 2
                    && matches!(before[i - 1].1, Tok::Ident(_))
                    && before[i - 2].1 == Tok::Spec;
                frames.push((
                    if attrs {
                        Frame::SpecAttrs
                    } else {
                        Frame::Paren
                    },
                    i,
                ));
            }
            Tok::LBracket => frames.push((Frame::Bracket, i)),
            Tok::RBrace | Tok::RParen | Tok::RBracket => {
                let want = |f: Frame| match tok {
                    Tok::RParen => matches!(f, Frame::Paren | Frame::SpecAttrs),
                    Tok::RBracket => f == Frame::Bracket,
                    _ => matches!(
                        f,
                        Frame::Task | Frame::Block(_) | Frame::EnvOptions | Frame::Brace
                    ),
                };
                if let Some(p) = frames.iter().rposition(|(f, _)| want(*f)) {
                    frames.truncate(p);
                }
            }
            _ => {}
        }
    }
    let prev = before.last().map(|t| t.1);
    let prev2 = before.len().checked_sub(2).map(|i| before[i].1);

    if let Some((s, tok, e)) = in_string {
        // `env KIND "|`
        if let (Some(Tok::Ident(kind)), Some(Tok::Env)) = (prev, prev2) {
            let end = match tok {
                Tok::Str(_) => e - 1,
                _ => e,
            };
            return env_ids(kind, false)
                .into_iter()
                .map(|mut it| {
                    it.replace = Some((s + 1, end.max(s + 1)));
                    it
                })
                .collect();
        }
        return vec![];
    }

    // `obs.|`
    if prev == Some(Tok::Dot) && prev2 == Some(Tok::Ident("obs")) {
        return fields(a);
    }
    if prev == Some(Tok::Dot) {
        return vec![];
    }

    let at_line_start = src[line_start..word_start].trim().is_empty();
    let frame = frames.last().copied();
    match frame {
        None => vec![Item::new("task", ItemKind::Keyword)
            .snippet("task ${1:name} {\n  $0\n}")
            .detail("a task file holds one task")],
        Some((Frame::Task, open)) => {
            let item = item.filter(|(_, i)| *i > open);
            let after = |i: usize| &before[i + 1..];
            match item {
                None => item_keywords(snippets),
                Some(_) if prev == Some(Tok::RBrace) || prev == Some(Tok::LBrace) => {
                    item_keywords(snippets)
                }
                Some((ItemKw::Env, i)) => match after(i) {
                    [] => env_kinds(),
                    [(_, Tok::Ident(kind), _)] => env_ids(kind, true),
                    _ => item_keywords(snippets),
                },
                Some((ItemKw::Signal | ItemKw::Spec, i)) => {
                    let rest = after(i);
                    let is_signal = before[i].1 == Tok::Signal;
                    match rest.iter().position(|t| t.1 == Tok::Assign) {
                        None if is_signal && prev == Some(Tok::Colon) => types(),
                        None => vec![],
                        Some(_) => {
                            let mut out = expression(a, &decls, is_signal, i, snippets);
                            if at_line_start {
                                out.extend(item_keywords(snippets));
                            }
                            out
                        }
                    }
                }
                Some((ItemKw::Block, _)) => item_keywords(snippets),
            }
        }
        Some((f @ (Frame::Block(_) | Frame::EnvOptions | Frame::SpecAttrs), open)) => {
            let table = table(a, f);
            let inside = &before[open + 1..];
            match prev {
                Some(Tok::Assign) => match prev2 {
                    Some(Tok::Ident(key)) => values(table, key, snippets),
                    _ => vec![],
                },
                _ => {
                    let set: Vec<&str> = inside
                        .windows(2)
                        .filter_map(|w| match (w[0].1, w[1].1) {
                            (Tok::Ident(k), Tok::Assign) => Some(k),
                            _ => None,
                        })
                        .collect();
                    let what = frame_name(a, f);
                    table
                        .iter()
                        .filter(|k| !set.contains(&k.name))
                        .map(|k| {
                            Item::new(k.name, ItemKind::Key)
                                .detail(k.kind.describe())
                                .doc(key_doc(k, &what))
                                .snippet(format!("{} = $0", k.name))
                        })
                        .collect()
                }
            }
        }
        Some((Frame::Paren | Frame::Bracket | Frame::Brace, _)) => {
            // Inside a value of a block (`merge(|`, `inputs = [|`) or an expression.
            let outer = frames
                .iter()
                .rev()
                .find(|(f, _)| !matches!(f, Frame::Paren | Frame::Bracket | Frame::Brace))
                .copied();
            match outer {
                Some((f @ (Frame::Block(_) | Frame::EnvOptions), open)) => {
                    let key = key_of_value(&before[open + 1..]);
                    match key {
                        Some("frontier") => ["min", "max", "mean"]
                            .iter()
                            .map(|s| Item::new(*s, ItemKind::Value).detail("merge statistic"))
                            .collect(),
                        Some("inputs") => fields(a)
                            .into_iter()
                            .map(|mut it| {
                                it.label = format!("obs.{}", it.label);
                                it
                            })
                            .collect(),
                        _ => {
                            let _ = f;
                            vec![]
                        }
                    }
                }
                Some((Frame::Task, open)) => {
                    let item = item.filter(|(_, i)| *i > open);
                    match item {
                        Some((ItemKw::Signal | ItemKw::Spec, i)) => {
                            expression(a, &decls, before[i].1 == Tok::Signal, i, snippets)
                        }
                        _ => vec![],
                    }
                }
                _ => vec![],
            }
        }
    }
}

/// Whether a `//` outside a string starts before the end of `line`.
fn in_comment(line: &str) -> bool {
    let mut in_str = false;
    let b = line.as_bytes();
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'"' => in_str = !in_str,
            b'/' if !in_str && b.get(i + 1) == Some(&b'/') => return true,
            _ => {}
        }
        i += 1;
    }
    false
}

/// The key whose value the last tokens are in: the name before the last `=`.
fn key_of_value<'s>(inside: &[lexer::Spanned<'s>]) -> Option<&'s str> {
    let eq = inside.iter().rposition(|t| t.1 == Tok::Assign)?;
    match inside.get(eq.checked_sub(1)?)?.1 {
        Tok::Ident(k) => Some(k),
        _ => None,
    }
}

fn table(a: &Analysis, f: Frame) -> &'static [KeySpec] {
    match f {
        Frame::Block(BlockKind::Demos) => DEMOS_KEYS,
        Frame::Block(BlockKind::Reward) => REWARD_KEYS,
        Frame::Block(BlockKind::Learn) => LEARN_KEYS,
        Frame::SpecAttrs => SPEC_ATTRS,
        Frame::EnvOptions => a
            .index
            .env
            .as_ref()
            .and_then(|e| envs::family(&e.kind))
            .map_or(&[], |f| f.options),
        _ => &[],
    }
}

fn frame_name(a: &Analysis, f: Frame) -> String {
    match f {
        Frame::Block(b) => b.keyword().to_string(),
        Frame::SpecAttrs => "spec".to_string(),
        Frame::EnvOptions => format!(
            "env {}",
            a.index.env.as_ref().map(|e| e.kind.as_str()).unwrap_or("")
        ),
        _ => String::new(),
    }
}

fn values(table: &[KeySpec], key: &str, snippets: bool) -> Vec<Item> {
    let Some(spec) = table.iter().find(|k| k.name == key) else {
        return vec![];
    };
    let v = |s: &str| Item::new(s, ItemKind::Value).detail(format!("{key} value"));
    let mut out: Vec<Item> = match spec.kind {
        ValueKind::Bool => vec![v("true"), v("false")],
        ValueKind::Sym(c) => c.iter().map(|s| v(s)).collect(),
        ValueKind::Str(c) => c.iter().map(|s| v(&format!("\"{s}\""))).collect(),
        ValueKind::Frontier => [
            "replace",
            "merge(min)",
            "merge(max)",
            "merge(mean)",
            "naive_merge",
        ]
        .iter()
        .map(|s| v(s))
        .collect(),
        ValueKind::RewardModel => vec![
            v("mlp[200, 200]").snippet("mlp[${1:200}, ${2:200}]"),
            v("gp"),
        ],
        ValueKind::DemoSource => vec![
            v("expert"),
            v("scripted"),
            v("file(\"demos.npz\")").snippet("file(\"${1:demos.npz}\")"),
        ],
        ValueKind::ObsList => vec![v("[obs.]").snippet("[obs.$0]")],
        ValueKind::RewardSource => ["learned", "constant", "env_dense", "env_sparse"]
            .iter()
            .map(|s| v(s))
            .collect(),
        ValueKind::Int { .. } | ValueKind::Float { .. } | ValueKind::IntList { .. } => {
            let d = spec.default;
            if d.parse::<f64>().is_ok() || d.starts_with('[') {
                vec![v(d).detail(format!("default of {key}"))]
            } else {
                vec![]
            }
        }
    };
    if !snippets {
        for it in &mut out {
            it.snippet = None;
        }
    }
    for it in &mut out {
        it.doc = Some(spec.doc.to_string());
    }
    out
}

fn item_keywords(snippets: bool) -> Vec<Item> {
    let kw = |label: &str, snippet: &str, detail: &str| {
        let it = Item::new(label, ItemKind::Keyword).detail(detail);
        if snippets {
            it.snippet(snippet)
        } else {
            it
        }
    };
    vec![
        kw(
            "env",
            "env ${1:panda_gym} \"${2:PandaReach-v3}\"",
            "the environment",
        ),
        kw(
            "signal",
            "signal ${1:name}: ${2:scalar} = $0",
            "a per-sample signal",
        ),
        kw("spec", "spec ${1:name} = $0", "an STL specification"),
        kw("demos", "demos { $0 }", "demonstration settings"),
        kw("reward", "reward { $0 }", "reward model settings"),
        kw(
            "learn",
            "learn { algo = ${1:sac}, timesteps = ${2:100000} }",
            "learning settings",
        ),
    ]
}

fn env_kinds() -> Vec<Item> {
    envs::families()
        .iter()
        .map(|f| Item::new(f.kind, ItemKind::Env).detail(f.doc))
        .collect()
}

fn env_ids(kind: &str, quoted: bool) -> Vec<Item> {
    let Some(f) = envs::family(kind) else {
        return vec![];
    };
    f.ids
        .iter()
        .map(|id| {
            let label = if quoted {
                format!("\"{id}\"")
            } else {
                id.to_string()
            };
            Item::new(label, ItemKind::Env).detail(format!("{} environment", f.kind))
        })
        .collect()
}

fn types() -> Vec<Item> {
    ["scalar", "bool", "vec2", "vec3", "vec4", "vec6", "vec7"]
        .iter()
        .map(|t| Item::new(*t, ItemKind::Type).detail("signal type"))
        .collect()
}

fn fields(a: &Analysis) -> Vec<Item> {
    let Some(env) = &a.env else {
        return vec![];
    };
    env.fields
        .iter()
        .map(|f| {
            Item::new(f.name.clone(), ItemKind::Field)
                .detail(f.ty.to_string())
                .doc(f.doc.clone())
        })
        .collect()
}

/// Names, functions and operators in a signal binding (`is_signal`) or a spec formula,
/// for the declaration whose keyword is token `at`.
fn expression(
    a: &Analysis,
    decls: &Declared<'_>,
    is_signal: bool,
    at: usize,
    snippets: bool,
) -> Vec<Item> {
    let _ = a;
    let mut out = Vec::new();
    // Token indices in `decls` count all tokens; `at` counts tokens before the cursor,
    // which are a prefix of them, so the two agree.
    for (sig, name, ty, i) in &decls.names {
        let earlier = *i < at;
        if *sig && (earlier || !is_signal) {
            out.push(
                Item::new(*name, ItemKind::Signal).detail(format!("signal: {}", ty.unwrap_or("?"))),
            );
        } else if !*sig && !is_signal && earlier {
            out.push(Item::new(*name, ItemKind::Spec).detail("spec"));
        }
    }
    for f in builtins::FUNCTIONS {
        if is_signal && f.allowed == Allowed::SpecsOnly {
            continue;
        }
        let mut it = Item::new(f.name, ItemKind::Function)
            .detail(f.signature)
            .doc(f.doc);
        if snippets {
            it = it.snippet(format!("{}($1)", f.name));
        }
        out.push(it);
    }
    let logic: &[(&str, Tok<'_>)] = &[
        ("and", Tok::And),
        ("or", Tok::Or),
        ("not", Tok::Not),
        ("implies", Tok::Implies),
        ("true", Tok::True),
        ("false", Tok::False),
    ];
    let temporal: &[(&str, Tok<'_>)] = &[
        ("always", Tok::Always),
        ("eventually", Tok::Eventually),
        ("until", Tok::Until),
        ("next", Tok::Next),
        ("historically", Tok::Historically),
        ("once", Tok::Once),
        ("since", Tok::Since),
        ("prev", Tok::Prev),
        ("inf", Tok::Inf),
    ];
    for (kw, tok) in logic
        .iter()
        .chain(if is_signal { &[][..] } else { temporal })
    {
        let mut it = Item::new(*kw, ItemKind::Keyword);
        if let Some(d) = keyword_doc(tok) {
            it = it.doc(d);
        }
        out.push(it);
    }
    if is_signal {
        out.push(Item::new("obs", ItemKind::Keyword).detail("the observation of the environment"));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(src_with_cursor: &str) -> Vec<String> {
        let offset = src_with_cursor.find('|').expect("cursor");
        let src = src_with_cursor.replacen('|', "", 1);
        let a = Analysis::new(&src, None);
        complete(&a, &src, offset, true)
            .into_iter()
            .map(|i| i.label)
            .collect()
    }

    #[test]
    fn contexts() {
        let head = "task t {\n  env panda_gym \"PandaReach-v3\"\n  signal d: scalar = norm(obs.achieved_goal - obs.desired_goal)\n";
        let l = labels(&format!("{head}  signal e: scalar = obs.|\n}}"));
        assert!(l.contains(&"desired_goal".to_string()), "{l:?}");
        let l = labels(&format!("{head}  spec s = eventually (|\n}}"));
        assert!(
            l.contains(&"d".to_string()) && l.contains(&"always".to_string()),
            "{l:?}"
        );
        assert!(!l.contains(&"obs".to_string()));
        let l = labels(&format!("{head}  learn {{ algo = sac, |\n}}"));
        assert!(
            l.contains(&"gamma".to_string()) && !l.contains(&"algo".to_string()),
            "{l:?}"
        );
        let l = labels(&format!("{head}  learn {{ algo = |\n}}"));
        assert_eq!(l, vec!["tqc", "sac", "a2c", "ppo", "bc", "gail", "airl"]);
        let l = labels(&format!("{head}  |\n}}"));
        assert!(l.contains(&"spec".to_string()), "{l:?}");
        let l = labels("task t {\n  env |\n}");
        assert!(l.contains(&"robosuite".to_string()), "{l:?}");
        let l = labels("task t {\n  env robosuite \"D|\"\n}");
        assert!(l.contains(&"Door".to_string()), "{l:?}");
        let l = labels("task t {\n  env robosuite |\n}");
        assert!(l.contains(&"\"Door\"".to_string()), "{l:?}");
        let l = labels("task t {\n  signal x: |\n}");
        assert!(l.contains(&"vec3".to_string()), "{l:?}");
        let l = labels(&format!("{head}  // obs.|\n}}"));
        assert!(l.is_empty());
        let l = labels(&format!("{head}  learn {{ frontier = merge(|) }}\n}}"));
        assert_eq!(l, vec!["min", "max", "mean"]);
    }
}
