//! The `stlc` binary as users run it: output, JSON and exit codes.

use std::process::{Command, Output};

fn stlc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_stlc"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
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
    assert_eq!(doc["warnings"], 1);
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
}

#[test]
fn show_and_explain() {
    let out = stlc(&["show", "tasks/panda_reach.task"]);
    assert_eq!(out.status.code(), Some(0));
    let s = text(&out.stdout);
    assert!(s.contains("sample period 0.04 s"), "{s}");
    assert!(s.contains("always (first_time(d <= 0.2) <= 50)"), "{s}");
    let out = stlc(&["show", "--format", "json", "tasks/door.task"]);
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["learn"]["frontier"], "merge(mean)");
    assert_eq!(doc["env"]["action"]["size"], 7);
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
