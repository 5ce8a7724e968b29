//! Keys, values and ranges of option lists and the `demos` / `reward` / `learn` blocks.
//!
//! Each block is described by a table of [`KeySpec`]s: the checker validates against it,
//! `stlc show` prints defaults from it, and the language server's hovers and completions
//! read it, so the three can never disagree.

use std::collections::BTreeMap;

use stlc_grammar::{Entry, ExprKind, Span, UnaryOp, Value};

use crate::codes::Code;
use crate::diagnostic::{Diagnostic, Sink};
use crate::suggest;

/// A constant value as written in a block.
#[derive(Debug, Clone, PartialEq)]
pub enum Const {
    Num(f64),
    Bool(bool),
    Str(String),
    /// A bare word: `expert`, `tqc`, `mean`.
    Sym(String),
    /// `merge(mean)`, `file("demos.npz")`.
    Call(String, Vec<Const>),
    /// `mlp[16, 16]`.
    Index(String, Vec<Const>),
    List(Vec<Const>),
    /// `obs.achieved_goal`.
    Obs(String, Span),
}

impl Const {
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Const::Num(n) => Some(*n),
            _ => None,
        }
    }

    pub fn as_bool(&self) -> Option<bool> {
        match self {
            Const::Bool(b) => Some(*b),
            _ => None,
        }
    }

    pub fn as_str(&self) -> Option<&str> {
        match self {
            Const::Str(s) | Const::Sym(s) => Some(s),
            _ => None,
        }
    }

    /// What kind of value this is, for "expected X, found Y".
    pub fn kind_name(&self) -> &'static str {
        match self {
            Const::Num(n) if n.fract() == 0.0 => "an integer",
            Const::Num(_) => "a number",
            Const::Bool(_) => "a boolean",
            Const::Str(_) => "a string",
            Const::Sym(_) => "a name",
            Const::Call(..) => "a call",
            Const::Index(..) => "an indexed name",
            Const::List(_) => "a list",
            Const::Obs(..) => "an observation",
        }
    }
}

/// What a key accepts.
#[derive(Debug, Clone, Copy)]
pub enum ValueKind {
    /// An integer in `[min, max]`: every count and size has a sane upper bound, so a
    /// typo such as `net = [100000000]` is an error here, not an out-of-memory later.
    Int {
        min: i64,
        max: i64,
    },
    Float {
        min: f64,
        min_incl: bool,
        max: f64,
        max_incl: bool,
    },
    Bool,
    /// A string from the list (any string when the list is empty).
    Str(&'static [&'static str]),
    /// A bare word from the list.
    Sym(&'static [&'static str]),
    IntList {
        min: i64,
        max: i64,
    },
    /// `replace`, `merge(min|max|mean)`, `naive_merge`.
    Frontier,
    /// `mlp[h1, h2, ...]` or `gp`.
    RewardModel,
    /// `expert`, `scripted` or `file("path")`.
    DemoSource,
    /// `[obs.a, obs.b]`.
    ObsList,
    /// `learned`, `constant`, `env_dense` or `env_sparse`.
    RewardSource,
}

impl ValueKind {
    /// The allowed values, in words.
    pub fn describe(&self) -> String {
        match self {
            ValueKind::Int { min, max } => format!("an integer in [{min}, {}]", big(*max)),
            ValueKind::Float {
                min,
                min_incl,
                max,
                max_incl,
            } => {
                let lo = if *min_incl { '[' } else { '(' };
                let hi = if *max_incl { ']' } else { ')' };
                if max.is_infinite() {
                    if *min_incl {
                        format!("a number >= {min}")
                    } else {
                        format!("a number > {min}")
                    }
                } else {
                    format!("a number in {lo}{min}, {max}{hi}")
                }
            }
            ValueKind::Bool => "`true` or `false`".into(),
            ValueKind::Str([]) => "a string".into(),
            ValueKind::Str(c) => one_of(c, true),
            ValueKind::Sym(c) => one_of(c, false),
            ValueKind::IntList { min, max } => {
                format!("a list of integers in [{min}, {}]", big(*max))
            }
            ValueKind::Frontier => "`replace`, `merge(min|max|mean)` or `naive_merge`".into(),
            ValueKind::RewardModel => "`mlp[h1, h2, ...]` or `gp`".into(),
            ValueKind::DemoSource => "`expert`, `scripted` or `file(\"path.npz\")`".into(),
            ValueKind::ObsList => "a list of observations `[obs.a, obs.b]`".into(),
            ValueKind::RewardSource => "`learned`, `constant`, `env_dense` or `env_sparse`".into(),
        }
    }
}

