//! Correctness of lowering, optimisation and the runtime: on random formulas (depth ≤ 5,
//! every operator, bounded and unbounded, future and past) over random signals of
//! length 1 to 12, the optimised program, the unoptimised program and a deliberately
//! naive evaluator — a direct transcription of the semantics table in
//! docs/language.md §7 — agree exactly at every sample.

#![allow(clippy::needless_range_loop)]

use proptest::prelude::*;
use stlc_compiler::hir::{ArithOp, Cmp, Formula, TemporalBinOp, TemporalOp, Term, Window};
use stlc_compiler::ir::{lower_formula, lower_task};
use stlc_compiler::{compile_formula, types::Ty};
use stlc_runtime::{evaluate, try_evaluate, Trace};

/// Signals by id: x, y (scalars), v (vec2), b (bool as 0/1).
#[derive(Debug)]
struct Sig {
    x: Vec<f64>,
    y: Vec<f64>,
    v0: Vec<f64>,
    v1: Vec<f64>,
    b: Vec<f64>,
}

fn signals() -> Vec<(String, Ty)> {
    vec![
        ("x".into(), Ty::Scalar),
        ("y".into(), Ty::Scalar),
        ("v".into(), Ty::Vec(2)),
        ("b".into(), Ty::Bool),
    ]
}

// ---------------------------------------------------------------- the naive evaluator

fn term(t: &Term, s: &Sig, k: usize, n: usize) -> Vec<f64> {
    match t {
        Term::Const(c) => vec![*c],
        Term::Signal(0) => vec![s.x[k]],
        Term::Signal(1) => vec![s.y[k]],
        Term::Signal(2) => vec![s.v0[k], s.v1[k]],
        Term::Signal(_) | Term::Obs(_) => unreachable!(),
        Term::Index(a, i) => vec![term(a, s, k, n)[*i]],
        Term::Neg(a) => term(a, s, k, n).into_iter().map(|v| -v).collect(),
        Term::Arith(op, a, b) => {
            let (x, y) = (term(a, s, k, n), term(b, s, k, n));
            let f = |u: f64, v: f64| match op {
                ArithOp::Add => u + v,
                ArithOp::Sub => u - v,
                ArithOp::Mul => u * v,
                ArithOp::Div => u / v,
            };
            if x.len() == y.len() {
                x.iter().zip(&y).map(|(u, v)| f(*u, *v)).collect()
            } else if x.len() == 1 {
                y.iter().map(|v| f(x[0], *v)).collect()
            } else {
                x.iter().map(|u| f(*u, y[0])).collect()
            }
        }
        Term::Abs(a) => vec![term(a, s, k, n)[0].abs()],
        Term::Min(v) => vec![v
            .iter()
            .map(|t| term(t, s, k, n)[0])
            .fold(f64::INFINITY, f64::min)],
        Term::Max(v) => vec![v
            .iter()
            .map(|t| term(t, s, k, n)[0])
            .fold(f64::NEG_INFINITY, f64::max)],
        Term::Norm(a) => vec![term(a, s, k, n).iter().map(|c| c * c).sum::<f64>().sqrt()],
        Term::Dot(a, b) => vec![term(a, s, k, n)
            .iter()
            .zip(term(b, s, k, n))
            .map(|(u, v)| u * v)
            .sum()],
        Term::FirstTime(f) => vec![(0..n)
            .find(|&j| rho(f, s, j, n) >= 0.0)
            .map_or(f64::INFINITY, |j| {
                TICKS.with(|c| c.borrow().as_ref().map_or(j as f64, |x| x[j]))
            })],
    }
}

thread_local! {
    /// Timestamps (in ticks from the first sample) for the timed tests: the naive
    /// evaluator then reads windows and `first_time` by time. `None`: sample k is tick k.
    static TICKS: std::cell::RefCell<Option<Vec<f64>>> = const { std::cell::RefCell::new(None) };
}

