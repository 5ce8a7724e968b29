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
                out[i] = SVector::<f64, $k>::from_fn(|j, _| cols[j][i]).norm()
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
                out[i] = v.norm();
            }
        }
    }
}

/// `out[i] = ⟨a_i, b_i⟩` for i in `range`, `a` and `b` of equal width.
pub fn dot_rows(a: &[&[f64]], b: &[&[f64]], range: std::ops::Range<usize>, out: &mut [f64]) {
    macro_rules! fixed {
        ($k:literal) => {
            for i in range {
                let u = SVector::<f64, $k>::from_fn(|j, _| a[j][i]);
                let v = SVector::<f64, $k>::from_fn(|j, _| b[j][i]);
                out[i] = crate::arith::defined(u.dot(&v));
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
                out[i] = crate::arith::defined(u.dot(&v));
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
}