/// A bound as a reader takes it in: `1e10` rather than `10000000000`.
fn big(n: i64) -> String {
    let mut m = n;
    let mut zeros = 0;
    while m >= 10 && m % 10 == 0 {
        m /= 10;
        zeros += 1;
    }
    if zeros >= 6 {
        format!("{m}e{zeros}")
    } else {
        n.to_string()
    }
}

fn one_of(choices: &[&str], quoted: bool) -> String {
    let q = |c: &&str| {
        if quoted {
            format!("`\"{c}\"`")
        } else {
            format!("`{c}`")
        }
    };
    match choices {
        [one] => q(one),
        _ => format!(
            "one of {}",
            choices.iter().map(q).collect::<Vec<_>>().join(", ")
        ),
    }
}

/// One key of a block or option list.
#[derive(Debug, Clone, Copy)]
pub struct KeySpec {
    pub name: &'static str,
    pub kind: ValueKind,
    pub doc: &'static str,
    /// How the default is written, for docs and hovers ("required" when there is none).
    pub default: &'static str,
}

impl KeySpec {
    pub const fn new(
        name: &'static str,
        kind: ValueKind,
        doc: &'static str,
        default: &'static str,
    ) -> KeySpec {
        KeySpec {
            name,
            kind,
            doc,
            default,
        }
    }

    pub fn required(&self) -> bool {
        self.default == "required"
    }
}

const fn float(min: f64, min_incl: bool, max: f64, max_incl: bool) -> ValueKind {
    ValueKind::Float {
        min,
        min_incl,
        max,
        max_incl,
    }
}

const fn int(min: i64, max: i64) -> ValueKind {
    ValueKind::Int { min, max }
}

/// Largest hidden layer of a network (policy, value or reward model).
pub const MAX_WIDTH: i64 = 16_384;
/// Most hidden layers of a reward MLP.
pub const MAX_LAYERS: usize = 16;
/// Seeds go to NumPy, whose generators take 32-bit seeds.
const MAX_SEED: i64 = u32::MAX as i64;
/// Environment steps of one run or expert: far beyond any budget in the paper (10⁷).
const MAX_STEPS: i64 = 10_000_000_000;
/// Counts of episodes, demonstrations and buffer entries the learner keeps in memory.
const MAX_EPISODES: i64 = 100_000;

const POS: ValueKind = float(0.0, false, f64::INFINITY, false);
const NONNEG: ValueKind = float(0.0, true, f64::INFINITY, false);

pub const DEMOS_KEYS: &[KeySpec] = &[
    KeySpec::new("source", ValueKind::DemoSource, "Where demonstrations come from: an RL `expert` trained on the environment's dense reward, a `scripted` controller, or a recorded `file(\"demos.npz\")` (relative to the task file).", "expert"),
    KeySpec::new("count", int(1, MAX_EPISODES), "Number of demonstrations.", "5"),
    KeySpec::new("successful", int(0, MAX_EPISODES), "How many of the generated demonstrations succeed (the rest are deliberately suboptimal, as in the paper).", "count"),
    KeySpec::new("expert_steps", int(1, MAX_STEPS), "Training steps of the RL expert.", "100000"),
    KeySpec::new("seed", int(0, MAX_SEED), "Seed for generating demonstrations.", "0"),
    KeySpec::new("path", ValueKind::Str(&[]), "Where the demonstration set is stored, relative to the task file's folder: `stlc demos` writes it, `stlc run` reads it (and generates it first when it is missing). With `source = file(\"x.npz\")` that file is the set, and `path` is not given.", "demos/<task file name>.npz"),
];

