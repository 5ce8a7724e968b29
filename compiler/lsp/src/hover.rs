//! Hovers: signals (type, binding, the docs of the observation fields it reads), specs
//! (the formula as written and as checked), hyperparameter and option keys (meaning,
//! accepted values, default), observation fields, environments, functions and the
//! temporal operators.

use std::fmt::Write;

use stlc_grammar::{lexer, BlockKind, Span, Tok};

use stlc_compiler::builtins;
use stlc_compiler::config::{KeySpec, DEMOS_KEYS, LEARN_KEYS, REWARD_KEYS, SPEC_ATTRS};
use stlc_compiler::envs::{self, EnvSchema, FieldSource, ObsField};
use stlc_compiler::hir;
use stlc_compiler::show;

use super::analysis::Analysis;
use super::checked;
use super::index::{DeclKind, KeyOwner, Target};

/// A hover: markdown text and the span it is about.
pub struct HoverText {
    pub markdown: String,
    pub span: Span,
}

/// The spec's robustness after lowering to the optimised IR (constants folded,
/// negations pushed to the predicates, windows fused), as an expression.
pub fn optimised_formula_text(task: &hir::Task, spec: usize) -> Option<String> {
    let mut one = task.clone();
    one.specs = vec![task.specs.get(spec)?.clone()];
    let program = stlc_compiler::ir::lower_task(&one, true);
    let root = program.roots.first()?.node;
    Some(stlc_compiler::ir::node_text(&program, root))
}

pub fn hover(a: &Analysis, src: &str, offset: usize) -> Option<HoverText> {
    let ix = &a.index;
    match ix.at(offset) {
        Some(t @ (Target::Decl(_) | Target::Ref(_))) => {
            let span = match t {
                Target::Decl(i) => ix.decls[i].name_span,
                Target::Ref(i) => ix.refs[i].span,
                _ => unreachable!(),
            };
            let Some(d) = ix.decl_of(t) else {
                let name = &ix.refs[match t {
                    Target::Ref(i) => i,
                    _ => unreachable!(),
                }]
                .name;
                return Some(HoverText {
                    markdown: format!("`{name}`: not declared in this task"),
                    span,
                });
            };
            let md = match ix.decls[d].kind {
                DeclKind::Signal => signal(a, src, d),
                DeclKind::Spec => spec(a, src, d),
            };
            Some(HoverText { markdown: md, span })
        }
        Some(Target::Field(i)) => {
            let f = &ix.fields[i];
            let md = match a.env.as_ref().and_then(|e| e.field(&f.name)) {
                Some(field) => field_doc(a.env.as_ref().expect("has env"), field),
                None => format!(
                    "`obs.{}`: not an observation of the declared environment",
                    f.name
                ),
            };
            Some(HoverText {
                markdown: md,
                span: f.span,
            })
        }
        Some(Target::Key(i)) => {
            let k = &ix.keys[i];
            let (table, what) = key_table(a, k.owner);
            let spec = table.iter().find(|s| s.name == k.name)?;
            Some(HoverText {
                markdown: key_doc(spec, &what),
                span: k.span,
            })
        }
        Some(Target::Call(i)) => {
            let c = &ix.calls[i];
            Some(HoverText {
                markdown: builtins::lookup(&c.name)
                    .map(|f| format!("```stl\n{}\n```\n{}", f.signature, f.doc))
                    .unwrap_or_else(|| format!("`{}`: not a function", c.name)),
                span: c.span,
            })
        }
        Some(Target::EnvKind) => {
            let env = ix.env.as_ref()?;
            let f = envs::family(&env.kind)?;
            let ids = f
                .ids
                .iter()
                .map(|i| format!("`\"{i}\"`"))
                .collect::<Vec<_>>();
            Some(HoverText {
                markdown: format!("**{}**: {}\n\nids: {}", f.kind, f.doc, ids.join(", ")),
                span: env.kind_span,
            })
        }
        Some(Target::EnvId) => {
            let env = ix.env.as_ref()?;
            let (_, span) = env.id.clone()?;
            Some(HoverText {
                markdown: env_doc(a.env.as_ref()?),
                span,
            })
        }
        None => keyword(src, offset),
    }
}