/// The samples a window covers on a trace with timestamps: those whose hold interval
/// (until the next sample; the last one only at its own time) meets `[τ + lo, τ + hi]`
/// (future) or `[τ − hi, τ − lo]` (past). A transcription of docs/python.md, checked
/// sample by sample with no search.
fn timed_window(x: &[f64], t: usize, w: &Window, past: bool) -> Vec<usize> {
    let n = x.len();
    let hi = w.hi.map_or(f64::INFINITY, |h| h as f64);
    let lo = w.lo as f64;
    (0..n)
        .filter(|&j| {
            let holds_until = |edge: f64| {
                if j + 1 < n {
                    x[j + 1] > edge
                } else {
                    x[j] >= edge
                }
            };
            if past {
                x[j] <= x[t] - lo && (j + 1 == n || x[j + 1] > x[t] - hi)
            } else {
                x[j] <= x[t] + hi && holds_until(x[t] + lo)
            }
        })
        .collect()
}

/// The samples of t + [lo, hi] (future) or t − [lo, hi] (past) inside the trace.
fn window(t: usize, w: &Window, n: usize, past: bool) -> Vec<usize> {
    if let Some(x) = TICKS.with(|c| c.borrow().clone()) {
        return timed_window(&x, t, w, past);
    }
    let (t, n) = (t as i64, n as i64);
    let hi = w.hi.map_or(n + 1, |h| h as i64);
    let (a, b) = if past {
        (t - hi, t - w.lo as i64)
    } else {
        (t + w.lo as i64, t + hi)
    };
    (a.max(0)..=b.min(n - 1)).map(|k| k as usize).collect()
}

fn rho(f: &Formula, s: &Sig, t: usize, n: usize) -> f64 {
    match f {
        Formula::Const(true) => f64::INFINITY,
        Formula::Const(false) => f64::NEG_INFINITY,
        Formula::Pred(c, a, b) => {
            let (x, y) = (term(a, s, t, n)[0], term(b, s, t, n)[0]);
            match c {
                Cmp::Gt | Cmp::Ge => x - y,
                Cmp::Lt | Cmp::Le => y - x,
            }
        }
        Formula::BoolSignal(_) => {
            if s.b[t] != 0.0 {
                f64::INFINITY
            } else {
                f64::NEG_INFINITY
            }
        }
        Formula::BoolObs(_) => unreachable!(),
        Formula::Not(a) => -rho(a, s, t, n),
        Formula::And(v) => v
            .iter()
            .map(|g| rho(g, s, t, n))
            .fold(f64::INFINITY, f64::min),
        Formula::Or(v) => v
            .iter()
            .map(|g| rho(g, s, t, n))
            .fold(f64::NEG_INFINITY, f64::max),
        Formula::Implies(a, b) => (-rho(a, s, t, n)).max(rho(b, s, t, n)),
        Formula::Temporal(op, w, a) => match op {
            TemporalOp::Always => window(t, w, n, false)
                .iter()
                .map(|&k| rho(a, s, k, n))
                .fold(f64::INFINITY, f64::min),
            TemporalOp::Eventually => window(t, w, n, false)
                .iter()
                .map(|&k| rho(a, s, k, n))
                .fold(f64::NEG_INFINITY, f64::max),
            TemporalOp::Historically => window(t, w, n, true)
                .iter()
                .map(|&k| rho(a, s, k, n))
                .fold(f64::INFINITY, f64::min),
            TemporalOp::Once => window(t, w, n, true)
                .iter()
                .map(|&k| rho(a, s, k, n))
                .fold(f64::NEG_INFINITY, f64::max),
            TemporalOp::Next => {
                if t + 1 < n {
                    rho(a, s, t + 1, n)
                } else {
                    f64::INFINITY
                }
            }
            TemporalOp::Prev => {
                if t >= 1 {
                    rho(a, s, t - 1, n)
                } else {
                    f64::INFINITY
                }
            }
        },
        Formula::TemporalBinary(op, w, a, b) => {
            let past = *op == TemporalBinOp::Since;
            let mut best = f64::NEG_INFINITY;
            for tp in window(t, w, n, past) {
                let between: Vec<usize> = if past {
                    (tp + 1..=t).collect()
                } else {
                    (t..tp).collect()
                };
                let m = between
                    .iter()
                    .map(|&k| rho(a, s, k, n))
                    .fold(rho(b, s, tp, n), f64::min);
                best = best.max(m);
            }
            best
        }
    }
}

// ---------------------------------------------------------------- random formulas

