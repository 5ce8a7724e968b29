//! The checker: from a parsed file to a [`hir::Task`] and every diagnostic, in one pass.

mod blocks;
pub mod expr;

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use stlc_grammar::{self as g, Item, Span};

use crate::codes::Code;
use crate::config::{self, Const};
use crate::diagnostic::{Diagnostic, Sink};
use crate::envs::{self, EnvSchema};
use crate::hir::{self, Binding, Formula, Term};
use crate::overrides::{self, OverrideSource, Overrides};
use crate::suggest;
use crate::syntax_errors::syntax_diagnostics;
use crate::types::Ty;
use expr::{Checked, LaterSpecs, Mode, Scope, SignalEntry, SpecTable, MAX_SPEC_DEPTH};

/// What checking a file produced.
#[derive(Debug, Clone)]
pub struct CheckOutput {
    /// The checked task, when there were no errors.
    pub task: Option<hir::Task>,
    pub diagnostics: Vec<Diagnostic>,
    /// The text of the overrides, when there were any: diagnostics may point into it.
    pub overrides: Option<OverrideSource>,
    /// The syntax tree the checker read: with error nodes where declarations did not
    /// parse, and completed at the end of input when the text stopped early.
    pub tree: g::File,
    /// What of the first task checked, even when other parts have errors (for editors).
    pub partial: Partial,
}

/// The parts of a task that checked, whatever else in the file did not.
#[derive(Debug, Clone, Default)]
pub struct Partial {
    /// The declared environment's schema, when its kind and id are known (invalid
    /// options are left at their defaults).
    pub env: Option<EnvSchema>,
    /// Every signal declaration (an unknown type is `Ty::Error`).
    pub signals: Vec<hir::Signal>,
    /// Every spec declaration in order, with its checked form when its formula (and
    /// every earlier spec it uses) checked.
    pub specs: Vec<(String, Option<hir::Spec>)>,
}

impl CheckOutput {
    pub fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }
}

/// Checks the source of a `.task` file. `base_dir` resolves relative paths (demo files);
/// `None` skips file-existence checks (e.g. an unsaved editor buffer).
pub fn check_source(src: &str, base_dir: Option<&Path>) -> CheckOutput {
    check_source_with(src, base_dir, &Overrides::default())
}

/// [`check_source`] with `block.key=value` overrides applied to the file before checking
/// (see [`crate::overrides`]); diagnostics about them point into `out.overrides`.
pub fn check_source_with(src: &str, base_dir: Option<&Path>, overrides: &Overrides) -> CheckOutput {
    check_source_in(src, base_dir, None, overrides)
}

/// [`check_source_with`] for the text of the file at `path`: relative paths resolve
/// against its folder, and the default demonstration file is named after the file
/// (`tasks/door.task` → `tasks/demos/door.npz`), so two task files that declare the same
/// task name never share one demonstration set.
pub fn check_file_source(src: &str, path: &Path, overrides: &Overrides) -> CheckOutput {
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .filter(|s| !s.is_empty());
    check_source_in(src, Some(crate::task_dir(path)), stem, overrides)
}

