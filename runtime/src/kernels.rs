//! O(N) kernels over contiguous f64 buffers: sliding min/max whatever the window width
//! (van Herk / Gil-Werman), prefix and suffix scans, and the strict until/since.
//!
//! Inputs never contain NaN (the evaluators reject them, and what a kernel computes from
//! a not-yet-checked NaN of a deferred trace is discarded), so `min`/`max` are plain
//! comparisons; ±∞ are ordinary values (and differences of them go through
//! [`crate::arith`], so none becomes NaN).

use crate::arith;

/// Where a kernel reads its input: a buffer, or a pointwise expression over buffers
/// (so `G[0,100](x > 0.1)` reads `x` and subtracts on the fly instead of writing
/// `x − 0.1` to memory first).
pub trait Source: Copy {
    fn len(&self) -> usize;
    fn at(&self, i: usize) -> f64;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl Source for &[f64] {
    #[inline(always)]
    fn len(&self) -> usize {
        <[f64]>::len(self)
    }
    #[inline(always)]
    fn at(&self, i: usize) -> f64 {
        self[i]
    }
}

/// A source computed by a closure; the closure is monomorphised into the kernel.
#[derive(Clone, Copy)]
pub struct FnSource<F: Fn(usize) -> f64 + Copy>(pub F, pub usize);

impl<F: Fn(usize) -> f64 + Copy> Source for FnSource<F> {
    #[inline(always)]
    fn len(&self) -> usize {
        self.1
    }
    #[inline(always)]
    fn at(&self, i: usize) -> f64 {
        (self.0)(i)
    }
}

/// `inner` seen from `start` on, for `len` samples.
#[derive(Clone, Copy)]
struct Offset<S: Source> {
    inner: S,
    start: usize,
    len: usize,
}

impl<S: Source> Source for Offset<S> {
    #[inline(always)]
    fn len(&self) -> usize {
        self.len
    }
    #[inline(always)]
    fn at(&self, i: usize) -> f64 {
        self.inner.at(self.start + i)
    }
}

/// One side of a difference: a buffer or a constant.
#[derive(Clone, Copy)]
pub enum Side<'a> {
    Slice(&'a [f64]),
    Scalar(f64),
}

/// A min or a max, with its identity (the value of an empty window).
pub trait Agg {
    const ID: f64;
    fn op(a: f64, b: f64) -> f64;
}

pub struct MinAgg;
pub struct MaxAgg;

impl Agg for MinAgg {
    const ID: f64 = f64::INFINITY;
    #[inline(always)]
    fn op(a: f64, b: f64) -> f64 {
        if b < a {
            b
        } else {
            a
        }
    }
}

impl Agg for MaxAgg {
    const ID: f64 = f64::NEG_INFINITY;
    #[inline(always)]
    fn op(a: f64, b: f64) -> f64 {
        if b > a {
            b
        } else {
            a
        }
    }
}

/// `out[s] = agg x[s .. min(s + w, n)]` for w ≥ 1.
///
/// van Herk / Gil-Werman: in blocks of w samples, `h` is the suffix aggregate within a
/// block and `g` the prefix aggregate; a window starting at s covers the tail of s's
/// block and the head of the next, so `out[s] = op(h[s], g[s + w − 1])`. Two passes: a
/// backward one writes `h` into `out`, a forward one keeps `g` as a running value.
pub fn sliding_forward<A: Agg, S: Source>(x: S, w: usize, out: &mut [f64]) {
    let n = x.len();
    debug_assert_eq!(out.len(), n);
    if n == 0 {
        return;
    }
    let w = w.max(1);
    if w >= n {
        suffix_scan::<A, _>(x, out);
        return;
    }
    // Cache blocking: the outputs of a tile of T samples read T + w − 1 inputs, so run
    // the two passes tile by tile in a scratch buffer that stays in cache. Memory then
    // sees one read of the input and one write of the output instead of two of each.
    const TILE: usize = 4096;
    if n > 2 * TILE && w <= TILE {
        let mut scratch = vec![0.0; TILE + w - 1];
        let mut s0 = 0;
        while s0 < n {
            let len = (TILE + w - 1).min(n - s0);
            let tile = Offset {
                inner: x,
                start: s0,
                len,
            };
            sliding_forward_untiled::<A, _>(tile, w, &mut scratch[..len]);
            let take = TILE.min(n - s0);
            out[s0..s0 + take].copy_from_slice(&scratch[..take]);
            s0 += take;
        }
        return;
    }
    sliding_forward_untiled::<A, _>(x, w, out);
}

/// [`sliding_forward`] in one piece, for 1 ≤ w < n.
fn sliding_forward_untiled<A: Agg, S: Source>(x: S, w: usize, out: &mut [f64]) {
    let n = x.len();
    if w >= n {
        suffix_scan::<A, _>(x, out);
        return;
    }
    // Backward: suffix within each block.
    let mut s = n;
    while s > 0 {
        let block_start = ((s - 1) / w) * w;
        let mut acc = A::ID;
        for i in (block_start..s).rev() {
            acc = A::op(acc, x.at(i));
            out[i] = acc;
        }
        s = block_start;
    }
    // Forward, block by block: the window of s = b + k (0 < k < w) ends at
    // e = b + w + k − 1, inside the next block, whose prefix aggregate `g` grows by one
    // sample per step. No division in the loop: it is the hot path of every window.
    let mut b = 0;
    while b < n {
        let next = b + w;
        if next < n {
            let mut g = A::ID;
            for k in 1..w.min(n - b) {
                let e = next + k - 1;
                if e < n {
                    g = A::op(g, x.at(e));
                }
                out[b + k] = A::op(out[b + k], g);
            }
        }
        b = next;
    }
}

/// `out[t] = agg x[max(0, t − w + 1) ..= t]` for w ≥ 1: the past mirror.
pub fn sliding_backward<A: Agg>(x: &[f64], w: usize, out: &mut [f64]) {
    let n = x.len();
    debug_assert_eq!(out.len(), n);
    if n == 0 {
        return;
    }
    let w = w.max(1);
    if w >= n {
        prefix_scan::<A>(x, out);
        return;
    }
    // Forward: prefix within each block.
    let mut i = 0;
    while i < n {
        let end = (i + w).min(n);
        let mut acc = A::ID;
        for k in i..end {
            acc = A::op(acc, x[k]);
            out[k] = acc;
        }
        i = end;
    }
    // Backward, block by block: the window of t = b + w − 1 − k (0 < k < w, b a block
    // start) begins at t − w + 1 = b − k, inside the previous block, whose suffix
    // aggregate `h` grows by one sample per step.
    let mut b = w;
    while b < n {
        let mut h = A::ID;
        for k in 1..w {
            let t = b + w - 1 - k;
            h = A::op(h, x[b - k]);
            if t < n {
                out[t] = A::op(out[t], h);
            }
        }
        b += w;
    }
}

/// `out[s] = agg x[s ..]`.
pub fn suffix_scan<A: Agg, S: Source>(x: S, out: &mut [f64]) {
    let mut acc = A::ID;
    for i in (0..x.len()).rev() {
        acc = A::op(acc, x.at(i));
        out[i] = acc;
    }
}

/// `out[t] = agg x[..= t]`.
pub fn prefix_scan<A: Agg>(x: &[f64], out: &mut [f64]) {
    let mut acc = A::ID;
    for (o, &v) in out.iter_mut().zip(x) {
        acc = A::op(acc, v);
        *o = acc;
    }
}

/// Future window `[lo, hi]` (hi = None: unbounded), clipped at the end:
/// `out[t] = agg x[t+lo ..= min(t+hi, n−1)]`, the identity when that is empty.
pub fn future_window<A: Agg, S: Source>(x: S, lo: u64, hi: Option<u64>, out: &mut [f64]) {
    let n = x.len();
    let lo = usize::try_from(lo).unwrap_or(usize::MAX);
    if lo >= n {
        out.fill(A::ID);
        return;
    }
    match hi {
        Some(hi) => {
            let w = usize::try_from(hi)
                .unwrap_or(usize::MAX)
                .saturating_sub(lo)
                .saturating_add(1);
            sliding_forward::<A, _>(x, w, out);
        }
        None => suffix_scan::<A, _>(x, out),
    }
    if lo > 0 {
        out.copy_within(lo.., 0);
        out[n - lo..].fill(A::ID);
    }
}

/// `out = outer(inner(x))` for two bounded future windows (`G[a,b] F[c,d] φ` and the
/// like), tile by tile: the inner window's values for a tile and the lookahead the outer
/// one needs stay in cache, so memory sees one read of x and one write of out.
pub fn chained_future<A2: Agg, A1: Agg, S: Source>(
    x: S,
    inner: (u64, u64),
    outer: (u64, u64),
    out: &mut [f64],
) {
    const TILE: usize = 4096;
    let n = x.len();
    let (lo2, hi2) = inner;
    let (lo1, hi1) = outer;
    let reach = usize::try_from(hi1.saturating_add(hi2)).unwrap_or(usize::MAX);
    if reach > TILE || n <= 2 * TILE {
        let mut tmp = vec![0.0; n];
        future_window::<A2, _>(x, lo2, Some(hi2), &mut tmp);
        future_window::<A1, _>(tmp.as_slice(), lo1, Some(hi1), out);
        return;
    }
    let cap = TILE + reach + 1;
    let mut mid = vec![0.0; cap];
    let mut top = vec![0.0; cap];
    let mut s0 = 0;
    while s0 < n {
        // Outputs [s0, s0 + TILE) read inner values up to s0 + TILE + hi1, which read x up
        // to s0 + TILE + hi1 + hi2: inside the tile, so only the true end clips.
        let len = cap.min(n - s0);
        let tile = Offset {
            inner: x,
            start: s0,
            len,
        };
        future_window::<A2, _>(tile, lo2, Some(hi2), &mut mid[..len]);
        future_window::<A1, _>(&mid[..len], lo1, Some(hi1), &mut top[..len]);
        let take = TILE.min(n - s0);
        out[s0..s0 + take].copy_from_slice(&top[..take]);
        s0 += take;
    }
}

/// The predicate `a − b` of a fused window: each side a buffer (usually an input column,
/// read in place) or a constant. `check` asks for the finiteness of a buffer side to be
/// verified while it is read (an input column whose check was deferred, see
/// [`crate::Trace::deferred`]).
#[derive(Clone, Copy)]
pub struct Diff<'a> {
    pub a: Side<'a>,
    pub b: Side<'a>,
    pub check: [bool; 2],
}