fn interval() -> impl Strategy<Value = String> {
    prop_oneof![
        Just(String::new()),
        (0u32..4, 0u32..7).prop_map(|(a, w)| format!("[{a}, {}]", a + w)),
        (0u32..4).prop_map(|a| format!("[{a}, inf)")),
    ]
}

fn constant() -> impl Strategy<Value = String> {
    (-8i32..8).prop_map(|c| format!("{}", c as f64 / 2.0))
}

fn atom() -> impl Strategy<Value = String> {
    prop_oneof![
        constant().prop_map(|c| format!("x > {c}")),
        constant().prop_map(|c| format!("y <= {c}")),
        Just("x < y".to_string()),
        constant().prop_map(|c| format!("abs(x - y) >= {c}")),
        constant().prop_map(|c| format!("norm(v) < {c}")),
        constant().prop_map(|c| format!("v[0] + x * 2 > {c}")),
        constant().prop_map(|c| format!("dot(v, v) - y >= {c}")),
        constant().prop_map(|c| format!("max(x, y, 0) - min(x, v[1]) > {c}")),
        Just("b".to_string()),
        Just("true".to_string()),
        Just("false".to_string()),
        (0u32..8).prop_map(|c| format!("first_time(x > 0) <= {c}")),
        (0u32..8).prop_map(|c| format!("first_time(b || y > 1) > {c}")),
        constant().prop_map(|c| format!("-x >= {c}")),
    ]
}

fn formula() -> impl Strategy<Value = String> {
    atom().prop_recursive(5, 48, 2, |inner| {
        prop_oneof![
            inner.clone().prop_map(|f| format!("!({f})")),
            (interval(), inner.clone()).prop_map(|(i, f)| format!("always{i} ({f})")),
            (interval(), inner.clone()).prop_map(|(i, f)| format!("eventually{i} ({f})")),
            (interval(), inner.clone()).prop_map(|(i, f)| format!("historically{i} ({f})")),
            (interval(), inner.clone()).prop_map(|(i, f)| format!("once{i} ({f})")),
            inner.clone().prop_map(|f| format!("next ({f})")),
            inner.clone().prop_map(|f| format!("prev ({f})")),
            (inner.clone(), inner.clone()).prop_map(|(f, g)| format!("({f}) && ({g})")),
            (inner.clone(), inner.clone()).prop_map(|(f, g)| format!("({f}) || ({g})")),
            (inner.clone(), inner.clone()).prop_map(|(f, g)| format!("({f}) -> ({g})")),
            (inner.clone(), interval(), inner.clone())
                .prop_map(|(f, i, g)| format!("({f}) until{i} ({g})")),
            (inner.clone(), interval(), inner.clone())
                .prop_map(|(f, i, g)| format!("({f}) since{i} ({g})")),
        ]
    })
}

fn values(n: usize) -> impl Strategy<Value = Vec<f64>> {
    proptest::collection::vec((-12i32..12).prop_map(|v| v as f64 / 4.0), n)
}

fn sig() -> impl Strategy<Value = Sig> {
    (1usize..13).prop_flat_map(|n| {
        (
            values(n),
            values(n),
            values(n),
            values(n),
            proptest::collection::vec(0u8..2, n),
        )
            .prop_map(|(x, y, v0, v1, b)| Sig {
                x,
                y,
                v0,
                v1,
                b: b.into_iter().map(f64::from).collect(),
            })
    })
}

fn column<'a>(s: &'a Sig, name: &str) -> Option<&'a [f64]> {
    Some(match name {
        "x" => &s.x,
        "y" => &s.y,
        "v[0]" => &s.v0,
        "v[1]" => &s.v1,
        "b" => &s.b,
        _ => return None,
    })
}