/// The option table a key belongs to, and how to name it.
pub fn key_table(a: &Analysis, owner: KeyOwner) -> (&'static [KeySpec], String) {
    match owner {
        KeyOwner::Block(b) => (
            match b {
                BlockKind::Demos => DEMOS_KEYS,
                BlockKind::Reward => REWARD_KEYS,
                BlockKind::Learn => LEARN_KEYS,
            },
            b.keyword().to_string(),
        ),
        KeyOwner::SpecAttrs => (SPEC_ATTRS, "spec".to_string()),
        KeyOwner::EnvOptions => {
            let kind = a.index.env.as_ref().map(|e| e.kind.as_str()).unwrap_or("");
            match envs::family(kind) {
                Some(f) => (f.options, format!("env {}", f.kind)),
                None => (&[], "env".to_string()),
            }
        }
    }
}

pub fn key_doc(spec: &KeySpec, what: &str) -> String {
    let default = if spec.required() {
        "required".to_string()
    } else {
        format!("default `{}`", spec.default)
    };
    format!(
        "**`{}`** ({what})\n\n{}\n\naccepts {}; {default}",
        spec.name,
        spec.doc,
        spec.kind.describe()
    )
}

fn field_source(f: &ObsField) -> String {
    match &f.source {
        FieldSource::Key(k) => format!("observation key `{k}`"),
        FieldSource::Slice { key, start, len } => {
            if *len == 1 {
                format!("`{key}[{start}]`")
            } else {
                format!("`{key}[{start}:{}]`", start + len)
            }
        }
        FieldSource::Derived => "computed by the adapter".to_string(),
    }
}

pub fn field_doc(env: &EnvSchema, f: &ObsField) -> String {
    format!(
        "```stl\nobs.{}: {}\n```\n{}\n\n{} of `{}` ({})",
        f.name,
        f.ty,
        f.doc,
        field_source(f),
        env.id,
        env.kind
    )
}

fn env_doc(s: &EnvSchema) -> String {
    let mut o = String::new();
    let period = s
        .sample_period
        .map_or("none (bounds in samples)".to_string(), |dt| {
            format!("{dt} s")
        });
    let _ = writeln!(o, "**{} \"{}\"**\n", s.kind, s.id);
    let _ = writeln!(
        o,
        "sample period {period}, {} steps per episode, actions {}{}\n",
        s.episode_steps,
        s.action,
        if s.goal_env { ", goal-conditioned" } else { "" }
    );
    let _ = writeln!(o, "success: {}\n", s.success);
    let _ = writeln!(o, "observations:");
    for f in &s.fields {
        let _ = writeln!(o, "- `{}`: {} — {}", f.name, f.ty, f.doc);
    }
    o
}

fn signal(a: &Analysis, src: &str, d: usize) -> String {
    let ix = &a.index;
    let decl = &ix.decls[d];
    let ty = decl.ty.as_deref().unwrap_or("?");
    let binding = src.get(decl.body.range()).unwrap_or("").trim();
    let mut o = format!("```stl\nsignal {}: {ty} = {binding}\n```\n", decl.name);
    if let Some(task) = a.task() {
        if let Some(s) = task.signal(&decl.name) {
            let names = show::Names::of(task);
            let checked = match &s.binding {
                hir::Binding::Term(t) => show::term(t, &names),
                hir::Binding::Condition(f) => show::formula(f, &names),
                hir::Binding::External => String::new(),
            };
            if checked != binding {
                let _ = write!(o, "checked:\n```stl\n{checked}\n```\n");
            }
        }
    }
    let fields: Vec<_> = ix.fields_in(decl.body).collect();
    if !fields.is_empty() {
        let _ = writeln!(o, "\nreads:");
        let mut seen = Vec::new();
        for f in fields {
            if seen.contains(&f.name) {
                continue;
            }
            seen.push(f.name.clone());
            match a.env.as_ref().and_then(|e| e.field(&f.name)) {
                Some(field) => {
                    let _ = writeln!(o, "- `obs.{}`: {} — {}", field.name, field.ty, field.doc);
                }
                None => {
                    let _ = writeln!(o, "- `obs.{}`: unknown observation", f.name);
                }
            }
        }
    }
    let users = users(a, d);
    if !users.is_empty() {
        let _ = writeln!(o, "\nused by {}", users.join(", "));
    }
    o
}