impl Diff<'_> {
    /// `dst[k] = a[start + k] − b[start + k]`; false when a checked side holds a NaN or
    /// ±∞ there. Branch-free loops over slices, so they vectorise.
    fn fill(&self, start: usize, dst: &mut [f64]) -> bool {
        let end = start + dst.len();
        let finite = |s: &[f64]| s.iter().fold(true, |ok, v| ok & v.is_finite());
        let mut ok = true;
        match (self.a, self.b) {
            (Side::Slice(x), Side::Slice(y)) => {
                let (x, y) = (&x[start..end], &y[start..end]);
                for ((o, &u), &v) in dst.iter_mut().zip(x).zip(y) {
                    *o = arith::sub(u, v);
                }
                if self.check[0] {
                    ok &= finite(x);
                }
                if self.check[1] {
                    ok &= finite(y);
                }
            }
            (Side::Slice(x), Side::Scalar(c)) => {
                let x = &x[start..end];
                for (o, &u) in dst.iter_mut().zip(x) {
                    *o = arith::sub(u, c);
                }
                if self.check[0] {
                    ok &= finite(x);
                }
            }
            (Side::Scalar(c), Side::Slice(y)) => {
                let y = &y[start..end];
                for (o, &v) in dst.iter_mut().zip(y) {
                    *o = arith::sub(c, v);
                }
                if self.check[1] {
                    ok &= finite(y);
                }
            }
            (Side::Scalar(c), Side::Scalar(d)) => dst.fill(arith::sub(c, d)),
        }
        ok
    }
}