fn same(a: f64, b: f64) -> bool {
    a == b || (a.is_nan() && b.is_nan())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, .. ProptestConfig::default() })]

    #[test]
    fn optimised_unoptimised_and_naive_agree(src in formula(), s in sig()) {
        let f = compile_formula(&src, &signals(), None).map_err(|e| TestCaseError::fail(format!("{src}: {e:?}")))?;
        let n = s.x.len();
        let naive: Vec<f64> = (0..n).map(|t| rho(&f.formula, &s, t, n)).collect();
        for optimize in [false, true] {
            let p = lower_formula(&f, optimize);
            p.validate().map_err(|e| TestCaseError::fail(e.to_string()))?;
            let trace = if p.inputs.is_empty() { Trace::empty_columns(n) } else {
                Trace::from_lookup(&p, |name| column(&s, name)).map_err(|e| TestCaseError::fail(e.to_string()))?
            };
            let got = evaluate(&p, &trace).remove(0);
            for t in 0..n {
                prop_assert!(same(got[t], naive[t]), "{src}\noptimize={optimize} t={t}: got {} naive {}\n{p}", got[t], naive[t]);
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, .. ProptestConfig::default() })]

    /// A trace whose finiteness checks are left to the kernels (`Trace::deferred`) gives
    /// the same signals as a checked one, and a NaN or ±∞ anywhere gives exactly the
    /// error `Trace::new` reports, whichever kernel reads the column.
    #[test]
    fn deferred_checks_report_what_trace_new_reports(
        src in formula(),
        s in sig(),
        bad in proptest::option::of((0usize..5, 0usize..12, prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)])),
    ) {
        let f = compile_formula(&src, &signals(), None).unwrap();
        let p = lower_formula(&f, true);
        if p.inputs.is_empty() { return Ok(()); }
        let mut s = s;
        if let Some((col, k, v)) = bad {
            let c = [&mut s.x, &mut s.y, &mut s.v0, &mut s.v1, &mut s.b][col].as_mut_slice();
            let k = k % c.len();
            c[k] = v;
        }
        let checked = Trace::from_lookup(&p, |name| column(&s, name)).map(|t| evaluate(&p, &t));
        let deferred = Trace::from_lookup_deferred(&p, |name| column(&s, name)).and_then(|t| try_evaluate(&p, &t));
        match (checked, deferred) {
            (Ok(a), Ok(b)) => {
                for (x, y) in a[0].iter().zip(&b[0]) {
                    prop_assert!(same(*x, *y), "{src}: {a:?} vs {b:?}\n{p}");
                }
            }
            // (Compared as text: a NaN value is not equal to itself.)
            (Err(a), Err(b)) => prop_assert_eq!(a.to_string(), b.to_string(), "{}\n{}", src, p),
            (a, b) => prop_assert!(false, "{src}: checked {a:?}, deferred {b:?}\n{p}"),
        }
    }

}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, .. ProptestConfig::default() })]

    /// On long signals (many tiles of the window kernels) the offline signal equals the
    /// online monitor's, which computes every window with its own kernels.
    #[test]
    fn long_signals_offline_equals_monitor(src in formula(), seed in any::<u64>(), n in 2000usize..7000) {
        let f = compile_formula(&src, &signals(), None).unwrap();
        let p = lower_formula(&f, true);
        if p.inputs.is_empty() { return Ok(()); }
        let mut state = seed;
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 33) % 24) as f64 / 4.0 - 3.0
        };
        let mut col = |bool01: bool| -> Vec<f64> {
            (0..n).map(|_| { let v = next(); if bool01 { f64::from(v > 0.0) } else { v } }).collect()
        };
        let s = Sig { x: col(false), y: col(false), v0: col(false), v1: col(false), b: col(true) };
        let trace = Trace::from_lookup_deferred(&p, |name| column(&s, name)).unwrap();
        let offline = try_evaluate(&p, &trace).unwrap().remove(0);
        let cols: Vec<&[f64]> = p.inputs.iter().map(|i| column(&s, &i.name).unwrap()).collect();
        let mut m = stlc_runtime::Monitor::new(p.clone());
        for start in (0..n).step_by(1000) {
            let part: Vec<&[f64]> = cols.iter().map(|c| &c[start..(start + 1000).min(n)]).collect();
            m.push_many(&part).unwrap();
        }
        m.finish();
        let online = m.current(0);
        for k in 0..n {
            prop_assert!(same(online[k], offline[k]), "{src}\nk={k}: monitor {} offline {}\n{p}", online[k], offline[k]);
        }
    }
}

