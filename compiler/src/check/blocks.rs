//! The `demos`, `reward` and `learn` blocks: keys and ranges through the shared tables
//! in [`crate::config`], then the rules that tie keys to each other and to the env.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use stlc_grammar::Block;

use crate::codes::Code;
use crate::config::{self, Const, Setting};
use crate::diagnostic::{Diagnostic, Sink};
use crate::envs::{ActionSpace, EnvSchema};
use crate::hir::{
    Algo, Backend, CriticNorm, DemoBuffer, DemoSource, DemosConfig, Device, EnvReward, FinalPolicy,
    FrontierUpdate, LearnConfig, Normalization, RewardConfig, RewardFeatures, RewardForm,
    RewardModel, RewardProgress, RewardRefit, RewardSource, RewardSupport, Signal, Statistic,
};
use crate::suggest;

/// A learn setting that only SBX's SAC and TQC have (behaviour cloning, the critic's
/// LayerNorm): E0068 with an on-policy algorithm, E0069 on another backend.
struct SbxOnly {
    key: &'static str,
    /// How the messages name it: `` `bc_weight` ``, `` `critic_norm = layer` ``.
    setting: String,
    /// What it does to "SAC or TQC", for the on-policy error.
    does: &'static str,
    missing: &'static str,
    sbx_label: &'static str,
}

impl SbxOnly {
    fn check(
        &self,
        s: &BTreeMap<String, Setting>,
        set: &Setting,
        algo: Option<Algo>,
        backend: Option<&str>,
    ) -> Option<Diagnostic> {
        let (key, setting) = (self.key, &self.setting);
        if let Some(algo) = algo.filter(|a| !a.off_policy()) {
            return Some(
                Diagnostic::error(
                    Code::NeedsReplayBuffer,
                    set.span,
                    format!(
                        "{setting} {} SAC or TQC, and `{}` is not one",
                        self.does,
                        algo.name()
                    ),
                )
                .with_label("only for SAC and TQC")
                .with_secondary(s["algo"].span, self.missing)
                .with_hint(format!(
                    "remove `{key}`, or use `algo = sac` or `algo = tqc`"
                )),
            );
        }
        if algo.is_none() || backend == Some("sbx") {
            return None;
        }
        let d = Diagnostic::error(
            Code::IncompatibleSettings,
            set.span,
            format!("{setting} needs `backend = sbx`"),
        )
        .with_label(self.sbx_label)
        .with_hint(format!("add `backend = sbx`, or remove `{key}`"));
        Some(match s.get("backend") {
            Some(b) => d.with_secondary(b.span, "Stable-Baselines3 (torch)"),
            None => d,
        })
    }
}

pub struct BlockChecker<'a> {
    pub sink: &'a mut Sink,
    /// The default demonstration file is `demos/<demos_stem>.npz`: the task file's name
    /// without `.task` when the task came from a file, else the task's name.
    pub demos_stem: &'a str,
    pub base_dir: Option<&'a Path>,
    pub env: Option<&'a EnvSchema>,
    pub signals: &'a [Signal],
}

/// Typed reads of checked settings, with defaults.
struct Get<'s>(&'s BTreeMap<String, Setting>);

impl Get<'_> {
    fn num(&self, k: &str, default: f64) -> f64 {
        self.0
            .get(k)
            .and_then(|s| s.value.as_f64())
            .unwrap_or(default)
    }
    fn int(&self, k: &str, default: u64) -> u64 {
        self.num(k, default as f64) as u64
    }
    fn flag(&self, k: &str, default: bool) -> bool {
        self.0
            .get(k)
            .and_then(|s| s.value.as_bool())
            .unwrap_or(default)
    }
    fn word(&self, k: &str) -> Option<&str> {
        self.0.get(k).and_then(|s| s.value.as_str())
    }
    fn ints(&self, k: &str) -> Option<Vec<u64>> {
        match &self.0.get(k)?.value {
            Const::List(items) => Some(
                items
                    .iter()
                    .filter_map(Const::as_f64)
                    .map(|n| n as u64)
                    .collect(),
            ),
            _ => None,
        }
    }
    fn has(&self, k: &str) -> bool {
        self.0.contains_key(k)
    }
}