pub const REWARD_KEYS: &[KeySpec] = &[
    KeySpec::new("model", ValueKind::RewardModel, "Reward model: an MLP with the given hidden sizes, or an exact Gaussian process (ScaleKernel(RBF)).", "mlp[200, 200]"),
    KeySpec::new("range", POS, "The inferred rewards are scaled into [-range, range] (the paper's Δ_R).", "1.0"),
    KeySpec::new("inputs", ValueKind::ObsList, "Observations the reward model reads; goal environments default to achieved and desired goal (so HER can score relabelled goals), others to the observations the signals read.", "derived"),
    KeySpec::new("samples", int(0, 10_000), "Gaussian samples drawn around each demonstrated state (k).", "20"),
    KeySpec::new("sigma", POS, "Standard deviation of those samples (σ).", "0.03"),
    KeySpec::new("epochs", int(1, 1_000_000), "Training epochs of the reward model per cycle.", "200"),
    KeySpec::new("lr", float(0.0, false, 1.0, true), "Learning rate of the reward model.", "1e-3"),
    KeySpec::new("form", ValueKind::Sym(&["state", "offset", "potential"]), "How the learned state reward R enters RL: `state` r = R(s′) (the paper); `offset` r = R(s′) − range, never positive, so an episode that ends on success is not cut short to farm reward; `potential` r = γ·Φ(s′) − Φ(s) with Φ = R + range ≥ 0 (potential-based shaping, for episodes that end on success and on failure).", "state"),
    KeySpec::new("features", ValueKind::Sym(&["signals", "inputs"]), "What the reward model reads: the task's signals computed from the reward inputs (the same function of the state for every goal, so it generalises across goals), or the raw `inputs`.", "signals"),
    KeySpec::new("progress", ValueKind::Sym(&["time", "features"]), "What advances a demonstration's inferred reward while its fitness stays flat: `time` (half of a satisfying ramp follows t/L, and a violating demonstration that never lost fitness descends with t/L), or `features` (only what the reward model can see: half of the ramp follows the distance moved in the model's features, and a violating demonstration that never lost fitness gets 0). With `time`, states the model cannot tell apart get different targets.", "time"),
    KeySpec::new("refit", ValueKind::Sym(&["changed", "every_cycle"]), "When a cycle fits a new reward model: `changed` (only when the data it is fitted on changed, the frontier with the demonstrations or the spec weights; otherwise the last model is kept, since a refit on the same episodes would only redraw the Gaussian samples), or `every_cycle` (every cycle, as Algorithm 1 is written).", "changed"),
    KeySpec::new("support", ValueKind::Sym(&["off", "box"]), "What the learned reward is where the model has no data: `off` (the model's own extrapolation, the paper's), or `box` (outside the box of feature values the model was fitted on, the reward at the box's nearest point less `range` per training spread of distance, so that a policy gains nothing by leaving the states the demonstrations and the frontier cover).", "off"),
    KeySpec::new("source", ValueKind::RewardSource, "The reward the policy is trained on: `learned` (AL-STL's reward model), `constant` (0 at every step: an uninformed reward, the PGA end bonus and the environment's termination kept; an ablation), or the environment's own reward, `env_dense` or `env_sparse` (the RL baseline, with no PGA bonus: the only setting under which a run sees that reward).", "learned"),
];