#[test]
fn window_fusion_and_sharing() {
    let f = compile_formula(
        "always[0,5] (always[2,3] (x > 0)) && eventually (x > 0)",
        &signals(),
        None,
    )
    .unwrap();
    let p = lower_formula(&f, true);
    let text = p.to_string();
    assert!(text.contains("always[2, 8]"), "{text}");
    // `x > 0` is computed once.
    assert_eq!(text.matches("input x").count(), 1, "{text}");
    let f = compile_formula("!!(x > 1) && !(always (y < 2))", &signals(), None).unwrap();
    let text = lower_formula(&f, true).to_string();
    assert!(
        !text.contains("neg"),
        "negation pushed to the predicates:\n{text}"
    );
}

#[test]
fn paper_tasks_lower_and_share_subformulas() {
    for name in [
        "door",
        "panda_reach",
        "pick_place",
        "frozenlake4x4",
        "frozenlake8x8",
    ] {
        let path = format!("{}/../tasks/{name}.task", env!("CARGO_MANIFEST_DIR"));
        let (_, out) = stlc_compiler::check_path(std::path::Path::new(&path)).unwrap();
        let task = out.task.expect("checks");
        let p = lower_task(&task, true);
        p.validate().unwrap();
        assert_eq!(p.roots.len(), task.specs.len());
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1500, .. ProptestConfig::default() })]

    /// p_t = ρ(φ, τ[0..=t], 0): the incremental computation equals evaluating every
    /// prefix offline.
    #[test]
    fn prefix_robustness_equals_offline_on_every_prefix(src in formula(), s in sig()) {
        let f = compile_formula(&src, &signals(), None).unwrap();
        let n = s.x.len();
        let p = lower_formula(&f, true);
        let full = if p.inputs.is_empty() { Trace::empty_columns(n) } else { Trace::from_lookup(&p, |name| column(&s, name)).unwrap() };
        let got = if p.inputs.is_empty() {
            // No inputs: the prefix values are those of a constant formula.
            (0..n).map(|t| evaluate(&p, &Trace::empty_columns(t + 1))[0][0]).collect::<Vec<_>>()
        } else {
            stlc_runtime::prefix_robustness(&p, &full).remove(0)
        };
        for t in 0..n {
            let cut = Sig { x: s.x[..=t].to_vec(), y: s.y[..=t].to_vec(), v0: s.v0[..=t].to_vec(), v1: s.v1[..=t].to_vec(), b: s.b[..=t].to_vec() };
            let expect = rho(&f.formula, &cut, 0, t + 1);
            prop_assert!(same(got[t], expect), "{src}\nt={t}: prefix {} naive {}\n{p}", got[t], expect);
        }
    }

    /// The online monitor, fed in random chunks, ends with the offline signal, and every
    /// value it declared final was already the offline value of the whole trace.
    #[test]
    fn monitor_matches_offline(src in formula(), s in sig(), chunk in 1usize..5) {
        let f = compile_formula(&src, &signals(), None).unwrap();
        let n = s.x.len();
        let p = lower_formula(&f, true);
        if p.inputs.is_empty() { return Ok(()); }
        let full = Trace::from_lookup(&p, |name| column(&s, name)).unwrap();
        let offline = evaluate(&p, &full).remove(0);
        let cols: Vec<&[f64]> = p.inputs.iter().map(|i| column(&s, &i.name).unwrap()).collect();
        let mut m = stlc_runtime::Monitor::new(p.clone());
        let mut verdicts = Vec::new();
        let mut t = 0;
        while t < n {
            let e = (t + chunk).min(n);
            let part: Vec<&[f64]> = cols.iter().map(|c| &c[t..e]).collect();
            m.push_many(&part).unwrap();
            verdicts.extend(m.verdicts(0));
            t = e;
        }
        for (k, v) in verdicts.iter().enumerate() {
            prop_assert!(same(*v, offline[k]), "{src}\nverdict {k}: {v} offline {}", offline[k]);
        }
        m.finish();
        verdicts.extend(m.verdicts(0));
        prop_assert_eq!(verdicts.len(), n);
        for k in 0..n {
            prop_assert!(same(m.current(0)[k], offline[k]), "{src}\nk={k}: monitor {} offline {}\n{p}", m.current(0)[k], offline[k]);
            prop_assert!(same(verdicts[k], offline[k]));
        }
    }
}