impl BlockChecker<'_> {
    fn missing_key(&mut self, b: &Block, key: &str, example: &str) {
        self.sink.push(
            Diagnostic::error(
                Code::MissingSection,
                b.keyword,
                format!("the `{}` block needs `{key}`", b.kind.keyword()),
            )
            .with_label(format!("`{key}` is missing"))
            .with_hint(format!("add `{example}`")),
        );
    }

    pub fn demos(&mut self, b: &Block) -> Option<DemosConfig> {
        let errors_before = self.sink.has_errors();
        let s = config::check_entries(
            &b.entries,
            config::DEMOS_KEYS,
            "the `demos` block",
            self.sink,
        );
        let get = Get(&s);
        let count = get.int("count", 5) as u32;
        let successful = get.int("successful", count as u64) as u32;
        if let Some(set) = s.get("successful") {
            if successful > count {
                self.sink.push(
                    Diagnostic::error(
                        Code::OutOfRange,
                        set.span,
                        format!("{successful} successful demonstrations out of {count}"),
                    )
                    .with_label("more than `count`")
                    .with_hint(format!("`successful` must be at most {count}")),
                );
            }
        }
        let mut recorded: Option<&str> = None;
        let source = match s.get("source").map(|x| &x.value) {
            None => DemoSource::Expert,
            Some(Const::Sym(w)) if w == "scripted" => DemoSource::Scripted,
            Some(Const::Call(_, args)) => {
                let Some(Const::Str(path)) = args.first() else {
                    return None;
                };
                recorded = Some(path);
                let full = match self.base_dir {
                    Some(dir) => dir.join(path),
                    None => path.into(),
                };
                if path.trim().is_empty() || (self.base_dir.is_some() && full.is_dir()) {
                    let what = if path.trim().is_empty() {
                        "is empty"
                    } else {
                        "is a directory"
                    };
                    self.sink.push(
                        Diagnostic::error(
                            Code::OutOfRange,
                            s["source"].span,
                            format!("the demonstration file `{path}` {what}"),
                        )
                        .with_label("expected a `.npz` file")
                        .with_hint("e.g. `source = file(\"demos/recorded.npz\")`"),
                    );
                } else if self.base_dir.is_some() && !full.exists() {
                    let span = s["source"].span;
                    self.sink.push(
                        Diagnostic::error(Code::MissingFile, span, format!("demonstration file `{path}` not found"))
                            .with_label(format!("looked for {}", full.display()))
                            .with_hint("record demonstrations with `stlc demos TASK --out FILE`, or use `source = expert`"),
                    );
                }
                DemoSource::File(full)
            }
            Some(_) => DemoSource::Expert,
        };
        let written = s.get("path").and_then(|p| p.value.as_str());
        if let Some(p) = s.get("path") {
            if written == Some("") {
                self.sink.push(
                    Diagnostic::error(
                        Code::OutOfRange,
                        p.span,
                        "`path` in the `demos` block is empty",
                    )
                    .with_label("expected a file name")
                    .with_hint(format!("e.g. `path = \"demos/{}.npz\"`", self.demos_stem)),
                );
            }
            if let (Some(file), Some(src)) = (recorded, s.get("source")) {
                self.sink.push(
                    Diagnostic::error(
                        Code::ConflictingSettings,
                        p.key_span,
                        "`path` and `source = file(...)` both say where the demonstrations are",
                    )
                    .with_label("`path` given here")
                    .with_secondary(src.span, "the demonstrations are read from this file, and only from it")
                    .with_note("`source = file(...)` never generates demonstrations; `path` is where generated ones are stored")
                    .with_hint(format!("remove `path`, or generate into it with `source = expert` or `source = scripted` and `path = \"{file}\"`")),
                );
            }
        }
        let default = format!("demos/{}.npz", self.demos_stem);
        let path = self.resolve(recorded.or(written).unwrap_or(&default));
        let ok = !self.sink.has_errors() || errors_before;
        ok.then_some(DemosConfig {
            source,
            count,
            successful,
            expert_steps: get.int("expert_steps", 100_000),
            seed: get.int("seed", 0),
            path,
        })
    }

    /// A path from the task file: against its folder and absolute when there is one.
    fn resolve(&self, path: &str) -> PathBuf {
        match self.base_dir {
            Some(dir) => {
                let joined = dir.join(path);
                std::path::absolute(&joined).unwrap_or(joined)
            }
            None => path.into(),
        }
    }

    pub fn reward(&mut self, b: &Block) -> Option<RewardConfig> {
        let s = config::check_entries(
            &b.entries,
            config::REWARD_KEYS,
            "the `reward` block",
            self.sink,
        );
        let model = match s.get("model").map(|x| &x.value) {
            Some(Const::Sym(w)) if w == "gp" => RewardModel::Gp,
            Some(Const::Index(_, sizes)) => RewardModel::Mlp(
                sizes
                    .iter()
                    .filter_map(Const::as_f64)
                    .map(|n| n as u32)
                    .collect(),
            ),
            _ => RewardModel::Mlp(vec![200, 200]),
        };
        let inputs = match s.get("inputs").map(|x| &x.value) {
            Some(Const::List(items)) if items.is_empty() => {
                if let Some(set) = s.get("inputs") {
                    self.sink.push(
                        Diagnostic::error(
                            Code::OutOfRange,
                            set.span,
                            "`inputs` needs at least one observation",
                        )
                        .with_label("empty list")
                        .with_hint("leave `inputs` out for the environment's default"),
                    );
                }
                Vec::new()
            }
            Some(Const::List(items)) => {
                let mut out = Vec::new();
                for item in items {
                    let Const::Obs(name, span) = item else {
                        continue;
                    };
                    if let Some(env) = self.env {
                        if env.field(name).is_none() {
                            let best =
                                suggest::closest(name, env.fields.iter().map(|f| f.name.as_str()));
                            self.sink.push(
                                Diagnostic::error(
                                    Code::UnknownField,
                                    *span,
                                    format!("`{}` has no observation `{name}`", env.id),
                                )
                                .with_label("unknown observation")
                                .with_suggestion(*span, name, best),
                            );
                        }
                    }
                    out.push(name.clone());
                }
                out
            }
            _ => self.default_inputs(),
        };
        let features = self.reward_features(b, &s, &inputs);
        let get = Get(&s);
        Some(RewardConfig {
            model,
            range: get.num("range", 1.0),
            inputs,
            samples: get.int("samples", 20) as u32,
            sigma: get.num("sigma", 0.03),
            epochs: get.int("epochs", 200) as u32,
            lr: get.num("lr", 1e-3),
            form: get
                .word("form")
                .and_then(RewardForm::parse)
                .unwrap_or(RewardForm::State),
            features,
            progress: get
                .word("progress")
                .and_then(RewardProgress::parse)
                .unwrap_or(RewardProgress::Time),
            refit: get
                .word("refit")
                .and_then(RewardRefit::parse)
                .unwrap_or(RewardRefit::Changed),
            support: get
                .word("support")
                .and_then(RewardSupport::parse)
                .unwrap_or(RewardSupport::Off),
            source: match s.get("source").map(|x| &x.value) {
                Some(Const::Sym(w)) if w == "constant" => RewardSource::Constant,
                Some(Const::Sym(w)) if w == "env_dense" => RewardSource::Env(EnvReward::Dense),
                Some(Const::Sym(w)) if w == "env_sparse" => RewardSource::Env(EnvReward::Sparse),
                _ => RewardSource::Learned,
            },
        })
    }

    /// What the reward model reads. `features = signals` (the default) needs every
    /// observation the signals read among the reward inputs; when one is missing the
    /// model reads the raw inputs, and W0004 says so, so that the runtime never falls
    /// back on its own. The result is what `stlc.learn` uses as it is.
    fn reward_features(
        &mut self,
        b: &Block,
        s: &BTreeMap<String, Setting>,
        inputs: &[String],
    ) -> RewardFeatures {
        let asked = Get(s)
            .word("features")
            .and_then(RewardFeatures::parse)
            .unwrap_or(RewardFeatures::Signals);
        let Some(env) = self.env else { return asked };
        if asked != RewardFeatures::Signals || inputs.is_empty() {
            return asked;
        }
        let missing: Vec<String> = crate::bindings::fields_read_by(self.signals, env)
            .into_iter()
            .filter(|f| !inputs.contains(f))
            .collect();
        if missing.is_empty() {
            return RewardFeatures::Signals;
        }
        let (span, label) = match (s.get("features"), s.get("inputs")) {
            (Some(f), _) => (f.span, "asks for the signals"),
            (None, Some(i)) => (i.span, "the signals cannot be computed from these"),
            (None, None) => (
                b.keyword,
                "its default inputs lack an observation a signal reads",
            ),
        };
        let list = |sep: &str| {
            missing
                .iter()
                .map(|f| format!("`obs.{f}`"))
                .collect::<Vec<_>>()
                .join(sep)
        };
        self.sink.push(
            Diagnostic::error(
                Code::RewardReadsInputs,
                span,
                format!(
                    "the reward model reads its raw inputs, not the signals: `reward.inputs` has no {}",
                    list(" or ")
                ),
            )
            .with_label(label)
            .with_hint(format!(
                "add {} to `reward.inputs`, or write `features = inputs` if the raw inputs are meant",
                list(", ")
            )),
        );
        RewardFeatures::Inputs
    }

    /// Goal environments: achieved and desired goal. Others: every observation the
    /// signals read, in declaration order.
    fn default_inputs(&self) -> Vec<String> {
        let Some(env) = self.env else { return vec![] };
        if env.goal_env {
            return vec!["achieved_goal".into(), "desired_goal".into()];
        }
        crate::bindings::fields_read_by(self.signals, env)
    }

    pub fn learn(
        &mut self,
        b: &Block,
        demos: Option<&DemosConfig>,
        reward: Option<&RewardConfig>,
    ) -> Option<LearnConfig> {
        let s = config::check_entries(
            &b.entries,
            config::LEARN_KEYS,
            "the `learn` block",
            self.sink,
        );
        let get = Get(&s);
        for key in config::LEARN_KEYS.iter().filter(|k| k.required()) {
            if !get.has(key.name) && !b.entries.iter().any(|e| e.key.name == key.name) {
                let example = match key.name {
                    "algo" => "algo = sac",
                    _ => "timesteps = 100000",
                };
                self.missing_key(b, key.name, example);
            }
        }
        let algo = get.word("algo").and_then(Algo::parse);
        let her = get.flag("her", false);
        if let (Some(algo), Some(env)) = (algo, self.env) {
            if let ActionSpace::Discrete(n) = env.action {
                if !algo.supports_discrete() {
                    let span = s["algo"].span;
                    self.sink.push(
                        Diagnostic::error(
                            Code::AlgoActionSpace,
                            span,
                            format!(
                                "`{}` cannot drive the discrete action space of `{}`",
                                algo.name(),
                                env.id
                            ),
                        )
                        .with_label(format!(
                            "{} needs continuous actions",
                            algo.name().to_uppercase()
                        ))
                        .with_note(format!("`{}` has {n} discrete actions", env.id))
                        .with_hint("use `algo = a2c` or `algo = ppo`"),
                    );
                }
            }
            if her {
                let span = s["her"].span;
                if !env.goal_env {
                    self.sink.push(
                        Diagnostic::error(
                            Code::HerNeedsGoals,
                            span,
                            format!(
                                "HER needs a goal-conditioned environment, and `{}` is not one",
                                env.id
                            ),
                        )
                        .with_label("no achieved/desired goal to relabel")
                        .with_hint("remove `her = true`"),
                    );
                } else if !algo.off_policy() {
                    self.sink.push(
                        Diagnostic::error(
                            Code::HerNeedsGoals,
                            span,
                            format!(
                                "HER needs an off-policy algorithm, and `{}` is on-policy",
                                algo.name()
                            ),
                        )
                        .with_label("no replay buffer to relabel")
                        .with_secondary(s["algo"].span, "on-policy algorithm")
                        .with_hint("use `algo = sac` or `algo = tqc`"),
                    );
                }
            }
        }
        if let Some(algo) = algo.filter(|a| !a.off_policy()) {
            // `overlap` too: an on-policy rollout has no update to run while its env steps.
            let overlap = get.flag("overlap", false).then_some("true");
            let off_policy_only = [
                ("backend", get.word("backend"), "sb3"),
                ("demo_buffer", get.word("demo_buffer"), "off"),
                ("overlap", overlap, "false"),
            ];
            for (key, value, off) in off_policy_only {
                if let (Some(set), Some(word)) = (s.get(key), value) {
                    if word != off {
                        self.sink.push(
                            Diagnostic::error(
                                Code::NeedsReplayBuffer,
                                set.span,
                                format!(
                                    "`{key} = {word}` needs an off-policy algorithm, and `{}` is on-policy",
                                    algo.name()
                                ),
                            )
                            .with_label("only for SAC and TQC")
                            .with_secondary(s["algo"].span, "on-policy algorithm")
                            .with_hint(format!("remove `{key}`, or use `algo = sac` or `algo = tqc`")),
                        );
                    }
                }
            }
        }
        // Behaviour cloning of the actor is built into SBX's jitted SAC/TQC update
        // (python/stlc/learn/actor_bc.py): other algorithms and backends have no such term.
        for key in ["bc_pretrain", "bc_weight", "bc_warmup"] {
            let Some(set) = s.get(key).filter(|_| get.num(key, 0.0) > 0.0) else {
                continue;
            };
            let needs = SbxOnly {
                key,
                setting: format!("`{key}`"),
                does: "clones the demonstrations into the actor of",
                missing: "no such actor",
                sbx_label: "behaviour cloning is part of SBX's actor update",
            };
            if let Some(d) = needs.check(&s, set, algo, get.word("backend")) {
                self.sink.push(d);
            }
            if let Some(RewardSource::Env(r)) = reward.map(|r| r.source) {
                self.sink.push(
                    Diagnostic::error(
                        Code::IncompatibleSettings,
                        set.span,
                        format!(
                            "`{key}` cannot be used with `reward.source = env_{}`",
                            r.name()
                        ),
                    )
                    .with_label("clones the demonstrations into the actor")
                    .with_note(
                        "an environment-reward baseline trains on the environment's reward alone",
                    )
                    .with_hint(format!("remove `{key}` for the baseline")),
                );
            }
        }
        // The critic's LayerNorm is an option of SBX's SAC/TQC critics; sb3-contrib's and
        // the on-policy algorithms' networks have none.
        if let Some(set) = s
            .get("critic_norm")
            .filter(|_| get.word("critic_norm") == Some("layer"))
        {
            let needs = SbxOnly {
                key: "critic_norm",
                setting: "`critic_norm = layer`".into(),
                does: "normalises the critic of",
                missing: "no such critic",
                sbx_label: "LayerNorm is an option of SBX's critics",
            };
            if let Some(d) = needs.check(&s, set, algo, get.word("backend")) {
                self.sink.push(d);
            }
        }
        // Prefilled demonstrations are stored as the transitions of one env, at positions
        // the reward tape shares with the buffer; SB3 stores one row per step of all envs.
        if let (Some(n), Some("prefill")) = (s.get("n_envs"), get.word("demo_buffer")) {
            if get.int("n_envs", 1) > 1 {
                self.sink.push(
                    Diagnostic::error(
                        Code::IncompatibleSettings,
                        n.span,
                        "`demo_buffer = prefill` needs one training env",
                    )
                    .with_label("more than one env")
                    .with_secondary(
                        s["demo_buffer"].span,
                        "stores the demonstrations as one env's transitions",
                    )
                    .with_hint(
                        "use `demo_buffer = symmetric` (any number of envs), or `n_envs = 1`",
                    ),
                );
            }
        }
        if let (Some(d), Some("sbx")) = (s.get("device"), get.word("backend")) {
            if get.word("device") != Some("cpu") {
                self.sink.push(
                    Diagnostic::error(
                        Code::IncompatibleSettings,
                        d.span,
                        "`device` chooses torch's device, and `backend = sbx` runs on JAX",
                    )
                    .with_label("not used by SBX")
                    .with_secondary(s["backend"].span, "JAX picks its own device")
                    .with_hint("remove `device`, or use `backend = sb3`"),
                );
            }
        }
        // HER relabels the goals of stored transitions and asks the reward model again, so
        // that model must read both goals.
        if let (Some(h), true, Some(r)) = (s.get("her"), her, reward) {
            let missing: Vec<&str> = ["achieved_goal", "desired_goal"]
                .into_iter()
                .filter(|g| !r.inputs.iter().any(|i| i == g))
                .collect();
            if self.env.is_some_and(|e| e.goal_env) && !missing.is_empty() {
                let names = missing
                    .iter()
                    .map(|m| format!("`obs.{m}`"))
                    .collect::<Vec<_>>()
                    .join(" and ");
                self.sink.push(
                    Diagnostic::error(
                        Code::HerNeedsGoals,
                        h.span,
                        format!("HER needs the reward model to read both goals, and `reward.inputs` has no {names}"),
                    )
                    .with_label("relabels the goals of stored transitions")
                    .with_hint(format!("add {names} to `reward.inputs`")),
                );
            }
        }
        // The demonstrations were recorded without the environment's reward, so under an
        // environment-reward baseline they could only enter the buffer with a made-up one
        // (0 at every step, against the env's dense reward on the policy's own steps).
        if let (Some(d), Some(word), Some(RewardSource::Env(r))) = (
            s.get("demo_buffer"),
            get.word("demo_buffer"),
            reward.map(|r| r.source),
        ) {
            if word != "off" {
                self.sink.push(
                    Diagnostic::error(
                        Code::IncompatibleSettings,
                        d.span,
                        format!(
                            "`demo_buffer = {word}` cannot be used with `reward.source = env_{}`",
                            r.name()
                        ),
                    )
                    .with_label("the demonstrations carry no environment reward")
                    .with_note(
                        "an environment-reward baseline trains on the environment's reward alone; \
                         the demonstrations would enter the buffer with a reward of 0",
                    )
                    .with_hint("set `demo_buffer = off` for the baseline"),
                );
            }
        }
        let timesteps = get.int("timesteps", 0);
        let cycles = get.int("cycles", 5);
        if let (Some(t), true) = (s.get("timesteps"), timesteps > 0) {
            if cycles > timesteps {
                self.sink.push(
                    Diagnostic::error(
                        Code::OutOfRange,
                        t.span,
                        format!("{timesteps} timesteps cannot be split across {cycles} cycles"),
                    )
                    .with_label("fewer steps than cycles")
                    .with_secondary(s.get("cycles").map_or(b.keyword, |c| c.span), "cycles"),
                );
            }
        }
        // Lists that must not be empty: a run with no evaluation seed would train for
        // hours and then have nothing to evaluate.
        for (key, what) in [
            ("net", "`net` needs at least one layer"),
            ("eval_seeds", "`eval_seeds` needs at least one seed"),
        ] {
            if let Some(set) = s.get(key) {
                if get.ints(key).is_some_and(|v| v.is_empty()) {
                    self.sink.push(
                        Diagnostic::error(Code::OutOfRange, set.span, what)
                            .with_label("empty list"),
                    );
                }
            }
        }
        // A seed given twice is the same episodes counted twice in every rate.
        if let (Some(set), Some(seeds)) = (s.get("eval_seeds"), get.ints("eval_seeds")) {
            if let Some(k) = (1..seeds.len()).find(|&k| seeds[..k].contains(&seeds[k])) {
                self.sink.push(
                    Diagnostic::error(
                        Code::OutOfRange,
                        set.span,
                        format!("evaluation seed {} is given twice", seeds[k]),
                    )
                    .with_label("repeated seed")
                    .with_note("each seed's episodes would count twice in the success rate"),
                );
            }
        }
        let frontier = match s.get("frontier").map(|x| &x.value) {
            Some(Const::Sym(w)) if w == "naive_merge" => FrontierUpdate::NaiveMerge,
            Some(Const::Call(_, args)) => {
                FrontierUpdate::Merge(match args.first().and_then(Const::as_str) {
                    Some("min") => Statistic::Min,
                    Some("max") => Statistic::Max,
                    _ => Statistic::Mean,
                })
            }
            _ => FrontierUpdate::Replace,
        };
        let delta = get.num("delta", 1.0);
        let frontier_size = get.int("frontier_size", demos.map_or(5, |d| d.count as u64)) as u32;
        let algo = algo?;
        Some(LearnConfig {
            algo,
            her,
            timesteps,
            cycles: cycles as u32,
            net: get.ints("net").map_or(vec![256, 256], |v| {
                v.into_iter().map(|n| n as u32).collect()
            }),
            lr: get.num("lr", 3e-4),
            gamma: get.num("gamma", 0.99),
            learning_starts: get.int("learning_starts", 100),
            batch: get.int("batch", 256) as u32,
            tau: get.num("tau", 0.005),
            replay_size: get.int("replay_size", 1_000_000),
            n_steps: get.int("n_steps", if algo == Algo::Ppo { 2048 } else { 5 }) as u32,
            ent_coef: get.num("ent_coef", 0.0),
            pga_lambda: get.num("pga_lambda", 0.5),
            pga_bonus: get.num("pga_bonus", 1.0),
            frontier,
            frontier_size,
            candidate_size: get.int("candidate_size", frontier_size as u64) as u32,
            delta,
            normalize: match get.word("normalize") {
                Some("linear") => Normalization::Linear,
                _ => Normalization::Tanh,
            },
            tolerance: get.num("tolerance", 1e-3 * delta),
            convergence: get.num("convergence", 0.0),
            normalize_obs: get.flag("normalize_obs", true),
            normalize_reward: get.flag("normalize_reward", true),
            seed: get.int("seed", 0),
            backend: match get.word("backend") {
                Some("sbx") => Backend::Sbx,
                _ => Backend::Sb3,
            },
            threads: get.int("threads", 1) as u32,
            device: match get.word("device") {
                Some("cuda") => Device::Cuda,
                Some("auto") => Device::Auto,
                _ => Device::Cpu,
            },
            n_envs: get.int("n_envs", if algo.off_policy() { 1 } else { 8 }) as u32,
            overlap: get.flag("overlap", false),
            demo_buffer: match get.word("demo_buffer") {
                Some("prefill") => DemoBuffer::Prefill,
                Some("symmetric") => DemoBuffer::Symmetric,
                _ => DemoBuffer::Off,
            },
            final_policy: match get.word("final_policy") {
                Some("best") => FinalPolicy::Best,
                _ => FinalPolicy::Last,
            },
            curve_every: get.int("curve_every", 0),
            curve_episodes: get.int("curve_episodes", 1) as u32,
            eval_episodes: get.int("eval_episodes", 20) as u32,
            eval_seeds: get
                .ints("eval_seeds")
                .unwrap_or_else(|| vec![0, 1, 2, 3, 4]),
            bc_epochs: get.int("bc_epochs", 200) as u32,
            bc_pretrain: get.int("bc_pretrain", 0),
            bc_weight: get.num("bc_weight", 0.0),
            bc_filter: get.flag("bc_filter", false),
            bc_warmup: get.int("bc_warmup", 0),
            critic_norm: match get.word("critic_norm") {
                Some("layer") => CriticNorm::Layer,
                _ => CriticNorm::Off,
            },
        })
    }
}