pub const LEARN_KEYS: &[KeySpec] = &[
    KeySpec::new("algo", ValueKind::Sym(&["tqc", "sac", "a2c", "ppo", "bc", "gail", "airl"]), "The learning algorithm: an RL algorithm for AL-STL (`tqc`, `sac`, `a2c`, `ppo`), or an imitation-learning baseline on the same demonstrations: behaviour cloning (`bc`), GAIL or AIRL (the `imitation` library, PPO generator).", "required"),
    KeySpec::new("her", ValueKind::Bool, "Hindsight experience replay (goal environments, off-policy algorithms).", "false"),
    KeySpec::new("timesteps", int(1, MAX_STEPS), "Total environment steps, split evenly across the cycles.", "required"),
    KeySpec::new("cycles", int(1, MAX_STEPS), "AL-STL cycles (reward refit, training, frontier update).", "5"),
    KeySpec::new("net", ValueKind::IntList { min: 1, max: MAX_WIDTH }, "Hidden layer sizes of the policy and value networks.", "[256, 256]"),
    KeySpec::new("lr", float(0.0, false, 1.0, true), "Learning rate.", "3e-4"),
    KeySpec::new("gamma", float(0.0, false, 1.0, true), "Discount factor γ.", "0.99"),
    KeySpec::new("learning_starts", int(0, MAX_STEPS), "Steps collected before off-policy training starts.", "100"),
    KeySpec::new("batch", int(1, 1_000_000), "Minibatch size.", "256"),
    KeySpec::new("tau", float(0.0, false, 1.0, true), "Polyak averaging coefficient τ of the target networks.", "0.005"),
    KeySpec::new("replay_size", int(1, 100_000_000), "Replay buffer capacity (off-policy algorithms).", "1000000"),
    KeySpec::new("n_steps", int(1, 1_000_000), "Rollout length per update (A2C, PPO).", "5 (A2C), 2048 (PPO)"),
    KeySpec::new("ent_coef", NONNEG, "Entropy coefficient (A2C, PPO; SAC and TQC tune it automatically).", "0.0"),
    KeySpec::new("pga_lambda", float(0.0, true, 1.0, false), "PGA's penalty λ on robustness differences between specs.", "0.5"),
    KeySpec::new("pga_bonus", NONNEG, "Weight β of the PGA bonus β·max(0, PGA + nΔ) added to the reward at the end of an episode (n specs).", "1.0"),
    KeySpec::new("frontier", ValueKind::Frontier, "How the frontier is updated from the candidate rollouts each cycle.", "replace"),
    KeySpec::new("frontier_size", int(1, MAX_EPISODES), "Size of the frontier buffer |F|.", "demos.count"),
    KeySpec::new("candidate_size", int(1, MAX_EPISODES), "Rollouts collected per cycle |C|.", "frontier_size"),
    KeySpec::new("delta", POS, "Each spec's robustness is normalised into [-delta, delta] (Δ).", "1.0"),
    KeySpec::new("normalize", ValueKind::Sym(&["tanh", "linear"]), "Robustness normalisation: delta·tanh(ρ/scale), or piecewise-linear clipping at ±scale.", "tanh"),
    KeySpec::new("tolerance", NONNEG, "Robustness differences at most this large add no edge to a performance graph (ε).", "1e-3 · delta"),
    KeySpec::new("convergence", NONNEG, "Stop when the frontier and candidate statistics differ by less than this (η); 0 never stops early.", "0"),
    KeySpec::new("normalize_obs", ValueKind::Bool, "Normalise observations (VecNormalize).", "true"),
    KeySpec::new("normalize_reward", ValueKind::Bool, "Normalise rewards (VecNormalize).", "true"),
    KeySpec::new("seed", int(0, MAX_SEED), "Training seed.", "0"),
    KeySpec::new("backend", ValueKind::Sym(&["sb3", "sbx"]), "Implementation of SAC and TQC: Stable-Baselines3 (torch) or SBX (JAX, the same algorithms with faster updates on a CPU). A2C and PPO always use Stable-Baselines3.", "sb3"),
    KeySpec::new("threads", int(1, 256), "CPU threads of the policy updates (torch or XLA) and the reward model.", "1"),
    KeySpec::new("device", ValueKind::Sym(&["cpu", "cuda", "auto"]), "Where torch runs the policy updates of Stable-Baselines3: `cpu`, `cuda` (a GPU; the run stops with a message when torch sees none) or `auto` (a GPU when there is one). With small networks the CPU is faster (docs/algorithm.md). SBX runs on JAX's own device.", "cpu"),
    KeySpec::new("n_envs", int(1, 64), "Training environments stepped together. More than one run in worker processes (SubprocVecEnv), one each, except FrozenLake's, whose steps cost less than a round trip to a worker and stay in the run's process.", "1 (SAC, TQC), 8 (A2C, PPO)"),
    KeySpec::new("overlap", ValueKind::Bool, "Step the training envs in worker processes while the policy update runs in the run's process (SAC and TQC): each update then overlaps the next env step, and each action comes from the policy one update older. The same updates on the same minibatches otherwise; faster when both the env step and the update are slow (Door).", "false"),
    KeySpec::new("demo_buffer", ValueKind::Sym(&["off", "prefill", "symmetric"]), "Demonstrations (and frontier episodes) in the replay buffer, with their learned rewards, relabelled on every refit: `off` (the paper's algorithm), `prefill` (stored once, like any other transition), `symmetric` (kept apart; half of each minibatch is drawn from them, as RLPD). Off-policy algorithms only.", "off"),
    KeySpec::new("curve_every", int(0, MAX_STEPS), "Evaluate the deterministic policy every this many steps during training (one episode per evaluation seed, `curve_episodes` each), for the learning curve of the report; 0 evaluates only at the end.", "0"),
    KeySpec::new("curve_episodes", int(1, MAX_EPISODES), "Episodes per evaluation seed at each point of the learning curve.", "1"),
    KeySpec::new("eval_episodes", int(1, MAX_EPISODES), "Evaluation episodes per seed.", "20"),
    KeySpec::new("eval_seeds", ValueKind::IntList { min: 0, max: MAX_SEED }, "Evaluation seeds (the evaluation environments are seeded apart from every training seed).", "[0, 1, 2, 3, 4]"),
    KeySpec::new("final_policy", ValueKind::Sym(&["last", "best"]), "The policy the final evaluation scores and `final/` keeps: `last` (the policy at the end of training, the paper's algorithm) or `best` (the policy of the cycle whose candidate rollouts satisfied all specs most often, ties broken by their mean PGA score: a selection by the task's own specs on training-seed rollouts, never by the evaluation seeds or the environment's reward).", "last"),
    KeySpec::new("bc_pretrain", int(0, MAX_STEPS), "Gradient steps of behaviour cloning that fit the actor to the demonstrations before the first env step (the demonstrations that satisfy every spec, or all when none does); 0 starts from a fresh actor. SAC and TQC on `backend = sbx`.", "0"),
    KeySpec::new("bc_weight", float(0.0, true, 1000.0, true), "Weight of a behaviour-cloning term in the actor's loss at every update, scaled by the critic's mean |Q| on the demonstrated states (as TD3+BC): the squared distance between the actor's action and the demonstrated one; 0 is the paper's actor loss; at most 1000 (TD3+BC's balance is 0.4, and a weight that large already leaves the critic no say). SAC and TQC on `backend = sbx`.", "0"),
    KeySpec::new("bc_filter", ValueKind::Bool, "Apply the behaviour-cloning term only on the demonstrated states where the critic rates the demonstrated action above the actor's (the Q-filter), so the actor can outgrow the demonstrator. Off by default: an actor trained to maximise the critic is rated above the demonstrations almost everywhere (Door: on 0–0.5 % of the demonstrated states after 20 000 steps, docs/algorithm.md), which turns the term off.", "false"),
    KeySpec::new("bc_warmup", int(0, MAX_STEPS), "Actor updates at the start of a fresh run in which the actor learns from the demonstrations alone (the behaviour-cloning term, unfiltered, without the critic's gradient), while the critic learns the value of what it does; after them the actor's loss is SAC's own plus the `bc_weight` term. SAC and TQC on `backend = sbx`.", "0"),
    KeySpec::new("critic_norm", ValueKind::Sym(&["off", "layer"]), "Normalisation inside the critic's hidden layers: `off` (the paper's TQC) or `layer` (LayerNorm after each hidden layer, as RLPD, Ball et al. 2023, which bounds how far the critic can extrapolate to actions and states its data does not cover). SAC and TQC on `backend = sbx`.", "off"),
    KeySpec::new("bc_epochs", int(1, 1_000_000), "Epochs of behaviour cloning over the demonstrations (`algo = bc`).", "200"),
];

