//! The checked task: names resolved, types known, intervals in samples, configuration
//! typed and defaulted. Lowering to the optimised IR starts from here.

use crate::envs::EnvSchema;
use crate::types::Ty;

pub type SignalId = usize;
pub type FieldId = usize;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ArithOp {
    Add,
    Sub,
    Mul,
    Div,
}

/// A numeric expression, evaluated per sample.
#[derive(Debug, Clone, PartialEq)]
pub enum Term {
    Const(f64),
    Signal(SignalId),
    /// An observation field of the environment (only in signal bindings).
    Obs(FieldId),
    Index(Box<Term>, usize),
    Neg(Box<Term>),
    Arith(ArithOp, Box<Term>, Box<Term>),
    Abs(Box<Term>),
    Min(Vec<Term>),
    Max(Vec<Term>),
    Norm(Box<Term>),
    Dot(Box<Term>, Box<Term>),
    /// The first sample at which the formula holds (ρ ≥ 0), in samples from the start
    /// of the trace; +∞ when it never holds. A constant of the trace.
    FirstTime(Box<Formula>),
}

/// How a predicate compares; `>`/`>=` have robustness lhs − rhs, `<`/`<=` rhs − lhs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Cmp {
    Lt,
    Le,
    Gt,
    Ge,
}

/// A temporal window in samples: `lo..=hi`, `hi = None` for unbounded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Window {
    pub lo: u64,
    pub hi: Option<u64>,
}

impl Window {
    pub const UNBOUNDED: Window = Window { lo: 0, hi: None };
}

pub use stlc_grammar::{TemporalBinOp, TemporalOp};

#[derive(Debug, Clone, PartialEq)]
pub enum Formula {
    Const(bool),
    Pred(Cmp, Term, Term),
    /// A boolean signal: ⊤ where it holds, ⊥ elsewhere.
    BoolSignal(SignalId),
    /// A boolean observation field (only in signal bindings).
    BoolObs(FieldId),
    Not(Box<Formula>),
    And(Vec<Formula>),
    Or(Vec<Formula>),
    Implies(Box<Formula>, Box<Formula>),
    Temporal(TemporalOp, Window, Box<Formula>),
    TemporalBinary(TemporalBinOp, Window, Box<Formula>, Box<Formula>),
}

/// The size of a checked formula: its formula and term nodes, and how deeply they nest
/// (a lone predicate over two signals is 3 nodes, 2 deep). Walked with a stack of its
/// own, because a formula with other specs copied in may nest deeper than the parser
/// lets one expression go.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Size {
    pub nodes: usize,
    pub depth: usize,
}

