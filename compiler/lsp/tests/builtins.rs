//! Completion and hover offer exactly the built-in functions of the compiler's one table
//! (`stlc_compiler::builtins::FUNCTIONS`), with its signatures and docs.

use stlc_compiler::builtins::{Allowed, Builtin, FUNCTIONS};
use stlc_lsp::analysis::Analysis;
use stlc_lsp::completion::{complete, ItemKind};
use stlc_lsp::hover::hover;

const HEAD: &str = "task t {\n  env panda_gym \"PandaReach-v3\"\n  signal x: scalar = obs.achieved_goal[0]\n  signal v: vec3 = obs.achieved_goal\n";

/// A call of each built-in that checks in a spec; no wildcard, so a new builtin needs one.
fn valid_call(b: Builtin) -> &'static str {
    match b {
        Builtin::Abs => "abs(x)",
        Builtin::Min => "min(x, 1)",
        Builtin::Max => "max(x, 1, 2)",
        Builtin::Norm => "norm(v)",
        Builtin::Dot => "dot(v, v)",
        Builtin::FirstTime => "first_time(x > 0)",
    }
}

fn function_items(src_with_cursor: &str) -> Vec<(String, Option<String>, Option<String>)> {
    let offset = src_with_cursor.find('|').expect("cursor");
    let src = src_with_cursor.replacen('|', "", 1);
    let a = Analysis::new(&src, None);
    complete(&a, &src, offset, false)
        .into_iter()
        .filter(|i| i.kind == ItemKind::Function)
        .map(|i| (i.label, i.detail, i.doc))
        .collect()
}

#[test]
fn completion_covers_the_table() {
    let expected = |places: &[Allowed]| -> Vec<(String, Option<String>, Option<String>)> {
        FUNCTIONS
            .iter()
            .filter(|f| places.contains(&f.allowed))
            .map(|f| {
                (
                    f.name.to_string(),
                    Some(f.signature.to_string()),
                    Some(f.doc.to_string()),
                )
            })
            .collect()
    };
    let in_spec = function_items(&format!("{HEAD}  spec s = eventually (|\n}}"));
    assert_eq!(in_spec, expected(&[Allowed::Anywhere, Allowed::SpecsOnly]));
    let in_binding = function_items(&format!("{HEAD}  signal y: scalar = |\n}}"));
    assert_eq!(in_binding, expected(&[Allowed::Anywhere]));
}

#[test]
fn hover_covers_the_table() {
    for f in FUNCTIONS {
        let call = valid_call(f.builtin);
        let src = format!("{HEAD}  spec s = always ({call} <= 5)\n}}");
        let at = src.find(call).expect("call") + 1;
        let h = hover(&Analysis::new(&src, None), &src, at).expect("hover");
        assert_eq!(
            h.markdown,
            format!("```stl\n{}\n```\n{}", f.signature, f.doc)
        );
    }
    let src = format!("{HEAD}  spec s = always (sqrt(x) <= 5)\n}}");
    let at = src.find("sqrt").expect("call") + 1;
    let h = hover(&Analysis::new(&src, None), &src, at).expect("hover");
    assert_eq!(h.markdown, "`sqrt`: not a function");
}