/// A long stream: the monitor forgets settled samples (bounded memory) and still
/// reports exactly the offline values, in order.
#[test]
fn long_stream_monitor_forgets_and_stays_exact() {
    let f = compile_formula(
        "always[2,30] (x > -1 -> once[0,7] (y > 0)) && eventually[0,5] (x < y)",
        &signals(),
        None,
    )
    .unwrap();
    let p = lower_formula(&f, true);
    let n = 300_000;
    let mut seed = 7u64;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 33) % 1000) as f64 / 250.0 - 2.0
    };
    let x: Vec<f64> = (0..n).map(|_| next()).collect();
    let y: Vec<f64> = (0..n).map(|_| next()).collect();
    let cols: Vec<&[f64]> = p
        .inputs
        .iter()
        .map(|i| {
            if i.name == "x" {
                x.as_slice()
            } else {
                y.as_slice()
            }
        })
        .collect();
    let offline = evaluate(&p, &Trace::new(&p, cols.clone()).unwrap()).remove(0);
    let mut m = stlc_runtime::Monitor::new(p.clone());
    let mut got = Vec::new();
    for (k, start) in (0..n).step_by(997).enumerate() {
        let end = (start + 997).min(n);
        let part: Vec<&[f64]> = cols.iter().map(|c| &c[start..end]).collect();
        m.push_many(&part).unwrap();
        if k % 7 == 0 {
            got.extend(m.verdicts(0));
        }
    }
    m.finish();
    got.extend(m.verdicts(0));
    assert!(m.offset() > 0, "the monitor kept the whole stream");
    assert_eq!(got.len(), n);
    assert_eq!(got, offline);
}

// ---------------------------------------------------------------- explanations, timestamps

fn trace_of<'a>(p: &stlc_runtime::Program, s: &'a Sig, n: usize) -> Trace<'a> {
    if p.inputs.is_empty() {
        Trace::empty_columns(n)
    } else {
        Trace::from_lookup(p, |name| column(s, name)).unwrap()
    }
}

