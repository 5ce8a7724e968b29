//! Quick timing of the window kernels: `cargo run --release -p stlc-runtime --example window_speed`.
use std::time::Instant;
use stlc_runtime::kernels::{future_window, MinAgg};

fn main() {
    let n = 1_000_000;
    let mut seed = 1u64;
    let x: Vec<f64> = (0..n)
        .map(|_| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 33) as f64
        })
        .collect();
    let mut out = vec![0.0; n];
    for w in [11u64, 21, 51, 101, 1001] {
        let mut best = f64::INFINITY;
        for _ in 0..20 {
            let t = Instant::now();
            future_window::<MinAgg, _>(x.as_slice(), 0, Some(w - 1), &mut out);
            best = best.min(t.elapsed().as_secs_f64());
        }
        println!("w = {w:5}: {:.0} M samples/s", n as f64 / best / 1e6);
    }
}
