//! The front end never panics and never overflows the stack, whatever it is fed.

use proptest::prelude::*;
use stlc_compiler::{check_source, compile_formula, types::Ty, Code};

const TOKENS: &[&str] = &[
    "task",
    "env",
    "signal",
    "spec",
    "demos",
    "reward",
    "learn",
    "{",
    "}",
    "(",
    ")",
    "[",
    "]",
    ",",
    ":",
    "=",
    ".",
    "+",
    "-",
    "*",
    "/",
    "<",
    "<=",
    ">",
    ">=",
    "==",
    "!=",
    "&&",
    "||",
    "!",
    "->",
    "always",
    "eventually",
    "until",
    "since",
    "next",
    "prev",
    "once",
    "historically",
    "inf",
    "true",
    "false",
    "x",
    "obs",
    "norm",
    "first_time",
    "0",
    "1.5",
    "2s",
    "300ms",
    "\"Door\"",
    "robosuite",
    "panda_gym",
    "scalar",
    "vec3",
    "mlp",
    "@",
    "\"",
    "G",
    "F",
    "U",
    "\n",
    "// c\n",
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, .. ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes);
        let _ = check_source(&text, None);
        let _ = compile_formula(&text, &[("x".into(), Ty::Scalar)], Some(0.05));
    }

    #[test]
    fn token_soup_never_panics(toks in proptest::collection::vec(proptest::sample::select(TOKENS), 0..120)) {
        let text = toks.join(" ");
        let out = check_source(&text, None);
        // Any diagnostic's span lies inside the text.
        for d in &out.diagnostics {
            prop_assert!(d.span.end as usize <= text.len());
        }
        let _ = compile_formula(&text, &[("x".into(), Ty::Scalar), ("v".into(), Ty::Vec(3))], None);
    }

    /// `--set` overrides (and Python's `overrides=`) are an entry point of their own:
    /// any mix of blocks, keys, `=`, values and junk is a diagnostic in the override
    /// text, never a panic, and every span points into the file or the overrides.
    #[test]
    fn override_soup_never_panics(sets in proptest::collection::vec(
        (
            proptest::sample::select(&["learn", "demos", "reward", "env", "lern", "", "learn.x"][..]),
            proptest::sample::select(&[".timesteps", ".net", ".lr", ".seed", ".eval_seeds", ".source", ".model", ".frontier", ".", "", ".cycles"][..]),
            proptest::sample::select(&["=", "", "==", " = "][..]),
            proptest::collection::vec(proptest::sample::select(TOKENS), 0..6),
        ),
        0..5,
    )) {
        let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../tasks/door.task")).unwrap();
        let texts: Vec<String> = sets
            .iter()
            .map(|(b, k, eq, v)| format!("{b}{k}{eq}{}", v.join(" ")))
            .collect();
        let overrides = stlc_compiler::Overrides::new("--set", texts);
        let out = stlc_compiler::check_source_with(&src, None, &overrides);
        let limit = src.len() + out.overrides.as_ref().map_or(0, |o| o.file.text.len() + 1);
        for d in &out.diagnostics {
            prop_assert!((d.span.end as usize) <= limit + src.len());
        }
        let file = stlc_compiler::SourceFile::new("door.task", src.clone());
        let sources = stlc_compiler::render::Sources::new(&file, out.overrides.as_ref());
        let _ = stlc_compiler::render::render_plain(sources, &out.diagnostics);
    }

    #[test]
    fn soup_inside_a_task_never_panics(toks in proptest::collection::vec(proptest::sample::select(TOKENS), 0..80)) {
        let text = format!(
            "task t {{ env robosuite \"Door\" signal x: scalar = obs.hinge_qpos spec s = {} }}",
            toks.join(" ")
        );
        let _ = check_source(&text, None);
    }
}

fn in_small_stack(f: impl FnOnce() + Send + 'static) {
    // 256 KiB: far less than a default thread, so unbounded recursion would show up.
    std::thread::Builder::new()
        .stack_size(256 * 1024)
        .spawn(f)
        .unwrap()
        .join()
        .unwrap();
}

#[test]
fn twenty_thousand_nested_parentheses_get_a_diagnostic() {
    in_small_stack(|| {
        let n = 20_000;
        let src = format!(
            "task t {{ env panda_gym \"PandaReach-v3\" signal d: scalar = norm(obs.achieved_goal) spec s = {}d < 1{} }}",
            "(".repeat(n),
            ")".repeat(n)
        );
        let out = check_source(&src, None);
        assert!(
            out.diagnostics.iter().any(|d| d.code == Code::TooDeep),
            "{:?}",
            out.diagnostics
        );
        // Unbalanced too.
        let out = check_source(&format!("task t {{ spec s = {} }}", "(".repeat(n)), None);
        assert!(out.has_errors());
        let formula = format!("{}x > 0{}", "(".repeat(n), ")".repeat(n));
        let err = compile_formula(&formula, &[("x".into(), Ty::Scalar)], None).unwrap_err();
        assert!(err.iter().any(|d| d.code == Code::TooDeep));
    });
}