/// The explanation's invariant, checked against evaluators that know nothing of it: the
/// critical node's value at the critical sample, computed on its own by the optimised
/// evaluator (`evaluate` of a program whose only root is that node), is the spec's
/// robustness from the naive evaluator, exactly (negated once per negation crossed).
fn check_explanation(
    src: &str,
    p: &stlc_runtime::Program,
    trace: &Trace<'_>,
    clock: &stlc_runtime::Clock<'_>,
    naive0: f64,
) -> Result<(), TestCaseError> {
    use stlc_runtime::explain::{comparison, margin, Cause};
    let (ex, nodes) =
        stlc_runtime::explain(p, trace, clock).map_err(|e| TestCaseError::fail(e.to_string()))?;
    prop_assert_eq!(ex.len(), 1);
    let e = &ex[0];
    prop_assert!(
        same(e.robustness, naive0),
        "{src}: explained {} naive {naive0}\n{p}",
        e.robustness
    );
    prop_assert_eq!(e.path[0].node, p.roots[0].node);
    prop_assert_eq!(e.path[0].sample, 0);
    let crit = e.critical();
    let alone = stlc_runtime::Program {
        roots: vec![stlc_runtime::Root {
            name: "critical".into(),
            node: crit.node,
        }],
        ..p.clone()
    };
    let v = match clock {
        stlc_runtime::Clock::Samples(_) => evaluate(&alone, trace).remove(0)[crit.sample],
        stlc_runtime::Clock::Times(_) => stlc_runtime::evaluate_clocked(&alone, trace, clock)
            .unwrap()
            .remove(0)[crit.sample],
    };
    prop_assert!(
        same(v, crit.value),
        "{src}: critical node {} at {}: {v} vs {}\n{p}",
        crit.node,
        crit.sample,
        crit.value
    );
    let signed = if e.negated { -v } else { v };
    match e.cause {
        Cause::Predicate => prop_assert!(
            same(signed, naive0),
            "{src}: critical {signed}, robustness {naive0}\npath {:?}\n{p}",
            e.path
        ),
        Cause::EmptyWindow => prop_assert!(
            naive0.is_infinite() && same(signed, naive0),
            "{src}: empty window but ρ = {naive0}"
        ),
    }
    if let (Cause::Predicate, Some(c)) = (e.cause, comparison(p, &nodes, crit.node, crit.sample)) {
        if c.rhs.is_some() && matches!(p.nodes[crit.node as usize], stlc_runtime::Op::Sub(..)) {
            prop_assert!(same(margin(&c), v), "{src}: sides {c:?} vs {v}");
        }
    }
    // Along the path each value is the one above it (negated under a `not`).
    for w in e.path.windows(2) {
        let flip = matches!(p.nodes[w[0].node as usize], stlc_runtime::Op::Neg(_));
        prop_assert!(
            same(if flip { -w[1].value } else { w[1].value }, w[0].value),
            "{src}: path {:?}",
            e.path
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, .. ProptestConfig::default() })]

    #[test]
    fn explanations_name_a_predicate_whose_value_is_the_robustness(src in formula(), s in sig()) {
        let f = compile_formula(&src, &signals(), None).unwrap();
        let n = s.x.len();
        let naive0 = rho(&f.formula, &s, 0, n);
        for optimize in [true, false] {
            let p = lower_formula(&f, optimize);
            let trace = trace_of(&p, &s, n);
            check_explanation(&src, &p, &trace, &stlc_runtime::Clock::Samples(n), naive0)?;
        }
    }

    /// Timestamps `t₀ + k·dt` give exactly the sample semantics.
    #[test]
    fn regular_timestamps_are_the_sample_semantics(
        src in formula(),
        s in sig(),
        dt in prop_oneof![Just(0.1), Just(0.02), Just(1.0), Just(1.0 / 3.0)],
        t0 in prop_oneof![Just(0.0), Just(-2.5), Just(1e4)],
    ) {
        let f = compile_formula(&src, &signals(), None).unwrap();
        let n = s.x.len();
        let p = lower_formula(&f, true);
        let trace = trace_of(&p, &s, n);
        let times: Vec<f64> = (0..n).map(|k| t0 + k as f64 * dt).collect();
        let tl = stlc_runtime::Timeline::new(&times, dt, n).unwrap();
        let timed = stlc_runtime::evaluate_clocked(&p, &trace, &stlc_runtime::Clock::Times(&tl)).unwrap().remove(0);
        let plain = evaluate(&p, &trace).remove(0);
        for t in 0..n {
            prop_assert!(same(timed[t], plain[t]), "{src}\nt={t}: timed {} samples {}\n{p}", timed[t], plain[t]);
        }
    }

    /// Irregular timestamps: the clocked evaluator, the naive evaluator reading windows
    /// by time, and the explanation agree. (Formulas that count samples, `next`/`prev`
    /// and untils from a bound above 0, are refused with timestamps and skipped here.)
    #[test]
    fn irregular_timestamps_match_the_naive_time_semantics(
        src in formula(),
        s in sig(),
        gaps in proptest::collection::vec(prop_oneof![Just(0.25), Just(0.5), Just(1.0), Just(1.75), Just(3.0)], 12),
    ) {
        let f = compile_formula(&src, &signals(), None).unwrap();
        if stlc_compiler::explain::timestamps_unsupported(&f.formula).is_some() {
            return Ok(());
        }
        let n = s.x.len();
        let mut ticks = vec![0.0];
        for g in &gaps[..n - 1] {
            ticks.push(ticks.last().unwrap() + g);
        }
        TICKS.with(|c| *c.borrow_mut() = Some(ticks.clone()));
        let naive: Vec<f64> = (0..n).map(|t| rho(&f.formula, &s, t, n)).collect();
        TICKS.with(|c| *c.borrow_mut() = None);
        let tl = stlc_runtime::Timeline::new(&ticks, 1.0, n).unwrap();
        let clock = stlc_runtime::Clock::Times(&tl);
        for optimize in [true, false] {
            let p = if optimize { stlc_compiler::ir::lower_formula_for_timestamps(&f) } else { lower_formula(&f, false) };
            let trace = trace_of(&p, &s, n);
            let got = stlc_runtime::evaluate_clocked(&p, &trace, &clock).unwrap().remove(0);
            for t in 0..n {
                prop_assert!(same(got[t], naive[t]), "{src}\nticks {ticks:?}\noptimize={optimize} t={t}: got {} naive {}\n{p}", got[t], naive[t]);
            }
            check_explanation(&src, &p, &trace, &clock, naive[0])?;
        }
    }
}
