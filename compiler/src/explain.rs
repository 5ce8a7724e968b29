//! Explanations ([`stlc_runtime::explain`]) for people and tools: the critical
//! predicate and sample of each spec, the path down to it, as text (`stlc eval
//! --explain`) and JSON (`--format json`, `Task.explain` in Python).
//!
//! The program is the optimised IR, so sub-formulas print as the compiler rewrote them:
//! negations pushed to the predicates, `x < 0.2` as `x <= 0.2` (the same robustness),
//! windows in samples.

use serde_json::{json, Value};
use stlc_runtime::explain::{comparison, Cause, Explanation};
use stlc_runtime::{NodeId, Op, Program};

use crate::hir::{Formula, TemporalOp, Term};
use crate::ir::node_text;
use crate::show::{num, num_json};

/// When sample k was taken, in seconds.
#[derive(Debug, Clone, Copy)]
pub enum TimeBase<'a> {
    /// Sample k is at k·period (`None`: the period is unknown).
    Period(Option<f64>),
    /// The trace's timestamps.
    Times(&'a [f64]),
}

impl TimeBase<'_> {
    pub fn at(&self, k: usize) -> Option<f64> {
        match self {
            // k·dt to 12 significant digits: sample 3 at 0.05 s is 0.15 s, not
            // 0.15000000000000002.
            TimeBase::Period(p) => p.map(|p| {
                let t = k as f64 * p;
                format!("{t:.11e}").parse().unwrap_or(t)
            }),
            TimeBase::Times(t) => t.get(k).copied(),
        }
    }
}

/// Why a formula cannot be evaluated on a trace with timestamps, if it cannot: these
/// operators count samples, which irregular sampling leaves without a meaning.
pub fn timestamps_unsupported(f: &Formula) -> Option<&'static str> {
    fn term(t: &Term) -> Option<&'static str> {
        match t {
            Term::FirstTime(f) => formula(f),
            Term::Index(a, _) | Term::Neg(a) | Term::Abs(a) | Term::Norm(a) => term(a),
            Term::Arith(_, a, b) | Term::Dot(a, b) => term(a).or_else(|| term(b)),
            Term::Min(v) | Term::Max(v) => v.iter().find_map(term),
            Term::Const(_) | Term::Signal(_) | Term::Obs(_) => None,
        }
    }
    fn formula(f: &Formula) -> Option<&'static str> {
        match f {
            Formula::Temporal(TemporalOp::Next | TemporalOp::Prev, ..) => Some(
                "`next` and `prev` mean one sample later or earlier, which irregular timestamps leave undefined; use `eventually[a, b]` or `once[a, b]` with a time bound",
            ),
            Formula::TemporalBinary(_, w, ..) if w.lo > 0 => Some(
                "`until` and `since` with a lower bound above 0 are evaluated in whole samples; on a trace with timestamps only bounds `[0, b]` are supported",
            ),
            Formula::Temporal(_, _, a) | Formula::Not(a) => formula(a),
            Formula::TemporalBinary(_, _, a, b) | Formula::Implies(a, b) => {
                formula(a).or_else(|| formula(b))
            }
            Formula::And(v) | Formula::Or(v) => v.iter().find_map(formula),
            Formula::Pred(_, a, b) => term(a).or_else(|| term(b)),
            Formula::Const(_) | Formula::BoolSignal(_) | Formula::BoolObs(_) => None,
        }
    }
    formula(f)
}

/// A term as text; a vector's components in order print as the vector (`norm(v)`).
pub fn term_text(p: &Program, n: NodeId) -> String {
    let whole_vector = |v: &[NodeId]| -> Option<String> {
        let mut signal = None;
        for (k, c) in v.iter().enumerate() {
            let Op::Input(col) = p.nodes[*c as usize] else {
                return None;
            };
            let input = &p.inputs[col as usize];
            if input.component != Some(k) || signal.is_some_and(|s| s != input.signal.as_str()) {
                return None;
            }
            signal = Some(input.signal.as_str());
        }
        (v.len() > 1).then(|| signal.map(str::to_string)).flatten()
    };
    match &p.nodes[n as usize] {
        Op::FirstTime(a) => format!("first_time({})", formula_text(p, *a)),
        Op::Norm(v) => match whole_vector(v) {
            Some(s) => format!("norm({s})"),
            None => node_text(p, n),
        },
        Op::Dot(a, b) => match (whole_vector(a), whole_vector(b)) {
            (Some(x), Some(y)) => format!("dot({x}, {y})"),
            _ => node_text(p, n),
        },
        _ => {
            let t = node_text(p, n);
            // The outer parentheses of `(a - b)` are noise as one side of a comparison.
            match t.strip_prefix('(').and_then(|s| s.strip_suffix(')')) {
                Some(inner) if balanced(inner) => inner.to_string(),
                _ => t,
            }
        }
    }
}

fn balanced(s: &str) -> bool {
    let mut depth = 0i32;
    for c in s.chars() {
        match c {
            '(' => depth += 1,
            ')' => depth -= 1,
            _ => {}
        }
        if depth < 0 {
            return false;
        }
    }
    depth == 0
}

