//! Reward-model inference, one state at a time.
//!
//! AL-STL scores every environment step with the learned reward model. The models are
//! fitted in Python (torch, gpytorch); what runs on every step is their forward pass,
//! and from Python that pass costs more in call overhead and temporaries than in
//! arithmetic (≈ 30–50 µs for a 2 000-point GP, next to panda-gym's ≈ 1 ms step). Here it is
//! one loop over weights that stay laid out for it.
//!
//! Both models take the *feature* vector (what the model was fitted on) and return the
//! reward clamped to ±range, exactly the formulas of `stlc.learn.reward`:
//! - [`Mlp`]: ReLU hidden layers, a linear output, float32 like the trained network
//!   (input standardisation already folded into the first layer by the caller);
//! - [`Gp`]: the posterior mean c + σ²·Σᵢ αᵢ exp(−½‖q − zᵢ‖²) of an exact GP with an ARD RBF
//!   kernel, q = (x − μ)/(s·ℓ), in float64.

use std::fmt;

/// Why a model could not be built from the given arrays.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModelError(pub String);

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ModelError {}

fn err<T>(msg: impl Into<String>) -> Result<T, ModelError> {
    Err(ModelError(msg.into()))
}

fn check_range(range: f64) -> Result<(), ModelError> {
    if range.is_finite() && range > 0.0 {
        Ok(())
    } else {
        err(format!("range must be finite and > 0, got {range}"))
    }
}

fn all_finite<T: Copy + Into<f64>>(name: &str, v: &[T]) -> Result<(), ModelError> {
    match v.iter().position(|x| !(*x).into().is_finite()) {
        None => Ok(()),
        Some(i) => err(format!("{name} is not finite at index {i}")),
    }
}

/// One fully connected layer: `w` is (inputs × outputs), row-major, so the forward pass
/// adds one contiguous row per input (a loop the compiler vectorises).
#[derive(Debug, Clone, PartialEq)]
struct Dense {
    w: Vec<f32>,
    b: Vec<f32>,
    inputs: usize,
}

impl Dense {
    fn outputs(&self) -> usize {
        self.b.len()
    }

    fn forward(&self, x: &[f32], out: &mut Vec<f32>) {
        out.clear();
        out.extend_from_slice(&self.b);
        let n = self.outputs();
        for (&xi, row) in x.iter().zip(self.w.chunks_exact(n)) {
            axpy(xi, row, out);
        }
        for o in out.iter_mut() {
            *o = o.max(0.0);
        }
    }
}

/// out += a·w. In lanes of 8 so that it compiles to packed multiply-adds (the plain zip
/// loop stayed scalar: 16 µs for a 200 × 200 layer instead of ≈ 3).
fn axpy(a: f32, w: &[f32], out: &mut [f32]) {
    let mut oc = out.chunks_exact_mut(8);
    let mut wc = w.chunks_exact(8);
    for (o, w) in (&mut oc).zip(&mut wc) {
        let o: &mut [f32; 8] = o.try_into().expect("lane of 8");
        let w: &[f32; 8] = w.try_into().expect("lane of 8");
        for (o, w) in o.iter_mut().zip(w) {
            *o += a * w;
        }
    }
    for (o, w) in oc.into_remainder().iter_mut().zip(wc.remainder()) {
        *o += a * w;
    }
}

/// An MLP with ReLU hidden layers and one linear output.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    hidden: Vec<Dense>,
    out_w: Vec<f32>,
    out_b: f32,
    range: f64,
}

impl Mlp {
    /// `layers` are (weights (in × out, row-major), biases (out)) for every hidden layer;
    /// `out_w` (the last hidden width) and `out_b` the output layer; `input_dim` the
    /// feature count.
    pub fn new(
        input_dim: usize,
        layers: Vec<(Vec<f32>, Vec<f32>)>,
        out_w: Vec<f32>,
        out_b: f32,
        range: f64,
    ) -> Result<Mlp, ModelError> {
        check_range(range)?;
        if input_dim == 0 {
            return err("the MLP needs at least one input");
        }
        let mut width = input_dim;
        let mut hidden = Vec::with_capacity(layers.len());
        for (i, (w, b)) in layers.into_iter().enumerate() {
            if b.is_empty() || w.len() != width * b.len() {
                return err(format!(
                    "layer {i}: weights have {} entries, expected {width} × {} = {}",
                    w.len(),
                    b.len(),
                    width * b.len()
                ));
            }
            all_finite(&format!("layer {i} weights"), &w)?;
            all_finite(&format!("layer {i} biases"), &b)?;
            let outputs = b.len();
            hidden.push(Dense {
                w,
                b,
                inputs: width,
            });
            width = outputs;
        }
        if out_w.len() != width {
            return err(format!(
                "output layer has {} weights, expected {width}",
                out_w.len()
            ));
        }
        all_finite("output weights", &out_w)?;
        all_finite("output bias", &[out_b])?;
        Ok(Mlp {
            hidden,
            out_w,
            out_b,
            range,
        })
    }