fn check_source_in(
    src: &str,
    base_dir: Option<&Path>,
    file_stem: Option<&str>,
    overrides: &Overrides,
) -> CheckOutput {
    let mut sink = Sink::default();
    let mut parsed = g::parse_file(src);
    let had_syntax_errors = !parsed.errors.is_empty();
    for d in syntax_diagnostics(&parsed.errors, src) {
        sink.push(d);
    }
    let set = overrides::apply(&mut parsed.tree, src.len(), overrides, &mut sink);
    let tasks = &parsed.tree.tasks;
    if tasks.is_empty() {
        if !had_syntax_errors {
            sink.push(
                Diagnostic::error(
                    Code::NoTask,
                    Span::new(0, 0),
                    "no task is declared in this file",
                )
                .with_label("expected `task NAME { ... }`")
                .with_hint("start with `task my_task { env ... }`"),
            );
        }
        return CheckOutput {
            task: None,
            diagnostics: sink.finish(),
            overrides: set,
            tree: parsed.tree,
            partial: Partial::default(),
        };
    }
    for extra in &tasks[1..] {
        sink.push(
            Diagnostic::error(
                Code::ExtraTask,
                extra.name.span,
                format!("a second task `{}` in the same file", extra.name.name),
            )
            .with_label("second task")
            .with_secondary(tasks[0].name.span, "first task")
            .with_hint("put each task in its own file"),
        );
    }
    // A file cut off at the end (being typed, or truncated) was completed by the parser;
    // what is missing from it may simply not be written yet.
    let cut_off = parsed
        .errors
        .iter()
        .any(|e| matches!(e, g::SyntaxError::UnexpectedEof { .. }));
    let mut checker = TaskChecker::new(src, base_dir, file_stem, &mut sink).cut_off(cut_off);
    let task = checker.task(&tasks[0]);
    let partial = std::mem::take(&mut checker.partial);
    let task = if sink.has_errors() || had_syntax_errors {
        None
    } else {
        task
    };
    CheckOutput {
        task,
        diagnostics: sink.finish(),
        overrides: set,
        tree: parsed.tree,
        partial,
    }
}

struct TaskChecker<'a> {
    src: &'a str,
    base_dir: Option<&'a Path>,
    file_stem: Option<&'a str>,
    sink: &'a mut Sink,
    /// The text stops before the task's end: no "missing section" or "unused signal".
    cut_off: bool,
    /// Filled by [`TaskChecker::task`] whatever its outcome.
    partial: Partial,
}

/// The declarations of a task, sorted by kind, duplicates reported.
#[derive(Default)]
struct Decls<'t> {
    env: Option<&'t g::EnvDecl>,
    signals: Vec<&'t g::SignalDecl>,
    specs: Vec<&'t g::SpecDecl>,
    blocks: BTreeMap<&'static str, &'t g::Block>,
    /// A signal or spec was dropped as a duplicate: it may have used signals.
    dropped: bool,
}

impl<'a> TaskChecker<'a> {
    fn new(
        src: &'a str,
        base_dir: Option<&'a Path>,
        file_stem: Option<&'a str>,
        sink: &'a mut Sink,
    ) -> Self {
        TaskChecker {
            src,
            base_dir,
            file_stem,
            sink,
            cut_off: false,
            partial: Partial::default(),
        }
    }

    fn cut_off(mut self, cut_off: bool) -> Self {
        self.cut_off = cut_off;
        self
    }

