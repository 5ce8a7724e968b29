//! Every diagnostic has a stable code. `stlc explain CODE` prints the long explanation.

use crate::severity::Severity;

macro_rules! codes {
    ($( $variant:ident = $code:literal, $sev:ident, $title:literal, $explain:literal; )*) => {
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Code { $( $variant, )* }

        impl Code {
            pub const ALL: &'static [Code] = &[ $( Code::$variant, )* ];

            /// `E0023`, `W0001`.
            pub fn as_str(self) -> &'static str {
                match self { $( Code::$variant => $code, )* }
            }

            pub fn severity(self) -> Severity {
                match self { $( Code::$variant => Severity::$sev, )* }
            }

            /// One line: what kind of mistake this is.
            pub fn title(self) -> &'static str {
                match self { $( Code::$variant => $title, )* }
            }

            /// A paragraph with an example, for `stlc explain`.
            pub fn explanation(self) -> &'static str {
                match self { $( Code::$variant => $explain, )* }
            }
        }
    };
}

impl Code {
    pub fn parse(s: &str) -> Option<Code> {
        Code::ALL
            .iter()
            .copied()
            .find(|c| c.as_str().eq_ignore_ascii_case(s.trim()))
    }
}

impl std::fmt::Display for Code {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

codes! {
    // ---- lexical and syntax
    UnexpectedChar = "E0001", Error, "unexpected character",
        "The lexer met a character that starts no token. Names are ASCII letters, digits and `_`; comments start with `//`.";
    UnterminatedString = "E0002", Error, "unterminated string",
        "A string starts with `\"` and must end with `\"` on the same line. Strings have no escapes.";
    UnexpectedToken = "E0003", Error, "unexpected token",
        "The parser met a token that cannot stand here. The message lists what could. A missing comma between list items or a stray operator are common causes.";
    UnexpectedEof = "E0004", Error, "unexpected end of file",
        "The file ended inside a declaration, usually because a `}` or `)` is missing.";
    TooDeep = "E0005", Error, "expression nested too deeply",
        "Expressions may nest at most 256 levels deep (parentheses included). Split the formula into several specs or signals.";
    BadNumber = "E0006", Error, "number out of range",
        "A number literal is too large to be represented as a 64-bit float.";
    // ---- structure
    NoTask = "E0010", Error, "no task declared",
        "A task file holds exactly one `task NAME { ... }` declaration.";
    ExtraTask = "E0011", Error, "more than one task in a file",
        "A task file holds exactly one task. Put each task in its own file.";
    MissingSection = "E0012", Error, "missing required section",
        "Every task needs an `env` declaration, at least one `spec`, and the `demos`, `reward` and `learn` blocks.";
    Duplicate = "E0013", Error, "duplicate declaration",
        "Two declarations share a name (or a task has two `env` lines or two blocks of the same kind). Rename or remove one.";
    DuplicateKey = "E0014", Error, "duplicate key",
        "A key appears twice in the same block or option list; the second would silently win, so it is an error.";
    SpecTooLarge = "E0015", Error, "spec too large once the specs it names are copied in",
        "A spec's name stands for its whole formula: naming spec `a` inside spec `b` copies `a` into `b`, so chains of references can grow exponentially (`s2 = s1 && eventually s1`, `s3 = s2 && eventually s2`, ...). A task's specs may copy in at most 200 000 operators in all, and a spec may nest at most 1 024 levels deep with its references copied in. Name the large spec fewer times, or write the shared part over signals instead.";
    // ---- names
    UnknownEnvKind = "E0020", Error, "unknown environment kind",
        "The environment kind names the simulator family: `robosuite`, `panda_gym` or `gymnasium`.";
    UnknownEnvId = "E0021", Error, "unknown environment id",
        "The string after the kind names the environment, e.g. `env robosuite \"Door\"` or `env panda_gym \"PandaReach-v3\"`. `stlc explain envs` lists them.";
    BadEnvOption = "E0022", Error, "invalid environment option",
        "An option of the `env` declaration conflicts with the environment: `use_latch` on an env other than `Door`, or a `map` that contradicts the id. (Unknown options are E0026, wrong types E0060, unsupported values E0065.)";
    UnknownField = "E0023", Error, "unknown observation field",
        "`obs.NAME` must name an observation of the declared environment. The list of fields is in docs/language.md and in `stlc show`.";
    UnknownName = "E0024", Error, "unknown name",
        "A formula or term uses a name that is not a declared signal.";
    UnknownFunction = "E0025", Error, "unknown function",
        "The functions are `abs`, `min`, `max`, `norm`, `dot` and `first_time`.";
    UnknownKey = "E0026", Error, "unknown key",
        "A block contains a key it does not define. docs/language.md lists the keys of each block with their meaning and range.";
    UnknownType = "E0027", Error, "unknown type",
        "Signal types are `scalar`, `bool` and `vecN` (e.g. `vec3`).";
    UseBeforeDecl = "E0028", Error, "signal used before its declaration",
        "A signal binding may only use signals declared above it, which rules out cycles.";
    ObsInSpec = "E0029", Error, "observation used directly in a formula",
        "Specs read the environment through declared signals. Declare `signal NAME: TYPE = obs.FIELD` and use NAME.";
    // ---- types
    ExpectedFormula = "E0030", Error, "expected a formula, found a term",
        "This place needs something that is true or false over time (a comparison, a boolean signal, or a formula built from them), not a number.";
    ExpectedTerm = "E0031", Error, "expected a term, found a formula",
        "Arithmetic and comparisons work on numbers; a formula has no numeric value. Compare the underlying terms instead.";
    VectorScalar = "E0032", Error, "vector where a scalar is expected",
        "Comparisons and most functions need scalars. Reduce the vector first: `norm(v)`, `v[i]` or `dot(u, v)`.";
    WidthMismatch = "E0033", Error, "vector widths differ",
        "Vector arithmetic needs both operands to have the same width.";
    BoolArith = "E0034", Error, "boolean in arithmetic",
        "Booleans cannot be added, compared or negated with `-`. Use `!`, `&&` and `||` on them.";
    Arity = "E0035", Error, "wrong number of arguments",
        "A function was called with the wrong number of arguments.";
    BadIndex = "E0036", Error, "invalid index",
        "Only vectors can be indexed, with one non-negative integer constant smaller than the width.";
    SignalType = "E0037", Error, "signal type does not match its binding",
        "The declared type of a signal must be the type of the expression it is bound to.";
    Equality = "E0038", Error, "equality has no robustness",
        "`==` and `!=` between real numbers are almost never exactly true, so they have no useful robustness. Compare with a tolerance: `abs(x - c) < eps`.";
    StringInFormula = "E0039", Error, "string in a formula",
        "Strings are only allowed as option values.";
    // ---- intervals
    ReversedInterval = "E0040", Error, "interval bounds are reversed",
        "An interval `[a, b]` needs a <= b.";
    NegativeBound = "E0041", Error, "negative interval bound",
        "Interval bounds are offsets from the current sample and are never negative; past operators look backwards by themselves.";
    FractionalBound = "E0042", Error, "bound is not a whole number of samples",
        "Time is discrete. A bound in samples must be an integer, and a bound in seconds must be a multiple of the sample period.";
    BadInfBound = "E0043", Error, "misplaced open or infinite bound",
        "Only the upper bound may be `inf`, written `[a, inf)` or `[a, inf]`; a finite upper bound is closed: `[a, b]`.";
    IntervalOnShift = "E0044", Error, "`next`/`prev` take no interval",
        "`next` and `prev` move exactly one sample. Use `eventually[k,k]` for a k-sample shift.";
    // ---- units
    UnitMismatch = "E0050", Error, "units do not fit",
        "A duration (`2.5s`, `200ms`) was compared with or added to a quantity that is not a time, or a time was mixed with a plain scalar where that has no meaning.";
    NoSamplePeriod = "E0051", Error, "environment has no sample period",
        "This environment advances in steps with no physical duration, so bounds must be written in samples.";
    UndefinedConstant = "E0052", Error, "constant arithmetic with no value",
        "A constant expression has no numeric value: `0/0`, `inf - inf`, `0 * inf` and `inf / inf` are undefined. Write the number you mean; `inf` and `-inf` on their own are fine.";
    // ---- configuration
    WrongType = "E0060", Error, "value of the wrong type",
        "A key received a value of the wrong kind, e.g. a string where a number is needed.";
    OutOfRange = "E0061", Error, "value out of range",
        "A key received a value outside its allowed range; the message gives the range.";
    UnknownAlgo = "E0062", Error, "unknown algorithm",
        "`learn.algo` is one of `tqc`, `sac`, `a2c`, `ppo`.";
    AlgoActionSpace = "E0063", Error, "algorithm cannot drive this action space",
        "SAC and TQC need a continuous (Box) action space; A2C and PPO work with both continuous and discrete actions.";
    HerNeedsGoals = "E0064", Error, "HER needs a goal-conditioned environment",
        "Hindsight experience replay relabels goals, so the environment must expose `achieved_goal` and `desired_goal` (panda_gym does; robosuite and FrozenLake do not). It also needs an off-policy algorithm (SAC, TQC).";
    UnknownChoice = "E0065", Error, "unknown option value",
        "The value is not one of the choices this key accepts; the message lists them.";
    MissingFile = "E0066", Error, "file not found",
        "A file named in the task does not exist. Paths are relative to the task file.";
    ConflictingSettings = "E0067", Error, "conflicting settings",
        "Two settings say the same thing in different ways, so one of them would be ignored. `demos.source = file(\"x.npz\")` names the file the demonstrations are read from, which is also where they are stored: do not give `demos.path` as well.";
    NeedsReplayBuffer = "E0068", Error, "setting needs an off-policy algorithm",
        "`learn.backend = sbx`, `learn.demo_buffer`, `learn.overlap`, `learn.bc_pretrain`, `learn.bc_warmup`, `learn.bc_weight` and `learn.critic_norm` concern the replay buffer, the update and the critic of SAC and TQC; A2C and PPO learn from fresh rollouts and always run on Stable-Baselines3.";
    IncompatibleSettings = "E0069", Error, "settings that cannot be combined",
        "Two learn settings that each work alone but not together: `demo_buffer = prefill` stores the demonstrations as the transitions of one training env, so it needs `n_envs = 1` (`symmetric` works with any number); `device` chooses torch's device, which SBX (`backend = sbx`, JAX) does not use; `bc_pretrain`, `bc_warmup` and `bc_weight` are built into SBX's update, and `critic_norm = layer` is an option of SBX's critics, so they need `backend = sbx`; an environment-reward baseline (`reward.source = env_dense | env_sparse`) takes neither the demonstrations in the buffer nor behaviour cloning.";
    // ---- command line
    BadOverride = "E0070", Error, "invalid override",
        "An override (`stlc check --set block.key=value`, or `overrides=` in Python) names a block (`demos`, `reward`, `learn`) or `env`, a dot, a key, `=` and a value written as in a task file: `--set learn.timesteps=10000`, `--set learn.frontier='merge(min)'`, `--set env.reward_type='\"dense\"'`. The value is checked exactly as if it were written in the file.";
    // ---- warnings
    UnusedSignal = "W0001", Warning, "unused signal",
        "A signal is declared but no spec or other signal binding uses it.";
    ConstantFormula = "W0002", Warning, "formula does not depend on the trace",
        "The spec uses no signal, so its robustness is the same for every trajectory and it cannot rank demonstrations.";
    NonDeterministic = "W0003", Warning, "stochastic environment",
        "The paper's FrozenLake experiments use the deterministic lake (`is_slippery = false`).";
    RewardReadsInputs = "W0004", Warning, "the reward model cannot read the signals",
        "With `features = signals` (the default) the reward model reads the task's signals, computed from the observations in `reward.inputs`. When a signal reads an observation that `reward.inputs` lacks, the signals cannot be computed from what the model is given, so it reads the raw inputs instead, and the signals' own scale and invariances (the same function of the state for every goal) are lost. Add the missing observations to `reward.inputs`, or write `features = inputs` to say that the raw inputs are meant.";
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_unique_and_parse() {
        let mut seen = std::collections::HashSet::new();
        for c in Code::ALL {
            assert!(seen.insert(c.as_str()), "duplicate {c}");
            assert_eq!(Code::parse(c.as_str()), Some(*c));
        }
    }
}
