//! `stlc show`: what a checked task means — the environment as the schema resolved it,
//! signals with their bindings, specs with intervals in samples, every setting with its
//! default applied.

use std::fmt::Write;

use serde_json::json;

use crate::config::Const;
use crate::envs::FieldSource;
use crate::hir::{
    ArithOp, Binding, Cmp, CriticNorm, DemoSource, FinalPolicy, Formula, FrontierUpdate,
    RewardModel, RewardSource, Task, Term, Window,
};

/// Names for printing: signals by id, observation fields by id.
pub struct Names<'a> {
    pub signals: Vec<&'a str>,
    pub fields: Vec<&'a str>,
}

impl<'a> Names<'a> {
    pub fn of(task: &'a Task) -> Names<'a> {
        Names {
            signals: task.signals.iter().map(|s| s.name.as_str()).collect(),
            fields: task
                .env
                .schema
                .fields
                .iter()
                .map(|f| f.name.as_str())
                .collect(),
        }
    }
}

fn window(w: &Window) -> String {
    match (w.lo, w.hi) {
        (0, None) => String::new(),
        (lo, None) => format!("[{lo}, inf)"),
        (lo, Some(hi)) => format!("[{lo}, {hi}]"),
    }
}

/// A number as the language writes it (`inf`, `-inf`).
pub fn num(x: f64) -> String {
    if x.is_infinite() {
        if x > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        }
    } else if x != 0.0 && !(1e-5..1e16).contains(&x.abs()) {
        // `{x}` writes 1e308 as 309 digits; the exponent form is as exact and readable.
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// A number in JSON output. JSON has no infinities, so every JSON the CLI writes spells
/// them as the strings `"inf"` and `"-inf"` (an evaluation never yields NaN).
pub fn num_json(x: f64) -> serde_json::Value {
    if x.is_finite() {
        serde_json::json!(x)
    } else if x > 0.0 {
        serde_json::json!("inf")
    } else if x < 0.0 {
        serde_json::json!("-inf")
    } else {
        serde_json::json!("nan")
    }
}

/// Prints a term fully parenthesised where precedence could be misread.
pub fn term(t: &Term, n: &Names<'_>) -> String {
    match t {
        Term::Const(c) => num(*c),
        Term::Signal(i) => n.signals.get(*i).copied().unwrap_or("?").to_string(),
        Term::Obs(i) => format!("obs.{}", n.fields.get(*i).copied().unwrap_or("?")),
        Term::Index(a, i) => format!("{}[{i}]", term(a, n)),
        Term::Neg(a) => format!("-{}", term(a, n)),
        Term::Arith(op, a, b) => {
            let s = match op {
                ArithOp::Add => "+",
                ArithOp::Sub => "-",
                ArithOp::Mul => "*",
                ArithOp::Div => "/",
            };
            format!("({} {s} {})", term(a, n), term(b, n))
        }
        Term::Abs(a) => format!("abs({})", term(a, n)),
        Term::Min(v) => format!(
            "min({})",
            v.iter().map(|t| term(t, n)).collect::<Vec<_>>().join(", ")
        ),
        Term::Max(v) => format!(
            "max({})",
            v.iter().map(|t| term(t, n)).collect::<Vec<_>>().join(", ")
        ),
        Term::Norm(a) => format!("norm({})", term(a, n)),
        Term::Dot(a, b) => format!("dot({}, {})", term(a, n), term(b, n)),
        Term::FirstTime(f) => format!("first_time({})", formula(f, n)),
    }
}

pub fn formula(f: &Formula, n: &Names<'_>) -> String {
    match f {
        Formula::Const(b) => b.to_string(),
        Formula::Pred(c, a, b) => {
            let s = match c {
                Cmp::Lt => "<",
                Cmp::Le => "<=",
                Cmp::Gt => ">",
                Cmp::Ge => ">=",
            };
            format!("{} {s} {}", term(a, n), term(b, n))
        }
        Formula::BoolSignal(i) => n.signals.get(*i).copied().unwrap_or("?").to_string(),
        Formula::BoolObs(i) => format!("obs.{}", n.fields.get(*i).copied().unwrap_or("?")),
        Formula::Not(a) => format!("!({})", formula(a, n)),
        Formula::And(v) => v
            .iter()
            .map(|g| format!("({})", formula(g, n)))
            .collect::<Vec<_>>()
            .join(" && "),
        Formula::Or(v) => v
            .iter()
            .map(|g| format!("({})", formula(g, n)))
            .collect::<Vec<_>>()
            .join(" || "),
        Formula::Implies(a, b) => format!("({}) -> ({})", formula(a, n), formula(b, n)),
        Formula::Temporal(op, w, a) => {
            let w = if op.takes_interval() {
                window(w)
            } else {
                String::new()
            };
            format!("{}{w} ({})", op.keyword(), formula(a, n))
        }
        Formula::TemporalBinary(op, w, a, b) => {
            format!(
                "({}) {}{} ({})",
                formula(a, n),
                op.keyword(),
                window(w),
                formula(b, n)
            )
        }
    }
}

fn konst(c: &Const) -> String {
    match c {
        Const::Num(x) => num(*x),
        Const::Bool(b) => b.to_string(),
        Const::Str(s) => format!("\"{s}\""),
        Const::Sym(s) => s.clone(),
        Const::Call(f, a) => format!(
            "{f}({})",
            a.iter().map(konst).collect::<Vec<_>>().join(", ")
        ),
        Const::Index(f, a) => format!(
            "{f}[{}]",
            a.iter().map(konst).collect::<Vec<_>>().join(", ")
        ),
        Const::List(a) => format!("[{}]", a.iter().map(konst).collect::<Vec<_>>().join(", ")),
        Const::Obs(f, _) => format!("obs.{f}"),
    }
}

/// A setting as a JSON value (numbers, booleans and strings as themselves).
fn const_json(c: &Const) -> serde_json::Value {
    match c {
        Const::Num(x) if x.is_finite() => json!(x),
        Const::Bool(b) => json!(b),
        Const::Str(s) | Const::Sym(s) => json!(s),
        Const::List(v) => v.iter().map(const_json).collect(),
        other => json!(konst(other)),
    }
}

fn frontier(f: FrontierUpdate) -> String {
    match f {
        FrontierUpdate::Replace => "replace".into(),
        FrontierUpdate::NaiveMerge => "naive_merge".into(),
        FrontierUpdate::Merge(s) => format!("merge({})", s.name()),
    }
}

// Settings with structure go to JSON (and so to Python) as objects, never as their
// source text to be parsed back: `{"kind": "mlp", "hidden": [200, 200]}`.

fn source_json_reward(s: RewardSource) -> serde_json::Value {
    match s {
        RewardSource::Learned => json!({ "kind": "learned" }),
        RewardSource::Constant => json!({ "kind": "constant" }),
        RewardSource::Env(e) => json!({ "kind": "env", "reward": e.name() }),
    }
}

fn frontier_json(f: FrontierUpdate) -> serde_json::Value {
    match f {
        FrontierUpdate::Replace => json!({ "kind": "replace" }),
        FrontierUpdate::NaiveMerge => json!({ "kind": "naive_merge" }),
        FrontierUpdate::Merge(s) => json!({ "kind": "merge", "statistic": s.name() }),
    }
}

fn model_json(m: &RewardModel) -> serde_json::Value {
    match m {
        RewardModel::Gp => json!({ "kind": "gp" }),
        RewardModel::Mlp(hidden) => json!({ "kind": "mlp", "hidden": hidden }),
    }
}

fn source_json(s: &DemoSource) -> serde_json::Value {
    match s {
        DemoSource::Expert => json!({ "kind": "expert" }),
        DemoSource::Scripted => json!({ "kind": "scripted" }),
        DemoSource::File(p) => json!({ "kind": "file", "path": p.display().to_string() }),
    }
}

fn model(m: &RewardModel) -> String {
    match m {
        RewardModel::Gp => "gp".into(),
        RewardModel::Mlp(s) => format!("mlp{s:?}"),
    }
}

fn source(s: &DemoSource) -> String {
    match s {
        DemoSource::Expert => "expert".into(),
        DemoSource::Scripted => "scripted".into(),
        DemoSource::File(p) => format!("file(\"{}\")", p.display()),
    }
}

/// The human summary.
pub fn text(task: &Task) -> String {
    let n = Names::of(task);
    let s = &task.env.schema;
    let mut o = String::new();
    let _ = writeln!(o, "task {}", task.name);
    let period = s
        .sample_period
        .map_or("none (steps)".to_string(), |dt| format!("{dt} s"));
    let _ = writeln!(
        o,
        "  env {} \"{}\": sample period {period}, {} steps per episode, actions {}{}",
        s.kind,
        s.id,
        s.episode_steps,
        s.action,
        if s.goal_env { ", goal-conditioned" } else { "" }
    );
    let _ = writeln!(o, "    success: {}", s.success);
    for (k, v) in &task.env.options {
        let _ = writeln!(o, "    {k} = {}", konst(v));
    }
    let _ = writeln!(o, "  signals");
    for sig in &task.signals {
        let b = match &sig.binding {
            Binding::Term(t) => term(t, &n),
            Binding::Condition(f) => formula(f, &n),
            Binding::External => "(external)".into(),
        };
        let _ = writeln!(o, "    {}: {} = {b}", sig.name, sig.ty);
    }
    let _ = writeln!(o, "  specs (intervals in samples)");
    for spec in &task.specs {
        let _ = writeln!(o, "    {} = {}", spec.name, formula(&spec.formula, &n));
        let _ = writeln!(
            o,
            "      scale {}{}",
            spec.scale,
            if spec.scale_inferred {
                " (inferred)"
            } else {
                ""
            }
        );
    }
    let d = &task.demos;
    let _ = writeln!(
        o,
        "  demos: {} × {}, {} successful, seed {}",
        d.count,
        source(&d.source),
        d.successful,
        d.seed
    );
    let _ = writeln!(o, "    stored in {}", d.path.display());
    let r = &task.reward;
    let _ = writeln!(
        o,
        "  reward: {} in [-{}, {}] from [{}], {} samples (σ = {})",
        model(&r.model),
        r.range,
        r.range,
        r.inputs.join(", "),
        r.samples,
        r.sigma
    );
    let _ = writeln!(
        o,
        "    form {}, features {}, progress {}, refit {}, support {}",
        r.form.name(),
        r.features.name(),
        r.progress.name(),
        r.refit.name(),
        r.support.name()
    );
    // Said only when it is not AL-STL's own reward, so that a baseline cannot pass for it.
    match r.source {
        RewardSource::Learned => {}
        RewardSource::Constant => {
            let _ = writeln!(
                o,
                "    trained on: a constant reward (ablation: no learned reward)"
            );
        }
        RewardSource::Env(e) => {
            let _ = writeln!(
                o,
                "    trained on: the environment's own {} reward (baseline: no learned reward, no PGA bonus)",
                e.name()
            );
        }
    }
    let l = &task.learn;
    let _ = writeln!(
        o,
        "  learn: {}{} for {} steps in {} cycles ({} per cycle)",
        l.algo.name(),
        if l.her { "+her" } else { "" },
        l.timesteps,
        l.cycles,
        l.timesteps / u64::from(l.cycles.max(1))
    );
    let _ = writeln!(
        o,
        "    net {:?}, lr {}, gamma {}, batch {}, tau {}, learning_starts {}",
        l.net, l.lr, l.gamma, l.batch, l.tau, l.learning_starts
    );
    let _ = writeln!(
        o,
        "    PGA lambda {}, bonus {}, frontier {} (|F| = {}, |C| = {}), delta {}, {} normalisation",
        l.pga_lambda,
        l.pga_bonus,
        frontier(l.frontier),
        l.frontier_size,
        l.candidate_size,
        l.delta,
        l.normalize.name()
    );
    let _ = writeln!(
        o,
        "    backend {}, {} thread{}, device {}, {} env{}, demonstrations in the replay buffer: {}",
        l.backend.name(),
        l.threads,
        if l.threads == 1 { "" } else { "s" },
        l.device.name(),
        l.n_envs,
        if l.n_envs == 1 { "" } else { "s" },
        l.demo_buffer.name()
    );
    if l.overlap {
        let _ = writeln!(
            o,
            "    overlap: the env steps in a worker process while each policy update runs"
        );
    }
    let _ = writeln!(
        o,
        "    evaluation: {} episodes × seeds {:?}{}",
        l.eval_episodes,
        l.eval_seeds,
        if l.curve_every > 0 {
            format!(
                "; learning curve every {} steps ({} episode{} per seed)",
                l.curve_every,
                l.curve_episodes,
                if l.curve_episodes == 1 { "" } else { "s" }
            )
        } else {
            String::new()
        }
    );
    if l.final_policy == FinalPolicy::Best {
        let _ = writeln!(
            o,
            "    final policy: the best cycle's, by its candidates' spec satisfaction (then mean PGA)"
        );
    }
    if l.critic_norm != CriticNorm::Off {
        let _ = writeln!(o, "    critic: LayerNorm after each hidden layer");
    }
    if l.bc_pretrain > 0 || l.bc_weight > 0.0 || l.bc_warmup > 0 {
        let _ = writeln!(
            o,
            "    behaviour cloning of the actor: {} pre-fit step{}, {} warm-up update{}; weight {} in the actor's loss{}",
            l.bc_pretrain,
            if l.bc_pretrain == 1 { "" } else { "s" },
            l.bc_warmup,
            if l.bc_warmup == 1 { "" } else { "s" },
            l.bc_weight,
            if l.bc_weight > 0.0 && l.bc_filter { " (Q-filtered)" } else { "" }
        );
    }
    o
}

/// The machine-readable form (what the Python adapter reads).
pub fn json(task: &Task) -> serde_json::Value {
    let n = Names::of(task);
    let s = &task.env.schema;
    json!({
        "name": task.name,
        "env": {
            "kind": s.kind,
            "id": s.id,
            "sample_period": s.sample_period,
            "episode_steps": s.episode_steps,
            "goal_env": s.goal_env,
            "action": match s.action {
                crate::envs::ActionSpace::Box(k) => json!({"type": "box", "size": k}),
                crate::envs::ActionSpace::Discrete(k) => json!({"type": "discrete", "size": k}),
            },
            "options": task.env.options.iter().map(|(k, v)| (k.clone(), const_json(v))).collect::<serde_json::Map<_, _>>(),
            "terminates_on_success": s.terminates_on_success,
            "success": s.success,
            "fields": s.fields.iter().map(|f| json!({
                "name": f.name,
                "type": f.ty.to_string(),
                "source": match &f.source {
                    FieldSource::Key(k) => json!({"key": k}),
                    FieldSource::Slice { key, start, len } => json!({"key": key, "start": start, "len": len}),
                    FieldSource::Derived => json!("derived"),
                },
            })).collect::<Vec<_>>(),
        },
        "signals": task.signals.iter().map(|sig| json!({
            "name": sig.name,
            "type": sig.ty.to_string(),
            "binding": match &sig.binding {
                Binding::Term(t) => term(t, &n),
                Binding::Condition(f) => formula(f, &n),
                Binding::External => String::new(),
            },
        })).collect::<Vec<_>>(),
        "specs": task.specs.iter().map(|spec| json!({
            "name": spec.name,
            "source": spec.source,
            "formula": formula(&spec.formula, &n),
            "scale": num_json(spec.scale),
            "scale_inferred": spec.scale_inferred,
        })).collect::<Vec<_>>(),
        "demos": {
            "source": source_json(&task.demos.source),
            "count": task.demos.count,
            "successful": task.demos.successful,
            "expert_steps": task.demos.expert_steps,
            "seed": task.demos.seed,
            "path": task.demos.path.display().to_string(),
        },
        "reward": {
            "model": model_json(&task.reward.model),
            "range": task.reward.range,
            "inputs": task.reward.inputs,
            "samples": task.reward.samples,
            "sigma": task.reward.sigma,
            "epochs": task.reward.epochs,
            "lr": task.reward.lr,
            "form": task.reward.form.name(),
            "features": task.reward.features.name(),
            "progress": task.reward.progress.name(),
            "refit": task.reward.refit.name(),
            "support": task.reward.support.name(),
            "source": source_json_reward(task.reward.source),
        },
        "learn": learn_json(task),
    })
}

/// The `learn` block of [`json`] (its own `json!`: one macro for the whole task
/// exceeds the macro recursion limit).
fn learn_json(task: &Task) -> serde_json::Value {
    let mut learn = json!({
        "algo": task.learn.algo.name(),
        "her": task.learn.her,
        "timesteps": task.learn.timesteps,
        "cycles": task.learn.cycles,
        "net": task.learn.net,
        "lr": task.learn.lr,
        "gamma": task.learn.gamma,
        "learning_starts": task.learn.learning_starts,
        "batch": task.learn.batch,
        "tau": task.learn.tau,
        "replay_size": task.learn.replay_size,
        "n_steps": task.learn.n_steps,
        "ent_coef": task.learn.ent_coef,
        "pga_lambda": task.learn.pga_lambda,
        "pga_bonus": task.learn.pga_bonus,
        "frontier": frontier_json(task.learn.frontier),
        "frontier_size": task.learn.frontier_size,
        "candidate_size": task.learn.candidate_size,
        "delta": task.learn.delta,
        "normalize": task.learn.normalize.name(),
        "tolerance": task.learn.tolerance,
        "convergence": task.learn.convergence,
        "normalize_obs": task.learn.normalize_obs,
        "normalize_reward": task.learn.normalize_reward,
        "seed": task.learn.seed,
        "backend": task.learn.backend.name(),
        "threads": task.learn.threads,
        "device": task.learn.device.name(),
        "n_envs": task.learn.n_envs,
        "overlap": task.learn.overlap,
        "demo_buffer": task.learn.demo_buffer.name(),
        "final_policy": task.learn.final_policy.name(),
        "curve_every": task.learn.curve_every,
        "curve_episodes": task.learn.curve_episodes,
        "eval_episodes": task.learn.eval_episodes,
        "eval_seeds": task.learn.eval_seeds,
    });
    // The actor's and critic's options, apart: one `json!` of every key passes the macro's
    // recursion limit.
    let networks = json!({
        "bc_epochs": task.learn.bc_epochs,
        "bc_pretrain": task.learn.bc_pretrain,
        "bc_weight": task.learn.bc_weight,
        "bc_filter": task.learn.bc_filter,
        "bc_warmup": task.learn.bc_warmup,
        "critic_norm": task.learn.critic_norm.name(),
    });
    if let (Some(all), serde_json::Value::Object(more)) = (learn.as_object_mut(), networks) {
        all.extend(more);
    }
    learn
}