/// Outputs per tile of [`window_diff`]: its four tile buffers stay in L1/L2.
const DIFF_TILE: usize = 2048;

/// The widest reach (`hi`, or `hi₁ + hi₂` for two chained windows) [`window_diff`] takes;
/// wider windows go through [`future_window`] / [`chained_future`].
pub const DIFF_MAX_REACH: u64 = 1024;

/// `dst[i] = agg src[i .. i + w]` for `i < src.len() − w + 1`, which is returned.
///
/// Doubling: pass k turns aggregates over spans of 2ᵏ into aggregates over 2ᵏ⁺¹
/// (`m[i] = op(m[i], m[i + 2ᵏ])`), and a last pass covers w with two overlapping spans
/// (min and max are idempotent). ⌈log₂ w⌉ passes, each a branch-free loop over slices
/// that vectorises; inside a cache-resident tile this beats the two latency-bound
/// passes of van Herk / Gil-Werman for every width up to [`DIFF_MAX_REACH`].
fn doubling<A: Agg>(
    src: &[f64],
    w: usize,
    t1: &mut [f64],
    t2: &mut [f64],
    dst: &mut [f64],
) -> usize {
    fn pass<A: Agg>(src: &[f64], k: usize, dst: &mut [f64]) -> usize {
        let m = src.len() - k;
        for ((o, &u), &v) in dst[..m].iter_mut().zip(&src[..m]).zip(&src[k..]) {
            *o = A::op(u, v);
        }
        m
    }
    let len = src.len();
    debug_assert!(w >= 1 && w <= len);
    if w == 1 {
        dst[..len].copy_from_slice(src);
        return len;
    }
    let mut span = 2;
    let mut cur_len = pass::<A>(src, 1, t1);
    let (mut cur, mut other) = (t1, t2);
    while span * 2 <= w {
        cur_len = pass::<A>(&cur[..cur_len], span, other);
        span *= 2;
        std::mem::swap(&mut cur, &mut other);
    }
    if span == w {
        dst[..cur_len].copy_from_slice(&cur[..cur_len]);
        return cur_len;
    }
    pass::<A>(&cur[..cur_len], w - span, dst)
}