impl Formula {
    pub fn size(&self) -> Size {
        enum Node<'a> {
            F(&'a Formula),
            T(&'a Term),
        }
        let mut size = Size::default();
        let mut stack = vec![(Node::F(self), 1usize)];
        while let Some((node, d)) = stack.pop() {
            size.nodes += 1;
            size.depth = size.depth.max(d);
            let d = d + 1;
            match node {
                Node::F(f) => match f {
                    Formula::Const(_) | Formula::BoolSignal(_) | Formula::BoolObs(_) => {}
                    Formula::Pred(_, a, b) => stack.extend([(Node::T(a), d), (Node::T(b), d)]),
                    Formula::Not(a) | Formula::Temporal(_, _, a) => stack.push((Node::F(a), d)),
                    Formula::And(v) | Formula::Or(v) => {
                        stack.extend(v.iter().map(|f| (Node::F(f), d)))
                    }
                    Formula::Implies(a, b) | Formula::TemporalBinary(_, _, a, b) => {
                        stack.extend([(Node::F(a), d), (Node::F(b), d)])
                    }
                },
                Node::T(t) => match t {
                    Term::Const(_) | Term::Signal(_) | Term::Obs(_) => {}
                    Term::Index(a, _) | Term::Neg(a) | Term::Abs(a) | Term::Norm(a) => {
                        stack.push((Node::T(a), d))
                    }
                    Term::Arith(_, a, b) | Term::Dot(a, b) => {
                        stack.extend([(Node::T(a), d), (Node::T(b), d)])
                    }
                    Term::Min(v) | Term::Max(v) => stack.extend(v.iter().map(|t| (Node::T(t), d))),
                    Term::FirstTime(f) => stack.push((Node::F(f), d)),
                },
            }
        }
        size
    }
}

/// What a signal is bound to.
#[derive(Debug, Clone, PartialEq)]
pub enum Binding {
    Term(Term),
    /// A boolean signal: a per-sample condition on the observation.
    Condition(Formula),
    /// Ad-hoc formulas: the value comes from the caller's data.
    External,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Signal {
    pub name: String,
    pub ty: Ty,
    pub binding: Binding,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Spec {
    pub name: String,
    pub formula: Formula,
    /// Normalisation scale (ρ/scale).
    pub scale: f64,
    /// Whether `scale` was written or inferred.
    pub scale_inferred: bool,
    /// The formula as written.
    pub source: String,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Env {
    pub schema: EnvSchema,
    /// The options as written (checked), for the Python adapter.
    pub options: Vec<(String, crate::config::Const)>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum DemoSource {
    Expert,
    Scripted,
    /// Resolved against the task file's folder.
    File(std::path::PathBuf),
}

#[derive(Debug, Clone, PartialEq)]
pub struct DemosConfig {
    pub source: DemoSource,
    pub count: u32,
    pub successful: u32,
    pub expert_steps: u64,
    pub seed: u64,
    /// Where the demonstration set is stored: `demos.path`, the file of
    /// `source = file(...)`, or `demos/<task file name>.npz` (the task's name when it has no file). Resolved against the task file's
    /// folder (and absolute) when the task has one; as written otherwise.
    pub path: std::path::PathBuf,
}

#[derive(Debug, Clone, PartialEq)]
pub enum RewardModel {
    Mlp(Vec<u32>),
    Gp,
}

/// How the learned state reward R enters RL (`reward.form`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RewardForm {
    /// r = R(s′), as in the paper.
    State,
    /// r = R(s′) − range: never positive.
    Offset,
    /// r = γ·Φ(s′) − Φ(s), Φ = R + range: potential-based shaping.
    Potential,
}

impl RewardForm {
    pub fn name(self) -> &'static str {
        match self {
            RewardForm::State => "state",
            RewardForm::Offset => "offset",
            RewardForm::Potential => "potential",
        }
    }

    pub fn parse(s: &str) -> Option<RewardForm> {
        match s {
            "state" => Some(RewardForm::State),
            "offset" => Some(RewardForm::Offset),
            "potential" => Some(RewardForm::Potential),
            _ => None,
        }
    }
}

/// What the reward model reads (`reward.features`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RewardFeatures {
    /// The task's signals computed from the reward inputs.
    Signals,
    /// The raw observation inputs.
    Inputs,
}

impl RewardFeatures {
    pub fn name(self) -> &'static str {
        match self {
            RewardFeatures::Signals => "signals",
            RewardFeatures::Inputs => "inputs",
        }
    }

    pub fn parse(s: &str) -> Option<RewardFeatures> {
        match s {
            "signals" => Some(RewardFeatures::Signals),
            "inputs" => Some(RewardFeatures::Inputs),
            _ => None,
        }
    }
}

/// What advances a demonstration's inferred reward where its fitness is flat
/// (`reward.progress`; docs/algorithm.md, "Reward inference").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RewardProgress {
    /// Time: half of a satisfying episode's ramp is t/L, and a violating episode that
    /// never lost fitness descends with t/L.
    Time,
    /// What the reward model sees: half of a satisfying ramp is the distance moved in the
    /// model's features, and a violating episode that never lost fitness gets 0.
    Features,
}

impl RewardProgress {
    pub fn name(self) -> &'static str {
        match self {
            RewardProgress::Time => "time",
            RewardProgress::Features => "features",
        }
    }

    pub fn parse(s: &str) -> Option<RewardProgress> {
        match s {
            "time" => Some(RewardProgress::Time),
            "features" => Some(RewardProgress::Features),
            _ => None,
        }
    }
}

/// When a cycle fits a new reward model (`reward.refit`; docs/algorithm.md, "When the
/// reward is refitted").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RewardRefit {
    /// Only when the data it is fitted on changed: the pool of frontier and demonstrations,
    /// or the spec weights. A refit on the same pool only redraws the Gaussian samples, so
    /// it would give the policy a new reward that says nothing new.
    Changed,
    /// Every cycle, as Algorithm 1 is written.
    EveryCycle,
}

