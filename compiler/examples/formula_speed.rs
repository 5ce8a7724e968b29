//! Timing of the benchmark's formulas (docs/performance.md) at N = 1e6, in Rust:
//! `taskset -c 0 cargo run --release -p stlc-compiler --example formula_speed [a b c d]`.
//!
//! validate: `Trace::from_lookup` (the NaN/±∞ pass); evaluate: `evaluate` on a checked
//! trace; both: the two; deferred: `Trace::from_lookup_deferred` + `try_evaluate` (what
//! the Python module runs). Best of 30 runs each; the result is freed after each run,
//! as when numpy frees it.
use std::time::Instant;

use stlc_compiler::{compile_formula, ir, types::Ty};
use stlc_runtime::{evaluate, try_evaluate, Trace};

const FORMULAS: &[(&str, &str)] = &[
    ("a", "always[0,100](x > 0.1)"),
    ("b", "eventually[0,50](always[0,20](x < y))"),
    ("c", "(x > 0) until[0,100] (y > 0.5)"),
    ("d", "always(eventually[0,10](x > 0.2))"),
];

fn signal(mut seed: u64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|_| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 2.0
        })
        .collect()
}

fn best(runs: usize, mut f: impl FnMut()) -> f64 {
    let mut b = f64::INFINITY;
    for _ in 0..runs {
        let t = Instant::now();
        f();
        b = b.min(t.elapsed().as_secs_f64());
    }
    b
}

fn main() {
    let n = 1_000_000;
    let x = signal(1, n);
    let y = signal(2, n);
    let names = vec![("x".to_string(), Ty::Scalar), ("y".to_string(), Ty::Scalar)];
    let wanted: Vec<String> = std::env::args().skip(1).collect();
    let mps = |t: f64| n as f64 / t / 1e6;
    for (key, src) in FORMULAS {
        if !wanted.is_empty() && !wanted.iter().any(|w| w == key) {
            continue;
        }
        let adhoc = compile_formula(src, &names, Some(1.0)).expect("compiles");
        let program = ir::lower_formula(&adhoc, true);
        let cols = |name: &str| match name {
            "x" => Some(x.as_slice()),
            "y" => Some(y.as_slice()),
            _ => None,
        };
        let t_trace = best(30, || {
            std::hint::black_box(Trace::from_lookup(&program, cols).unwrap());
        });
        let trace = Trace::from_lookup(&program, cols).unwrap();
        // The result dropped each time (as when handed to numpy and freed).
        let t_eval = best(30, || {
            std::hint::black_box(evaluate(&program, &trace));
        });
        let t_all = best(30, || {
            let trace = Trace::from_lookup(&program, cols).unwrap();
            std::hint::black_box(evaluate(&program, &trace));
        });
        let t_deferred = best(30, || {
            let trace = Trace::from_lookup_deferred(&program, cols).unwrap();
            std::hint::black_box(try_evaluate(&program, &trace).unwrap());
        });
        println!(
            "({key}) validate {:7.1} M/s  evaluate {:6.1} M/s  both {:6.1} M/s  deferred {:6.1} M/s",
            mps(t_trace),
            mps(t_eval),
            mps(t_all),
            mps(t_deferred)
        );
    }
}