/// The sides of the predicate at `n` as written for a reader: `lhs op rhs` with the
/// constant on the right (`0.2 - d` reads `d <= 0.2`). `swapped`: `lhs` is the runtime's
/// right side.
fn sides(p: &Program, n: NodeId) -> Option<(String, &'static str, String, bool)> {
    match &p.nodes[n as usize] {
        Op::BoolInput(_) | Op::Const(_) => None,
        Op::Sub(a, b) => {
            let konst = |id: &NodeId| matches!(p.nodes[*id as usize], Op::Const(_));
            if konst(a) && !konst(b) {
                Some((term_text(p, *b), "<=", term_text(p, *a), true))
            } else {
                Some((term_text(p, *a), ">=", term_text(p, *b), false))
            }
        }
        _ => Some((term_text(p, n), ">=", "0".to_string(), false)),
    }
}

/// The operator of a node at a formula position, by name.
fn kind(op: &Op) -> &'static str {
    match op {
        Op::Min(_) => "and",
        Op::Max(_) => "or",
        Op::Always(..) => "always",
        Op::Eventually(..) => "eventually",
        Op::Historically(..) => "historically",
        Op::Once(..) => "once",
        Op::Until(..) => "until",
        Op::Since(..) => "since",
        Op::Neg(_) => "not",
        _ => "predicate",
    }
}

/// A node at a formula position as task-language text (windows in samples).
pub fn formula_text(p: &Program, n: NodeId) -> String {
    let wrap = |c: NodeId| {
        let t = formula_text(p, c);
        match &p.nodes[c as usize] {
            Op::Min(_) | Op::Max(_) | Op::Until(..) | Op::Since(..) => format!("({t})"),
            _ => t,
        }
    };
    let window = |name: &str, w: &stlc_runtime::Window, a: NodeId| {
        let w = if w.lo == 0 && w.hi.is_none() {
            String::new()
        } else {
            w.to_string()
        };
        format!("{name}{w} ({})", formula_text(p, a))
    };
    let binary = |name: &str, h: &Option<u64>, a: NodeId, b: NodeId| {
        let w = h.map_or(String::new(), |h| format!("[0, {h}]"));
        format!("{} {name}{w} {}", wrap(a), wrap(b))
    };
    match &p.nodes[n as usize] {
        Op::Const(c) if *c == f64::INFINITY => "true".into(),
        Op::Const(c) if *c == f64::NEG_INFINITY => "false".into(),
        Op::BoolInput(c) => p.inputs[*c as usize].name.clone(),
        Op::Min(v) => v.iter().map(|c| wrap(*c)).collect::<Vec<_>>().join(" && "),
        Op::Max(v) => v.iter().map(|c| wrap(*c)).collect::<Vec<_>>().join(" || "),
        Op::Always(w, a) => window("always", w, *a),
        Op::Eventually(w, a) => window("eventually", w, *a),
        Op::Historically(w, a) => window("historically", w, *a),
        Op::Once(w, a) => window("once", w, *a),
        Op::Until(h, a, b) => binary("until", h, *a, *b),
        Op::Since(h, a, b) => binary("since", h, *a, *b),
        Op::Neg(a) if kind(&p.nodes[*a as usize]) != "predicate" => {
            format!("!({})", formula_text(p, *a))
        }
        _ => match sides(p, n) {
            Some((l, op, r, _)) => format!("{l} {op} {r}"),
            None => term_text(p, n),
        },
    }
}

/// One explanation as JSON (the schema is in docs/python.md, "Explanations").
pub fn json(p: &Program, sig: &[Vec<f64>], e: &Explanation, time: TimeBase<'_>) -> Value {
    let crit = e.critical();
    let t = |k: usize| time.at(k).map_or(Value::Null, num_json);
    let path: Vec<Value> = e
        .path
        .iter()
        .map(|s| {
            json!({
                "formula": formula_text(p, s.node),
                "op": kind(&p.nodes[s.node as usize]),
                "sample": s.sample,
                "time": t(s.sample),
                "value": num_json(s.value),
            })
        })
        .collect();
    let mut doc = json!({
        "spec": e.spec,
        "robustness": num_json(e.robustness),
        "holds": e.robustness >= 0.0,
        "cause": match e.cause { Cause::Predicate => "predicate", Cause::EmptyWindow => "empty_window" },
        "predicate": formula_text(p, crit.node),
        "sample": crit.sample,
        "time": t(crit.sample),
        "value": num_json(crit.value),
        "negated": e.negated,
        "lhs": Value::Null,
        "op": Value::Null,
        "rhs": Value::Null,
        "path": path,
    });
    if e.cause == Cause::Predicate {
        if let (Some((l, op, r, swapped)), Some(c)) = (
            sides(p, crit.node),
            comparison(p, sig, crit.node, crit.sample),
        ) {
            let (lv, rv) = if swapped {
                (c.rhs_value, c.lhs_value)
            } else {
                (c.lhs_value, c.rhs_value)
            };
            doc["lhs"] = json!({ "text": l, "value": num_json(lv) });
            doc["op"] = json!(op);
            doc["rhs"] = json!({ "text": r, "value": num_json(rv) });
        }
    }
    doc
}