    fn task(&mut self, t: &g::Task) -> Option<hir::Task> {
        let decls = self.collect(t);
        let env = decls.env.and_then(|e| self.env(e));
        let env_ok = decls.env.is_some() && env.is_some();
        self.partial.env = env.as_ref().map(|e| e.schema.clone());

        // Signals.
        let mut entries: Vec<SignalEntry> = Vec::new();
        let mut declared_tys: Vec<Option<Ty>> = Vec::new();
        for s in &decls.signals {
            let ty = self.signal_type(&s.ty);
            declared_tys.push(ty);
            entries.push(SignalEntry {
                name: s.name.name.clone(),
                ty: ty.unwrap_or(Ty::Error),
                span: s.name.span,
            });
        }
        let mut used = vec![false; entries.len()];
        let signal_ids: HashMap<String, usize> = entries
            .iter()
            .enumerate()
            .map(|(i, e)| (e.name.clone(), i))
            .collect();
        let mut specs = SpecTable::default();
        let mut signals = Vec::new();
        for (i, s) in decls.signals.iter().enumerate() {
            let mut scope = Scope {
                env: env.as_ref().map(|e| &e.schema),
                signals: &entries,
                signal_ids: &signal_ids,
                specs: &mut specs,
                later_specs: Default::default(),
                too_large: false,
                mode: Mode::Binding { index: i },
                sample_period: env.as_ref().and_then(|e| e.schema.sample_period),
                used: &mut used,
                sink: self.sink,
            };
            let checked = if env_ok || decls.env.is_none() {
                scope.check(&s.value)
            } else {
                // The env is broken: bindings cannot be checked against it, and every
                // `obs.x` would repeat the env error.
                Checked::Error
            };
            let binding = self.binding(s, declared_tys[i], checked);
            signals.push(hir::Signal {
                name: s.name.name.clone(),
                ty: declared_tys[i].unwrap_or(Ty::Error),
                binding: binding.unwrap_or(Binding::External),
            });
        }

        // A declaration that did not parse or check may be the one that uses a signal or
        // fills a section: then "unused" and "missing" would be false alarms.
        let mut incomplete =
            self.cut_off || decls.dropped || t.items.iter().any(|i| matches!(i, Item::Error(_)));

        // Specs.
        let spec_order: HashMap<String, usize> = decls
            .specs
            .iter()
            .enumerate()
            .map(|(k, s)| (s.name.name.clone(), k))
            .collect();
        for (k, s) in decls.specs.iter().enumerate() {
            let attrs =
                config::check_entries(&s.attrs, config::SPEC_ATTRS, "spec attributes", self.sink);
            let mut scope = Scope {
                env: env.as_ref().map(|e| &e.schema),
                signals: &entries,
                signal_ids: &signal_ids,
                specs: &mut specs,
                later_specs: LaterSpecs {
                    order: Some(&spec_order),
                    current: k,
                },
                too_large: false,
                mode: Mode::Spec,
                sample_period: env.as_ref().and_then(|e| e.schema.sample_period),
                used: &mut used,
                sink: self.sink,
            };
            let errors_before = scope.sink.error_count();
            let formula = scope.formula(&s.body);
            let clean = self.sink.error_count() == errors_before;
            let size = formula.as_ref().map(hir::Formula::size);
            let too_deep = size.filter(|z| z.depth > MAX_SPEC_DEPTH);
            if let Some(z) = too_deep {
                self.sink.push(
                    Diagnostic::error(
                        Code::SpecTooLarge,
                        s.body.span,
                        format!(
                            "spec `{}` nests {} levels deep once the specs it names are copied in",
                            s.name.name, z.depth
                        ),
                    )
                    .with_label(format!("more than {MAX_SPEC_DEPTH} levels"))
                    .with_hint("name specs inside fewer layers of operators"),
                );
            }
            let (Some(formula), Some(size), None) = (formula, size, too_deep) else {
                incomplete = true;
                specs.add_failed(&s.name.name);
                self.partial.specs.push((s.name.name.clone(), None));
                continue;
            };
            if !mentions_signal(&formula) {
                self.sink.push(
                    Diagnostic::error(
                        Code::ConstantFormula,
                        s.body.span,
                        format!("spec `{}` does not depend on any signal", s.name.name),
                    )
                    .with_label("the same robustness for every trajectory")
                    .with_hint("compare a signal, e.g. `eventually (d < 0.05)`"),
                );
            }
            let (scale, inferred) = spec_scale(&attrs, &formula);
            let spec = hir::Spec {
                name: s.name.name.clone(),
                formula,
                scale,
                scale_inferred: inferred,
                source: self.src[s.body.span.range()].to_string(),
            };
            self.partial
                .specs
                .push((s.name.name.clone(), clean.then(|| spec.clone())));
            specs.add(spec, size.nodes);
        }
        self.partial.signals = signals.clone();

        // Blocks.
        let demos_block = decls.blocks.get("demos").copied();
        let reward_block = decls.blocks.get("reward").copied();
        let learn_block = decls.blocks.get("learn").copied();
        let mut cfg = blocks::BlockChecker {
            sink: self.sink,
            demos_stem: self.file_stem.unwrap_or(&t.name.name),
            base_dir: self.base_dir,
            env: env.as_ref().map(|e| &e.schema),
            signals: &signals,
        };
        let demos = demos_block.map(|b| cfg.demos(b));
        let reward = reward_block.map(|b| cfg.reward(b));
        let learn = learn_block.map(|b| {
            cfg.learn(
                b,
                demos.as_ref().and_then(|d| d.as_ref()),
                reward.as_ref().and_then(|r| r.as_ref()),
            )
        });

        // Missing sections, reported once at the task name.
        let mut missing = Vec::new();
        if decls.env.is_none() {
            missing.push(("env", "env panda_gym \"PandaReach-v3\""));
        }
        if !t.items.iter().any(|i| matches!(i, Item::Spec(_))) {
            missing.push(("spec", "spec reach = eventually (d < 0.05)"));
        }
        for (kind, example) in [
            ("demos", "demos { source = expert, count = 5 }"),
            ("reward", "reward { model = mlp[200, 200], range = 1.0 }"),
            ("learn", "learn { algo = sac, timesteps = 10000 }"),
        ] {
            if !decls.blocks.contains_key(kind) {
                missing.push((kind, example));
            }
        }
        let missing = if self.cut_off || t.items.iter().any(|i| matches!(i, Item::Error(_))) {
            vec![]
        } else {
            missing
        };
        for (kind, example) in &missing {
            let what = if *kind == "spec" {
                "at least one `spec`".to_string()
            } else {
                format!(
                    "a `{kind}` {}",
                    if *kind == "env" {
                        "declaration"
                    } else {
                        "block"
                    }
                )
            };
            self.sink.push(
                Diagnostic::error(
                    Code::MissingSection,
                    t.name.span,
                    format!(
                        "task `{}` has no {}",
                        t.name.name,
                        what.trim_start_matches("a ")
                            .trim_start_matches("at least one ")
                    ),
                )
                .with_label(format!("needs {what}"))
                .with_hint(format!("add, for example: `{example}`")),
            );
        }

        // Unused signals. When the reward model reads the signals (`reward.features`,
        // resolved by the reward block's check), a signal no spec mentions is still a
        // reward feature: not worth a warning then.
        let reward_reads_signals = reward
            .as_ref()
            .and_then(|r| r.as_ref())
            .is_some_and(|r| r.features == hir::RewardFeatures::Signals);
        for (i, s) in decls.signals.iter().enumerate() {
            if !used[i] && declared_tys[i].is_some() && !incomplete && !reward_reads_signals {
                self.sink.push(
                    Diagnostic::error(
                        Code::UnusedSignal,
                        s.name.span,
                        format!("signal `{}` is never used", s.name.name),
                    )
                    .with_label("declared here")
                    .with_hint(
                        "use it in a spec, or remove it (the reward model reads the signals \
                         only with `features = signals` and inputs that hold what they read)",
                    ),
                );
            }
        }

        Some(hir::Task {
            name: t.name.name.clone(),
            env: env?,
            signals,
            specs: specs.into_specs(),
            demos: demos??,
            reward: reward??,
            learn: learn??,
        })
    }