#[test]
fn deep_prefix_operators_and_long_chains() {
    in_small_stack(|| {
        let nots = format!("{}x > 0", "! ".repeat(20_000));
        let err = compile_formula(&nots, &[("x".into(), Ty::Scalar)], None).unwrap_err();
        assert!(err.iter().any(|d| d.code == Code::TooDeep));
        let negs = format!("{}x > 0", "- ".repeat(20_000));
        assert!(compile_formula(&negs, &[("x".into(), Ty::Scalar)], None).is_err());
        let temporal = format!("{}x > 0", "always ".repeat(20_000));
        assert!(compile_formula(&temporal, &[("x".into(), Ty::Scalar)], None).is_err());
        // A long flat conjunction is fine: it is wide, not deep.
        let wide = (0..20_000)
            .map(|i| format!("x > {i}"))
            .collect::<Vec<_>>()
            .join(" && ");
        assert!(compile_formula(&wide, &[("x".into(), Ty::Scalar)], None).is_ok());
        let sums = format!("{} > 0", vec!["x"; 20_000].join(" + "));
        assert!(compile_formula(&sums, &[("x".into(), Ty::Scalar)], None).is_err());
    });
}

#[test]
fn ad_hoc_formulas() {
    let sig = |n: &str| (n.to_string(), Ty::Scalar);
    assert!(compile_formula("always[0,10](x > 0.1)", &[sig("x")], None).is_ok());
    assert!(compile_formula(
        "(x > 0) until[0,100] (y > 0.5)",
        &[sig("x"), sig("y")],
        None
    )
    .is_ok());
    assert!(compile_formula(
        "eventually[0,50](always[0,20](x < y))",
        &[sig("x"), sig("y")],
        None
    )
    .is_ok());
    assert!(compile_formula("always[0, 1s](x > 0)", &[sig("x")], Some(0.1)).is_ok());
    let e = compile_formula("always(z > 0)", &[sig("x")], None).unwrap_err();
    assert_eq!(e[0].code, Code::UnknownName);
    let e = compile_formula("", &[sig("x")], None).unwrap_err();
    assert!(!e.is_empty());
}

/// Specs built from specs: `n1 = next … next n0` and so on, 250 `next`s a line.
fn chained_specs(lines: usize) -> String {
    let mut src = String::from(
        "task t { env robosuite \"Door\" signal hinge: scalar = obs.hinge_qpos\n spec n0 = hinge > 0.3\n",
    );
    for i in 1..=lines {
        src += &format!(" spec n{i} = {}n{}\n", "next ".repeat(250), i - 1);
    }
    src + TASK_TAIL
}

const TASK_TAIL: &str = " demos { source = scripted, count = 5 } reward { model = mlp[16] } \
                         learn { algo = tqc, timesteps = 1000 } }";

#[test]
fn specs_named_in_specs_stay_within_what_every_later_pass_can_walk() {
    // The deepest spec the checker accepts, 1 002 levels once its references are copied
    // in, is checked, lowered and shown on a thread's default stack.
    in_default_stack(|| {
        let out = check_source(&chained_specs(4), None);
        let task = out.task.unwrap_or_else(|| panic!("{:?}", out.diagnostics));
        let depth = task.specs[4].formula.size().depth;
        assert_eq!(depth, 1002, "n4: 1 000 `next`s over `hinge > 0.3`");
        for optimize in [true, false] {
            let p = stlc_compiler::ir::lower_task(&task, optimize);
            assert_eq!(p.roots.len(), 5);
        }
        stlc_compiler::ir::lower_task_for_timestamps(&task);
        assert!(stlc_compiler::show::text(&task).contains("n4"));
        stlc_compiler::show::json(&task);
        // One more line passes the limit: an error at that spec, nothing after it.
        let out = check_source(&chained_specs(5), None);
        let codes: Vec<Code> = out.diagnostics.iter().map(|d| d.code).collect();
        assert_eq!(codes, [Code::SpecTooLarge], "{:?}", out.diagnostics);
    });
}

/// 2 MiB, what a spawned thread gets unless told otherwise (a language server's worker,
/// a Python thread on some platforms), in an unoptimised build.
fn in_default_stack(f: impl FnOnce() + Send + 'static) {
    std::thread::Builder::new()
        .stack_size(2 * 1024 * 1024)
        .spawn(f)
        .unwrap()
        .join()
        .unwrap();
}

#[test]
fn references_that_double_every_line_are_refused_before_they_are_built() {
    in_default_stack(|| {
        // 40 lines of `sᵢ = sᵢ₋₁ && eventually sᵢ₋₁` would be 2⁴¹ nodes: one error, at the
        // reference that passes the limit, and the lines after it stay quiet.
        let mut src = String::from(
            "task t { env robosuite \"Door\" signal hinge: scalar = obs.hinge_qpos\n spec s0 = hinge > 0.3\n",
        );
        for i in 1..40 {
            src += &format!(" spec s{i} = s{} && eventually s{}\n", i - 1, i - 1);
        }
        src += TASK_TAIL;
        let out = check_source(&src, None);
        let e: Vec<_> = out.diagnostics.iter().filter(|d| d.is_error()).collect();
        assert_eq!(e.len(), 1, "{e:?}");
        assert_eq!(e[0].code, Code::SpecTooLarge);
        // Quadratic growth too: 10 000 specs, each `next` of the one before.
        let mut src = String::from(
            "task t { env robosuite \"Door\" signal hinge: scalar = obs.hinge_qpos\n spec c0 = hinge > 0.3\n",
        );
        for i in 1..10_000 {
            src += &format!(" spec c{i} = next c{}\n", i - 1);
        }
        src += TASK_TAIL;
        let out = check_source(&src, None);
        assert!(
            out.diagnostics.iter().any(|d| d.code == Code::SpecTooLarge),
            "{:?}",
            &out.diagnostics[..out.diagnostics.len().min(3)]
        );
        assert!(out.diagnostics.len() < 5, "{}", out.diagnostics.len());
    });
}
