//! `stlc check` speed on a generated 10 000-line task file (a benchmark, not a test):
//! `cargo bench -p stlc-compiler --bench check`. Prints the processing time (lex, parse,
//! check) as minimum and median over repeated runs; the target is under 50 ms.

use std::time::Instant;

/// A task that looks like the paper's, scaled up: per group of 8 lines a comment, two
/// signals (one vector), a short spec, a long spec with intervals in samples and seconds,
/// and a blank line. About 40 bytes per line, like the hand-written tasks in `tasks/`.
fn generate(lines: usize) -> String {
    let mut s = String::from(
        "task big {\n  env robosuite \"Door\" { horizon = 500, control_freq = 20 }\n  signal hinge: scalar = obs.hinge_qpos\n  signal to_handle: vec3 = obs.handle_to_eef_pos\n",
    );
    let mut n = 4;
    let mut i = 0;
    while n + 8 < lines - 4 {
        let k = i % 9 + 1;
        s.push_str(&format!(
            "  // group {i}\n  signal d{i}: scalar = norm(to_handle) * {k}\n  signal v{i}: vec3 = to_handle * 0.{k}\n  spec reach{i} = eventually (d{i} < 0.2)\n  spec open{i} = eventually[0, 2.5s] (hinge >= 0.3)\n  spec keep{i} = always[0, 40] (norm(v{i}) < 0.{k} || hinge > {k})\n  spec fast{i} = always (first_time(d{i} < 0.05) <= 50)\n\n"
        ));
        n += 8;
        i += 1;
    }
    s.push_str("  demos { count = 5 }\n  reward { model = mlp[16, 16] }\n  learn { algo = tqc, timesteps = 5e6 }\n}\n");
    s
}

/// A worst case: every other line a long formula (about 76 bytes per line).
fn generate_dense(lines: usize) -> String {
    let mut s = String::from(
        "task big {\n  env robosuite \"Door\" { horizon = 500, control_freq = 20 }\n  signal hinge: scalar = obs.hinge_qpos\n  signal to_handle: vec3 = obs.handle_to_eef_pos\n",
    );
    let mut n = 4;
    let mut i = 0;
    while n < lines - 6 {
        n += 2;
        s.push_str(&format!(
            "  signal s{i}: scalar = norm(to_handle) * {k} + hinge\n  spec p{i} = eventually[0, 2.5s] (s{i} >= 0.3) && always[0, 40] (norm(to_handle) < 0.{k} || hinge > {k})\n",
            k = i % 9 + 1
        ));
        i += 1;
    }
    s.push_str("  demos { count = 5 }\n  reward { model = mlp[16, 16] }\n  learn { algo = tqc, timesteps = 5e6 }\n}\n");
    s
}

fn main() {
    bench("typical", &generate(10_000));
    bench("dense", &generate_dense(10_000));
}

fn bench(kind: &str, src: &str) {
    let src = src.to_string();
    let lines = src.lines().count();
    let out = stlc_compiler::check_source(&src, None);
    assert!(!out.has_errors(), "generated task must check clean");
    // STLC_BENCH_ITERS=1 for instruction counting under callgrind.
    let iters: usize = std::env::var("STLC_BENCH_ITERS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(30);
    let mut times = Vec::new();
    for _ in 0..iters {
        let t = Instant::now();
        let out = stlc_compiler::check_source(&src, None);
        times.push(t.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(out);
    }
    times.sort_by(f64::total_cmp);
    let phase = |f: &dyn Fn()| {
        let mut v: Vec<f64> = (0..iters.div_ceil(2))
            .map(|_| {
                let t = Instant::now();
                f();
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let lex = phase(&|| {
        std::hint::black_box(stlc_grammar::lexer::lex(&src));
    });
    let parse = phase(&|| {
        std::hint::black_box(stlc_grammar::parse_file(&src));
    });
    println!(
        "{kind}:   phases (median): lex {lex:.2} ms, lex+parse {parse:.2} ms, check {:.2} ms",
        times[times.len() / 2] - parse
    );
    println!(
        "{kind}: check of a {lines}-line task ({} KiB, {} tokens): min {:.2} ms, median {:.2} ms, max {:.2} ms (target < 50 ms)",
        src.len() / 1024,
        stlc_grammar::lexer::lex(&src).0.len(),
        times[0],
        times[times.len() / 2],
        times[times.len() - 1]
    );
}