    fn collect<'t>(&mut self, t: &'t g::Task) -> Decls<'t> {
        let mut d = Decls::default();
        let mut names: BTreeMap<&str, (Span, &str)> = BTreeMap::new();
        let mut dup = |sink: &mut Sink, name: &'t g::Ident, what: &'static str| -> bool {
            if let Some((first, first_what)) = names.get(name.name.as_str()) {
                sink.push(
                    Diagnostic::error(
                        Code::Duplicate,
                        name.span,
                        format!("`{}` is declared twice", name.name),
                    )
                    .with_label(format!("{what} redeclared here"))
                    .with_secondary(*first, format!("first declared here as a {first_what}"))
                    .with_hint("give it another name"),
                );
                false
            } else {
                names.insert(&name.name, (name.span, what));
                true
            }
        };
        for item in &t.items {
            match item {
                Item::Env(e) => match d.env {
                    Some(first) => self.sink.push(
                        Diagnostic::error(
                            Code::Duplicate,
                            e.kind.span,
                            "a task has one environment",
                        )
                        .with_label("second `env`")
                        .with_secondary(first.kind.span, "first `env`"),
                    ),
                    None => d.env = Some(e),
                },
                Item::Signal(s) => {
                    if dup(self.sink, &s.name, "signal") {
                        d.signals.push(s);
                    } else {
                        d.dropped = true;
                    }
                }
                Item::Spec(s) => {
                    if dup(self.sink, &s.name, "spec") {
                        d.specs.push(s);
                    } else {
                        d.dropped = true;
                    }
                }
                Item::Block(b) => {
                    let kw = b.kind.keyword();
                    if let Some(first) = d.blocks.get(kw) {
                        self.sink.push(
                            Diagnostic::error(
                                Code::Duplicate,
                                b.keyword,
                                format!("a second `{kw}` block"),
                            )
                            .with_label("duplicate block")
                            .with_secondary(first.keyword, "first block")
                            .with_hint("merge the two blocks"),
                        );
                    } else {
                        d.blocks.insert(kw, b);
                    }
                }
                Item::Error(_) => {}
            }
        }
        d
    }

    fn env(&mut self, e: &g::EnvDecl) -> Option<hir::Env> {
        let families = envs::families();
        let Some(family) = envs::family(&e.kind.name) else {
            let best = suggest::closest(&e.kind.name, families.iter().map(|f| f.kind));
            let list = families
                .iter()
                .map(|f| format!("`{}`", f.kind))
                .collect::<Vec<_>>()
                .join(", ");
            self.sink.push(
                Diagnostic::error(
                    Code::UnknownEnvKind,
                    e.kind.span,
                    format!("unknown environment kind `{}`", e.kind.name),
                )
                .with_label("not an environment kind")
                .with_suggestion(e.kind.span, &e.kind.name, best)
                .with_note(format!("the kinds are {list}")),
            );
            return None;
        };
        let ids = || {
            family
                .ids
                .iter()
                .map(|i| format!("\"{i}\""))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let Some(id) = &e.id else {
            self.sink.push(
                Diagnostic::error(
                    Code::UnknownEnvId,
                    e.kind.span,
                    format!("`{}` needs an environment id", family.kind),
                )
                .with_label("which environment?")
                .with_hint(format!("write `env {} \"{}\"`", family.kind, family.ids[0]))
                .with_note(format!("the ids are {}", ids())),
            );
            return None;
        };
        if !family.ids.contains(&id.value.as_str()) {
            let best = suggest::closest(&id.value, family.ids.iter().copied());
            let other = families
                .iter()
                .find(|f| f.ids.contains(&id.value.as_str()))
                .filter(|_| best.is_none())
                .map(|f| format!("`{}` is a `{}` environment", id.value, f.kind));
            self.sink.push(
                Diagnostic::error(
                    Code::UnknownEnvId,
                    id.span,
                    format!("`{}` has no environment \"{}\"", family.kind, id.value),
                )
                .with_label("unknown id")
                .with_suggestion(id.span, &id.value, best)
                .with_hint_opt(other)
                .with_note(format!("the ids are {}", ids())),
            );
            return None;
        }
        let settings =
            config::check_entries(&e.options, family.options, "the env options", self.sink);
        // Options with constraints across keys.
        if let Some(s) = settings.get("use_latch") {
            if id.value != "Door" {
                self.sink.push(
                    Diagnostic::error(
                        Code::BadEnvOption,
                        s.key_span,
                        "`use_latch` only applies to `Door`",
                    )
                    .with_label("not an option of this environment"),
                );
            }
        }
        if let Some(s) = settings.get("map") {
            if id.value == "FrozenLake8x8-v1" && s.value.as_str() == Some("4x4") {
                self.sink.push(
                    Diagnostic::error(
                        Code::BadEnvOption,
                        s.span,
                        "`FrozenLake8x8-v1` is the 8x8 lake",
                    )
                    .with_label("conflicts with the id")
                    .with_hint("use `env gymnasium \"FrozenLake-v1\" { map = \"4x4\" }`"),
                );
            }
        }
        if let Some(s) = settings.get("is_slippery") {
            if s.value.as_bool() == Some(true) {
                self.sink.push(
                    Diagnostic::error(Code::NonDeterministic, s.span, "the lake is slippery")
                        .with_label("moves become random")
                        .with_note("the paper's FrozenLake results are on the deterministic lake"),
                );
            }
        }
        let lookup = |k: &str| settings.get(k).map(|s| s.value.clone());
        let schema: EnvSchema = (family.build)(&id.value, &lookup);
        Some(hir::Env {
            schema,
            options: settings
                .into_iter()
                .map(|(k, s)| (k, s.value))
                .collect::<Vec<(String, Const)>>(),
        })
    }

    fn signal_type(&mut self, ty: &g::TypeExpr) -> Option<Ty> {
        match Ty::parse(&ty.name.name) {
            Some(Ty::Time) | None => {
                let known = ["scalar", "bool", "vec2", "vec3", "vec4", "vec6", "vec7"];
                let best = suggest::closest(&ty.name.name, known);
                let hint = (best.is_none() && ty.name.name == "time").then(|| {
                    "times come from `first_time(...)` inside specs; a signal is `scalar`"
                        .to_string()
                });
                self.sink.push(
                    Diagnostic::error(
                        Code::UnknownType,
                        ty.name.span,
                        format!("unknown signal type `{}`", ty.name.name),
                    )
                    .with_label("not a type")
                    .with_suggestion(ty.name.span, &ty.name.name, best)
                    .with_hint_opt(hint)
                    .with_note("signal types are `scalar`, `bool` and `vecN` (1 <= N <= 64)"),
                );
                None
            }
            t => t,
        }
    }

    fn binding(
        &mut self,
        s: &g::SignalDecl,
        declared: Option<Ty>,
        checked: Checked,
    ) -> Option<Binding> {
        let declared = declared?;
        let (found, binding) = match checked {
            Checked::Error => return None,
            Checked::Term(t, ty) => (ty, Binding::Term(t)),
            Checked::Formula(f) => (Ty::Bool, Binding::Condition(f)),
        };
        if found == declared {
            return Some(binding);
        }
        let hint = match (declared, found) {
            (Ty::Scalar, Ty::Vec(_)) => Some("reduce it: `norm(...)` or `...[i]`".to_string()),
            (_, Ty::Time) => {
                Some("a signal is a value per sample; durations belong in specs".to_string())
            }
            (_, _) => Some(format!("declare it as `{found}`")),
        };
        self.sink.push(
            Diagnostic::error(
                Code::SignalType,
                s.value.span,
                format!(
                    "signal `{}` is declared `{declared}` but bound to a {found}",
                    s.name.name
                ),
            )
            .with_label(format!("this is a {found}"))
            .with_secondary(s.ty.name.span, format!("declared `{declared}` here"))
            .with_hint_opt(hint),
        );
        None
    }
}

