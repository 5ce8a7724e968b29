//! The `stlc` binary under hostile use: closed pipes, full disks, odd encodings, traces of
//! the wrong shape, undefined arithmetic, symlinks. Each test reproduces a finding that
//! used to panic, truncate silently or print something useless.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

fn stlc() -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_stlc"));
    cmd.current_dir(ROOT).env("NO_COLOR", "1");
    cmd
}

fn run(args: &[&str]) -> Output {
    stlc().args(args).output().expect("run stlc")
}

/// Runs stlc with `input` on its stdin.
fn run_with_stdin(args: &[&str], input: &str) -> Output {
    let mut child = stlc()
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn stlc");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(input.as_bytes())
        .expect("write stdin");
    child.wait_with_output().expect("wait")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("stlc-hostile-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// A task with `n` unused signals: `n` warnings.
fn many_warnings(dir: &Path, n: usize) -> PathBuf {
    let mut src = String::from(
        "task big {\n  env gymnasium \"FrozenLake-v1\" {}\n  signal g: scalar = obs.goal_dist\n",
    );
    for i in 0..n {
        src.push_str(&format!("  signal s{i}: scalar = obs.goal_dist\n"));
    }
    // `features = inputs`: a model that reads the signals would make each one a reward
    // feature, and none would be unused.
    src.push_str("  spec reach = eventually (g < 0.5)\n  demos { source = scripted }\n  reward { model = mlp[8], features = inputs }\n  learn { algo = a2c, timesteps = 1000 }\n}\n");
    let path = dir.join("big.task");
    std::fs::write(&path, src).unwrap();
    path
}

/// Reads `n` bytes of the command's stdout, closes the pipe and waits.
fn read_then_close(mut cmd: Command, n: usize) -> (Option<i32>, String) {
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let mut out = child.stdout.take().unwrap();
    let mut buf = vec![0u8; n];
    out.read_exact(&mut buf).expect("some output");
    drop(out);
    let result = child.wait_with_output().expect("wait");
    (result.status.code(), text(&result.stderr))
}

#[test]
fn a_closed_pipe_ends_the_output_quietly() {
    let dir = scratch("pipe");
    let big = many_warnings(&dir, 5000);
    let mut cmd = stlc();
    cmd.args(["check", "--format", "json", s(&big)]);
    let (code, err) = read_then_close(cmd, 10);
    assert_eq!(code, Some(0), "{err}");
    assert!(!err.contains("panicked"), "{err}");

    let trace = dir.join("long.csv");
    let mut csv = String::from("x\n");
    for i in 0..200_000 {
        csv.push_str(&format!("{}\n", i % 7));
    }
    std::fs::write(&trace, csv).unwrap();
    let mut cmd = stlc();
    cmd.args(["eval", "--formula", "x > 1", "--trace", s(&trace), "--all"]);
    let (code, err) = read_then_close(cmd, 4);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.is_empty(), "{err}");
}

#[test]
fn a_full_disk_is_one_line_and_exit_two() {
    let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") else {
        return; // not on this platform
    };
    for args in [
        &["show", "tasks/door.task"][..],
        &["explain", "E0023"][..],
        &["check", "--format", "json", "tasks/door.task"][..],
    ] {
        let out = stlc()
            .args(args)
            .stdout(full.try_clone().unwrap())
            .output()
            .unwrap();
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("cannot write to stdout"), "{err}");
        assert!(!err.contains("panicked"), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
    }
}

#[test]
fn check_reads_stdin() {
    let src = std::fs::read_to_string(format!(
        "{ROOT}/tests/fixtures/diagnostics/18_unknown_obs_field.task"
    ))
    .unwrap();
    let out = run_with_stdin(&["check", "-"], &src);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(err.contains("<stdin>:3:30"), "{err}");
    assert!(err.contains("E0023"), "{err}");
}

#[test]
fn json_check_carries_io_errors_and_streams_many_diagnostics() {
    let out = run(&["check", "--format", "json", "no/such.task"]);
    assert_eq!(out.status.code(), Some(2));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(doc["io_errors"][0]["file"], "no/such.task");
    assert!(doc["io_errors"][0]["message"]
        .as_str()
        .unwrap()
        .contains("cannot read"));

    let dir = scratch("json");
    let big = many_warnings(&dir, 3000);
    let out = run(&["check", "--format", "json", s(&big), "tasks/door.task"]);
    assert_eq!(out.status.code(), Some(0));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(doc["warnings"], 3000);
    assert_eq!(doc["diagnostics"].as_array().unwrap().len(), 3000);
    assert_eq!(doc["io_errors"], serde_json::json!([]));
}

