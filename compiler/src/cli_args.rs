//! The arguments of the commands that hand over to Python (`stlc run`, `stlc demos`),
//! declared once.
//!
//! `stlc run` checks the task in Rust, then runs `python -m stlc.learn run` with the
//! arguments as given. Both sides parse them: the CLI builds its clap subcommands from
//! these tables (so `stlc run --help` lists every flag and bad values are usage errors
//! before Python starts), and the Python module builds its argparse parser from the same
//! tables, read through the extension as JSON (`stlc._stlc._cli_spec()`). Adding a flag
//! is one row here.

use serde_json::{json, Value};

/// What an argument takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArgValue {
    /// A switch (`--no-progress`).
    Flag,
    /// Any text; `repeat` arguments collect every occurrence into a list.
    Text { repeat: bool },
    /// A file or directory.
    Path,
    /// A whole number `>= min`.
    Int { min: i64 },
    /// One of the words.
    Choice(&'static [&'static str]),
}

/// One argument: `--name VALUE`, or a positional one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ArgSpec {
    /// The long name without `--` (`no-progress`), or the positional's name (`task`).
    pub name: &'static str,
    pub positional: bool,
    pub value: ArgValue,
    /// How the value is shown in help (`DIR`, `N`).
    pub metavar: &'static str,
    pub help: &'static str,
    /// A positional that may be left out when this other argument is given.
    pub unless: Option<&'static str>,
}

impl ArgSpec {
    /// The attribute name a parser stores it under (`no-progress` → `no_progress`).
    pub fn dest(&self) -> String {
        self.name.replace('-', "_")
    }
}

/// A command's description and arguments.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CommandSpec {
    pub name: &'static str,
    pub about: &'static str,
    pub args: &'static [ArgSpec],
}

const fn opt(
    name: &'static str,
    value: ArgValue,
    metavar: &'static str,
    help: &'static str,
) -> ArgSpec {
    ArgSpec {
        name,
        positional: false,
        value,
        metavar,
        help,
        unless: None,
    }
}

/// The task file, the first positional of every command; `unless` names the option that
/// makes it optional (`run --resume DIR`).
const fn task_arg(help: &'static str, unless: Option<&'static str>) -> ArgSpec {
    ArgSpec {
        name: "task",
        positional: true,
        value: ArgValue::Path,
        metavar: "TASK",
        help,
        unless,
    }
}

const SET: ArgSpec = opt(
    "set",
    ArgValue::Text { repeat: true },
    "BLOCK.KEY=VALUE",
    "Override a setting (`block.key=value`, as for `stlc check`). Repeatable; a later one wins.",
);

/// The demonstration sources `--source` accepts (a recorded file is named in the task).
pub const DEMO_SOURCES: &[&str] = &["scripted", "expert"];

pub const RUN: CommandSpec = CommandSpec {
    name: "run",
    about: "Learn a reward and a policy for a task with AL-STL.",
    args: &[
        task_arg(
            "The task file (with --resume: the run directory's own copy).",
            Some("resume"),
        ),
        opt(
            "out",
            ArgValue::Path,
            "DIR",
            "The run directory: checkpoints, logs, the learned reward and policy (default runs/<task>-<date>).",
        ),
        SET,
        opt(
            "seed",
            ArgValue::Int { min: 0 },
            "N",
            "Training seed (default: `learn.seed`).",
        ),
        opt(
            "resume",
            ArgValue::Path,
            "DIR",
            "Continue an interrupted run from its directory; only `learn.cycles` and `learn.timesteps` may change (--set), to extend it.",
        ),
        opt(
            "no-progress",
            ArgValue::Flag,
            "",
            "No progress bar (the default when stderr is not a terminal).",
        ),
    ],
};

pub const DEMOS: CommandSpec = CommandSpec {
    name: "demos",
    about: "Generate a task's demonstration set (scripted controller or RL expert): exactly SUCCESSFUL of COUNT succeed, written as .npz + .json.",
    args: &[
        task_arg("The task file.", None),
        opt(
            "count",
            ArgValue::Int { min: 1 },
            "N",
            "Number of demonstrations (default: `demos.count`).",
        ),
        opt(
            "successful",
            ArgValue::Int { min: 0 },
            "N",
            "How many of them succeed (default: `demos.successful`).",
        ),
        opt(
            "out",
            ArgValue::Path,
            "FILE",
            "Where to write the set (default: `demos.path`).",
        ),
        opt(
            "source",
            ArgValue::Choice(DEMO_SOURCES),
            "SOURCE",
            "Who demonstrates: the scripted controller or an RL expert (default: `demos.source`).",
        ),
        opt(
            "seed",
            ArgValue::Int { min: 0 },
            "N",
            "First seed for generating (default: `demos.seed`).",
        ),
        opt(
            "expert-steps",
            ArgValue::Int { min: 1 },
            "N",
            "Training steps of the RL expert (default: `demos.expert_steps`).",
        ),
        opt(
            "max-tries",
            ArgValue::Int { min: 1 },
            "N",
            "Give up after this many rollouts (default: 10 · count + 10).",
        ),
        SET,
        opt(
            "quiet",
            ArgValue::Flag,
            "",
            "Print only the demo lines and the summary.",
        ),
    ],
};

/// Every command declared here.
pub const COMMANDS: &[CommandSpec] = &[RUN, DEMOS];

/// The tables as JSON, for the Python side: `{"run": {"about", "args": [...]}, ...}`.
pub fn json() -> Value {
    let arg = |a: &ArgSpec| {
        let (kind, extra) = match a.value {
            ArgValue::Flag => ("flag", json!({})),
            ArgValue::Text { repeat } => ("text", json!({ "repeat": repeat })),
            ArgValue::Path => ("path", json!({})),
            ArgValue::Int { min } => ("int", json!({ "min": min })),
            ArgValue::Choice(c) => ("choice", json!({ "choices": c })),
        };
        let mut o = json!({
            "name": a.name,
            "dest": a.dest(),
            "positional": a.positional,
            "kind": kind,
            "metavar": a.metavar,
            "help": a.help,
            "unless": a.unless,
        });
        if let (Some(o), Value::Object(extra)) = (o.as_object_mut(), extra) {
            o.extend(extra);
        }
        o
    };
    COMMANDS
        .iter()
        .map(|c| {
            (
                c.name.to_string(),
                json!({ "about": c.about, "args": c.args.iter().map(arg).collect::<Vec<_>>() }),
            )
        })
        .collect::<serde_json::Map<_, _>>()
        .into()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_dests_are_identifiers() {
        for c in COMMANDS {
            let mut seen = std::collections::HashSet::new();
            for a in c.args {
                assert!(seen.insert(a.name), "{}: `{}` twice", c.name, a.name);
                assert!(a
                    .dest()
                    .chars()
                    .all(|ch| ch.is_ascii_alphanumeric() || ch == '_'));
                if let Some(u) = a.unless {
                    assert!(
                        c.args.iter().any(|b| b.name == u),
                        "{}: unless `{u}`",
                        c.name
                    );
                }
            }
        }
    }

    #[test]
    fn the_json_lists_every_argument() {
        let j = json();
        assert_eq!(j["run"]["args"].as_array().unwrap().len(), RUN.args.len());
        assert_eq!(j["demos"]["args"][1]["kind"], "int");
        assert_eq!(j["demos"]["args"][1]["min"], 1);
        assert_eq!(j["run"]["args"][5]["dest"], "no_progress");
    }
}