pub const SPEC_ATTRS: &[KeySpec] = &[KeySpec::new(
    "scale",
    POS,
    "Robustness scale used by normalisation (ρ/scale); by default the constant the spec compares against.",
    "inferred",
)];

/// Evaluates an entry's value to a constant, or reports why it is not one.
pub fn eval_const(value: &Value, sink: &mut Sink) -> Option<Const> {
    match value {
        Value::List(items, _) => {
            let mut out = Vec::with_capacity(items.len());
            for e in items {
                out.push(eval_expr(e, sink)?);
            }
            Some(Const::List(out))
        }
        Value::Expr(e) => eval_expr(e, sink),
    }
}

fn eval_expr(e: &stlc_grammar::Expr, sink: &mut Sink) -> Option<Const> {
    Some(match &e.kind {
        ExprKind::Number(n) => Const::Num(finite(*n, e.span, sink)?),
        ExprKind::Inf => Const::Num(f64::INFINITY),
        ExprKind::Bool(b) => Const::Bool(*b),
        ExprKind::Str(s) => Const::Str(s.clone()),
        ExprKind::Name(n) => Const::Sym(n.name.clone()),
        ExprKind::Unary(UnaryOp::Neg, inner) => match eval_expr(inner, sink)? {
            Const::Num(n) => Const::Num(-n),
            other => {
                sink.push(
                    Diagnostic::error(
                        Code::WrongType,
                        e.span,
                        format!("cannot negate {}", other.kind_name()),
                    )
                    .with_label("`-` needs a number"),
                );
                return None;
            }
        },
        ExprKind::Call(f, args) => {
            let mut out = Vec::with_capacity(args.len());
            for a in args {
                out.push(eval_expr(a, sink)?);
            }
            Const::Call(f.name.clone(), out)
        }
        ExprKind::Index(base, args) => {
            let ExprKind::Name(n) = &base.kind else {
                return not_const(e, sink);
            };
            let mut out = Vec::with_capacity(args.len());
            for a in args {
                out.push(eval_expr(a, sink)?);
            }
            Const::Index(n.name.clone(), out)
        }
        ExprKind::Field(base, f) => match &base.kind {
            ExprKind::Name(n) if n.name == "obs" => Const::Obs(f.name.clone(), f.span),
            _ => return not_const(e, sink),
        },
        ExprKind::Error => return None,
        ExprKind::TooDeep => {
            sink.push(Diagnostic::error(
                Code::TooDeep,
                e.span,
                "expression nested too deeply",
            ));
            return None;
        }
        _ => return not_const(e, sink),
    })
}

