//! Overrides: `--set block.key=value` on the command line, `overrides=` in Python.
//!
//! An override replaces (or adds) one entry of a task's `demos`, `reward` or `learn` block
//! or of its `env` options. It is applied to the parsed file before checking, so the
//! checker validates it exactly as if it were written in the file: the same ranges, the
//! same codes, the same cross-key rules. The value is parsed with the task language's
//! own value grammar (`10000`, `"dense"`, `[64, 64]`, `mlp[16, 16]`, `merge(mean)`).
//!
//! Diagnostics point into the override text itself: the overrides, one per line, form a
//! second source (named `--set` on the command line) that lives after the task file in
//! span space (see [`OverrideSource`]); [`crate::render::Sources`] renders both.

use stlc_grammar::{self as g, Entry, Expr, ExprKind, Ident, Interval, Item, Span, Value};

use crate::codes::Code;
use crate::config::{self, KeySpec};
use crate::diagnostic::{Diagnostic, Sink};
use crate::source::SourceFile;
use crate::suggest;
use crate::syntax_errors::syntax_diagnostic;

/// The name of the override text on the command line.
pub const SET_SOURCE_NAME: &str = "--set";

/// What overrides may target.
pub const TARGETS: [&str; 4] = ["demos", "reward", "learn", "env"];

/// A list of overrides, each `block.key=value`, and the name their text is shown under.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Overrides {
    pub name: String,
    pub items: Vec<String>,
}

impl Default for Overrides {
    fn default() -> Self {
        Overrides::new(SET_SOURCE_NAME, Vec::new())
    }
}

impl Overrides {
    pub fn new(name: impl Into<String>, items: Vec<String>) -> Overrides {
        Overrides {
            name: name.into(),
            items,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }
}

/// The override text as diagnostics see it: the overrides one per line. In span space it
/// starts at `base`, one byte past the end of the task file, so a span at or after
/// `base` points into it.
#[derive(Debug, Clone)]
pub struct OverrideSource {
    pub file: SourceFile,
    pub base: u32,
}

impl OverrideSource {
    /// Whether a span points into the override text.
    pub fn contains(&self, span: Span) -> bool {
        span.start >= self.base
    }