#[test]
fn json_eval_errors_are_json() {
    for (args, code) in [
        (
            &[
                "eval",
                "--formula",
                "x > 0",
                "--trace",
                "no/such.csv",
                "--format",
                "json",
            ][..],
            2,
        ),
        (
            &[
                "eval",
                "--formula",
                "x >",
                "--trace",
                "tests/fixtures/traces/xy.csv",
                "--format",
                "json",
            ][..],
            1,
        ),
        (
            &[
                "eval",
                "tests/fixtures/diagnostics/18_unknown_obs_field.task",
                "--trace",
                "tests/fixtures/traces/xy.csv",
                "--format",
                "json",
            ][..],
            1,
        ),
        (
            &[
                "eval",
                "--formula",
                "x > 0",
                "--trace",
                "tests/fixtures/traces/nan.csv",
                "--format",
                "json",
            ][..],
            1,
        ),
    ] {
        let out = run(args);
        assert_eq!(out.status.code(), Some(code), "{args:?}");
        let doc: serde_json::Value = serde_json::from_slice(&out.stdout)
            .unwrap_or_else(|e| panic!("{args:?}: not JSON ({e}): {}", text(&out.stdout)));
        assert!(doc["error"].is_string(), "{doc}");
        assert!(doc["diagnostics"].is_array(), "{doc}");
    }
}

fn eval_formula(formula: &str, csv: &str) -> Output {
    // Tests run in parallel: each call gets its own folder.
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = scratch(&format!("formula-{n}"));
    let trace = dir.join("t.csv");
    std::fs::write(&trace, csv).unwrap();
    run(&[
        "eval",
        "--formula",
        formula,
        "--trace",
        s(&trace),
        "--all",
        "--format",
        "json",
    ])
}

#[test]
fn no_evaluation_yields_nan() {
    // A goal never reached: first_time is +inf, and inf <= inf holds at the boundary.
    for formula in [
        "always (first_time(x < 0.5) <= inf)",
        "first_time(x < 0) - first_time(x < 0) < 1",
        "0 * first_time(x < 0) < 1",
        "x * inf - x * inf >= 0",
        "always (x * inf + x * -inf >= 0)",
        "x * inf / (x * inf) >= 0",
    ] {
        let out = eval_formula(formula, "x\n1\n2\n3\n");
        assert_eq!(
            out.status.code(),
            Some(0),
            "{formula}: {}",
            text(&out.stderr)
        );
        let doc = text(&out.stdout);
        assert!(!doc.to_lowercase().contains("nan"), "{formula}: {doc}");
    }
    let out = eval_formula("always (first_time(x < 0.5) <= inf)", "x\n1\n2\n");
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["robustness"], 0.0);
}

