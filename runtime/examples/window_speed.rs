//! Quick timing of the window kernels at N = 1e6:
//! `taskset -c 0 cargo run --release -p stlc-runtime --example window_speed`.
//!
//! `future_window` is van Herk / Gil-Werman (two passes, any width); `window_diff` is
//! what the evaluator runs for bounded future windows over a predicate (doubling passes
//! in cache-sized tiles, reach up to 1024), here over `x − 0.1` and, for formula (b) of
//! docs/performance.md, `F[0,50] G[0,20] (y − x)`.
use std::time::Instant;
use stlc_runtime::kernels::{future_window, window_diff, Diff, MaxAgg, MinAgg, Side};

fn signal(mut seed: u64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|_| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 33) as f64
        })
        .collect()
}

fn best(mut f: impl FnMut()) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..20 {
        let t = Instant::now();
        f();
        best = best.min(t.elapsed().as_secs_f64());
    }
    best
}

fn main() {
    let n = 1_000_000;
    let x = signal(1, n);
    let y = signal(2, n);
    let mps = |t: f64| n as f64 / t / 1e6;
    let mut out = vec![0.0; n];
    let mut appended = Vec::with_capacity(n);
    let mut scratch = Vec::new();
    for w in [11u64, 21, 51, 101, 1001, 10_001] {
        let van_herk = best(|| future_window::<MinAgg, _>(x.as_slice(), 0, Some(w - 1), &mut out));
        let pred = Diff {
            a: Side::Slice(&x),
            b: Side::Scalar(0.1),
            check: [true, false],
        };
        let doubling = if w <= 1025 {
            format!(
                "{:5.0} M samples/s",
                mps(best(|| {
                    appended.clear();
                    window_diff::<MinAgg, MinAgg>(
                        pred,
                        n,
                        None,
                        (0, w - 1),
                        &mut appended,
                        &mut scratch,
                    );
                }))
            )
        } else {
            "    (van Herk)".into()
        };
        println!(
            "w = {w:6}: future_window {:5.0} M samples/s, window_diff {doubling}",
            mps(van_herk)
        );
    }
    let pred = Diff {
        a: Side::Slice(&y),
        b: Side::Slice(&x),
        check: [true, true],
    };
    let chained = best(|| {
        appended.clear();
        window_diff::<MaxAgg, MinAgg>(pred, n, Some((0, 20)), (0, 50), &mut appended, &mut scratch);
    });
    println!(
        "F[0,50] G[0,20] (y - x), checking x and y: {:.0} M samples/s",
        mps(chained)
    );
}