fn finite(n: f64, span: Span, sink: &mut Sink) -> Option<f64> {
    if n.is_finite() {
        Some(n)
    } else {
        sink.push(
            Diagnostic::error(Code::BadNumber, span, "number literal is too large")
                .with_label("does not fit in a 64-bit float"),
        );
        None
    }
}

fn not_const<T>(e: &stlc_grammar::Expr, sink: &mut Sink) -> Option<T> {
    sink.push(
        Diagnostic::error(Code::WrongType, e.span, "expected a constant value")
            .with_label("this is an expression")
            .with_hint(
                "option values are numbers, strings, names, lists, or calls such as `merge(mean)`",
            ),
    );
    None
}

/// A checked value with the span it was written at.
#[derive(Debug, Clone, PartialEq)]
pub struct Setting {
    pub value: Const,
    pub span: Span,
    pub key_span: Span,
}

/// Checks `entries` against `specs`: unknown keys (with "did you mean"), duplicates,
/// types and ranges. Returns the valid settings by key.
pub fn check_entries(
    entries: &[Entry],
    specs: &[KeySpec],
    what: &str,
    sink: &mut Sink,
) -> BTreeMap<String, Setting> {
    let mut out: BTreeMap<String, Setting> = BTreeMap::new();
    let mut seen: BTreeMap<&str, Span> = BTreeMap::new();
    for entry in entries {
        let key = entry.key.name.as_str();
        if let Some(first) = seen.get(key) {
            sink.push(
                Diagnostic::error(
                    Code::DuplicateKey,
                    entry.key.span,
                    format!("`{key}` is set twice in {what}"),
                )
                .with_label("set again here")
                .with_secondary(*first, "first set here")
                .with_hint("remove one of them"),
            );
            continue;
        }
        seen.insert(key, entry.key.span);
        let Some(spec) = specs.iter().find(|s| s.name == key) else {
            let names = specs.iter().map(|s| s.name);
            let best = suggest::closest(key, names);
            let known = specs
                .iter()
                .map(|s| format!("`{}`", s.name))
                .collect::<Vec<_>>()
                .join(", ");
            sink.push(
                Diagnostic::error(
                    Code::UnknownKey,
                    entry.key.span,
                    format!("unknown key `{key}` in {what}"),
                )
                .with_label("not a key of this block")
                .with_suggestion(entry.key.span, key, best)
                .with_note(format!("the keys are {known}")),
            );
            continue;
        };
        let Some(value) = eval_const(&entry.value, sink) else {
            continue;
        };
        if validate(&value, spec, entry.value.span(), what, sink) {
            out.insert(
                key.to_string(),
                Setting {
                    value,
                    span: entry.value.span(),
                    key_span: entry.key.span,
                },
            );
        }
    }
    out
}

fn wrong_type(spec: &KeySpec, v: &Const, span: Span, what: &str) -> Diagnostic {
    Diagnostic::error(
        Code::WrongType,
        span,
        format!(
            "`{}` in {what} expects {}, found {}",
            spec.name,
            spec.kind.describe(),
            v.kind_name()
        ),
    )
    .with_label(format!("expected {}", spec.kind.describe()))
}

/// A number as a message quotes it: `1e300`, not its 301 digits.
fn quoted(n: f64) -> String {
    let a = n.abs();
    if a != 0.0 && !(1e-4..1e16).contains(&a) {
        format!("{n:e}")
    } else {
        format!("{n}")
    }
}

fn out_of_range(spec: &KeySpec, n: f64, span: Span, what: &str) -> Diagnostic {
    Diagnostic::error(
        Code::OutOfRange,
        span,
        format!(
            "`{}` in {what} must be {}, found {}",
            spec.name,
            spec.kind.describe(),
            quoted(n)
        ),
    )
    .with_label("out of range")
    .with_note(spec.doc)
}

