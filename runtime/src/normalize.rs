//! Robustness normalisation into [−Δ, Δ], so that specs of different scales (a distance
//! in metres, a time in samples) can be compared, as AL-STL requires.

/// How ρ is mapped into [−Δ, Δ].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Normalization {
    /// Δ·tanh(ρ / scale): smooth, strictly increasing, ±∞ ↦ ±Δ.
    Tanh,
    /// Δ·clip(ρ / scale, −1, 1): linear up to ±scale, then saturated.
    Linear,
}

impl Normalization {
    /// The setting's value as written (`learn.normalize = tanh`).
    pub fn name(self) -> &'static str {
        match self {
            Normalization::Tanh => "tanh",
            Normalization::Linear => "linear",
        }
    }
}

/// ρ̃ = normalised ρ. `scale > 0` and `delta > 0`; the sign is preserved and 0 ↦ 0.
pub fn normalize(rho: f64, scale: f64, delta: f64, how: Normalization) -> f64 {
    match how {
        Normalization::Tanh => delta * (rho / scale).tanh(),
        Normalization::Linear => delta * (rho / scale).clamp(-1.0, 1.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounded_monotone_sign_preserving() {
        for how in [Normalization::Tanh, Normalization::Linear] {
            assert_eq!(normalize(f64::INFINITY, 0.2, 3.0, how), 3.0);
            assert_eq!(normalize(f64::NEG_INFINITY, 0.2, 3.0, how), -3.0);
            assert_eq!(normalize(0.0, 0.2, 3.0, how), 0.0);
            let mut last = -3.0;
            for k in -100..=100 {
                let v = normalize(k as f64 / 10.0, 2.0, 3.0, how);
                assert!(v >= last && v.abs() <= 3.0);
                assert_eq!(v > 0.0, k > 0);
                assert_eq!(v < 0.0, k < 0);
                last = v;
            }
        }
        assert_eq!(normalize(0.2, 0.2, 1.0, Normalization::Tanh), 1f64.tanh());
        assert_eq!(normalize(0.1, 0.2, 1.0, Normalization::Linear), 0.5);
    }
}