/// A bounded future window `[lo₁, hi₁]` over the predicate `a − b`, or over an inner
/// bounded future window `[lo₂, hi₂]` of it (`F[0,50] G[0,20] (x < y)`), appended to
/// `out`: `out` ends `n` values longer. Clipped at the trace end like
/// [`future_window`]. Requires [`window_diff_fits`].
///
/// Tile by tile: the predicate for a tile and its lookahead goes into a buffer (and the
/// checked sides' finiteness is verified as they are read), the windows are taken by
/// [`doubling`], and the tile's outputs are appended, so memory sees one read of each
/// input and one write of the output, and nothing is zero-filled. Returns false when a
/// checked side holds a NaN or ±∞ (the values appended are then meaningless).
pub fn window_diff<A1: Agg, A2: Agg>(
    pred: Diff<'_>,
    n: usize,
    inner: Option<(u64, u64)>,
    outer: (u64, u64),
    out: &mut Vec<f64>,
    scratch: &mut Vec<f64>,
) -> bool {
    debug_assert!(window_diff_fits(inner, outer));
    let (lo1, hi1) = (outer.0 as usize, outer.1 as usize);
    let (lo2, hi2) = inner.map_or((0, 0), |(l, h)| (l as usize, h as usize));
    let w1 = hi1 - lo1 + 1;
    let w2 = hi2 - lo2 + 1;
    let reach = hi1 + hi2;
    let cap = DIFF_TILE.min(n) + reach;
    // Every scratch value is written before it is read: grow it, never clear it.
    if scratch.len() < 4 * cap {
        scratch.resize(4 * cap, 0.0);
    }
    let (p, rest) = scratch.split_at_mut(cap);
    let (q, rest) = rest.split_at_mut(cap);
    let (t1, t2) = rest.split_at_mut(cap);
    out.reserve(n);
    let mut ok = true;
    let mut s0 = 0;
    while s0 < n {
        // Outputs [s0, s0 + take) read the inner window up to s0 + take − 1 + hi₁, which
        // reads the predicate up to s0 + take − 1 + hi₁ + hi₂.
        let take = DIFF_TILE.min(n - s0);
        let len = take + reach;
        let avail = len.min(n - s0);
        ok &= pred.fill(s0, &mut p[..avail]);
        let k = if inner.is_some() {
            // Past the end the predicate is the inner identity (the inner window clips),
            // and the inner values are the outer identity (the outer window clips).
            p[avail..len].fill(A2::ID);
            let m = doubling::<A2>(&p[lo2..len], w2, t1, t2, q);
            debug_assert_eq!(m, take + hi1);
            if avail < m {
                q[avail..m].fill(A1::ID);
            }
            let k = doubling::<A1>(&q[lo1..m], w1, t1, t2, p);
            out.extend_from_slice(&p[..take]);
            k
        } else {
            p[avail..len].fill(A1::ID);
            let k = doubling::<A1>(&p[lo1..len], w1, t1, t2, q);
            out.extend_from_slice(&q[..take]);
            k
        };
        debug_assert_eq!(k, take);
        s0 += take;
    }
    ok
}

