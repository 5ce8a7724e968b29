//! Arithmetic on signal values that never yields NaN.
//!
//! Robustness values can be infinite (`inf` constants, booleans as ±∞, `first_time` of
//! a formula that never holds, empty windows), and IEEE arithmetic turns some
//! combinations into NaN: ∞ − ∞, 0 · ∞, 0 / 0, ∞ / ∞. A NaN then poisons everything
//! above it in a silent way (`f64::min` ignores it, so `always (x < 0/0)` came out as
//! +∞). Every arithmetic node therefore goes through [`defined`]: an undefined result
//! is 0, the boundary between satisfied and violated. The rule is chosen so that
//! `first_time(p) <= inf` with `p` never holding is 0 (the two sides are equal), and it
//! is what constant folding in the compiler uses too, so folding never changes a value.

/// `x`, or 0 when `x` is NaN. Branch-free (a compare and a select), so loops vectorise.
#[inline(always)]
pub fn defined(x: f64) -> f64 {
    if x.is_nan() {
        0.0
    } else {
        x
    }
}

#[inline(always)]
pub fn add(x: f64, y: f64) -> f64 {
    defined(x + y)
}

#[inline(always)]
pub fn sub(x: f64, y: f64) -> f64 {
    defined(x - y)
}

#[inline(always)]
pub fn mul(x: f64, y: f64) -> f64 {
    defined(x * y)
}

#[inline(always)]
pub fn div(x: f64, y: f64) -> f64 {
    defined(x / y)
}

#[cfg(test)]
mod tests {
    use super::*;

    const INF: f64 = f64::INFINITY;

    #[test]
    fn undefined_results_are_zero() {
        assert_eq!(sub(INF, INF), 0.0);
        assert_eq!(sub(-INF, -INF), 0.0);
        assert_eq!(add(INF, -INF), 0.0);
        assert_eq!(mul(0.0, INF), 0.0);
        assert_eq!(mul(-INF, 0.0), 0.0);
        assert_eq!(div(0.0, 0.0), 0.0);
        assert_eq!(div(INF, -INF), 0.0);
    }

    #[test]
    fn defined_results_are_ieee() {
        assert_eq!(sub(INF, 1.0), INF);
        assert_eq!(sub(1.0, INF), -INF);
        assert_eq!(div(1.0, 0.0), INF);
        assert_eq!(div(-1.0, 0.0), -INF);
        assert_eq!(mul(2.0, -INF), -INF);
        assert_eq!(add(0.1, 0.2), 0.1 + 0.2);
    }
}