    pub fn input_dim(&self) -> usize {
        self.hidden.first().map_or(self.out_w.len(), |l| l.inputs)
    }

    /// The reward of one feature vector (`x.len() == input_dim()`).
    pub fn predict(&self, x: &[f64]) -> f64 {
        self.predict_with(x, &mut Scratch::default())
    }

    /// `predict` with the activations kept in `s`, so that a batch allocates once.
    fn predict_with(&self, x: &[f64], s: &mut Scratch) -> f64 {
        debug_assert_eq!(x.len(), self.input_dim());
        let (a, b) = (&mut s.a, &mut s.b);
        a.clear();
        a.extend(x.iter().map(|v| *v as f32));
        for layer in &self.hidden {
            layer.forward(a, b);
            std::mem::swap(a, b);
        }
        let y: f32 = a.iter().zip(&self.out_w).map(|(h, w)| h * w).sum::<f32>() + self.out_b;
        f64::from(y).clamp(-self.range, self.range)
    }
}

/// Working memory of one prediction, reused across the rows of a batch.
#[derive(Debug, Default)]
struct Scratch {
    a: Vec<f32>,
    b: Vec<f32>,
    q: Vec<f64>,
    d2: Vec<f64>,
}

/// eˣ for x ≤ 0, in straight-line arithmetic that the compiler vectorises (libm's `exp`
/// is a call per value, and 2 000 of them were most of a GP prediction). Cody–Waite
/// reduction x = k·ln 2 + r, |r| ≤ ln 2 / 2, then Taylor to r¹³ (truncation < 5·10⁻¹⁸
/// relative); the relative error is a few ulp. Below −708, where eˣ is subnormal, it
/// returns e⁻⁷⁰⁸ ≈ 3·10⁻³⁰⁸ instead, which no kernel weight can tell from 0.
#[inline(always)]
fn exp_nonpositive(x: f64) -> f64 {
    const LN2_HI: f64 = 0.693_147_180_369_123_8;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    // 1.5·2⁵²: adding it rounds to an integer, which then sits in the low mantissa bits.
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    const C: [f64; 14] = [
        1.0,
        1.0,
        1.0 / 2.0,
        1.0 / 6.0,
        1.0 / 24.0,
        1.0 / 120.0,
        1.0 / 720.0,
        1.0 / 5_040.0,
        1.0 / 40_320.0,
        1.0 / 362_880.0,
        1.0 / 3_628_800.0,
        1.0 / 39_916_800.0,
        1.0 / 479_001_600.0,
        1.0 / 6_227_020_800.0,
    ];
    let x = x.clamp(-708.0, 0.0);
    let t = x * std::f64::consts::LOG2_E + SHIFT;
    let k = t - SHIFT;
    let r = (x - k * LN2_HI) - k * LN2_LO;
    let mut p = C[13];
    for c in C[..13].iter().rev() {
        p = p * r + c;
    }
    // k ∈ [−1022, 0], so 2ᵏ is a normal number: its exponent field is k + 1023.
    let ki = (t.to_bits() as i64).wrapping_sub(SHIFT.to_bits() as i64);
    p * f64::from_bits(((ki + 1023) as u64) << 52)
}

/// The posterior mean of an exact GP with a scaled ARD RBF kernel.
#[derive(Debug, Clone, PartialEq)]
pub struct Gp {
    dim: usize,
    /// Training inputs, standardised and divided by the lengthscales, column-major
    /// (dim × n): each input's pass in `predict` runs over all points contiguously.
    zt: Vec<f64>,
    z2: Vec<f64>,
    alpha: Vec<f64>,
    mean: Vec<f64>,
    /// 1 / (std · lengthscale), per input.
    inv_scale: Vec<f64>,
    outputscale: f64,
    y_scale: f64,
    constant: f64,
    range: f64,
}

/// The scalars of a [`Gp`] besides its arrays.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpScalars {
    pub outputscale: f64,
    pub y_scale: f64,
    pub constant: f64,
    pub range: f64,
}