/// Whether [`window_diff`] takes these windows (`lo ≤ hi`, the reach within
/// [`DIFF_MAX_REACH`]).
pub fn window_diff_fits(inner: Option<(u64, u64)>, outer: (u64, u64)) -> bool {
    let (lo2, hi2) = inner.unwrap_or((0, 0));
    lo2 <= hi2 && outer.0 <= outer.1 && hi2.saturating_add(outer.1) <= DIFF_MAX_REACH
}

/// Past window `[lo, hi]`, clipped at the start:
/// `out[t] = agg x[max(0, t−hi) ..= t−lo]`, the identity when that is empty.
pub fn past_window<A: Agg>(x: &[f64], lo: u64, hi: Option<u64>, out: &mut [f64]) {
    let n = x.len();
    let lo = usize::try_from(lo).unwrap_or(usize::MAX);
    if lo >= n {
        out.fill(A::ID);
        return;
    }
    match hi {
        Some(hi) => {
            let w = usize::try_from(hi)
                .unwrap_or(usize::MAX)
                .saturating_sub(lo)
                .saturating_add(1);
            sliding_backward::<A>(x, w, out);
        }
        None => prefix_scan::<A>(x, out),
    }
    if lo > 0 {
        out.copy_within(..n - lo, lo);
        out[..lo].fill(A::ID);
    }
}

/// Strict until with window `[0, hi]`:
/// `out[s] = max_{t' ∈ [s, s+hi]} min(ψ(t'), min_{t'' ∈ [s, t')} φ(t''))`.
///
/// Unbounded: the backward recurrence `U(s) = max(ψ(s), min(φ(s), U(s+1)))`.
/// Bounded: `φ U[0,w] ψ = min(φ U ψ, F[0,w] ψ)`, exact for min/max robustness. Proof:
/// both sides bound the left one from above. If the best t' of the unbounded until lies
/// in the window, the two untils are equal. Otherwise that value is at most the minimum
/// of φ over the whole window, so with t₁ the best ψ of the window,
/// `min(U, ψ(t₁)) ≤ min(min φ[s, t₁), ψ(t₁)) ≤ left side`. Three branch-free passes,
/// whatever w: O(N).
pub fn until(phi: &[f64], psi: &[f64], hi: Option<u64>, out: &mut [f64], scratch: &mut Vec<f64>) {
    let n = phi.len();
    let mut u = f64::NEG_INFINITY;
    for s in (0..n).rev() {
        u = MaxAgg::op(psi[s], MinAgg::op(phi[s], u));
        out[s] = u;
    }
    if let Some(w) = hi {
        if (w as u128) + 1 < n as u128 {
            scratch.clear();
            scratch.resize(n, 0.0);
            future_window::<MaxAgg, _>(psi, 0, Some(w), scratch);
            for (o, &f) in out.iter_mut().zip(scratch.iter()) {
                *o = MinAgg::op(*o, f);
            }
        }
    }
}

/// Strict since with window `[0, hi]`:
/// `out[s] = max_{t' ∈ [s−hi, s]} min(ψ(t'), min_{t'' ∈ (t', s]} φ(t''))`; the mirror
/// of [`until`]: `φ S[0,w] ψ = min(φ S ψ, O[0,w] ψ)`.
pub fn since(phi: &[f64], psi: &[f64], hi: Option<u64>, out: &mut [f64], scratch: &mut Vec<f64>) {
    let n = phi.len();
    let mut u = f64::NEG_INFINITY;
    for s in 0..n {
        u = MaxAgg::op(psi[s], MinAgg::op(phi[s], u));
        out[s] = u;
    }
    if let Some(w) = hi {
        if (w as u128) + 1 < n as u128 {
            scratch.clear();
            scratch.resize(n, 0.0);
            past_window::<MaxAgg>(psi, 0, Some(w), scratch);
            for (o, &f) in out.iter_mut().zip(scratch.iter()) {
                *o = MinAgg::op(*o, f);
            }
        }
    }
}