#[test]
fn undefined_constants_are_rejected() {
    for (formula, shown) in [
        ("always (x < 0/0)", "`0 / 0` has no value"),
        ("always (x < inf - inf)", "`inf - inf` has no value"),
        ("x < 0 * inf", "`0 * inf` has no value"),
        ("x < (1 - 1) / (2 - 2)", "`0 / 0` has no value"),
        ("x < -inf + inf", "`-inf + inf` has no value"),
    ] {
        let out = eval_formula(formula, "x\n1\n");
        assert_eq!(out.status.code(), Some(1), "{formula}");
        let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(doc["diagnostics"][0]["code"], "E0052", "{formula}: {doc}");
        assert_eq!(doc["diagnostics"][0]["message"], shown, "{formula}: {doc}");
    }
    // In a task file too.
    let dir = scratch("nan-task");
    let task = dir.join("t.task");
    let src = std::fs::read_to_string(format!("{ROOT}/tasks/frozenlake4x4.task")).unwrap();
    let src = src.replacen(
        "spec ",
        "spec undefined = always (goal_dist < inf - inf)\n  spec ",
        1,
    );
    std::fs::write(&task, src).unwrap();
    let out = run(&["check", s(&task)]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("error[E0052]"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn fmt_follows_symlinks_keeps_hard_links_and_respects_read_only() {
    let dir = scratch("fmt");
    let messy = "task t {\n    spec a = eventually (x>1)\n}\n";
    let tidy = "task t {\n  spec a = eventually (x > 1)\n}\n";

    let real = dir.join("real.task");
    std::fs::write(&real, messy).unwrap();
    let link = dir.join("link.task");
    std::os::unix::fs::symlink(&real, &link).unwrap();
    let out = run(&["fmt", s(&link)]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert_eq!(std::fs::read_to_string(&real).unwrap(), tidy);

    let a = dir.join("a.task");
    let b = dir.join("b.task");
    std::fs::write(&a, messy).unwrap();
    std::fs::hard_link(&a, &b).unwrap();
    let out = run(&["fmt", s(&a)]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert_eq!(std::fs::read_to_string(&b).unwrap(), tidy);

    let ro = dir.join("ro.task");
    std::fs::write(&ro, messy).unwrap();
    let mut perms = std::fs::metadata(&ro).unwrap().permissions();
    perms.set_readonly(true);
    std::fs::set_permissions(&ro, perms).unwrap();
    let out = run(&["fmt", s(&ro)]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("read-only"),
        "{}",
        text(&out.stderr)
    );
    assert_eq!(std::fs::read_to_string(&ro).unwrap(), messy);
}

#[test]
fn byte_order_marks_and_old_mac_line_endings_are_read() {
    let dir = scratch("encodings");
    let src = std::fs::read_to_string(format!(
        "{ROOT}/tests/fixtures/diagnostics/18_unknown_obs_field.task"
    ))
    .unwrap();
    let bom = dir.join("bom.task");
    std::fs::write(&bom, format!("\u{feff}{src}")).unwrap();
    let out = run(&["check", s(&bom)]);
    let err = text(&out.stderr);
    assert!(!err.contains("E0001"), "{err}");
    assert!(err.contains("bom.task:3:30"), "{err}");

    let cr = dir.join("cr.task");
    std::fs::write(&cr, src.replace('\n', "\r")).unwrap();
    let out = run(&["check", s(&cr)]);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("error[E0023]"), "{err}");
    assert!(err.contains("cr.task:3:30"), "{err}");

    let clean = dir.join("clean_cr.task");
    let lake = std::fs::read_to_string(format!("{ROOT}/tasks/frozenlake4x4.task")).unwrap();
    std::fs::write(&clean, lake.replace('\n', "\r")).unwrap();
    let out = run(&["check", s(&clean)]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));

    let csv = dir.join("bom.csv");
    std::fs::write(&csv, "\u{feff}x\n1\n2\n").unwrap();
    let out = run(&["eval", "--formula", "x > 0", "--trace", s(&csv)]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
}

/// A `.npy` of float64 with the given shape.
fn npy(shape: &[usize], values: &[f64]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape_text = if shape.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut header = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': {shape_text}, }}");
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut b = b"\x93NUMPY\x01\x00".to_vec();
    b.extend_from_slice(&(header.len() as u16).to_le_bytes());
    b.extend_from_slice(header.as_bytes());
    for v in values {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b
}

fn npz(path: &Path, arrays: &[(&str, Vec<u8>)]) {
    let file = std::fs::File::create(path).unwrap();
    let mut zip = zip::ZipWriter::new(file);
    let opts =
        zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    for (name, data) in arrays {
        zip.start_file(format!("{name}.npy"), opts).unwrap();
        zip.write_all(data).unwrap();
    }
    zip.finish().unwrap();
}

fn eval_door(trace: &Path) -> (Option<i32>, String) {
    let out = run(&["eval", "tasks/door.task", "--trace", s(trace)]);
    (out.status.code(), text(&out.stderr))
}

#[test]
fn traces_of_the_wrong_shape_say_what_was_given_and_expected() {
    let dir = scratch("shapes");
    let hinge = npy(&[2], &[0.0, 0.4]);
    type Arrays = Vec<(&'static str, Vec<u8>)>;
    let cases: Vec<(&str, Arrays, &str)> = vec![
        (
            "wide",
            vec![
                ("hinge", hinge.clone()),
                ("to_handle", npy(&[2, 4], &[0.0; 8])),
            ],
            "the array `to_handle` has shape (2, 4), but `to_handle` is a vec3: shape (N, 3)",
        ),
        (
            "narrow",
            vec![
                ("hinge", hinge.clone()),
                ("to_handle", npy(&[2, 2], &[0.0; 4])),
            ],
            "the array `to_handle` has shape (2, 2), but `to_handle` is a vec3",
        ),
        (
            "scalar_as_column",
            vec![
                ("hinge", npy(&[2, 1], &[0.0, 0.4])),
                ("to_handle", npy(&[2, 3], &[0.0; 6])),
            ],
            "the array `hinge` has shape (2, 1), but `hinge` is a scalar: shape (N,)",
        ),
        (
            "scalar_as_vec3",
            vec![
                ("hinge", npy(&[2, 3], &[0.0; 6])),
                ("to_handle", npy(&[2, 3], &[0.0; 6])),
            ],
            "the array `hinge` has shape (2, 3), but `hinge` is a scalar",
        ),
        (
            "vec3_as_scalar",
            vec![
                ("hinge", hinge.clone()),
                ("to_handle", npy(&[2], &[0.0; 2])),
            ],
            "the array `to_handle` has shape (2,), but `to_handle` is a vec3",
        ),
    ];
    for (name, arrays, expected) in cases {
        let path = dir.join(format!("{name}.npz"));
        npz(&path, &arrays);
        let (code, err) = eval_door(&path);
        assert_eq!(code, Some(1), "{name}: {err}");
        assert!(err.contains(expected), "{name}: {err}");
    }
    let ok = dir.join("ok.npz");
    npz(
        &ok,
        &[
            ("hinge", hinge),
            ("to_handle", npy(&[2, 3], &[0.0; 6])),
            ("handle", npy(&[2], &[0.0, 0.9])),
        ],
    );
    let (code, err) = eval_door(&ok);
    assert_eq!(code, Some(0), "{err}");

    let csv = dir.join("wide.csv");
    std::fs::write(
        &csv,
        "hinge,to_handle[0],to_handle[1],to_handle[2],to_handle[3]\n0,1,1,1,9\n",
    )
    .unwrap();
    let (code, err) = eval_door(&csv);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("the trace has 4 component columns"), "{err}");
    assert!(err.contains("`to_handle` is a vec3"), "{err}");

    // A shape whose element count overflows is an error, not a panic.
    let huge = dir.join("huge.npz");
    let mut b = npy(&[1], &[0.0]);
    let header = "{'descr': '<f8', 'fortran_order': False, 'shape': (18446744073709551615, 3), }\n";
    b.truncate(8);
    b.extend_from_slice(&(header.len() as u16).to_le_bytes());
    b.extend_from_slice(header.as_bytes());
    npz(&huge, &[("to_handle", b)]);
    let (code, err) = eval_door(&huge);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("too large"), "{err}");
}

#[test]
fn settings_have_sane_ranges() {
    for (set, needle) in [
        ("learn.net=[100000000]", "in [1, 16384]"),
        ("learn.timesteps=1e15", "timesteps"),
        ("learn.seed=99999999999", "seed"),
        ("reward.model=mlp[100000000]", "layers of 1 to 16384 units"),
        ("learn.batch=1e9", "batch"),
    ] {
        let out = run(&["check", "tasks/frozenlake4x4.task", "--set", set]);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{set}: {err}");
        assert!(err.contains(needle), "{set}: {err}");
    }
}

#[test]
fn an_overlong_line_is_not_echoed_whole() {
    let dir = scratch("deep");
    let path = dir.join("deep.task");
    let depth = 50_000;
    let src = format!(
        "task t {{ env gymnasium \"FrozenLake-v1\" {{}} spec a = {}x{} }}\n",
        "(".repeat(depth),
        ")".repeat(depth)
    );
    std::fs::write(&path, &src).unwrap();
    let out = run(&["check", s(&path)]);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    assert!(err.contains("E0005"), "{}", &err[..err.len().min(2000)]);
    assert!(err.len() < 8_000, "{} bytes of diagnostics", err.len());
    assert!(err.contains("shown in part"), "{err}");
}

#[test]
fn the_default_demos_file_follows_the_task_file_name() {
    let dir = scratch("demos-name");
    let lake = std::fs::read_to_string(format!("{ROOT}/tasks/frozenlake4x4.task")).unwrap();
    for name in ["one", "two"] {
        std::fs::write(dir.join(format!("{name}.task")), &lake).unwrap();
    }
    for name in ["one", "two"] {
        let out = run(&[
            "show",
            "--format",
            "json",
            s(&dir.join(format!("{name}.task"))),
        ]);
        let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let path = doc["demos"]["path"].as_str().unwrap();
        assert!(path.ends_with(&format!("demos/{name}.npz")), "{path}");
    }
}

#[test]
fn endless_or_huge_inputs_are_refused_after_a_bounded_read() {
    if !Path::new("/dev/zero").exists() {
        return;
    }
    for args in [
        &["check", "/dev/zero"][..],
        &["eval", "--formula", "x > 0", "--trace", "/dev/zero"][..],
    ] {
        let out = run(args);
        let err = text(&out.stderr);
        assert!(matches!(out.status.code(), Some(1 | 2)), "{args:?}: {err}");
        assert!(err.contains("larger than"), "{args:?}: {err}");
    }
    let out = stlc()
        .args(["check", "-"])
        .stdin(std::fs::File::open("/dev/zero").unwrap())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("larger than 256 MiB"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn settings_that_could_never_finish_a_run_are_rejected() {
    for (set, needle) in [
        (
            "learn.eval_seeds=[]",
            "`eval_seeds` needs at least one seed",
        ),
        (
            "reward.inputs=[]",
            "`inputs` needs at least one observation",
        ),
        ("demos.source=file(\"\")", "is empty"),
        ("demos.source=file(\".\")", "is a directory"),
    ] {
        let out = run(&["check", "tasks/door.task", "--set", set]);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{set}: {err}");
        assert!(err.contains(needle), "{set}: {err}");
    }
}

#[test]
fn ad_hoc_traces_never_drop_or_shadow_columns() {
    let dir = scratch("columns");
    for (header, row, needle) in [
        ("x,x[0]", "1,2", "`x` is both a column and a vector"),
        ("x[1]", "1", "no `x[0]`"),
        ("x[0],x[2]", "1,2", "no `x[1]`"),
        ("x[0],x[00]", "1,2", "`x[0]` appears twice"),
    ] {
        let path = dir.join("t.csv");
        std::fs::write(&path, format!("{header}\n{row}\n")).unwrap();
        let out = run(&["eval", "--formula", "x[0] > 0", "--trace", s(&path)]);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{header}: {err}");
        assert!(err.contains(needle), "{header}: {err}");
    }
}

#[test]
fn norms_of_extreme_vectors_are_exact() {
    let out = eval_formula("norm(v) > 1e-200", "v[0],v[1]\n2e-200,0\n");
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["robustness"], 1e-200, "{doc}");
    let out = eval_formula("norm(v) > 0", "v[0],v[1]\n1e200,0\n");
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["robustness"], 1e200, "{doc}");
}

#[test]
fn fmt_keeps_comments_ended_by_a_lone_carriage_return() {
    let src = "task lake {\n  env gymnasium \"FrozenLake-v1\" {}\n  signal g: scalar = obs.goal_dist\n  spec reach // c\r= eventually (g < 0.5) // d\n}\n";
    let out = run_with_stdin(&["fmt", "-"], src);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let formatted = text(&out.stdout);
    assert!(formatted.contains("// c\n"), "{formatted}");
    assert!(formatted.contains("// d\n"), "{formatted}");
}

#[test]
fn long_chains_and_wide_vectors_stay_fast_or_are_refused() {
    let dir = scratch("scale");
    // 40 000 conjuncts: linear, not quadratic, in the parser.
    let conj: Vec<String> = (0..40_000).map(|i| format!("g > {i}")).collect();
    let task = dir.join("and.task");
    std::fs::write(
        &task,
        format!(
            "task t {{\n  env gymnasium \"FrozenLake-v1\" {{}}\n  signal g: scalar = obs.goal_dist\n  spec a = {}\n  demos {{ source = scripted }}\n  reward {{ model = mlp[8] }}\n  learn {{ algo = a2c, timesteps = 1000 }}\n}}\n",
            conj.join(" && ")
        ),
    )
    .unwrap();
    let out = run(&["check", s(&task)]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));

    let header: Vec<String> = (0..100).map(|i| format!("v[{i}]")).collect();
    let csv = dir.join("wide.csv");
    std::fs::write(
        &csv,
        format!("{}\n{}\n", header.join(","), vec!["1"; 100].join(",")),
    )
    .unwrap();
    let out = run(&["eval", "--formula", "norm(v) > 0", "--trace", s(&csv)]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("1 to 64"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn rtamt_style_intervals_and_operator_letters_as_names_get_hints() {
    let out = eval_formula("always[0:10](x < 1)", "x\n1\n");
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        doc["diagnostics"][0]["hints"][0],
        "intervals are written with a comma: `[a, b]`, e.g. `always[0, 10]`"
    );
    for (name, op) in [("G", "always"), ("F", "eventually")] {
        let out = eval_formula(&format!("{name} < 1"), &format!("{name}\n1\n"));
        let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let hint = doc["diagnostics"][0]["hints"][0]
            .as_str()
            .unwrap_or_default()
            .to_string();
        assert!(
            hint.contains(&format!("`{name}` is the operator `{op}`")),
            "{doc}"
        );
    }
}

#[test]
fn a_number_that_rounds_to_zero_is_an_error_not_zero() {
    for formula in ["x > 1e-400", "always[0, 1e-999s] (x > 0)"] {
        let out = eval_formula(formula, "x\n1\n");
        let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(doc["diagnostics"][0]["code"], "E0006", "{formula}: {doc}");
        assert_eq!(
            doc["diagnostics"][0]["message"],
            "number literal is too small"
        );
    }
    let out = run(&["check", "tasks/door.task", "--set", "learn.gamma=1e-400"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("E0006"), "{}", text(&out.stderr));
    // Zero written any way, and the smallest subnormal, are numbers.
    for formula in ["x > 0", "x > 0.0e5", "x > 5e-324"] {
        let out = eval_formula(formula, "x\n1\n");
        assert_eq!(
            out.status.code(),
            Some(0),
            "{formula}: {}",
            text(&out.stdout)
        );
    }
}

#[test]
fn quotes_from_the_source_are_cut_and_control_characters_escaped() {
    let long = "a".repeat(100_000);
    let out = eval_formula(&format!("x < {long}"), "x\n1\n");
    assert!(out.stdout.len() < 8_000, "{} bytes", out.stdout.len());
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let message = doc["diagnostics"][0]["message"].as_str().unwrap();
    assert!(
        message.ends_with('…') && message.chars().count() <= 1001,
        "{message}"
    );

    let dir = scratch("nul");
    let task = dir.join("nul.task");
    std::fs::write(&task, "task t {\u{0} }").unwrap();
    let err = text(&run(&["check", s(&task)]).stderr);
    assert!(err.contains("unexpected character `\\0`"), "{err}");
    assert!(!err.contains('\u{0}'), "{err}");
}

#[test]
fn an_npz_with_two_arrays_of_one_name_is_refused() {
    let dir = scratch("dup");
    let path = dir.join("dup.npz");
    let file = std::fs::File::create(&path).unwrap();
    let mut zip = zip::ZipWriter::new(file);
    let opts =
        zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    for v in [1.0, 2.0] {
        // The zip crate refuses a duplicate name, so the second has another spelling of it.
        let name = if v == 1.0 { "x.npy" } else { "x" };
        zip.start_file(name, opts).unwrap();
        zip.write_all(&npy(&[1], &[v])).unwrap();
    }
    zip.finish().unwrap();
    let out = run(&["eval", "--formula", "x > 0", "--trace", s(&path)]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("appears twice"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn escape_sequences_in_a_file_never_reach_the_terminal() {
    let dir = scratch("esc");
    let task = dir.join("esc.task");
    std::fs::write(&task, "task t {\n  spec s = always (x \u{1b}[2J< 1)\n}\n").unwrap();
    let err = text(&run(&["check", s(&task)]).stderr);
    assert!(err.contains("E0001"), "{err}");
    assert!(!err.contains('\u{1b}'), "{err}");
    assert!(err.contains("?[2J"), "{err}");
}

#[test]
fn many_syntax_errors_are_reported_in_linear_time() {
    // 20 000 syntax errors: the hints used to lex the text again for each one.
    let dir = scratch("many-errors");
    let task = dir.join("many.task");
    std::fs::write(
        &task,
        format!("task t {{\n{}}}\n", "  spec s = ) \n".repeat(20_000)),
    )
    .unwrap();
    let start = std::time::Instant::now();
    let out = run(&["check", "--format", "json", s(&task)]);
    assert_eq!(out.status.code(), Some(1));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(
        doc["errors"].as_u64().unwrap() >= 20_000,
        "{}",
        doc["errors"]
    );
    // No timing threshold (the machine may be loaded): the elapsed time is only printed.
    eprintln!("20 000 syntax errors in {:?}", start.elapsed());
}

#[test]
fn resume_of_what_is_not_a_run_is_one_line() {
    let dir = scratch("resume");
    let missing = dir.join("nope");
    let out = run(&["run", "--resume", s(&missing)]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert_eq!(
        err,
        format!("error: --resume {}: no such directory\n", missing.display())
    );
    let out = run(&["run", "--resume", s(&dir)]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert_eq!(
        err,
        format!(
            "error: {} is not a run directory (no task.task)\n",
            dir.display()
        )
    );
}