impl RewardRefit {
    pub fn name(self) -> &'static str {
        match self {
            RewardRefit::Changed => "changed",
            RewardRefit::EveryCycle => "every_cycle",
        }
    }

    pub fn parse(s: &str) -> Option<RewardRefit> {
        match s {
            "changed" => Some(RewardRefit::Changed),
            "every_cycle" => Some(RewardRefit::EveryCycle),
            _ => None,
        }
    }
}

/// What the learned reward is outside the feature values it was fitted on
/// (`reward.support`; docs/algorithm.md, "Where the reward model has no data").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RewardSupport {
    /// The model's own extrapolation (the paper's).
    Off,
    /// Outside the box of the training features, the reward at the box's nearest point
    /// less `range` per training spread of distance from it.
    Box,
}

impl RewardSupport {
    pub fn name(self) -> &'static str {
        match self {
            RewardSupport::Off => "off",
            RewardSupport::Box => "box",
        }
    }

    pub fn parse(s: &str) -> Option<RewardSupport> {
        match s {
            "off" => Some(RewardSupport::Off),
            "box" => Some(RewardSupport::Box),
            _ => None,
        }
    }
}

/// The environment's own reward, for the baseline that learns from it
/// (`reward.source = env_dense` / `env_sparse`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EnvReward {
    Dense,
    Sparse,
}

impl EnvReward {
    pub fn name(self) -> &'static str {
        match self {
            EnvReward::Dense => "dense",
            EnvReward::Sparse => "sparse",
        }
    }
}

/// Where the reward the policy is trained on comes from (`reward.source`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RewardSource {
    /// AL-STL: the reward model fitted to the frontier each cycle.
    Learned,
    /// An uninformed reward, 0 at every step (the PGA end bonus and the environment's
    /// termination kept): the ablation that shows what the learned reward adds.
    Constant,
    /// The environment's own reward and nothing else (no PGA bonus): the RL baseline,
    /// and the only setting under which a run sees that reward.
    Env(EnvReward),
}

impl RewardSource {
    /// As written in a task file.
    pub fn text(self) -> String {
        match self {
            RewardSource::Learned => "learned".into(),
            RewardSource::Constant => "constant".into(),
            RewardSource::Env(r) => format!("env_{}", r.name()),
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct RewardConfig {
    pub model: RewardModel,
    pub range: f64,
    /// Observation fields read by the reward model.
    pub inputs: Vec<String>,
    pub samples: u32,
    pub sigma: f64,
    pub epochs: u32,
    pub lr: f64,
    pub form: RewardForm,
    /// What the model reads, resolved: `Signals` only when the inputs hold every
    /// observation the signals read (W0004 otherwise).
    pub features: RewardFeatures,
    pub progress: RewardProgress,
    pub refit: RewardRefit,
    pub support: RewardSupport,
    pub source: RewardSource,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Algo {
    Tqc,
    Sac,
    A2c,
    Ppo,
    /// Behaviour cloning from the demonstrations (no environment steps).
    Bc,
    /// GAIL and AIRL of the `imitation` library, with a PPO generator.
    Gail,
    Airl,
}

impl Algo {
    pub fn name(self) -> &'static str {
        match self {
            Algo::Tqc => "tqc",
            Algo::Sac => "sac",
            Algo::A2c => "a2c",
            Algo::Ppo => "ppo",
            Algo::Bc => "bc",
            Algo::Gail => "gail",
            Algo::Airl => "airl",
        }
    }

    pub fn parse(s: &str) -> Option<Algo> {
        match s {
            "tqc" => Some(Algo::Tqc),
            "sac" => Some(Algo::Sac),
            "a2c" => Some(Algo::A2c),
            "ppo" => Some(Algo::Ppo),
            "bc" => Some(Algo::Bc),
            "gail" => Some(Algo::Gail),
            "airl" => Some(Algo::Airl),
            _ => None,
        }
    }

    /// SAC and TQC learn from a replay buffer; only they can use HER.
    pub fn off_policy(self) -> bool {
        matches!(self, Algo::Tqc | Algo::Sac)
    }

    /// SAC and TQC need continuous actions.
    pub fn supports_discrete(self) -> bool {
        !self.off_policy()
    }
}

/// Which library runs SAC and TQC.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    Sb3,
    Sbx,
}

impl Backend {
    pub fn name(self) -> &'static str {
        match self {
            Backend::Sb3 => "sb3",
            Backend::Sbx => "sbx",
        }
    }
}

/// Where torch runs the policy updates (`learn.device`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Device {
    Cpu,
    Cuda,
    /// A GPU when torch sees one, else the CPU.
    Auto,
}