fn validate(v: &Const, spec: &KeySpec, span: Span, what: &str, sink: &mut Sink) -> bool {
    let int_ok = |n: f64, min: i64, max: i64, sink: &mut Sink| -> bool {
        if n.fract() != 0.0 || n.is_infinite() {
            sink.push(
                Diagnostic::error(
                    Code::WrongType,
                    span,
                    format!(
                        "`{}` in {what} must be a whole number, found {n}",
                        spec.name
                    ),
                )
                .with_label("not an integer"),
            );
            false
        } else if n < min as f64 || n > max as f64 {
            sink.push(out_of_range(spec, n, span, what));
            false
        } else {
            true
        }
    };
    match (spec.kind, v) {
        (ValueKind::Int { min, max }, Const::Num(n)) => int_ok(*n, min, max, sink),
        (
            ValueKind::Float {
                min,
                min_incl,
                max,
                max_incl,
            },
            Const::Num(n),
        ) => {
            let lo_ok = if min_incl { *n >= min } else { *n > min };
            let hi_ok = if max_incl { *n <= max } else { *n < max };
            if lo_ok && hi_ok && n.is_finite() {
                true
            } else {
                sink.push(out_of_range(spec, *n, span, what));
                false
            }
        }
        (ValueKind::Bool, Const::Bool(_)) => true,
        (ValueKind::Str(choices), Const::Str(s)) => {
            choice_ok(s, choices, true, spec, span, what, sink)
        }
        (ValueKind::Str(choices), Const::Sym(s))
            if choices.is_empty() || choices.contains(&s.as_str()) =>
        {
            sink.push(
                wrong_type(spec, v, span, what)
                    .with_hint(format!("write it as a string: `\"{s}\"`")),
            );
            false
        }
        (ValueKind::Sym(choices), Const::Sym(s)) => {
            choice_ok(s, choices, false, spec, span, what, sink)
        }
        (ValueKind::Sym(choices), Const::Str(s)) if choices.contains(&s.as_str()) => {
            sink.push(
                wrong_type(spec, v, span, what)
                    .with_hint(format!("write it without quotes: `{s}`")),
            );
            false
        }
        (ValueKind::IntList { min, max }, Const::List(items)) => items.iter().all(|i| match i {
            Const::Num(n) => int_ok(*n, min, max, sink),
            other => {
                sink.push(wrong_type(spec, other, span, what));
                false
            }
        }),
        (ValueKind::Frontier, _) => frontier_ok(v, spec, span, what, sink),
        (ValueKind::RewardModel, _) => reward_model_ok(v, spec, span, what, sink),
        (ValueKind::DemoSource, _) => demo_source_ok(v, spec, span, what, sink),
        (ValueKind::RewardSource, _) => reward_source_ok(v, spec, span, what, sink),
        (ValueKind::ObsList, Const::List(items)) => items.iter().all(|i| match i {
            Const::Obs(..) => true,
            other => {
                sink.push(wrong_type(spec, other, span, what));
                false
            }
        }),
        _ => {
            sink.push(wrong_type(spec, v, span, what));
            false
        }
    }
}

fn choice_ok(
    s: &str,
    choices: &[&str],
    quoted: bool,
    spec: &KeySpec,
    span: Span,
    what: &str,
    sink: &mut Sink,
) -> bool {
    if choices.is_empty() || choices.contains(&s) {
        return true;
    }
    let code = if spec.name == "algo" {
        Code::UnknownAlgo
    } else {
        Code::UnknownChoice
    };
    let best = suggest::closest(s, choices.iter().copied());
    let shown = if quoted {
        format!("\"{s}\"")
    } else {
        s.to_string()
    };
    sink.push(
        Diagnostic::error(
            code,
            span,
            format!("`{shown}` is not a valid `{}` in {what}", spec.name),
        )
        .with_label(format!("expected {}", spec.kind.describe()))
        .with_suggestion(span, s, best),
    );
    false
}

const STATS: &[&str] = &["min", "max", "mean"];

