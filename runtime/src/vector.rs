//! Vector predicates (`norm`, `dot`) through nalgebra. Vector signals are stored as one
//! buffer per component (structure of arrays); each sample's components are gathered
//! into a fixed-size `SVector` (no allocation, unrolled for the usual widths) or, for
//! unusual widths, a reused `DVector`.

use nalgebra::{DVector, SVector};

/// `out[i] = ‖(cols[0][i], …, cols[k−1][i])‖` for i in `range`.
pub fn norm_rows(cols: &[&[f64]], range: std::ops::Range<usize>, out: &mut [f64]) {
    macro_rules! fixed {
        ($k:literal) => {
            for i in range {
                let v = SVector::<f64, $k>::from_fn(|j, _| cols[j][i]);
                out[i] = checked_norm(v.norm_squared(), || v.iter().copied());
            }
        };
    }
    match cols.len() {
        1 => fixed!(1),
        2 => fixed!(2),
        3 => fixed!(3),
        4 => fixed!(4),
        6 => fixed!(6),
        7 => fixed!(7),
        k => {
            let mut v = DVector::<f64>::zeros(k);
            for i in range {
                for (j, c) in cols.iter().enumerate() {
                    v[j] = c[i];
                }
                out[i] = checked_norm(v.norm_squared(), || v.iter().copied());
            }
        }
    }
}

/// √`squares`, or, when the sum of squares overflowed or lost its precision to
/// underflow (components beyond about 1e154 or below 1e-154), the norm computed with
/// the components scaled by the largest one, as `hypot` does: ‖(1e200, 0)‖ is 1e200, not
/// +∞, and ‖(2e-200, 0)‖ is 2e-200, not 0. The common case costs one comparison.
#[inline]
fn checked_norm<I: Iterator<Item = f64>>(squares: f64, components: impl Fn() -> I) -> f64 {
    if squares.is_finite() && squares >= f64::MIN_POSITIVE * 4503599627370496.0 {
        return squares.sqrt();
    }
    let m = components().fold(0.0f64, |m, x| m.max(x.abs()));
    if m == 0.0 || !m.is_finite() {
        return m;
    }
    m * components().map(|x| (x / m) * (x / m)).sum::<f64>().sqrt()
}

/// The dot product of row `i` as the language defines it, given the vectorised `fast`
/// one: a product 0·∞ is 0 before it is summed (§7), so ⟨(0, 1), (∞, ∞)⟩ is +∞ where
/// the plain sum is NaN. Only a NaN sends it down the slow path; then a sum that still
/// meets ∞ − ∞ is 0, as any other.
#[inline]
fn defined_dot(fast: f64, a: &[&[f64]], b: &[&[f64]], i: usize) -> f64 {
    if !fast.is_nan() {
        return fast;
    }
    let sum: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| crate::arith::mul(x[i], y[i]))
        .sum();
    crate::arith::defined(sum)
}

/// `out[i] = ⟨a_i, b_i⟩` for i in `range`, `a` and `b` of equal width.
pub fn dot_rows(a: &[&[f64]], b: &[&[f64]], range: std::ops::Range<usize>, out: &mut [f64]) {
    macro_rules! fixed {
        ($k:literal) => {
            for i in range {
                let u = SVector::<f64, $k>::from_fn(|j, _| a[j][i]);
                let v = SVector::<f64, $k>::from_fn(|j, _| b[j][i]);
                out[i] = defined_dot(u.dot(&v), a, b, i);
            }
        };
    }
    match a.len() {
        1 => fixed!(1),
        2 => fixed!(2),
        3 => fixed!(3),
        4 => fixed!(4),
        6 => fixed!(6),
        7 => fixed!(7),
        k => {
            let mut u = DVector::<f64>::zeros(k);
            let mut v = DVector::<f64>::zeros(k);
            for i in range {
                for j in 0..k {
                    u[j] = a[j][i];
                    v[j] = b[j][i];
                }
                out[i] = defined_dot(u.dot(&v), a, b, i);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn norms_and_dots_of_every_width() {
        for k in 1..=9usize {
            let cols: Vec<Vec<f64>> = (0..k).map(|j| vec![j as f64 + 1.0, -(j as f64)]).collect();
            let refs: Vec<&[f64]> = cols.iter().map(|c| c.as_slice()).collect();
            let mut out = vec![0.0; 2];
            norm_rows(&refs, 0..2, &mut out);
            let expect0 = (1..=k).map(|j| (j * j) as f64).sum::<f64>().sqrt();
            assert!((out[0] - expect0).abs() < 1e-12);
            dot_rows(&refs, &refs, 0..2, &mut out);
            assert!((out[0] - expect0 * expect0).abs() < 1e-9);
            assert!((out[1] - (0..k).map(|j| (j * j) as f64).sum::<f64>()).abs() < 1e-9);
        }
    }

    #[test]
    fn a_product_zero_times_infinity_is_zero_before_the_sum() {
        let inf = f64::INFINITY;
        for k in 2..=9usize {
            // u = (0, 1, 0, …), v = (∞, ∞, 1, …): 0·∞ = 0, then + ∞ = +∞ (not NaN → 0).
            let u: Vec<Vec<f64>> = (0..k)
                .map(|j| vec![if j == 1 { 1.0 } else { 0.0 }])
                .collect();
            let v: Vec<Vec<f64>> = (0..k)
                .map(|j| vec![if j < 2 { inf } else { 1.0 }])
                .collect();
            let (ur, vr): (Vec<&[f64]>, Vec<&[f64]>) = (
                u.iter().map(Vec::as_slice).collect(),
                v.iter().map(Vec::as_slice).collect(),
            );
            let mut out = [0.0];
            dot_rows(&ur, &vr, 0..1, &mut out);
            assert_eq!(out[0], inf, "k = {k}");
            // +∞ and −∞ products still meet as ∞ − ∞ = 0.
            let w: Vec<Vec<f64>> = (0..k)
                .map(|j| vec![if j == 0 { -1.0 } else { 1.0 }])
                .collect();
            let wr: Vec<&[f64]> = w.iter().map(Vec::as_slice).collect();
            dot_rows(&wr, &vr, 0..1, &mut out);
            assert_eq!(out[0], 0.0, "k = {k}");
        }
    }
}

#[cfg(test)]
mod norm_tests {
    use super::*;

    fn norm(v: &[f64]) -> f64 {
        let cols: Vec<Vec<f64>> = v.iter().map(|&x| vec![x]).collect();
        let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
        let mut out = [0.0];
        norm_rows(&refs, 0..1, &mut out);
        out[0]
    }

    #[test]
    fn extreme_components_keep_their_norm() {
        for k in [1usize, 2, 3, 5, 9] {
            let mut v = vec![0.0; k];
            v[0] = 1e200;
            assert_eq!(norm(&v), 1e200, "k = {k}");
            v[0] = 2e-200;
            assert_eq!(norm(&v), 2e-200, "k = {k}");
            v[0] = -3e300;
            assert_eq!(norm(&v), 3e300, "k = {k}");
            v[0] = f64::INFINITY;
            assert_eq!(norm(&v), f64::INFINITY, "k = {k}");
        }
        assert!((norm(&[3e200, 4e200]) - 5e200).abs() <= 5e200 * 1e-15);
        assert!((norm(&[3e-200, 4e-200]) - 5e-200).abs() <= 5e-200 * 1e-15);
        assert_eq!(norm(&[3.0, 4.0]), 5.0);
        assert_eq!(norm(&[0.0, 0.0, 0.0]), 0.0);
    }
}