/// The first index with `x ≥ 0`, or +∞.
pub fn first_time(x: &[f64]) -> f64 {
    x.iter()
        .position(|&v| v >= 0.0)
        .map_or(f64::INFINITY, |k| k as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn naive_window(x: &[f64], t: usize, lo: i64, hi: i64, past: bool, min: bool) -> f64 {
        let n = x.len() as i64;
        let (a, b) = if past {
            (t as i64 - hi, t as i64 - lo)
        } else {
            (t as i64 + lo, t as i64 + hi)
        };
        let mut acc = if min {
            f64::INFINITY
        } else {
            f64::NEG_INFINITY
        };
        for k in a.max(0)..=b.min(n - 1) {
            let v = x[k as usize];
            acc = if min { acc.min(v) } else { acc.max(v) };
        }
        acc
    }

    fn naive_until(phi: &[f64], psi: &[f64], hi: usize, t: usize) -> f64 {
        let n = phi.len();
        let mut best = f64::NEG_INFINITY;
        for tp in t..=(t + hi).min(n - 1) {
            let mut m = psi[tp];
            for &p in &phi[t..tp] {
                m = m.min(p);
            }
            best = best.max(m);
        }
        best
    }

    fn naive_since(phi: &[f64], psi: &[f64], hi: usize, t: usize) -> f64 {
        let mut best = f64::NEG_INFINITY;
        for tp in t.saturating_sub(hi)..=t {
            let mut m = psi[tp];
            for &p in &phi[tp + 1..=t] {
                m = m.min(p);
            }
            best = best.max(m);
        }
        best
    }

    /// A deterministic pseudo-random signal, long enough for the tiled paths.
    fn lcg_signal(mut seed: u64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|_| {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (seed >> 33) as f64 / 1e9 - 2.0
            })
            .collect()
    }

    #[test]
    fn tiled_windows_equal_untiled() {
        // Long enough for the cache-blocked path; the untiled path is checked against
        // the naive window by the property test below.
        let x = lcg_signal(12345, 30_011);
        for w in [1, 2, 7, 100, 4095, 4096, 4097, 9000] {
            let mut tiled = vec![0.0; x.len()];
            let mut plain = vec![0.0; x.len()];
            sliding_forward::<MinAgg, _>(x.as_slice(), w, &mut tiled);
            sliding_forward_untiled::<MinAgg, _>(x.as_slice(), w, &mut plain);
            assert_eq!(tiled, plain, "min w={w}");
            sliding_forward::<MaxAgg, _>(x.as_slice(), w, &mut tiled);
            sliding_forward_untiled::<MaxAgg, _>(x.as_slice(), w, &mut plain);
            assert_eq!(tiled, plain, "max w={w}");
        }
        for w in [1, 3, 50] {
            let mut out = vec![0.0; x.len()];
            sliding_forward::<MinAgg, _>(x.as_slice(), w, &mut out);
            for t in (0..x.len()).step_by(97) {
                assert_eq!(out[t], naive_window(&x, t, 0, w as i64 - 1, false, true));
            }
        }
    }

    #[test]
    fn chained_windows_equal_two_passes() {
        let x = lcg_signal(99, 20_003);
        for (inner, outer) in [
            ((0, 20), (0, 50)),
            ((3, 9), (2, 2)),
            ((0, 0), (5, 4000)),
            ((7, 3000), (0, 1500)),
        ] {
            let mut tmp = vec![0.0; x.len()];
            let mut two = vec![0.0; x.len()];
            future_window::<MinAgg, _>(x.as_slice(), inner.0, Some(inner.1), &mut tmp);
            future_window::<MaxAgg, _>(tmp.as_slice(), outer.0, Some(outer.1), &mut two);
            let mut one = vec![0.0; x.len()];
            chained_future::<MinAgg, MaxAgg, _>(x.as_slice(), inner, outer, &mut one);
            assert_eq!(one, two, "{inner:?} {outer:?}");
        }
    }

    /// [`window_diff`] by way of the materialised predicate and [`future_window`].
    fn diff_reference(
        x: &[f64],
        y: Option<&[f64]>,
        c: f64,
        inner: Option<(u64, u64, bool)>,
        outer: (u64, u64, bool),
    ) -> Vec<f64> {
        let n = x.len();
        let p: Vec<f64> = match y {
            Some(y) => x.iter().zip(y).map(|(a, b)| a - b).collect(),
            None => x.iter().map(|a| a - c).collect(),
        };
        let window = |v: &[f64], (lo, hi, min): (u64, u64, bool)| {
            let mut out = vec![0.0; n];
            if min {
                future_window::<MinAgg, _>(v, lo, Some(hi), &mut out);
            } else {
                future_window::<MaxAgg, _>(v, lo, Some(hi), &mut out);
            }
            out
        };
        let q = match inner {
            Some(i) => window(&p, i),
            None => p,
        };
        window(&q, outer)
    }

    fn diff_kernel(
        x: &[f64],
        y: Option<&[f64]>,
        c: f64,
        inner: Option<(u64, u64, bool)>,
        outer: (u64, u64, bool),
    ) -> (Vec<f64>, bool) {
        let pred = Diff {
            a: Side::Slice(x),
            b: y.map_or(Side::Scalar(c), Side::Slice),
            check: [true, y.is_some()],
        };
        let iw = inner.map(|(lo, hi, _)| (lo, hi));
        let ow = (outer.0, outer.1);
        assert!(window_diff_fits(iw, ow));
        let n = x.len();
        // Appends to what is already there, reusing a dirty scratch buffer.
        let mut out = vec![7.0; 3];
        let mut scratch = vec![f64::NAN; 5];
        let ok = match (inner.map(|i| i.2), outer.2) {
            (None, true) => window_diff::<MinAgg, MinAgg>(pred, n, iw, ow, &mut out, &mut scratch),
            (None, false) => window_diff::<MaxAgg, MaxAgg>(pred, n, iw, ow, &mut out, &mut scratch),
            (Some(true), true) => {
                window_diff::<MinAgg, MinAgg>(pred, n, iw, ow, &mut out, &mut scratch)
            }
            (Some(true), false) => {
                window_diff::<MaxAgg, MinAgg>(pred, n, iw, ow, &mut out, &mut scratch)
            }
            (Some(false), true) => {
                window_diff::<MinAgg, MaxAgg>(pred, n, iw, ow, &mut out, &mut scratch)
            }
            (Some(false), false) => {
                window_diff::<MaxAgg, MaxAgg>(pred, n, iw, ow, &mut out, &mut scratch)
            }
        };
        assert_eq!(&out[..3], &[7.0; 3]);
        (out.split_off(3), ok)
    }

    #[test]
    fn window_diff_on_long_signals_equals_the_two_pass_windows() {
        // Lengths around the tile size, windows up to the widest reach, ±∞ among the values.
        let mut x = lcg_signal(5, 20_011);
        let y = lcg_signal(6, 20_011);
        for k in (0..x.len()).step_by(1777) {
            x[k] = if k % 2 == 0 {
                f64::INFINITY
            } else {
                f64::NEG_INFINITY
            };
        }
        let windows = [
            (None, (0, 0, true)),
            (None, (0, 100, true)),
            (None, (7, 7, false)),
            (None, (0, 1024, false)),
            (Some((0, 20, true)), (0, 50, false)),
            (Some((3, 9, false)), (2, 2, true)),
            (Some((0, 1000, true)), (0, 24, true)),
            (Some((5, 512, false)), (7, 500, false)),
            (Some((600, 600, true)), (300, 424, false)),
        ];
        for n in [1, 2, 100, 2047, 2048, 2049, 4113, 20_011] {
            let (xs, ys) = (&x[..n], &y[..n]);
            for (inner, outer) in windows {
                let expect = diff_reference(xs, Some(ys), 0.0, inner, outer);
                let (got, _) = diff_kernel(xs, Some(ys), 0.0, inner, outer);
                assert_eq!(got, expect, "n={n} {inner:?} {outer:?}");
                let expect = diff_reference(xs, None, 0.25, inner, outer);
                let (got, _) = diff_kernel(xs, None, 0.25, inner, outer);
                assert_eq!(got, expect, "n={n} {inner:?} {outer:?} (constant)");
            }
        }
    }

    #[test]
    fn window_diff_reports_non_finite_checked_values() {
        let y = lcg_signal(8, 9_000);
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for k in [0, 1, 2047, 2048, 5000, 8_999] {
                let mut x = lcg_signal(7, 9_000);
                x[k] = bad;
                let (_, ok) = diff_kernel(&x, Some(&y), 0.0, Some((0, 20, true)), (0, 50, false));
                assert!(!ok, "{bad} at {k}");
                let (_, ok) = diff_kernel(&y, Some(&x), 0.0, None, (3, 30, true));
                assert!(!ok, "{bad} at {k} (second side)");
                // An unchecked side is not looked at.
                let pred = Diff {
                    a: Side::Slice(&y),
                    b: Side::Slice(&x),
                    check: [true, false],
                };
                let mut out = Vec::new();
                let ok = window_diff::<MinAgg, MinAgg>(
                    pred,
                    x.len(),
                    None,
                    (0, 5),
                    &mut out,
                    &mut Vec::new(),
                );
                assert!(ok);
            }
        }
        let x = lcg_signal(7, 9_000);
        assert!(diff_kernel(&x, Some(&y), 0.0, None, (0, 9, true)).1);
    }

    fn signal() -> impl Strategy<Value = Vec<f64>> {
        proptest::collection::vec(
            prop_oneof![
                (-50i32..50).prop_map(|v| v as f64 / 4.0),
                Just(f64::INFINITY),
                Just(f64::NEG_INFINITY)
            ],
            1..60,
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 2000, .. ProptestConfig::default() })]
        #[test]
        fn windows_match_naive(x in signal(), lo in 0u64..8, len in 0u64..70, unbounded in any::<bool>()) {
            let hi = if unbounded { None } else { Some(lo + len) };
            let n = x.len();
            let hi_i = hi.map_or(n as i64 + 100, |h| h as i64);
            let mut out = vec![0.0; n];
            future_window::<MinAgg, _>(x.as_slice(), lo, hi, &mut out);
            for t in 0..n { prop_assert_eq!(out[t], naive_window(&x, t, lo as i64, hi_i, false, true), "F min t={}", t); }
            future_window::<MaxAgg, _>(x.as_slice(), lo, hi, &mut out);
            for t in 0..n { prop_assert_eq!(out[t], naive_window(&x, t, lo as i64, hi_i, false, false)); }
            past_window::<MinAgg>(&x, lo, hi, &mut out);
            for t in 0..n { prop_assert_eq!(out[t], naive_window(&x, t, lo as i64, hi_i, true, true), "P min t={}", t); }
            past_window::<MaxAgg>(&x, lo, hi, &mut out);
            for t in 0..n { prop_assert_eq!(out[t], naive_window(&x, t, lo as i64, hi_i, true, false)); }
        }

        #[test]
        fn window_diff_matches_the_windows(
            pair in signal().prop_flat_map(|a| { let n = a.len(); (Just(a), proptest::collection::vec((-50i32..50).prop_map(|v| v as f64 / 4.0), n)) }),
            outer in (0u64..8, 0u64..70, any::<bool>()),
            inner in proptest::option::of((0u64..8, 0u64..70, any::<bool>())),
            constant in any::<bool>(),
        ) {
            let (x, y) = pair;
            let outer = (outer.0, outer.0 + outer.1, outer.2);
            let inner = inner.map(|(lo, len, m)| (lo, lo + len, m));
            let y = (!constant).then_some(y.as_slice());
            let expect = diff_reference(&x, y, 0.5, inner, outer);
            let (got, _) = diff_kernel(&x, y, 0.5, inner, outer);
            prop_assert_eq!(got, expect);
        }

        #[test]
        fn until_and_since_match_naive(pair in signal().prop_flat_map(|a| { let n = a.len(); (Just(a), proptest::collection::vec((-50i32..50).prop_map(|v| v as f64 / 4.0), n)) }), w in 0usize..70, unbounded in any::<bool>()) {
            let (phi, psi) = pair;
            let n = phi.len();
            let hi = if unbounded { None } else { Some(w as u64) };
            let hw = if unbounded { n + 5 } else { w };
            let mut out = vec![0.0; n];
            let mut dq: Vec<f64> = Vec::new();
            until(&phi, &psi, hi, &mut out, &mut dq);
            for t in 0..n { prop_assert_eq!(out[t], naive_until(&phi, &psi, hw, t), "until t={}", t); }
            since(&phi, &psi, hi, &mut out, &mut dq);
            for t in 0..n { prop_assert_eq!(out[t], naive_since(&phi, &psi, hw, t), "since t={}", t); }
        }
    }
}
