//! O(N) kernels over contiguous f64 buffers: sliding min/max whatever the window width
//! (van Herk / Gil-Werman), prefix and suffix scans, and the strict until/since.
//!
//! Inputs never contain NaN (the evaluators reject them), so `min`/`max` are plain
//! comparisons; ±∞ are ordinary values.

use std::collections::VecDeque;

/// Where a kernel reads its input: a buffer, or a pointwise expression over buffers
/// (so `G[0,100](x > 0.1)` reads `x` and subtracts on the fly instead of writing
/// `x − 0.1` to memory first).
pub trait Source: Copy {
    fn len(&self) -> usize;
    fn at(&self, i: usize) -> f64;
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

/// One side of a difference: a buffer or a constant.
#[derive(Clone, Copy)]
pub enum Side<'a> {
    Slice(&'a [f64]),
    Scalar(f64),
}

/// `a(i) − b(i)`: a predicate. At least one side is a buffer; `len` is its length.
#[derive(Clone, Copy)]
pub struct Diff<'a> {
    pub a: Side<'a>,
    pub b: Side<'a>,
    pub len: usize,
}

impl Source for Diff<'_> {
    #[inline(always)]
    fn len(&self) -> usize {
        self.len
    }
    #[inline(always)]
    fn at(&self, i: usize) -> f64 {
        let a = match self.a {
            Side::Slice(s) => s[i],
            Side::Scalar(c) => c,
        };
        let b = match self.b {
            Side::Slice(s) => s[i],
            Side::Scalar(c) => c,
        };
        a - b
    }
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
    // Forward: combine with the running prefix of the block holding e = s + w − 1.
    let mut g = A::ID;
    let mut j = 0usize; // next index to absorb into g
    let mut j_in_block = 0usize; // j's offset in its block
    for s in 0..n {
        let e = (s + w - 1).min(n - 1);
        while j <= e {
            g = if j_in_block == 0 {
                x.at(j)
            } else {
                A::op(g, x.at(j))
            };
            j += 1;
            j_in_block += 1;
            if j_in_block == w {
                j_in_block = 0;
            }
        }
        if e / w != s / w {
            out[s] = A::op(out[s], g);
        }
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
    // Backward: combine with the running suffix of the block holding b = t − w + 1.
    let last_block = (n - 1) / w;
    let mut h = A::ID;
    let mut j = n; // h covers x[j .. end of j's block]
    for t in (0..n).rev() {
        let b = t.saturating_sub(w - 1);
        while j > b {
            j -= 1;
            h = if (j + 1).is_multiple_of(w) || (j / w == last_block && j == n - 1) {
                x[j]
            } else {
                A::op(h, x[j])
            };
        }
        if b / w != t / w {
            out[t] = A::op(out[t], h);
        }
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
/// Bounded: a monotone deque of candidates t' (newest at the front), holding their exact
/// current values. Going from s+1 to s, every candidate is clipped by φ(s); those at or
/// above φ(s) all become φ(s), so only the newest of them survives. A candidate is
/// dominated when a newer one (which expires later) is at least as large, so values
/// increase towards the back, and the back is the maximum. Every candidate is pushed at
/// most twice: O(N).
pub fn until(
    phi: &[f64],
    psi: &[f64],
    hi: Option<u64>,
    out: &mut [f64],
    deque: &mut VecDeque<(usize, f64)>,
) {
    let n = phi.len();
    match hi {
        None => {
            let mut u = f64::NEG_INFINITY;
            for s in (0..n).rev() {
                u = MaxAgg::op(psi[s], MinAgg::op(phi[s], u));
                out[s] = u;
            }
        }
        Some(w) => {
            let w = usize::try_from(w).unwrap_or(usize::MAX);
            deque.clear();
            for s in (0..n).rev() {
                let c = phi[s];
                let mut merged = None;
                while let Some(&(t, v)) = deque.back() {
                    if v >= c {
                        merged = Some(t);
                        deque.pop_back();
                    } else {
                        break;
                    }
                }
                if let Some(t) = merged {
                    deque.push_back((t, c));
                }
                let v = psi[s];
                while let Some(&(_, fv)) = deque.front() {
                    if fv <= v {
                        deque.pop_front();
                    } else {
                        break;
                    }
                }
                deque.push_front((s, v));
                while let Some(&(t, _)) = deque.back() {
                    if t - s > w {
                        deque.pop_back();
                    } else {
                        break;
                    }
                }
                out[s] = deque.back().map_or(f64::NEG_INFINITY, |&(_, v)| v);
            }
        }
    }
}

/// Strict since with window `[0, hi]`:
/// `out[s] = max_{t' ∈ [s−hi, s]} min(ψ(t'), min_{t'' ∈ (t', s]} φ(t''))`; the mirror
/// of [`until`], computed in the forward direction.
pub fn since(
    phi: &[f64],
    psi: &[f64],
    hi: Option<u64>,
    out: &mut [f64],
    deque: &mut VecDeque<(usize, f64)>,
) {
    let n = phi.len();
    match hi {
        None => {
            let mut u = f64::NEG_INFINITY;
            for s in 0..n {
                u = MaxAgg::op(psi[s], MinAgg::op(phi[s], u));
                out[s] = u;
            }
        }
        Some(w) => {
            let w = usize::try_from(w).unwrap_or(usize::MAX);
            deque.clear();
            for s in 0..n {
                let c = phi[s];
                let mut merged = None;
                while let Some(&(t, v)) = deque.back() {
                    if v >= c {
                        merged = Some(t);
                        deque.pop_back();
                    } else {
                        break;
                    }
                }
                if let Some(t) = merged {
                    deque.push_back((t, c));
                }
                let v = psi[s];
                while let Some(&(_, fv)) = deque.front() {
                    if fv <= v {
                        deque.pop_front();
                    } else {
                        break;
                    }
                }
                deque.push_front((s, v));
                while let Some(&(t, _)) = deque.back() {
                    if s - t > w {
                        deque.pop_back();
                    } else {
                        break;
                    }
                }
                out[s] = deque.back().map_or(f64::NEG_INFINITY, |&(_, v)| v);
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
        fn until_and_since_match_naive(pair in signal().prop_flat_map(|a| { let n = a.len(); (Just(a), proptest::collection::vec((-50i32..50).prop_map(|v| v as f64 / 4.0), n)) }), w in 0usize..70, unbounded in any::<bool>()) {
            let (phi, psi) = pair;
            let n = phi.len();
            let hi = if unbounded { None } else { Some(w as u64) };
            let hw = if unbounded { n + 5 } else { w };
            let mut out = vec![0.0; n];
            let mut dq = VecDeque::new();
            until(&phi, &psi, hi, &mut out, &mut dq);
            for t in 0..n { prop_assert_eq!(out[t], naive_until(&phi, &psi, hw, t), "until t={}", t); }
            since(&phi, &psi, hi, &mut out, &mut dq);
            for t in 0..n { prop_assert_eq!(out[t], naive_since(&phi, &psi, hw, t), "since t={}", t); }
        }
    }
}