/// Whether a formula depends on the trace at all.
fn mentions_signal(f: &Formula) -> bool {
    fn term(t: &Term) -> bool {
        match t {
            Term::Const(_) => false,
            Term::Signal(_) | Term::Obs(_) => true,
            Term::Index(a, _) | Term::Neg(a) | Term::Abs(a) | Term::Norm(a) => term(a),
            Term::Arith(_, a, b) | Term::Dot(a, b) => term(a) || term(b),
            Term::Min(v) | Term::Max(v) => v.iter().any(term),
            Term::FirstTime(f) => mentions_signal(f),
        }
    }
    match f {
        Formula::Const(_) => false,
        Formula::Pred(_, a, b) => term(a) || term(b),
        Formula::BoolSignal(_) | Formula::BoolObs(_) => true,
        Formula::Not(a) | Formula::Temporal(_, _, a) => mentions_signal(a),
        Formula::And(v) | Formula::Or(v) => v.iter().any(mentions_signal),
        Formula::Implies(a, b) | Formula::TemporalBinary(_, _, a, b) => {
            mentions_signal(a) || mentions_signal(b)
        }
    }
}

/// A spec's normalisation scale: its `scale` attribute, else [`infer_scale`]; and whether
/// it was inferred.
pub fn spec_scale(attrs: &BTreeMap<String, config::Setting>, formula: &Formula) -> (f64, bool) {
    match attrs.get("scale").and_then(|s| s.value.as_f64()) {
        Some(v) => (v, false),
        None => (infer_scale(formula), true),
    }
}