impl Device {
    pub fn name(self) -> &'static str {
        match self {
            Device::Cpu => "cpu",
            Device::Cuda => "cuda",
            Device::Auto => "auto",
        }
    }
}

/// Where demonstrations go in the replay buffer (`learn.demo_buffer`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DemoBuffer {
    /// Not at all: the paper's algorithm.
    Off,
    /// Stored once with the other transitions.
    Prefill,
    /// Kept apart; half of each minibatch comes from them.
    Symmetric,
}

/// Normalisation inside the critic's hidden layers (`learn.critic_norm`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CriticNorm {
    /// None: the paper's TQC.
    Off,
    /// LayerNorm after each hidden layer (RLPD).
    Layer,
}

impl CriticNorm {
    pub fn name(self) -> &'static str {
        match self {
            CriticNorm::Off => "off",
            CriticNorm::Layer => "layer",
        }
    }
}

/// Which policy a run's final evaluation scores (`learn.final_policy`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FinalPolicy {
    /// The policy at the end of training: the paper's algorithm.
    Last,
    /// The policy of the cycle whose candidate rollouts did best on the specs.
    Best,
}

impl FinalPolicy {
    pub fn name(self) -> &'static str {
        match self {
            FinalPolicy::Last => "last",
            FinalPolicy::Best => "best",
        }
    }
}

impl DemoBuffer {
    pub fn name(self) -> &'static str {
        match self {
            DemoBuffer::Off => "off",
            DemoBuffer::Prefill => "prefill",
            DemoBuffer::Symmetric => "symmetric",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Statistic {
    Min,
    Max,
    Mean,
}

impl Statistic {
    pub fn name(self) -> &'static str {
        match self {
            Statistic::Min => "min",
            Statistic::Max => "max",
            Statistic::Mean => "mean",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrontierUpdate {
    Replace,
    /// Strategic merge on the given statistic of the PGAs.
    Merge(Statistic),
    NaiveMerge,
}

pub use stlc_runtime::Normalization;

#[derive(Debug, Clone, PartialEq)]
pub struct LearnConfig {
    pub algo: Algo,
    pub her: bool,
    pub timesteps: u64,
    pub cycles: u32,
    pub net: Vec<u32>,
    pub lr: f64,
    pub gamma: f64,
    pub learning_starts: u64,
    pub batch: u32,
    pub tau: f64,
    pub replay_size: u64,
    pub n_steps: u32,
    pub ent_coef: f64,
    pub pga_lambda: f64,
    pub pga_bonus: f64,
    pub frontier: FrontierUpdate,
    pub frontier_size: u32,
    pub candidate_size: u32,
    pub delta: f64,
    pub normalize: Normalization,
    pub tolerance: f64,
    pub convergence: f64,
    pub normalize_obs: bool,
    pub normalize_reward: bool,
    pub seed: u64,
    pub backend: Backend,
    pub threads: u32,
    pub device: Device,
    pub n_envs: u32,
    pub overlap: bool,
    pub demo_buffer: DemoBuffer,
    pub final_policy: FinalPolicy,
    pub curve_every: u64,
    pub curve_episodes: u32,
    pub eval_episodes: u32,
    pub eval_seeds: Vec<u64>,
    pub bc_epochs: u32,
    pub bc_pretrain: u64,
    pub bc_weight: f64,
    pub bc_filter: bool,
    pub bc_warmup: u64,
    pub critic_norm: CriticNorm,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Task {
    pub name: String,
    pub env: Env,
    pub signals: Vec<Signal>,
    pub specs: Vec<Spec>,
    pub demos: DemosConfig,
    pub reward: RewardConfig,
    pub learn: LearnConfig,
}

impl Task {
    pub fn signal(&self, name: &str) -> Option<&Signal> {
        self.signals.iter().find(|s| s.name == name)
    }
}