impl Gp {
    /// `z`: n × dim row-major; `alpha`: n; `mean`, `std`, `lengthscale`: dim each.
    pub fn new(
        z: Vec<f64>,
        alpha: Vec<f64>,
        mean: Vec<f64>,
        std: &[f64],
        lengthscale: &[f64],
        s: GpScalars,
    ) -> Result<Gp, ModelError> {
        check_range(s.range)?;
        let dim = mean.len();
        if dim == 0 {
            return err("the GP needs at least one input");
        }
        if std.len() != dim || lengthscale.len() != dim {
            return err(format!(
                "mean, std and lengthscale must have one entry per input: {dim}, {}, {}",
                std.len(),
                lengthscale.len()
            ));
        }
        if alpha.is_empty() || z.len() != alpha.len() * dim {
            return err(format!(
                "Z has {} entries, expected {} points × {dim} inputs",
                z.len(),
                alpha.len()
            ));
        }
        for (name, v) in [
            ("Z", &z[..]),
            ("alpha", &alpha[..]),
            ("mean", &mean[..]),
            ("std", std),
            ("lengthscale", lengthscale),
        ] {
            all_finite(name, v)?;
        }
        if let Some(i) = std
            .iter()
            .zip(lengthscale)
            .position(|(s, l)| !(*s > 0.0 && *l > 0.0))
        {
            return err(format!("std and lengthscale must be > 0 (input {i})"));
        }
        all_finite(
            "outputscale, y_scale, constant",
            &[s.outputscale, s.y_scale, s.constant],
        )?;
        let z2 = z
            .chunks_exact(dim)
            .map(|r| r.iter().map(|v| v * v).sum())
            .collect();
        let inv_scale = std
            .iter()
            .zip(lengthscale)
            .map(|(s, l)| 1.0 / (s * l))
            .collect();
        let n = alpha.len();
        let zt = (0..dim)
            .flat_map(|j| (0..n).map(move |i| (i, j)))
            .map(|(i, j)| z[i * dim + j])
            .collect();
        Ok(Gp {
            dim,
            zt,
            z2,
            alpha,
            mean,
            inv_scale,
            outputscale: s.outputscale,
            y_scale: s.y_scale,
            constant: s.constant,
            range: s.range,
        })
    }

    pub fn input_dim(&self) -> usize {
        self.dim
    }

    pub fn points(&self) -> usize {
        self.alpha.len()
    }

    /// The reward of one feature vector (`x.len() == input_dim()`).
    pub fn predict(&self, x: &[f64]) -> f64 {
        self.predict_with(x, &mut Scratch::default())
    }

    /// `predict` with its vectors kept in `s`, so that a batch allocates once.
    fn predict_with(&self, x: &[f64], s: &mut Scratch) -> f64 {
        debug_assert_eq!(x.len(), self.dim);
        let (q, d2) = (&mut s.q, &mut s.d2);
        q.clear();
        q.extend(
            x.iter()
                .zip(&self.mean)
                .zip(&self.inv_scale)
                .map(|((v, m), s)| (v - m) * s),
        );
        let qq: f64 = q.iter().map(|v| v * v).sum();
        if !qq.is_finite() {
            // Infinitely far from every training point (‖q‖² overflows): every kernel
            // term is 0, which the expansion below would turn into inf − inf.
            return (self.y_scale * self.constant).clamp(-self.range, self.range);
        }
        // ‖q − zᵢ‖² = ‖zᵢ‖² + ‖q‖² − 2 q·zᵢ (the expansion the GP was solved with).
        let n = self.alpha.len();
        d2.clear();
        d2.extend(self.z2.iter().map(|z2| z2 + qq));
        for (col, qj) in self.zt.chunks_exact(n).zip(q.iter()) {
            let c = -2.0 * qj;
            for (d, z) in d2.iter_mut().zip(col) {
                *d += c * z;
            }
        }
        // Σ αᵢ exp(−½ d²ᵢ) in four lanes (a strict sequential sum would keep the loop,
        // and with it the exponentials, scalar); max(·, 0) undoes rounding below 0.
        let mut acc = [0.0f64; 4];
        let mut dc = d2.chunks_exact(4);
        let mut ac = self.alpha.chunks_exact(4);
        for (d, a) in (&mut dc).zip(&mut ac) {
            for ((s, d), a) in acc.iter_mut().zip(d).zip(a) {
                *s += exp_nonpositive(-0.5 * d.max(0.0)) * a;
            }
        }
        let mut mu = (acc[0] + acc[1]) + (acc[2] + acc[3]);
        for (d, a) in dc.remainder().iter().zip(ac.remainder()) {
            mu += exp_nonpositive(-0.5 * d.max(0.0)) * a;
        }
        (self.y_scale * (self.constant + self.outputscale * mu)).clamp(-self.range, self.range)
    }
}