/// The default normalisation scale of a spec: the magnitude of the constant its
/// predicates compare against (δ for `d < δ`, T for `first_time(..) <= T`), when there is
/// exactly one; 1 otherwise. Constants inside `first_time(...)` do not count: they are
/// thresholds of the inner condition, not of the spec's value.
pub fn infer_scale(f: &Formula) -> f64 {
    fn visit(f: &Formula, out: &mut Vec<f64>) {
        match f {
            Formula::Pred(_, a, b) => {
                for t in [a, b] {
                    if let Term::Const(c) = t {
                        if c.is_finite() && *c != 0.0 {
                            out.push(c.abs());
                        }
                    }
                }
            }
            Formula::Not(a) | Formula::Temporal(_, _, a) => visit(a, out),
            Formula::And(v) | Formula::Or(v) => v.iter().for_each(|g| visit(g, out)),
            Formula::Implies(a, b) | Formula::TemporalBinary(_, _, a, b) => {
                visit(a, out);
                visit(b, out);
            }
            Formula::Const(_) | Formula::BoolSignal(_) | Formula::BoolObs(_) => {}
        }
    }
    let mut consts = Vec::new();
    visit(f, &mut consts);
    consts.sort_by(f64::total_cmp);
    consts.dedup();
    match consts.as_slice() {
        [c] => *c,
        _ => 1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const REACH: &str = "task t {\n  env panda_gym \"PandaReach-v3\"\n  signal d: scalar = norm(obs.achieved_goal - obs.desird_goal)\n  signal e: scalar = norm(obs.achieved_goal - obs.desired_goal)\n  spec reach = eventually[0, 2s] (e <= 0.2)\n  spec both = reach && always (e < 1)\n  spec bad = always (e + 1)\n  learn { algo = nope }\n";

    fn codes(out: &CheckOutput) -> Vec<&'static str> {
        out.diagnostics.iter().map(|d| d.code.as_str()).collect()
    }

    #[test]
    fn a_cut_off_file_reports_its_syntax_error_and_every_semantic_error() {
        let out = check_source(REACH, None);
        let codes = codes(&out);
        // The unknown field, the bad spec and the bad algorithm, then the missing `}`.
        for code in ["E0023", "E0030", "E0062", "E0004"] {
            assert!(codes.contains(&code), "{code} missing from {codes:?}");
        }
        // Nothing that only says the rest of the file is not written yet.
        assert!(
            !out.diagnostics
                .iter()
                .any(|d| d.message.starts_with("task `")),
            "{:?}",
            out.diagnostics
        );
        assert!(out.task.is_none());
    }

    #[test]
    fn the_parts_that_check_are_kept() {
        let out = check_source(REACH, None);
        let p = &out.partial;
        assert_eq!(p.env.as_ref().map(|e| e.id.as_str()), Some("PandaReach-v3"));
        assert_eq!(p.signals.len(), 2);
        let names: Vec<&str> = p.specs.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["reach", "both", "bad"]);
        assert!(p.specs[0].1.is_some() && p.specs[1].1.is_some());
        assert!(p.specs[2].1.is_none());
        assert_eq!(out.tree.tasks.len(), 1);
    }

    #[test]
    fn a_clean_file_has_its_task_and_the_same_partial() {
        let src = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../tasks/panda_reach.task"
        ))
        .unwrap();
        let out = check_source(&src, None);
        let task = out.task.as_ref().expect("checks");
        let checked: Vec<_> = out
            .partial
            .specs
            .iter()
            .filter_map(|(_, s)| s.clone())
            .collect();
        assert_eq!(checked, task.specs);
    }
}
