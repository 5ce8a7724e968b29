//! The `stlc` binary as users run it: output, JSON and exit codes.

use std::process::{Command, Output};

fn stlc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_stlc"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .env("NO_COLOR", "1")
        .output()
        .expect("run stlc")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn clean_tasks_exit_zero() {
    let out = stlc(&[
        "check",
        "tasks/door.task",
        "tasks/panda_reach.task",
        "tasks/pick_place.task",
        "tasks/frozenlake4x4.task",
        "tasks/frozenlake8x8.task",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert_eq!(text(&out.stdout).matches(": ok").count(), 5);
}

#[test]
fn errors_exit_one_with_rustc_style_output() {
    let out = stlc(&[
        "check",
        "tests/fixtures/diagnostics/18_unknown_obs_field.task",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(err.contains("error[E0023]"), "{err}");
    assert!(err.contains("18_unknown_obs_field.task:3:30"), "{err}");
    assert!(err.contains("did you mean `hinge_qpos`?"), "{err}");
    // Plain text off a terminal: no escape codes.
    assert!(!err.contains('\u{1b}'));
}

#[test]
fn warnings_alone_exit_zero() {
    let out = stlc(&["check", "tests/fixtures/diagnostics/53_unused_signal.task"]);
    assert_eq!(out.status.code(), Some(0));
    assert!(text(&out.stderr).contains("warning[W0001]"));
}

#[test]
fn colour_when_asked() {
    let out = stlc(&[
        "check",
        "--color",
        "always",
        "tests/fixtures/diagnostics/20_unknown_signal.task",
    ]);
    assert!(text(&out.stderr).contains('\u{1b}'));
}

#[test]
fn missing_file_exits_two_and_names_it() {
    let out = stlc(&["check", "tasks/door.task", "no/such/file.task"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("no/such/file.task"));
}

#[test]
fn usage_errors_exit_two() {
    assert_eq!(stlc(&["check"]).status.code(), Some(2));
    assert_eq!(stlc(&["frobnicate"]).status.code(), Some(2));
    assert_eq!(
        stlc(&["check", "--format", "xml", "tasks/door.task"])
            .status
            .code(),
        Some(2)
    );
    assert_eq!(stlc(&["explain", "E9999"]).status.code(), Some(2));
}

#[test]
fn json_output_has_the_documented_fields() {
    let out = stlc(&[
        "check",
        "--format",
        "json",
        "tests/fixtures/diagnostics/14_duplicate_key.task",
        "tests/fixtures/diagnostics/53_unused_signal.task",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).expect("valid JSON");
    assert_eq!(doc["errors"], 1);
    // 53: the unused signal (W0001), which also keeps the reward from its signals (W0004).
    assert_eq!(doc["warnings"], 2);
    let d = &doc["diagnostics"][0];
    assert_eq!(d["code"], "E0014");
    assert_eq!(d["severity"], "error");
    assert!(d["file"]
        .as_str()
        .unwrap()
        .ends_with("14_duplicate_key.task"));
    assert_eq!(d["range"]["start"]["line"], 7);
    assert_eq!(d["range"]["start"]["column"], 66);
    assert_eq!(d["range"]["end"]["column"], 71);
    assert_eq!(d["labels"][0]["message"], "first set here");
    assert_eq!(d["hints"][0], "remove one of them");
    assert_eq!(doc["diagnostics"][1]["severity"], "warning");
    assert_eq!(doc["diagnostics"][2]["code"], "W0004");
}

#[test]
fn show_and_explain() {
    let out = stlc(&["show", "tasks/panda_reach.task"]);
    assert_eq!(out.status.code(), Some(0));
    let s = text(&out.stdout);
    assert!(s.contains("sample period 0.04 s"), "{s}");
    assert!(s.contains("always (first_time(d <= 0.2) <= 50)"), "{s}");
    let out = stlc(&["show", "--format", "json", "tasks/panda_reach.task"]);
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let r = &doc["reward"];
    let line = format!(
        "form {}, features {}, progress {}",
        r["form"].as_str().unwrap(),
        r["features"].as_str().unwrap(),
        r["progress"].as_str().unwrap()
    );
    assert!(s.contains(&line), "{line}\n{s}");
    assert_eq!(r["progress"], "time", "the default");
    assert_eq!(r["refit"], "changed", "the default");
    assert_eq!(r["support"], "off", "the default");
    let out = stlc(&["show", "--format", "json", "tasks/pick_place_paper.task"]);
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        doc["reward"]["refit"], "every_cycle",
        "Algorithm 1 as written"
    );
    let out = stlc(&["show", "--format", "json", "tasks/pick_place.task"]);
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["reward"]["progress"], "features");
    let out = stlc(&["show", "--format", "json", "tasks/door.task"]);
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        doc["learn"]["frontier"],
        serde_json::json!({"kind": "merge", "statistic": "mean"})
    );
    assert_eq!(doc["env"]["action"]["size"], 7);
    assert_eq!(doc["reward"]["support"], "off");
    let out = stlc(&["show", "tasks/door.task", "--set", "reward.support=box"]);
    let s = text(&out.stdout);
    assert!(s.contains("refit changed, support box"), "{s}");
    let out = stlc(&["explain", "E0064"]);
    assert!(text(&out.stdout).contains("HER"));
    let out = stlc(&["explain", "envs"]);
    assert!(text(&out.stdout).contains("FrozenLake8x8-v1"));
}

#[test]
fn eval_formula_value_and_signal() {
    let out = stlc(&[
        "eval",
        "--formula",
        "(x > 0) until[0,100] (y > 0.5)",
        "--trace",
        "tests/fixtures/traces/xy.csv",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let v: f64 = text(&out.stdout).trim().parse().unwrap();
    assert!((v - 0.2).abs() < 1e-12);
    let out = stlc(&[
        "eval",
        "--formula",
        "always[0,2](x > 0.1)",
        "--trace",
        "tests/fixtures/traces/xy.csv",
        "--all",
        "--format",
        "json",
    ]);
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["signal"].as_array().unwrap().len(), 4);
    assert_eq!(doc["robustness"], -1.1);
    // Windows past the end give the identity, written as a string in JSON.
    let out = stlc(&[
        "eval",
        "--formula",
        "eventually[5,6](x > 0)",
        "--trace",
        "tests/fixtures/traces/xy.csv",
        "--format",
        "json",
    ]);
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["robustness"], "-inf");
}

#[test]
fn eval_task_raw_and_normalised() {
    let out = stlc(&[
        "eval",
        "tasks/panda_reach.task",
        "--trace",
        "tests/fixtures/traces/reach.csv",
        "--format",
        "json",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let specs = doc["specs"].as_array().unwrap();
    assert_eq!(specs[0]["spec"], "reach");
    assert!((specs[0]["robustness"].as_f64().unwrap() - 0.15).abs() < 1e-12);
    // Reached at sample 2: 50 − 2.
    assert_eq!(specs[1]["robustness"], 48.0);
    assert!((specs[1]["normalized"].as_f64().unwrap() - (48.0f64 / 50.0).tanh()).abs() < 1e-12);
}

#[test]
fn eval_bad_traces_name_the_culprit() {
    let out = stlc(&[
        "eval",
        "--formula",
        "x > 0",
        "--trace",
        "tests/fixtures/traces/ragged.csv",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("line 3"),
        "{}",
        text(&out.stderr)
    );
    let out = stlc(&[
        "eval",
        "--formula",
        "x > 0",
        "--trace",
        "tests/fixtures/traces/nan.csv",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(err.contains("`x`") && err.contains("sample 1"), "{err}");
    let out = stlc(&[
        "eval",
        "tasks/door.task",
        "--trace",
        "tests/fixtures/traces/xy.csv",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("`hinge`"),
        "{}",
        text(&out.stderr)
    );
    let out = stlc(&["eval", "--formula", "x > 0", "--trace", "no/such.csv"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn emit_ir() {
    let out = stlc(&["check", "--emit", "ir", "tasks/panda_reach.task"]);
    let s = text(&out.stdout);
    assert!(s.contains("first_time"), "{s}");
    assert!(s.contains("spec quick ="), "{s}");
    // `d <= 0.2` is shared by both specs.
    assert_eq!(s.matches("sub %1, %0").count(), 1, "{s}");
}

fn stlc_with(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_stlc"));
    cmd.args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .env("NO_COLOR", "1")
        .env_remove("STLC_PYTHON");
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().expect("run stlc")
}

/// A fresh, empty scratch folder for one test.
fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("stlc-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}

#[test]
fn overrides_change_the_effective_config() {
    let out = stlc(&[
        "show",
        "--format",
        "json",
        "tasks/panda_reach.task",
        "--set",
        "learn.timesteps=10000",
        "--set",
        "learn.frontier=merge(min)",
        "--set",
        "learn.net=[16, 16]",
        "--set",
        "reward.model=mlp[8]",
        "--set",
        "env.reward_type=\"dense\"",
        "--set",
        "reward.form=offset",
        "--set",
        "reward.features=inputs",
        "--set",
        "learn.cycles=2",
        "--set",
        "learn.cycles=4",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["learn"]["timesteps"], 10000);
    assert_eq!(
        doc["learn"]["frontier"],
        serde_json::json!({"kind": "merge", "statistic": "min"})
    );
    assert_eq!(doc["learn"]["net"], serde_json::json!([16, 16]));
    assert_eq!(
        doc["reward"]["model"],
        serde_json::json!({"kind": "mlp", "hidden": [8]})
    );
    assert_eq!(doc["reward"]["form"], "offset");
    assert_eq!(doc["reward"]["features"], "inputs");
    assert_eq!(doc["env"]["options"]["reward_type"], "dense");
    // A later override of the same key wins; untouched keys keep the file's values.
    assert_eq!(doc["learn"]["cycles"], 4);
    assert_eq!(doc["learn"]["gamma"], 0.95);
    let out = stlc(&[
        "check",
        "tasks/door.task",
        "tasks/frozenlake4x4.task",
        "--set",
        "demos.count=7",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert_eq!(text(&out.stdout).matches(": ok").count(), 2);
}

/// The rendered diagnostic of one bad override: exit 1, the code, `--set:LINE:COL`, and
/// the caret line under the bad text.
fn bad_override(set: &str, code: &str, at: &str, caret: &str) -> String {
    let out = stlc(&["check", "tasks/panda_reach.task", "--set", set]);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains(&format!("error[{code}]")), "{set}: {err}");
    assert!(err.contains(&format!("┌─ --set:{at}")), "{set}: {err}");
    assert!(err.contains(&format!("1 │ {set}")), "{set}: {err}");
    assert!(
        err.lines()
            .any(|l| l.trim_end() == format!("  │ {caret}").trim_end()
                || l.starts_with(&format!("  │ {caret} "))),
        "{set}: no caret `{caret}` in\n{err}"
    );
    err
}

#[test]
fn bad_overrides_point_into_the_override() {
    let err = bad_override("lern.timesteps=5", "E0070", "1:1", "^^^^");
    assert!(err.contains("unknown block `lern`"), "{err}");
    assert!(err.contains("did you mean `learn`?"), "{err}");
    let err = bad_override("learn.timestep=5", "E0026", "1:7", "      ^^^^^^^^");
    assert!(err.contains("did you mean `timesteps`?"), "{err}");
    let err = bad_override("learn.timesteps", "E0070", "1:1", "^^^^^^^^^^^^^^^");
    assert!(err.contains("has no `=`"), "{err}");
    let err = bad_override("timesteps=5", "E0070", "1:1", "^^^^^^^^^");
    assert!(err.contains("did you mean `learn.timesteps`?"), "{err}");
    bad_override("learn.timesteps=", "E0070", "1:16", "               ^");
    let err = bad_override(
        "learn.timesteps=fast",
        "E0060",
        "1:17",
        "                ^^^^",
    );
    assert!(
        err.contains("expects an integer in [1, 1e10], found a name"),
        "{err}"
    );
    bad_override("learn.gamma=1.5", "E0061", "1:13", "            ^^^");
    bad_override(
        "learn.frontier=merge(median)",
        "E0065",
        "1:16",
        "               ^^^^^^^^^^^^^",
    );
    bad_override("learn.net=[64 64]", "E0003", "1:15", "              ^^");
    let err = bad_override(
        "env.reward_type=dense",
        "E0060",
        "1:17",
        "                ^^^^^",
    );
    assert!(err.contains("write it as a string: `\"dense\"`"), "{err}");
}

#[test]
fn override_diagnostics_in_json_name_the_override_source() {
    let out = stlc(&[
        "check",
        "--format",
        "json",
        "tasks/panda_reach.task",
        "--set",
        "learn.seed=0",
        "--set",
        "learn.cycles=300000",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // The rule ties the file's timesteps to the override's cycles.
    let d = &doc["diagnostics"][0];
    assert_eq!(d["code"], "E0061");
    assert_eq!(d["file"], "tasks/panda_reach.task");
    assert_eq!(d["labels"][0]["file"], "--set");
    assert_eq!(d["labels"][0]["range"]["start"]["line"], 2);
    assert_eq!(d["labels"][0]["range"]["start"]["column"], 14);
    let out = stlc(&[
        "check",
        "--format",
        "json",
        "tasks/panda_reach.task",
        "--set",
        "learn.seed=-1",
    ]);
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let d = &doc["diagnostics"][0];
    assert_eq!(d["file"], "--set");
    assert_eq!(d["range"]["start"]["column"], 12);
    assert_eq!(d["range"]["end"]["column"], 14);
}

#[test]
fn show_resolves_the_demo_path() {
    let out = stlc(&["show", "--format", "json", "tasks/door.task"]);
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let path = std::path::PathBuf::from(doc["demos"]["path"].as_str().unwrap());
    assert!(path.is_absolute(), "{}", path.display());
    assert!(path.ends_with("tasks/demos/door.npz"), "{}", path.display());
    let out = stlc(&[
        "show",
        "tasks/door.task",
        "--set",
        "demos.path=\"recorded/door5.npz\"",
    ]);
    let s = text(&out.stdout);
    assert!(s.contains("tasks/recorded/door5.npz"), "{s}");
}

#[test]
fn run_and_demos_document_their_flags() {
    let out = stlc(&["run", "--help"]);
    assert_eq!(out.status.code(), Some(0));
    let s = text(&out.stdout);
    for flag in ["--out", "--set", "--seed", "--resume", "STLC_PYTHON"] {
        assert!(s.contains(flag), "{flag} in {s}");
    }
    let out = stlc(&["demos", "--help"]);
    let s = text(&out.stdout);
    for flag in [
        "--count", "--out", "--source", "--seed", "--set", "scripted", "expert",
    ] {
        assert!(s.contains(flag), "{flag} in {s}");
    }
}

#[test]
fn run_does_not_start_python_when_the_task_does_not_check() {
    let out = stlc_with(
        &[
            "run",
            "tests/fixtures/diagnostics/18_unknown_obs_field.task",
        ],
        &[("STLC_PYTHON", "/nonexistent")],
    );
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(err.contains("error[E0023]"), "{err}");
    assert!(!err.contains("/nonexistent"), "{err}");
    // A bad override stops it too, with the same diagnostics as `stlc check`.
    let out = stlc_with(
        &[
            "demos",
            "tasks/door.task",
            "--count",
            "3",
            "--set",
            "demos.count=0",
        ],
        &[("STLC_PYTHON", "/nonexistent")],
    );
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(
        err.contains("error[E0061]") && err.contains("--set:1:13"),
        "{err}"
    );
    assert!(out.stdout.is_empty());
}

#[test]
fn run_without_an_interpreter_says_what_was_tried() {
    for cmd in ["run", "demos"] {
        let out = stlc_with(
            &[cmd, "tasks/door.task"],
            &[("STLC_PYTHON", "/nonexistent")],
        );
        assert_eq!(out.status.code(), Some(2));
        let err = text(&out.stderr);
        assert!(err.contains("`/nonexistent` (from STLC_PYTHON)"), "{err}");
        assert!(err.contains("pip install './python[learn]'"), "{err}");
    }
    // A missing task file is a usage error, before any interpreter is looked for.
    let out = stlc_with(&["run", "no/such.task"], &[("STLC_PYTHON", "/nonexistent")]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("no/such.task"));
}

/// A stand-in interpreter: passes the probe (`-c ...`), then prints its arguments and
/// exits 7.
#[cfg(unix)]
/// Runs a file this test process has just written. Another test thread forking at that
/// moment holds the file open for writing until its exec, and exec then fails with
/// ETXTBSY for a moment: retry.
fn output_retrying(cmd: &mut Command) -> std::process::Output {
    for _ in 0..100 {
        match cmd.output() {
            Err(e) if e.kind() == std::io::ErrorKind::ExecutableFileBusy => {
                std::thread::sleep(std::time::Duration::from_millis(20));
            }
            r => return r.unwrap(),
        }
    }
    panic!("{cmd:?} stayed busy");
}

fn fake_python(path: &std::path::Path) {
    use std::os::unix::fs::PermissionsExt;
    std::fs::write(
        path,
        "#!/bin/sh\nif [ \"$1\" = \"-c\" ]; then exit 0; fi\necho \"ARGS: $*\"\nexit 7\n",
    )
    .unwrap();
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755)).unwrap();
}

#[cfg(unix)]
#[test]
fn run_hands_every_argument_to_python_and_returns_its_exit_code() {
    let dir = scratch("passthrough");
    let py = dir.join("python3");
    fake_python(&py);
    let out = stlc_with(
        &[
            "run",
            "tasks/door.task",
            "--out",
            "runs/x",
            "--no-progress",
            "--set",
            "learn.seed=4",
            "--seed",
            "1",
        ],
        &[("STLC_PYTHON", py.to_str().unwrap())],
    );
    assert_eq!(out.status.code(), Some(7), "{}", text(&out.stderr));
    assert_eq!(
        text(&out.stdout).trim(),
        "ARGS: -m stlc.learn run tasks/door.task --out runs/x --no-progress --set learn.seed=4 --seed 1"
    );
    // Every flag is declared (stlc_compiler::cli_args): a misspelt one is a usage error
    // before Python starts, not something Python finds after the task was checked.
    let out = stlc_with(
        &["run", "tasks/door.task", "--sed", "1"],
        &[("STLC_PYTHON", py.to_str().unwrap())],
    );
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("--sed"), "{}", text(&out.stderr));
    assert!(out.stdout.is_empty());
    // A memory limit is checked here too, and handed over as written.
    let out = stlc_with(
        &["run", "tasks/door.task", "--memory-limit", "6X"],
        &[("STLC_PYTHON", py.to_str().unwrap())],
    );
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("`X` is not a unit"),
        "{}",
        text(&out.stderr)
    );
    assert!(out.stdout.is_empty());
    let out = stlc_with(
        &["run", "tasks/door.task", "--memory-limit", "1.5G"],
        &[("STLC_PYTHON", py.to_str().unwrap())],
    );
    assert_eq!(out.status.code(), Some(7), "{}", text(&out.stderr));
    assert_eq!(
        text(&out.stdout).trim(),
        "ARGS: -m stlc.learn run tasks/door.task --memory-limit 1.5G"
    );
    // Python-side flags of `demos` are declared too, and a bad --set is still checked.
    let out = stlc_with(
        &[
            "demos",
            "tasks/door.task",
            "--max-tries",
            "3",
            "--set",
            "demos.seed=x",
        ],
        &[("STLC_PYTHON", py.to_str().unwrap())],
    );
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    assert!(out.stdout.is_empty());
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(unix)]
#[test]
fn enjoy_hands_its_run_directory_to_python_unchecked() {
    let dir = scratch("enjoy");
    let py = dir.join("python3");
    fake_python(&py);
    // No task file is checked here: the run directory holds its own.
    let out = stlc_with(
        &[
            "enjoy",
            "runs/x",
            "--episodes",
            "3",
            "--video",
            "a.gif",
            "--cycle",
            "2",
        ],
        &[("STLC_PYTHON", py.to_str().unwrap())],
    );
    assert_eq!(out.status.code(), Some(7), "{}", text(&out.stderr));
    assert_eq!(
        text(&out.stdout).trim(),
        "ARGS: -m stlc.learn enjoy runs/x --episodes 3 --video a.gif --cycle 2"
    );
    // Its flags are declared like the others': bounds are usage errors before Python.
    let out = stlc_with(
        &["enjoy", "runs/x", "--episodes", "0"],
        &[("STLC_PYTHON", py.to_str().unwrap())],
    );
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(out.stdout.is_empty());
    let help = text(&stlc(&["enjoy", "--help"]).stdout);
    for flag in ["--episodes", "--video", "--cycle", "--seed", "RUN"] {
        assert!(help.contains(flag), "{flag} in {help}");
    }
    assert!(!help.contains("Checks the task"), "{help}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(unix)]
#[test]
fn run_finds_the_python_next_to_stlc() {
    let dir = scratch("beside");
    let exe = dir.join("stlc");
    std::fs::copy(env!("CARGO_BIN_EXE_stlc"), &exe).unwrap();
    fake_python(&dir.join("python3"));
    let out = output_retrying(
        Command::new(&exe)
            .args(["demos", "tasks/door.task", "--count", "2"])
            .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
            .env_remove("STLC_PYTHON"),
    );
    assert_eq!(out.status.code(), Some(7), "{}", text(&out.stderr));
    assert_eq!(
        text(&out.stdout).trim(),
        "ARGS: -m stlc.learn demos tasks/door.task --count 2"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(unix)]
#[test]
fn run_with_a_python_that_lacks_stlc_says_so() {
    use std::os::unix::fs::PermissionsExt;
    let dir = scratch("nostlc");
    let py = dir.join("python3");
    std::fs::write(
        &py,
        "#!/bin/sh\necho \"ModuleNotFoundError: No module named 'stlc'\" >&2\nexit 3\n",
    )
    .unwrap();
    std::fs::set_permissions(&py, std::fs::Permissions::from_mode(0o755)).unwrap();
    let out = stlc_with(
        &["run", "tasks/door.task"],
        &[("STLC_PYTHON", py.to_str().unwrap())],
    );
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("cannot import the stlc module: ModuleNotFoundError"),
        "{err}"
    );
    assert!(err.contains("pip install './python[learn]'"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn eval_explain_names_the_critical_predicate_and_sample() {
    let dir = scratch("explain");
    let trace = dir.join("door.csv");
    std::fs::write(
        &trace,
        "hinge,to_handle[0],to_handle[1],to_handle[2],handle\n0,0.5,0.1,0.1,0\n0.1,0.3,0.1,0,0.4\n0.21,0.1,0.05,0,0.9\n0.15,0.1,0,0,0.9\n",
    )
    .unwrap();
    let t = trace.to_str().unwrap();
    let out = stlc(&["eval", "tasks/door.task", "--trace", t, "--explain"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let s = text(&out.stdout);
    assert!(s.contains("open: violated, robustness -0.09"), "{s}");
    assert!(
        s.contains("decided by `hinge >= 0.3` at sample 2 (t = 0.1 s): hinge = 0.21, needs >= 0.3"),
        "{s}"
    );
    assert!(
        s.contains("path: eventually (hinge >= 0.3) @ 0  ->  hinge >= 0.3 @ 2"),
        "{s}"
    );
    assert!(s.contains("reach: holds, robustness 0.1"), "{s}");
    assert!(
        s.contains(
            "decided by `handle >= 0.8` at sample 2 (t = 0.1 s): handle = 0.9, needs >= 0.8"
        ),
        "{s}"
    );
    let out = stlc(&[
        "eval",
        "tasks/door.task",
        "--trace",
        t,
        "--explain",
        "--format",
        "json",
    ]);
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let e = &doc["specs"][0]["explanation"];
    assert_eq!(e["predicate"], "hinge >= 0.3");
    assert_eq!(e["sample"], 2);
    assert_eq!(e["time"], 0.1);
    assert_eq!(e["lhs"]["value"], 0.21);
    assert_eq!(e["rhs"]["value"], 0.3);
    assert_eq!(e["op"], ">=");
    assert_eq!(e["value"], e["robustness"]);
    assert_eq!(e["path"].as_array().unwrap().len(), 2);
    assert_eq!(
        doc["specs"][1]["explanation"]["predicate"],
        "norm(to_handle) <= 0.2"
    );
    // An ad-hoc formula, and an empty window (the value is the identity).
    let out = stlc(&[
        "eval",
        "--formula",
        "always[5,6](x > 0) && eventually[0,1](y > 0.5)",
        "--trace",
        "tests/fixtures/traces/xy.csv",
        "--explain",
        "--format",
        "json",
    ]);
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let e = &doc["explanation"];
    assert_eq!(e["robustness"], doc["robustness"]);
    assert_eq!(e["cause"], "predicate");
    assert_eq!(e["path"][0]["op"], "and");
    let out = stlc(&[
        "eval",
        "--formula",
        "always[5,6](x > 0)",
        "--trace",
        "tests/fixtures/traces/xy.csv",
        "--explain",
    ]);
    let s = text(&out.stdout);
    assert!(s.starts_with("inf\n"), "{s}");
    assert!(
        s.contains("its window holds no sample of the trace, so its value is inf"),
        "{s}"
    );
    // Without --explain the output is unchanged.
    let out = stlc(&["eval", "tasks/door.task", "--trace", t, "--format", "json"]);
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(doc["specs"][0].get("explanation").is_none());
}