/// One explanation as indented lines of text (`stlc eval --explain`).
pub fn text(p: &Program, sig: &[Vec<f64>], e: &Explanation, time: TimeBase<'_>) -> String {
    let crit = e.critical();
    let at = |k: usize| match time.at(k) {
        Some(t) => format!("sample {k} (t = {} s)", num(t)),
        None => format!("sample {k}"),
    };
    let verdict = if e.robustness >= 0.0 {
        "holds"
    } else {
        "violated"
    };
    let mut out = format!("{}: {verdict}, robustness {}\n", e.spec, num(e.robustness));
    let what = formula_text(p, crit.node);
    match e.cause {
        Cause::EmptyWindow => out += &format!(
            "  decided by `{what}` at {}: its window holds no sample of the trace, so its value is {}\n",
            at(crit.sample),
            num(crit.value)
        ),
        Cause::Predicate => {
            out += &format!("  decided by `{what}` at {}", at(crit.sample));
            if e.negated {
                out += " (negated)";
            }
            match (sides(p, crit.node), comparison(p, sig, crit.node, crit.sample)) {
                (Some((l, op, r, swapped)), Some(c)) => {
                    let (lv, rv) = if swapped {
                        (c.rhs_value, c.lhs_value)
                    } else {
                        (c.lhs_value, c.rhs_value)
                    };
                    out += &format!(": {l} = {}, needs {op} {}", num(lv), num(rv));
                    if r != num(rv) {
                        out += &format!(" ({r})");
                    }
                    out += "\n";
                }
                _ => out += &format!(": value {}\n", num(crit.value)),
            }
        }
    }
    if e.path.len() > 1 {
        let steps: Vec<String> = e
            .path
            .iter()
            .map(|s| format!("{} @ {}", formula_text(p, s.node), s.sample))
            .collect();
        out += &format!("  path: {}\n", steps.join("  ->  "));
    }
    out
}

/// Every comparison of every spec, with both sides over the whole trace: the thresholds
/// a trajectory is measured against (the report's trajectory figure draws each `lhs`
/// against its `rhs`). The predicates are those at formula positions under each spec's
/// root (below `and`/`or`/`not` and the temporal operators, not inside terms such as
/// `first_time`), each once, as the explainer names them (`d <= 0.2`, constant on the
/// right). `negated`: an odd number of negations lies above it (the optimiser pushes
/// negations into the predicates, so this is rare). Boolean signals and constants have
/// no sides and are left out. A JSON list, one entry per spec:
/// `{"spec", "comparisons": [{"predicate", "lhs", "op", "rhs", "negated",
/// "lhs_values", "rhs_values"}]}`, ±∞ as the strings "inf" / "-inf".
pub fn comparisons_json(p: &Program, sig: &[Vec<f64>]) -> Value {
    fn walk(p: &Program, n: NodeId, negated: bool, out: &mut Vec<(NodeId, bool)>) {
        match &p.nodes[n as usize] {
            Op::Min(v) | Op::Max(v) => v.iter().for_each(|c| walk(p, *c, negated, out)),
            Op::Always(_, a) | Op::Eventually(_, a) | Op::Historically(_, a) | Op::Once(_, a) => {
                walk(p, *a, negated, out)
            }
            Op::Until(_, a, b) | Op::Since(_, a, b) => {
                walk(p, *a, negated, out);
                walk(p, *b, negated, out);
            }
            Op::Neg(a) if kind(&p.nodes[*a as usize]) != "predicate" => walk(p, *a, !negated, out),
            Op::Neg(a) => {
                if !out.iter().any(|(m, _)| m == a) {
                    out.push((*a, !negated));
                }
            }
            _ => {
                if !out.iter().any(|(m, _)| *m == n) {
                    out.push((n, negated));
                }
            }
        }
    }
    let series = |id: NodeId| -> Value {
        Value::Array(sig[id as usize].iter().map(|v| num_json(*v)).collect())
    };
    let docs: Vec<Value> = p
        .roots
        .iter()
        .map(|root| {
            let mut found = Vec::new();
            walk(p, root.node, false, &mut found);
            let list: Vec<Value> = found
                .into_iter()
                .filter_map(|(n, negated)| {
                    let (l, op, r, swapped) = sides(p, n)?;
                    let (a, b) = match &p.nodes[n as usize] {
                        Op::Sub(a, b) if swapped => (*b, Some(*a)),
                        Op::Sub(a, b) => (*a, Some(*b)),
                        _ => (n, None),
                    };
                    // `x >= 0` when the node is not a difference: the node against zero.
                    let rhs_values = b.map_or_else(
                        || Value::Array(vec![json!(0.0); sig[n as usize].len()]),
                        series,
                    );
                    Some(json!({
                        "predicate": formula_text(p, n),
                        "lhs": l,
                        "op": op,
                        "rhs": r,
                        "negated": negated,
                        "lhs_values": series(a),
                        "rhs_values": rhs_values,
                    }))
                })
                .collect();
            json!({ "spec": root.name, "comparisons": list })
        })
        .collect();
    Value::Array(docs)
}