/// The declarations whose expressions use declaration `d`.
fn users(a: &Analysis, d: usize) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for r in a.index.uses_of(d) {
        let name = format!("`{}`", a.index.decls[r.owner].name);
        if !out.contains(&name) {
            out.push(name);
        }
    }
    out
}

fn spec(a: &Analysis, src: &str, d: usize) -> String {
    let decl = &a.index.decls[d];
    let written = src.get(decl.body.range()).unwrap_or("").trim();
    let mut o = format!("```stl\nspec {} = {written}\n```\n", decl.name);
    let checked = a.task().and_then(|task| {
        let k = task.specs.iter().position(|s| s.name == decl.name)?;
        Some((task, k))
    });
    match checked {
        Some((task, k)) => {
            let s = &task.specs[k];
            let names = show::Names::of(task);
            let _ = write!(
                o,
                "checked (intervals in samples):\n```stl\n{}\n```\n",
                show::formula(&s.formula, &names)
            );
            if let Some(opt) = optimised_formula_text(task, k) {
                let _ = write!(o, "optimised:\n```stl\n{opt}\n```\n");
            }
            let _ = writeln!(
                o,
                "\nscale {}{}",
                s.scale,
                if s.scale_inferred { " (inferred)" } else { "" }
            );
        }
        // The file has errors elsewhere: check this spec on its own.
        None => match checked::spec(&a.check, &decl.name) {
            Some(c) => {
                let _ = write!(
                    o,
                    "checked (intervals in samples):\n```stl\n{}\n```\n\nscale {}{}\n",
                    c.formula,
                    c.scale,
                    if c.scale_inferred { " (inferred)" } else { "" }
                );
            }
            None => {
                let _ = writeln!(o, "\n*no checked form: this spec has errors*");
            }
        },
    }
    let users = users(a, d);
    if !users.is_empty() {
        let _ = writeln!(o, "\nused by {}", users.join(", "));
    }
    o
}

/// Docs of the logic and temporal keywords.
pub fn keyword_doc(tok: &Tok<'_>) -> Option<&'static str> {
    Some(match tok {
        Tok::Always => "`always[a, b] φ` (`G`): φ holds at every sample of the window; ρ is the minimum over t + [a, b].",
        Tok::Eventually => "`eventually[a, b] φ` (`F`): φ holds at some sample of the window; ρ is the maximum over t + [a, b].",
        Tok::Until => "`φ until[a, b] ψ` (`U`): ψ holds at some t' in t + [a, b] and φ holds on [t, t').",
        Tok::Since => "`φ since[a, b] ψ`: ψ held at some t' in [t − b, t − a] and φ has held on (t', t].",
        Tok::Next => "`next φ`: φ at the next sample.",
        Tok::Prev => "`prev φ`: φ at the previous sample.",
        Tok::Historically => "`historically[a, b] φ`: φ held at every sample of [t − b, t − a].",
        Tok::Once => "`once[a, b] φ`: φ held at some sample of [t − b, t − a].",
        Tok::And => "`φ && ψ` (`and`): both; ρ is the minimum.",
        Tok::Or => "`φ || ψ` (`or`): either; ρ is the maximum.",
        Tok::Not => "`!φ` (`not`): negation; ρ is −ρ(φ).",
        Tok::Implies => "`φ -> ψ` (`implies`): ρ is max(−ρ(φ), ρ(ψ)).",
        Tok::Inf => "`inf`: an unbounded interval end, `[a, inf)`.",
        _ => return None,
    })
}

fn keyword(src: &str, offset: usize) -> Option<HoverText> {
    let (tokens, _) = lexer::lex(src);
    let i = tokens.partition_point(|(_, _, e)| *e < offset);
    let (s, tok, e) = tokens.get(i)?;
    if *s > offset {
        return None;
    }
    let doc = keyword_doc(tok)?;
    Some(HoverText {
        markdown: doc.to_string(),
        span: Span::new(*s, *e),
    })
}