/// Either model.
#[derive(Debug, Clone, PartialEq)]
pub enum RewardModel {
    Mlp(Mlp),
    Gp(Gp),
}

impl RewardModel {
    pub fn input_dim(&self) -> usize {
        match self {
            RewardModel::Mlp(m) => m.input_dim(),
            RewardModel::Gp(g) => g.input_dim(),
        }
    }

    /// The reward of one feature vector; `x.len()` must be `input_dim()`.
    pub fn predict(&self, x: &[f64]) -> Result<f64, ModelError> {
        self.check_one(x)?;
        self.predict_checked(x)
    }

    /// One feature vector of the right length, every feature usable.
    fn check_one(&self, x: &[f64]) -> Result<(), ModelError> {
        if x.len() != self.input_dim() {
            return err(format!(
                "expected {} reward features, got {}",
                self.input_dim(),
                x.len()
            ));
        }
        self.check_features(x, None)
    }

    /// `predict` of a vector `check_one` accepted.
    fn predict_checked(&self, x: &[f64]) -> Result<f64, ModelError> {
        let y = match self {
            RewardModel::Mlp(m) => m.predict(x),
            RewardModel::Gp(g) => g.predict(x),
        };
        no_nan(y, None)
    }

    /// Every feature finite, and for the MLP, which computes in f32, within f32's range
    /// (1e39 is a finite f64 but inf in f32, and inf − inf inside a layer is NaN).
    fn check_features(&self, x: &[f64], row_len: Option<usize>) -> Result<(), ModelError> {
        let limit = match self {
            RewardModel::Mlp(_) => f64::from(f32::MAX),
            RewardModel::Gp(_) => f64::MAX,
        };
        let Some(i) = x.iter().position(|v| v.is_nan() || v.abs() > limit) else {
            return Ok(());
        };
        let at = match row_len {
            Some(d) => format!("row {}: reward feature {}", i / d, i % d),
            None => format!("reward feature {i}"),
        };
        if x[i].is_finite() {
            err(format!(
                "{at} ({:e}) is beyond the range of the MLP's float32 arithmetic (±3.4e38)",
                x[i]
            ))
        } else {
            err(format!("{at} is not finite ({})", x[i]))
        }
    }

    /// The reward of every row of `x` (rows of `input_dim()` features, one after the
    /// other): the one prediction the run uses, for a single step and for relabelling a
    /// whole replay buffer alike. A non-finite feature is an error naming its row.
    pub fn predict_rows(&self, x: &[f64]) -> Result<Vec<f64>, ModelError> {
        let d = self.input_dim();
        if !x.len().is_multiple_of(d) {
            return err(format!(
                "{} values are not whole rows of {d} reward features",
                x.len()
            ));
        }
        self.check_features(x, Some(d))?;
        let mut s = Scratch::default();
        x.chunks_exact(d)
            .enumerate()
            .map(|(i, row)| {
                let y = match self {
                    RewardModel::Mlp(m) => m.predict_with(row, &mut s),
                    RewardModel::Gp(g) => g.predict_with(row, &mut s),
                };
                no_nan(y, Some(i))
            })
            .collect()
    }
}

/// The box of feature values a model was fitted on, and how its reward falls outside it
/// (`reward.support = box`). A neural network extrapolates freely beyond its data, and a
/// policy finds where: on Door, an MLP fitted on the demonstrations gave its maximum to
/// the arm parked a metre from the handle, above every demonstrated state. Outside the
/// box the model reads the nearest point of the box, and the reward drops by `range` per
/// training spread of distance from it: R(x) = clamp(f(c(x)) − range·‖(x − c(x))/s‖, ±range),
/// c(x) the coordinate-wise clamp into [lo, hi]. Inside the box R is f itself.
#[derive(Debug, Clone, PartialEq)]
pub struct Support {
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// 1 / the spread of each feature over the training rows.
    inv_spread: Vec<f64>,
    range: f64,
}

impl Support {
    /// `lo ≤ hi` and `spread > 0`, finite, one entry per feature.
    pub fn new(
        lo: Vec<f64>,
        hi: Vec<f64>,
        spread: &[f64],
        range: f64,
    ) -> Result<Support, ModelError> {
        check_range(range)?;
        if lo.is_empty() || hi.len() != lo.len() || spread.len() != lo.len() {
            return err(format!(
                "the support box needs one lower bound, upper bound and spread per feature, got {}, {} and {}",
                lo.len(),
                hi.len(),
                spread.len()
            ));
        }
        all_finite("support lower bounds", &lo)?;
        all_finite("support upper bounds", &hi)?;
        all_finite("support spreads", spread)?;
        if let Some(i) = (0..lo.len()).find(|&i| lo[i] > hi[i]) {
            return err(format!(
                "support box: feature {i} has lower bound {} above its upper bound {}",
                lo[i], hi[i]
            ));
        }
        if let Some(i) = spread.iter().position(|s| *s <= 0.0) {
            return err(format!(
                "support box: feature {i} has spread {}, expected > 0",
                spread[i]
            ));
        }
        Ok(Support {
            lo,
            hi,
            inv_spread: spread.iter().map(|s| 1.0 / s).collect(),
            range,
        })
    }