fn frontier_ok(v: &Const, spec: &KeySpec, span: Span, what: &str, sink: &mut Sink) -> bool {
    match v {
        Const::Sym(s) if s == "replace" || s == "naive_merge" => true,
        Const::Call(f, args) if f == "merge" => match args.as_slice() {
            [Const::Sym(stat)] if STATS.contains(&stat.as_str()) => true,
            [Const::Sym(stat)] => {
                sink.push(
                    Diagnostic::error(
                        Code::UnknownChoice,
                        span,
                        format!("`{stat}` is not a merge statistic"),
                    )
                    .with_label("expected `min`, `max` or `mean`")
                    .with_suggestion(
                        span,
                        stat,
                        suggest::closest(stat, STATS.iter().copied()),
                    ),
                );
                false
            }
            _ => {
                sink.push(
                    Diagnostic::error(Code::Arity, span, "`merge` takes one statistic")
                        .with_label("expected `merge(min)`, `merge(max)` or `merge(mean)`"),
                );
                false
            }
        },
        Const::Sym(s) | Const::Call(s, _) => {
            sink.push(unknown_form(
                s,
                "a frontier update strategy",
                &["replace", "merge", "naive_merge"],
                spec,
                span,
            ));
            false
        }
        _ => {
            sink.push(wrong_type(spec, v, span, what));
            false
        }
    }
}

/// `name` is none of the forms a structured value accepts (`merge(...)`, `mlp[...]`, ...).
fn unknown_form(name: &str, what: &str, forms: &[&str], spec: &KeySpec, span: Span) -> Diagnostic {
    Diagnostic::error(Code::UnknownChoice, span, format!("`{name}` is not {what}"))
        .with_label(format!("expected {}", spec.kind.describe()))
        .with_suggestion(span, name, suggest::closest(name, forms.iter().copied()))
}

fn reward_model_ok(v: &Const, spec: &KeySpec, span: Span, what: &str, sink: &mut Sink) -> bool {
    match v {
        Const::Sym(s) if s == "gp" => true,
        Const::Index(f, sizes) if f == "mlp" => {
            let ok = !sizes.is_empty()
                && sizes.len() <= MAX_LAYERS
                && sizes.iter().all(|s| {
                    matches!(s, Const::Num(n) if *n >= 1.0 && n.fract() == 0.0 && *n <= MAX_WIDTH as f64)
                });
            if !ok {
                sink.push(
                    Diagnostic::error(
                        Code::OutOfRange,
                        span,
                        format!("an MLP has 1 to {MAX_LAYERS} layers of 1 to {MAX_WIDTH} units"),
                    )
                    .with_label("e.g. `mlp[200, 200]`"),
                );
            }
            ok
        }
        Const::Sym(s) | Const::Index(s, _) | Const::Call(s, _) => {
            sink.push(
                unknown_form(s, "a reward model", &["mlp", "gp"], spec, span).with_hint_opt(
                    (s == "mlp").then(|| "give the hidden sizes: `mlp[200, 200]`".to_string()),
                ),
            );
            false
        }
        _ => {
            sink.push(wrong_type(spec, v, span, what));
            false
        }
    }
}

fn demo_source_ok(v: &Const, spec: &KeySpec, span: Span, what: &str, sink: &mut Sink) -> bool {
    match v {
        Const::Sym(s) if s == "expert" || s == "scripted" => true,
        Const::Call(f, args) if f == "file" => match args.as_slice() {
            [Const::Str(_)] => true,
            _ => {
                sink.push(
                    Diagnostic::error(Code::Arity, span, "`file` takes one path string")
                        .with_label("expected `file(\"demos.npz\")`"),
                );
                false
            }
        },
        Const::Str(s) => {
            sink.push(
                wrong_type(spec, v, span, what)
                    .with_hint(format!("a recorded file is written `file(\"{s}\")`")),
            );
            false
        }
        Const::Sym(s) | Const::Call(s, _) => {
            sink.push(unknown_form(
                s,
                "a demonstration source",
                &["expert", "scripted", "file"],
                spec,
                span,
            ));
            false
        }
        _ => {
            sink.push(wrong_type(spec, v, span, what));
            false
        }
    }
}

const REWARD_SOURCES: &[&str] = &["learned", "constant", "env_dense", "env_sparse"];

fn reward_source_ok(v: &Const, spec: &KeySpec, span: Span, what: &str, sink: &mut Sink) -> bool {
    match v {
        Const::Sym(s) if REWARD_SOURCES.contains(&s.as_str()) => true,
        Const::Sym(s) | Const::Call(s, _) => {
            sink.push(
                unknown_form(s, "a reward source", REWARD_SOURCES, spec, span).with_hint_opt(
                    s.starts_with("env").then(|| {
                        "say which of the environment's rewards: `env_dense` or `env_sparse`"
                            .to_string()
                    }),
                ),
            );
            false
        }
        _ => {
            sink.push(wrong_type(spec, v, span, what));
            false
        }
    }
}
