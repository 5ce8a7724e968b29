//! Snapshot tests of the rendered diagnostics: one fixture file per mistake, in
//! `fixtures/diagnostics/`, recorded as SOURCE / DIAGNOSTICS blocks.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use stlc_compiler::{check_path, render, Severity};

fn fixtures() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir("fixtures/diagnostics")
        .expect("fixtures folder")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "task"))
        .collect();
    files.sort();
    files
}

#[test]
fn every_fixture_matches_its_snapshot() {
    let files = fixtures();
    let mut codes = BTreeSet::new();
    for path in &files {
        let (file, out) = check_path(path).expect("readable fixture");
        assert!(
            !out.diagnostics.is_empty(),
            "{} produced no diagnostic",
            path.display()
        );
        codes.extend(out.diagnostics.iter().map(|d| d.code));
        let rendered = render::render_plain(&file, &out.diagnostics);
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        let snapshot = format!("---- SOURCE\n{}\n---- DIAGNOSTICS\n{}", file.text, rendered);
        insta::with_settings!({ snapshot_path => "snapshots", prepend_module_to_snapshot => false }, {
            insta::assert_snapshot!(name, snapshot);
        });
    }
    assert!(files.len() >= 30, "only {} fixtures", files.len());
    assert!(
        codes.len() >= 30,
        "only {} distinct codes: {codes:?}",
        codes.len()
    );
}

#[test]
fn paper_tasks_check_clean() {
    let mut n = 0;
    for entry in std::fs::read_dir("../tasks").expect("tasks folder") {
        let path = entry.expect("entry").path();
        if path.extension().is_none_or(|e| e != "task") {
            continue;
        }
        n += 1;
        let (file, out) = check_path(&path).expect("readable task");
        assert!(
            out.diagnostics.is_empty(),
            "{}:\n{}",
            path.display(),
            render::render_plain(&file, &out.diagnostics)
        );
        assert!(out.task.is_some());
    }
    assert!(n >= 5, "expected the five paper tasks, found {n}");
}

#[test]
fn errors_come_with_codes_spans_and_help() {
    // Each diagnostic has a non-empty message and a span inside the file; errors that
    // have a known fix carry a hint.
    for path in fixtures() {
        let (file, out) = check_path(&path).unwrap();
        for d in &out.diagnostics {
            assert!(!d.message.is_empty());
            assert!(d.span.end as usize <= file.text.len(), "{}", path.display());
            assert!(d.span.start <= d.span.end);
        }
    }
    let (_, out) = check_path(Path::new("fixtures/diagnostics/18_unknown_obs_field.task")).unwrap();
    assert_eq!(out.diagnostics.len(), 1);
    assert!(out.diagnostics[0]
        .hints
        .iter()
        .any(|h| h.contains("hinge_qpos")));
    assert_eq!(out.diagnostics[0].severity, Severity::Error);
}

#[test]
fn a_signal_only_the_reward_model_reads_is_not_unused() {
    // `features = signals` (the default) with inputs that hold ee_pos: the model reads g.
    let src =
        std::fs::read_to_string("fixtures/diagnostics/77_reward_reads_inputs_not_signals.task")
            .unwrap()
            .replace(", features = inputs", "");
    let out = stlc_compiler::check_source(&src, None);
    assert!(out.diagnostics.is_empty(), "{:?}", out.diagnostics);
    assert!(out.task.is_some());
    // Without ee_pos among the inputs the model reads the raw inputs: g is unused again,
    // and W0004 says that the signals cannot be computed, at the inputs it names.
    let fallback = src.replace(", obs.ee_pos]", "]");
    let out = stlc_compiler::check_source(&fallback, None);
    let codes: Vec<_> = out.diagnostics.iter().map(|d| d.code).collect();
    assert_eq!(
        codes,
        [
            stlc_compiler::Code::UnusedSignal,
            stlc_compiler::Code::RewardReadsInputs
        ],
        "{:?}",
        out.diagnostics
    );
    let w = &out.diagnostics[1];
    assert!(w.message.contains("`obs.ee_pos`"), "{}", w.message);
    assert!(fallback[w.span.start as usize..w.span.end as usize].starts_with("[obs.achieved_goal"));
    let task = out.task.expect("a warning does not stop the task");
    assert_eq!(
        task.reward.features,
        stlc_compiler::hir::RewardFeatures::Inputs
    );
}

#[test]
fn the_reward_models_features_are_resolved_once() {
    // Asked for `inputs`: no warning, whatever the signals read. Asked (or left) at
    // `signals` with inputs that hold everything: the model reads the signals.
    let src =
        std::fs::read_to_string("fixtures/diagnostics/77_reward_reads_inputs_not_signals.task")
            .unwrap();
    let out = stlc_compiler::check_source(&src.replace(", obs.ee_pos]", "]"), None);
    assert!(out
        .diagnostics
        .iter()
        .all(|d| d.code != stlc_compiler::Code::RewardReadsInputs));
    let signals = src.replace("features = inputs", "features = signals");
    let out = stlc_compiler::check_source(&signals, None);
    assert!(out.diagnostics.is_empty(), "{:?}", out.diagnostics);
    let task = out.task.expect("checks");
    assert_eq!(
        task.reward.features,
        stlc_compiler::hir::RewardFeatures::Signals
    );
    // Written `features = signals` without ee_pos: the caret is on that value.
    let out = stlc_compiler::check_source(&signals.replace(", obs.ee_pos]", "]"), None);
    let w = out
        .diagnostics
        .iter()
        .find(|d| d.code == stlc_compiler::Code::RewardReadsInputs)
        .expect("W0004");
    let text = signals.replace(", obs.ee_pos]", "]");
    assert!(
        &text[w.span.start as usize..w.span.end as usize] == "signals",
        "{}",
        &text[w.span.start as usize..w.span.end as usize]
    );
}