    /// A span of span space as a span of the override text.
    pub fn local(&self, span: Span) -> Span {
        let len = self.file.text.len() as u32;
        Span {
            start: span.start.saturating_sub(self.base).min(len),
            end: span.end.saturating_sub(self.base).min(len),
        }
    }
}

/// One parsed override: where it goes and the entry it becomes (spans in span space).
struct Parsed {
    block: String,
    block_span: Span,
    entry: Entry,
}

/// Applies `overrides` to the first task of `file` (the one that is checked), in order,
/// so a later override of the same key wins. `src_len` is the task file's length.
/// Malformed overrides are reported to `sink` and skipped. Returns the override source,
/// `None` when there are no overrides.
pub fn apply(
    file: &mut g::File,
    src_len: usize,
    overrides: &Overrides,
    sink: &mut Sink,
) -> Option<OverrideSource> {
    if overrides.is_empty() {
        return None;
    }
    let text = overrides.items.join("\n");
    let base = src_len + 1;
    if base.saturating_add(text.len()) > crate::MAX_SOURCE_BYTES {
        sink.push(
            Diagnostic::error(
                Code::BadOverride,
                Span::new(0, 0),
                "the task file is too large to take overrides",
            )
            .with_label("overrides apply to files under 4 GiB"),
        );
        return None;
    }
    let source = OverrideSource {
        file: SourceFile::new(overrides.name.clone(), text),
        base: base as u32,
    };
    let mut start = base;
    for item in &overrides.items {
        if let Some(p) = parse(item, start, sink) {
            if let Some(task) = file.tasks.first_mut() {
                put(task, p, sink);
            }
        }
        start += item.len() + 1;
    }
    Some(source)
}

/// Parses one `block.key=value`; `at` is where it starts in span space.
fn parse(item: &str, at: usize, sink: &mut Sink) -> Option<Parsed> {
    let span = |lo: usize, hi: usize| Span::new(at + lo, at + hi);
    let malformed = |lo: usize, hi: usize, message: String, label: &str| {
        Diagnostic::error(Code::BadOverride, span(lo, hi), message)
            .with_label(label)
            .with_note("an override is `block.key=value`, e.g. `learn.timesteps=10000`")
    };
    if item.trim().is_empty() {
        sink.push(malformed(
            0,
            item.len(),
            "empty override".into(),
            "expected `block.key=value`",
        ));
        return None;
    }
    let Some(eq) = item.find('=') else {
        let (lo, hi) = trimmed(item, 0, item.len());
        let whole = &item[lo..hi];
        let hint = match whole.split_once(char::is_whitespace) {
            Some((k, v)) => format!("write `{k}={}`", v.trim()),
            None => format!("give it a value: `{whole}=...`"),
        };
        sink.push(
            malformed(
                lo,
                hi,
                format!("override `{whole}` has no `=`"),
                "expected `block.key=value`",
            )
            .with_hint(hint),
        );
        return None;
    };
    let (lo, hi) = trimmed(item, 0, eq);
    let lhs = &item[lo..hi];
    if lhs.is_empty() {
        sink.push(malformed(
            eq,
            eq + 1,
            "override has no key before `=`".into(),
            "expected `block.key` before `=`",
        ));
        return None;
    }
    let parts: Vec<&str> = lhs.split('.').collect();
    let [block, key] = parts.as_slice() else {
        let (message, hint) = if parts.len() == 1 {
            (
                format!("`{lhs}` names no block"),
                block_hint(lhs).unwrap_or_else(|| {
                    "name the block: `demos`, `reward`, `learn` or `env`".into()
                }),
            )
        } else {
            (
                format!("`{lhs}` is not `block.key`"),
                "an override sets one key of one block".into(),
            )
        };
        sink.push(malformed(lo, hi, message, "expected `block.key`").with_hint(hint));
        return None;
    };
    let block_span = span(lo, lo + block.len());
    let key_lo = lo + block.len() + 1;
    let key_span = span(key_lo, hi);
    if !is_ident(block) {
        sink.push(malformed(
            lo,
            lo + block.len(),
            format!("`{block}` is not a block name"),
            "expected `demos`, `reward`, `learn` or `env`",
        ));
        return None;
    }
    if !is_ident(key) {
        sink.push(malformed(
            key_lo,
            hi,
            format!("`{key}` is not a key name"),
            "expected a name such as `timesteps`",
        ));
        return None;
    }
    if !TARGETS.contains(block) {
        let hint = suggest::did_you_mean(block, TARGETS);
        sink.push(
            Diagnostic::error(
                Code::BadOverride,
                block_span,
                format!("unknown block `{block}` in override"),
            )
            .with_label("not a block of a task")
            .with_hint_opt(hint)
            .with_note(
                "overrides apply to the `demos`, `reward` and `learn` blocks and the `env` options",
            ),
        );
        return None;
    }
    let value_lo = eq + 1;
    let value_text = &item[value_lo..];
    if value_text.trim().is_empty() {
        sink.push(
            Diagnostic::error(
                Code::BadOverride,
                span(eq, eq + 1),
                format!("override of `{block}.{key}` has no value"),
            )
            .with_label("expected a value after `=`")
            .with_hint_opt(takes(block, key)),
        );
        return None;
    }
    let parsed = g::parse_value(value_text);
    let shift = (at + value_lo) as u32;
    if !parsed.errors.is_empty() {
        for e in &parsed.errors {
            let mut d = syntax_diagnostic(e, value_text);
            d.span = moved(d.span, shift);
            for l in &mut d.secondary {
                l.span = moved(l.span, shift);
            }
            sink.push(d);
        }
        return None;
    }
    let mut value = parsed.tree?;
    shift_value(&mut value, shift);
    Some(Parsed {
        block: block.to_string(),
        block_span,
        entry: Entry {
            key: Ident {
                name: key.to_string(),
                span: key_span,
            },
            span: key_span.to(value.span()),
            value,
        },
    })
}

/// Puts an override into its block: replaces the first entry with that key, or adds one.
fn put(task: &mut g::Task, p: Parsed, sink: &mut Sink) {
    let entries = task.items.iter_mut().find_map(|item| match item {
        Item::Block(b) if b.kind.keyword() == p.block => Some(&mut b.entries),
        Item::Env(e) if p.block == "env" => Some(&mut e.options),
        _ => None,
    });
    let Some(entries) = entries else {
        let (what, hint) = if p.block == "env" {
            ("`env` declaration".to_string(), "add one to the task file")
        } else {
            (
                format!("`{}` block", p.block),
                "add it to the task file (it may be empty: `{ }`)",
            )
        };
        sink.push(
            Diagnostic::error(
                Code::BadOverride,
                p.block_span,
                format!("task `{}` has no {what} to override", task.name.name),
            )
            .with_label("not in the task file")
            .with_hint(hint),
        );
        return;
    };
    match entries.iter_mut().find(|e| e.key.name == p.entry.key.name) {
        Some(e) => *e = p.entry,
        None => entries.push(p.entry),
    }
}

/// `did you mean `learn.timesteps`?` when `word` is a key of a block.
fn block_hint(word: &str) -> Option<String> {
    let blocks: [(&str, &[KeySpec]); 3] = [
        ("demos", config::DEMOS_KEYS),
        ("reward", config::REWARD_KEYS),
        ("learn", config::LEARN_KEYS),
    ];
    let found: Vec<String> = blocks
        .iter()
        .filter(|(_, keys)| keys.iter().any(|k| k.name == word))
        .map(|(b, _)| format!("`{b}.{word}`"))
        .collect();
    (!found.is_empty()).then(|| format!("did you mean {}?", found.join(" or ")))
}

/// What a key takes, for an override that gave it no value.
fn takes(block: &str, key: &str) -> Option<String> {
    let keys = match block {
        "demos" => config::DEMOS_KEYS,
        "reward" => config::REWARD_KEYS,
        "learn" => config::LEARN_KEYS,
        _ => return None,
    };
    let spec = keys.iter().find(|k| k.name == key)?;
    Some(format!("`{block}.{key}` takes {}", spec.kind.describe()))
}

fn is_ident(s: &str) -> bool {
    let mut chars = s.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// `lo..hi` without the whitespace at either end.
fn trimmed(s: &str, lo: usize, hi: usize) -> (usize, usize) {
    let part = &s[lo..hi];
    let start = lo + (part.len() - part.trim_start().len());
    let end = hi - (part.len() - part.trim_end().len());
    (start, end.max(start))
}

fn moved(s: Span, by: u32) -> Span {
    Span {
        start: s.start.saturating_add(by),
        end: s.end.saturating_add(by),
    }
}

fn shift_value(v: &mut Value, by: u32) {
    match v {
        Value::Expr(e) => shift_expr(e, by),
        Value::List(items, span) => {
            *span = moved(*span, by);
            items.iter_mut().for_each(|e| shift_expr(e, by));
        }
    }
}

fn shift_interval(i: &mut Option<Box<Interval>>, by: u32) {
    if let Some(i) = i {
        i.span = moved(i.span, by);
        i.lo.span = moved(i.lo.span, by);
        i.hi.span = moved(i.hi.span, by);
    }
}

/// Moves every span of an expression (its depth is bounded by the parser).
fn shift_expr(e: &mut Expr, by: u32) {
    e.span = moved(e.span, by);
    match &mut e.kind {
        ExprKind::Number(_)
        | ExprKind::Duration(..)
        | ExprKind::Bool(_)
        | ExprKind::Str(_)
        | ExprKind::Inf
        | ExprKind::Error
        | ExprKind::TooDeep => {}
        ExprKind::Name(n) => n.span = moved(n.span, by),
        ExprKind::Field(base, f) => {
            shift_expr(base, by);
            f.span = moved(f.span, by);
        }
        ExprKind::Index(base, args) => {
            shift_expr(base, by);
            args.iter_mut().for_each(|a| shift_expr(a, by));
        }
        ExprKind::Call(f, args) => {
            f.span = moved(f.span, by);
            args.iter_mut().for_each(|a| shift_expr(a, by));
        }
        ExprKind::Unary(_, a) => shift_expr(a, by),
        ExprKind::Binary(_, a, b) => {
            shift_expr(a, by);
            shift_expr(b, by);
        }
        ExprKind::Logic(_, args) => args.iter_mut().for_each(|a| shift_expr(a, by)),
        ExprKind::Temporal(_, i, a) => {
            shift_interval(i, by);
            shift_expr(a, by);
        }
        ExprKind::TemporalBinary(_, i, a, b) => {
            shift_interval(i, by);
            shift_expr(a, by);
            shift_expr(b, by);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::check_source_with;
    use crate::render::{render_plain, Sources};
    use proptest::prelude::*;

    const TASK: &str = "task t {\n  env panda_gym \"PandaReach-v3\"\n  signal d: scalar = norm(obs.achieved_goal - obs.desired_goal)\n  spec reach = eventually (d <= 0.2)\n  demos { count = 5 }\n  reward { }\n  learn { algo = sac, timesteps = 1000 }\n}\n";

    fn check(items: &[&str]) -> crate::CheckOutput {
        let o = Overrides::new("--set", items.iter().map(|s| s.to_string()).collect());
        check_source_with(TASK, None, &o)
    }

    #[test]
    fn overrides_replace_and_add_entries() {
        let out = check(&["demos.count=7", "learn.gamma=0.5", "learn.timesteps=5e4"]);
        let task = out.task.expect("checks");
        assert_eq!(task.demos.count, 7);
        assert_eq!(task.learn.gamma, 0.5);
        assert_eq!(task.learn.timesteps, 50_000);
        assert!(check(&[]).overrides.is_none());
        let task = check(&[
            "reward.form=offset",
            "reward.features=inputs",
            "reward.progress=features",
            "reward.refit=every_cycle",
            "reward.support=box",
        ])
        .task
        .expect("checks");
        assert_eq!(task.reward.refit, crate::hir::RewardRefit::EveryCycle);
        assert_eq!(task.reward.support, crate::hir::RewardSupport::Box);
        assert_eq!(
            check(&[]).task.expect("checks").reward.support,
            crate::hir::RewardSupport::Off,
            "the paper's"
        );
        assert_eq!(
            check(&[]).task.expect("checks").reward.refit,
            crate::hir::RewardRefit::Changed
        );
        assert_eq!(task.reward.form, crate::hir::RewardForm::Offset);
        assert_eq!(task.reward.features, crate::hir::RewardFeatures::Inputs);
        assert_eq!(task.reward.progress, crate::hir::RewardProgress::Features);
    }

    #[test]
    fn a_missing_block_is_named() {
        let src = TASK.replace("  reward { }\n", "");
        let o = Overrides::new("--set", vec!["reward.range=2".into()]);
        let out = check_source_with(&src, None, &o);
        let d = out
            .diagnostics
            .iter()
            .find(|d| d.code == Code::BadOverride)
            .expect("E0070");
        assert_eq!(d.message, "task `t` has no `reward` block to override");
        let range = Sources::new(&SourceFile::new("t", src.as_str()), out.overrides.as_ref())
            .locate(d.span)
            .2;
        assert_eq!(range, 0..6);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]
        /// Any override text: no panic, and every span lands inside one of the two texts.
        #[test]
        fn any_override_is_safe(items in proptest::collection::vec("[a-z._=\\[\\]()\" ,0-9é\n-]{0,24}", 0..4)) {
            let refs: Vec<&str> = items.iter().map(String::as_str).collect();
            let out = check(&refs);
            let file = SourceFile::new("t.task", TASK);
            let sources = Sources::new(&file, out.overrides.as_ref());
            for d in &out.diagnostics {
                for span in std::iter::once(d.span).chain(d.secondary.iter().map(|l| l.span)) {
                    let (_, text, range) = sources.locate(span);
                    prop_assert!(range.start <= range.end && range.end <= text.text.len());
                    prop_assert!(text.text.is_char_boundary(range.start) && text.text.is_char_boundary(range.end));
                }
            }
            let _ = render_plain(sources, &out.diagnostics);
        }
    }
}