    pub fn dim(&self) -> usize {
        self.lo.len()
    }

    /// Writes c(x) to `out` and returns ‖(x − c(x))/s‖.
    fn clamp_into(&self, x: &[f64], out: &mut Vec<f64>) -> f64 {
        let mut d2 = 0.0;
        for (j, &v) in x.iter().enumerate() {
            let c = v.clamp(self.lo[j], self.hi[j]);
            let e = (v - c) * self.inv_spread[j];
            d2 += e * e;
            out.push(c);
        }
        d2.sqrt()
    }

    fn bound(&self, y: f64, dist: f64) -> f64 {
        (y - self.range * dist).clamp(-self.range, self.range)
    }

    /// R of one feature vector under `model`.
    pub fn predict(&self, model: &RewardModel, x: &[f64]) -> Result<f64, ModelError> {
        self.check_dim(model)?;
        // Checked before clamping: an infinite feature would clamp to a finite one.
        model.check_one(x)?;
        // One step of training: one allocation, the features checked once.
        let mut inside = Vec::with_capacity(x.len());
        let dist = self.clamp_into(x, &mut inside);
        Ok(self.bound(model.predict_checked(&inside)?, dist))
    }

    fn check_dim(&self, model: &RewardModel) -> Result<(), ModelError> {
        if model.input_dim() != self.dim() {
            return err(format!(
                "the support box has {} features, the model reads {}",
                self.dim(),
                model.input_dim()
            ));
        }
        Ok(())
    }

    /// R of every row of `x` under `model` (see `RewardModel::predict_rows`).
    pub fn predict_rows(&self, model: &RewardModel, x: &[f64]) -> Result<Vec<f64>, ModelError> {
        self.check_dim(model)?;
        let d = model.input_dim();
        if !x.len().is_multiple_of(d) {
            return err(format!(
                "{} values are not whole rows of {d} reward features",
                x.len()
            ));
        }
        // Checked before clamping: an infinite feature would clamp to a finite one.
        model.check_features(x, Some(d))?;
        let mut inside = Vec::with_capacity(x.len());
        let dist: Vec<f64> = x
            .chunks_exact(d)
            .map(|row| self.clamp_into(row, &mut inside))
            .collect();
        let ys = model.predict_rows(&inside)?;
        Ok(ys
            .into_iter()
            .zip(dist)
            .map(|(y, r)| self.bound(y, r))
            .collect())
    }
}

/// A prediction that overflowed inside the model (features in range, but a layer's sum
/// past f32's) is an error, never a NaN reward handed to the agent.
fn no_nan(y: f64, row: Option<usize>) -> Result<f64, ModelError> {
    if y.is_nan() {
        let at = row.map_or(String::new(), |r| format!("row {r}: "));
        return err(format!(
            "{at}the reward model's arithmetic overflowed on these features (no value)"
        ));
    }
    Ok(y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The textbook forward pass in f64 (the reference the f32 one must track).
    fn mlp_reference(layers: &[(Vec<f32>, Vec<f32>)], out_w: &[f32], out_b: f32, x: &[f64]) -> f64 {
        let mut h: Vec<f64> = x.to_vec();
        for (w, b) in layers {
            let n = b.len();
            h = (0..n)
                .map(|j| {
                    let s: f64 = h
                        .iter()
                        .enumerate()
                        .map(|(i, v)| v * f64::from(w[i * n + j]))
                        .sum();
                    (s + f64::from(b[j])).max(0.0)
                })
                .collect();
        }
        h.iter()
            .zip(out_w)
            .map(|(v, w)| v * f64::from(*w))
            .sum::<f64>()
            + f64::from(out_b)
    }

    /// The GP mean from the definition, ‖q − z‖² summed directly.
    fn gp_reference(
        z: &[f64],
        alpha: &[f64],
        mean: &[f64],
        std: &[f64],
        ls: &[f64],
        s: GpScalars,
        x: &[f64],
    ) -> f64 {
        let d = mean.len();
        let q: Vec<f64> = (0..d)
            .map(|j| (x[j] - mean[j]) / (std[j] * ls[j]))
            .collect();
        let mu: f64 = z
            .chunks(d)
            .zip(alpha)
            .map(|(r, a)| {
                let d2: f64 = r.iter().zip(&q).map(|(z, q)| (z - q) * (z - q)).sum();
                a * (-0.5 * d2).exp()
            })
            .sum();
        (s.y_scale * (s.constant + s.outputscale * mu)).clamp(-s.range, s.range)
    }

    fn vec_f32(n: usize) -> impl Strategy<Value = Vec<f32>> {
        prop::collection::vec(-1.0f32..1.0, n)
    }

    /// (input dim, hidden layers, output weights, output bias, x).
    type MlpCase = (usize, Vec<(Vec<f32>, Vec<f32>)>, Vec<f32>, f32, Vec<f64>);

    fn mlp_case() -> impl Strategy<Value = MlpCase> {
        (1usize..5, prop::collection::vec(1usize..24, 0..3)).prop_flat_map(|(d, widths)| {
            let mut dims = vec![d];
            dims.extend(&widths);
            let layers: Vec<_> = dims
                .windows(2)
                .map(|w| (vec_f32(w[0] * w[1]), vec_f32(w[1])))
                .collect();
            let last = *dims.last().unwrap();
            (
                Just(d),
                layers,
                vec_f32(last),
                -1.0f32..1.0,
                prop::collection::vec(-3.0f64..3.0, d),
            )
        })
    }

    fn box_case() -> (RewardModel, Support) {
        // f(x) = x0 − x1 on two features, clamped to ±1; box [0, 1]², spreads 0.5 and 2.
        let m = Mlp::new(2, vec![], vec![1.0, -1.0], 0.0, 1.0).unwrap();
        let s = Support::new(vec![0.0, 0.0], vec![1.0, 1.0], &[0.5, 2.0], 1.0).unwrap();
        (RewardModel::Mlp(m), s)
    }

    #[test]
    fn support_is_the_model_inside_the_box_and_falls_outside_it() {
        let (m, s) = box_case();
        for x in [[0.0, 0.0], [0.3, 0.9], [1.0, 0.2]] {
            assert_eq!(s.predict(&m, &x).unwrap(), m.predict(&x).unwrap());
        }
        // 0.25 past x0's upper bound is half a spread: f(1, 0) = 1, minus 0.5.
        assert!((s.predict(&m, &[1.25, 0.0]).unwrap() - 0.5).abs() < 1e-6);
        // The model alone would give its maximum there; far out the reward is −range.
        assert_eq!(m.predict(&[1.25, 0.0]).unwrap(), 1.0);
        assert_eq!(s.predict(&m, &[40.0, -3.0]).unwrap(), -1.0);
        assert!(s.predict_rows(&m, &[]).unwrap().is_empty());
        let rows = [0.3, 0.9, 1.25, 0.0, 40.0, -3.0];
        let single: Vec<f64> = rows.chunks(2).map(|r| s.predict(&m, r).unwrap()).collect();
        assert_eq!(s.predict_rows(&m, &rows).unwrap(), single);
    }

    #[test]
    fn support_rejects_what_it_cannot_bound() {
        let (m, s) = box_case();
        // An infinite feature is an error, not a clamp to the box's edge.
        let e = s.predict(&m, &[f64::INFINITY, 0.0]).unwrap_err();
        assert!(e.0.contains("not finite"), "{e}");
        assert!(s
            .predict_rows(&m, &[0.0, 0.0, f64::NAN, 0.0])
            .unwrap_err()
            .0
            .contains("row 1"));
        assert!(s.predict(&m, &[0.0]).is_err());
        assert!(Support::new(vec![1.0], vec![0.0], &[1.0], 1.0)
            .unwrap_err()
            .0
            .contains("above"));
        assert!(Support::new(vec![0.0], vec![1.0], &[0.0], 1.0)
            .unwrap_err()
            .0
            .contains("spread"));
        assert!(Support::new(vec![0.0], vec![1.0, 2.0], &[1.0], 1.0).is_err());
        assert!(Support::new(vec![0.0], vec![f64::NAN], &[1.0], 1.0).is_err());
        let three = Support::new(vec![0.0; 3], vec![1.0; 3], &[1.0; 3], 1.0).unwrap();
        assert!(three
            .predict_rows(&m, &[0.0; 6])
            .unwrap_err()
            .0
            .contains("3 features"));
    }

    proptest! {
        #[test]
        fn support_never_rewards_leaving_the_box(
            (d, layers, out_w, out_b, x) in mlp_case(),
            step in 0.0f64..5.0,
        ) {
            // Moving a point away from the box never raises its reward above the reward at
            // the box's nearest point.
            let model = RewardModel::Mlp(Mlp::new(d, layers, out_w, out_b, 2.0).unwrap());
            let s = Support::new(vec![-1.0; d], vec![1.0; d], &vec![0.7; d], 2.0).unwrap();
            let inside: Vec<f64> = x.iter().map(|v| v.clamp(-1.0, 1.0)).collect();
            prop_assert_eq!(s.predict(&model, &inside).unwrap(), model.predict(&inside).unwrap());
            // A corner of the box, and a point `step` beyond it along the same signs.
            let corner: Vec<f64> = x.iter().map(|v| v.signum()).collect();
            let out: Vec<f64> = corner.iter().map(|c| c * (1.0 + step)).collect();
            let at_box = s.predict(&model, &corner).unwrap();
            prop_assert!(s.predict(&model, &out).unwrap() <= at_box + 1e-9);
        }
    }

    proptest! {
        #[test]
        fn mlp_matches_the_reference((d, layers, out_w, out_b, x) in mlp_case()) {
            let m = Mlp::new(d, layers.clone(), out_w.clone(), out_b, 1e9).unwrap();
            let want = mlp_reference(&layers, &out_w, out_b, &x);
            let got = m.predict(&x);
            prop_assert!((got - want).abs() <= 1e-4 * (1.0 + want.abs()), "{got} vs {want}");
            let model = RewardModel::Mlp(m);
            let rows: Vec<f64> = [x.clone(), x.iter().map(|v| -v).collect(), x.clone()].concat();
            let batch = model.predict_rows(&rows).unwrap();
            let single: Vec<f64> = rows.chunks_exact(d).map(|r| model.predict(r).unwrap()).collect();
            prop_assert_eq!(batch, single);
        }

        #[test]
        fn gp_matches_the_reference(
            (d, n) in (1usize..5, 1usize..40),
            seed in any::<u64>(),
        ) {
            // Deterministic pseudo-random arrays from the seed (shapes drive the strategy).
            let mut state = seed | 1;
            let mut next = || {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state % 20_001) as f64 / 10_000.0 - 1.0
            };
            let z: Vec<f64> = (0..n * d).map(|_| 2.0 * next()).collect();
            let alpha: Vec<f64> = (0..n).map(|_| next()).collect();
            let mean: Vec<f64> = (0..d).map(|_| next()).collect();
            let std: Vec<f64> = (0..d).map(|_| 0.5 + next().abs()).collect();
            let ls: Vec<f64> = (0..d).map(|_| 0.3 + next().abs()).collect();
            let x: Vec<f64> = (0..d).map(|_| 2.0 * next()).collect();
            let s = GpScalars { outputscale: 1.5, y_scale: 0.7, constant: 0.1, range: 1e9 };
            let g = Gp::new(z.clone(), alpha.clone(), mean.clone(), &std, &ls, s).unwrap();
            let want = gp_reference(&z, &alpha, &mean, &std, &ls, s, &x);
            let got = g.predict(&x);
            prop_assert!((got - want).abs() <= 1e-9 * (1.0 + want.abs()), "{got} vs {want}");
            // A batch (scratch reused across rows) gives each row's own prediction exactly.
            let model = RewardModel::Gp(g);
            let rows: Vec<f64> = [x.clone(), z[..d].to_vec(), x.clone()].concat();
            let batch = model.predict_rows(&rows).unwrap();
            let single: Vec<f64> = rows.chunks_exact(d).map(|r| model.predict(r).unwrap()).collect();
            prop_assert_eq!(batch, single);
        }
    }

    #[test]
    fn exp_matches_libm() {
        let mut worst = 0.0f64;
        for i in 0..=200_000 {
            let x = -745.0 * f64::from(i) / 200_000.0;
            let want = x.exp();
            let got = exp_nonpositive(x);
            if x >= -708.0 {
                worst = worst.max(((got - want) / want).abs());
            } else {
                assert!((0.0..=4e-308).contains(&got), "{x}: {got}");
            }
        }
        for x in [
            0.0,
            -1e-300,
            -1e-10,
            -0.5,
            -0.346_573_590_279_972_6,
            -1.0,
            -700.0,
        ] {
            let want = f64::exp(x);
            worst = worst.max(((exp_nonpositive(x) - want) / want).abs());
        }
        assert!(worst < 1e-15, "worst relative error {worst}");
        assert_eq!(exp_nonpositive(0.0), 1.0);
    }

    #[test]
    fn outputs_are_clamped_to_the_range() {
        let m = Mlp::new(1, vec![], vec![10.0], 0.0, 1.0).unwrap();
        assert_eq!(m.predict(&[5.0]), 1.0);
        assert_eq!(m.predict(&[-5.0]), -1.0);
        assert_eq!(m.predict(&[0.05]), f64::from(10.0f32 * 0.05f32));
    }

    #[test]
    fn bad_shapes_and_values_are_errors() {
        let mlp = |d, layers, out_w| Mlp::new(d, layers, out_w, 0.0, 1.0);
        // 2 inputs × 2 outputs need 4 weights, not 3; then 2 output weights, not 3.
        assert!(mlp(2, vec![(vec![0.0; 3], vec![0.0; 2])], vec![0.0; 2]).is_err());
        assert!(mlp(2, vec![(vec![0.0; 4], vec![0.0; 2])], vec![0.0; 3]).is_err());
        assert!(Mlp::new(1, vec![], vec![f32::NAN], 0.0, 1.0).is_err());
        assert!(Mlp::new(1, vec![], vec![1.0], 0.0, 0.0).is_err());
        let s = GpScalars {
            outputscale: 1.0,
            y_scale: 1.0,
            constant: 0.0,
            range: 1.0,
        };
        assert!(Gp::new(
            vec![0.0; 3],
            vec![1.0, 2.0],
            vec![0.0; 2],
            &[1.0; 2],
            &[1.0; 2],
            s
        )
        .is_err());
        assert!(Gp::new(
            vec![0.0; 2],
            vec![1.0],
            vec![0.0; 2],
            &[1.0, 0.0],
            &[1.0; 2],
            s
        )
        .is_err());
        let m = one_point_gp(s);
        assert!(m.predict(&[0.0]).is_err());
        assert!(m.predict(&[0.0, f64::NAN]).is_err());
        assert_eq!(m.predict(&[0.0, 0.0]).unwrap(), 1.0);
        assert_eq!(m.predict_rows(&[0.0; 4]).unwrap(), vec![1.0, 1.0]);
        assert_eq!(m.predict_rows(&[]).unwrap(), Vec::<f64>::new());
        let e = m.predict_rows(&[0.0, 0.0, 0.0, f64::INFINITY]).unwrap_err();
        assert!(e.0.contains("row 1: reward feature 1 is not finite"), "{e}");
        assert!(m
            .predict_rows(&[0.0; 3])
            .unwrap_err()
            .0
            .contains("not whole rows of 2"));
    }

    /// A GP over two features with one training point at the origin, weight 1.
    fn one_point_gp(s: GpScalars) -> RewardModel {
        RewardModel::Gp(
            Gp::new(
                vec![0.0; 2],
                vec![1.0],
                vec![0.0; 2],
                &[1.0; 2],
                &[1.0; 2],
                s,
            )
            .unwrap(),
        )
    }

    #[test]
    fn huge_finite_features_give_an_error_or_the_far_field_value_never_nan() {
        // 1e39 is a finite f64 but inf in the MLP's f32: refused, naming the row.
        let m = RewardModel::Mlp(
            Mlp::new(
                2,
                vec![(vec![0.5, 0.3, 0.1, 0.2], vec![0.0; 2])],
                vec![1.0, -1.0],
                0.0,
                1.0,
            )
            .unwrap(),
        );
        let e = m.predict(&[1e39, 0.0]).unwrap_err();
        assert!(
            e.0.contains("reward feature 0 (1e39) is beyond the range"),
            "{e}"
        );
        let e = m.predict_rows(&[0.1, 0.2, 0.0, -1e39]).unwrap_err();
        assert!(e.0.contains("row 1: reward feature 1"), "{e}");
        // In range, but the hidden sums overflow f32 and meet inf − inf: an error.
        let ones = RewardModel::Mlp(
            Mlp::new(
                2,
                vec![(vec![1.0; 4], vec![0.0; 2])],
                vec![1.0, -1.0],
                0.0,
                1.0,
            )
            .unwrap(),
        );
        let e = ones.predict(&[3e38, 3e38]).unwrap_err();
        assert!(e.0.contains("overflowed"), "{e}");
        // The GP is in f64: a point infinitely far from every training point gets the
        // prior mean (constant 0.25 here), not NaN and not the value at a training point.
        let s = GpScalars {
            outputscale: 1.0,
            y_scale: 1.0,
            constant: 0.25,
            range: 1.0,
        };
        let g = one_point_gp(s);
        assert_eq!(g.predict(&[1e200, 1e200]).unwrap(), 0.25);
        assert_eq!(g.predict(&[0.0, 0.0]).unwrap(), 1.0);
        assert_eq!(
            g.predict_rows(&[1e300, 0.0, 0.0, 0.0]).unwrap(),
            vec![0.25, 1.0]
        );
    }
}
