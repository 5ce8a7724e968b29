//! `_RewardKernel`: the per-step reward path of AL-STL training in one call, from the
//! environment's reward inputs x (e.g. achieved and desired goal) to R(x): the task's
//! signals computed from x (when the model reads signals), then the model's forward pass
//! (`stlc_alstl::reward`). The Python path did the same in three layers of numpy
//! calls (≈ 80–90 µs per step for a 2 000-point GP; this takes 2–10 µs).

use std::borrow::Cow;

use numpy::{PyArray1, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use stlc_alstl::reward::{Gp, GpScalars, Mlp, RewardModel, Support};
use stlc_compiler::{bindings, hir};

use crate::{guard, value_err, PyTask};

/// How reward inputs become model features.
enum Features {
    /// The inputs themselves.
    Inputs,
    /// The task's signals (every signal, declaration order, vector components in order),
    /// computed from the input fields laid side by side in x.
    Signals {
        task: Box<hir::Task>,
        /// (field name, offset in x, width).
        fields: Vec<(String, usize, usize)>,
        dim: usize,
    },
}

#[pyclass(module = "stlc", frozen, name = "_RewardKernel")]
pub(crate) struct PyRewardKernel {
    input_dim: usize,
    features: Features,
    model: RewardModel,
    /// `reward.support = box`: the model's reward outside the box it was fitted on.
    support: Option<Support>,
}

/// (lower bounds, upper bounds, spreads) of the features, one entry each.
type SupportArrays<'py> = (
    PyReadonlyArray1<'py, f64>,
    PyReadonlyArray1<'py, f64>,
    PyReadonlyArray1<'py, f64>,
);

fn support_of(arrays: Option<SupportArrays<'_>>, range: f64) -> PyResult<Option<Support>> {
    let Some((lo, hi, spread)) = arrays else {
        return Ok(None);
    };
    Support::new(
        lo.as_array().to_vec(),
        hi.as_array().to_vec(),
        &spread.as_array().to_vec(),
        range,
    )
    .map(Some)
    .map_err(value_err)
}

fn features(task: Option<&PyTask>, inputs: Vec<(String, usize)>) -> PyResult<(usize, Features)> {
    let input_dim = inputs
        .iter()
        .try_fold(0usize, |n, (_, w)| n.checked_add(*w))
        .ok_or_else(|| {
            PyValueError::new_err("the reward inputs' widths add up past any array size")
        })?;
    let Some(t) = task else {
        return Ok((input_dim, Features::Inputs));
    };
    let mut fields = Vec::with_capacity(inputs.len());
    let mut offset = 0;
    for (name, width) in inputs {
        fields.push((name, offset, width));
        offset += width;
    }
    for name in bindings::fields_read(&t.task) {
        if !fields.iter().any(|(f, _, _)| *f == name) {
            return Err(PyValueError::new_err(format!(
                "the task's signals read `{name}`, which is not among the reward inputs"
            )));
        }
    }
    let dim = t.task.signals.iter().map(|s| bindings::width(s.ty)).sum();
    Ok((
        input_dim,
        Features::Signals {
            task: Box::new(t.task.clone()),
            fields,
            dim,
        },
    ))
}

impl PyRewardKernel {
    fn feature_dim(&self) -> usize {
        match &self.features {
            Features::Inputs => self.input_dim,
            Features::Signals { dim, .. } => *dim,
        }
    }

    fn new(
        input_dim: usize,
        features: Features,
        model: RewardModel,
        support: Option<Support>,
    ) -> PyResult<Self> {
        let k = PyRewardKernel {
            input_dim,
            features,
            model,
            support,
        };
        if k.model.input_dim() != k.feature_dim() {
            return Err(PyValueError::new_err(format!(
                "the model reads {} features, the reward inputs give {}",
                k.model.input_dim(),
                k.feature_dim()
            )));
        }
        if let Some(s) = &k.support {
            if s.dim() != k.feature_dim() {
                return Err(PyValueError::new_err(format!(
                    "the support box has {} features, the model reads {}",
                    s.dim(),
                    k.feature_dim()
                )));
            }
        }
        Ok(k)
    }

    /// Features of B samples, row-major (B × feature_dim); `x` is B × input_dim. In
    /// `Inputs` mode that is `x` itself, borrowed.
    fn featurize<'a>(&self, x: &'a [f64], rows: usize) -> PyResult<Cow<'a, [f64]>> {
        let Features::Signals { task, fields, dim } = &self.features else {
            return Ok(Cow::Borrowed(x));
        };
        let d = self.input_dim;
        let cols: Vec<(String, bindings::Columns)> = fields
            .iter()
            .map(|(name, off, w)| {
                let c = (0..*w)
                    .map(|j| (0..rows).map(|i| x[i * d + off + j]).collect())
                    .collect();
                (name.clone(), bindings::Columns(c))
            })
            .collect();
        let values =
            bindings::compute_signals(task, |n| cols.iter().find(|(f, _)| f == n).map(|(_, c)| c))
                .map_err(value_err)?;
        let mut out = vec![0.0; rows * dim];
        let mut j = 0;
        for v in values {
            for c in v.0 {
                for (i, x) in c.into_iter().enumerate() {
                    out[i * dim + j] = x;
                }
                j += 1;
            }
        }
        Ok(Cow::Owned(out))
    }

    fn check_width(&self, width: usize) -> PyResult<()> {
        if width != self.input_dim {
            return Err(PyValueError::new_err(format!(
                "reward input has width {width}, expected {}",
                self.input_dim
            )));
        }
        Ok(())
    }
}

fn f32_layer(w: &PyReadonlyArray2<'_, f32>) -> PyResult<Vec<f32>> {
    Ok(w.as_array().iter().copied().collect())
}

#[pymethods]
impl PyRewardKernel {
    /// An MLP: `layers` are (W (in, out) float32, b (out,) float32) of the hidden layers
    /// (standardisation folded into the first), `out_w` (last hidden,) and `out_b` the
    /// output layer. `task` None: the model reads the inputs; otherwise the task's signals.
    #[staticmethod]
    #[pyo3(signature = (task, inputs, layers, out_w, out_b, range, support=None))]
    fn mlp(
        task: Option<PyRef<'_, PyTask>>,
        inputs: Vec<(String, usize)>,
        layers: Vec<(PyReadonlyArray2<'_, f32>, PyReadonlyArray1<'_, f32>)>,
        out_w: PyReadonlyArray1<'_, f32>,
        out_b: f32,
        range: f64,
        support: Option<SupportArrays<'_>>,
    ) -> PyResult<Self> {
        guard(|| {
            let (input_dim, feats) = features(task.as_deref(), inputs)?;
            let mut ls = Vec::with_capacity(layers.len());
            for (w, b) in &layers {
                if w.shape()[1] != b.len() {
                    return Err(PyValueError::new_err(format!(
                        "layer weights have {} outputs, biases {}",
                        w.shape()[1],
                        b.len()
                    )));
                }
                ls.push((f32_layer(w)?, b.as_array().to_vec()));
            }
            let first_in = layers.first().map_or(out_w.len(), |(w, _)| w.shape()[0]);
            let m = Mlp::new(first_in, ls, out_w.as_array().to_vec(), out_b, range)
                .map_err(value_err)?;
            Self::new(
                input_dim,
                feats,
                RewardModel::Mlp(m),
                support_of(support, range)?,
            )
        })
    }

    /// An exact GP's posterior mean (see `GPReward`): `z` (n, d) standardised training
    /// inputs divided by the lengthscales, `alpha` (n,), `mean`/`std`/`lengthscale` (d,).
    #[staticmethod]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (task, inputs, z, alpha, mean, std, lengthscale, outputscale, y_scale, constant, range, support=None))]
    fn gp(
        task: Option<PyRef<'_, PyTask>>,
        inputs: Vec<(String, usize)>,
        z: PyReadonlyArray2<'_, f64>,
        alpha: PyReadonlyArray1<'_, f64>,
        mean: PyReadonlyArray1<'_, f64>,
        std: PyReadonlyArray1<'_, f64>,
        lengthscale: PyReadonlyArray1<'_, f64>,
        outputscale: f64,
        y_scale: f64,
        constant: f64,
        range: f64,
        support: Option<SupportArrays<'_>>,
    ) -> PyResult<Self> {
        guard(|| {
            let (input_dim, feats) = features(task.as_deref(), inputs)?;
            if z.shape()[1] != mean.len() {
                return Err(PyValueError::new_err(format!(
                    "Z has {} columns, mean {} entries",
                    z.shape()[1],
                    mean.len()
                )));
            }
            let g = Gp::new(
                z.as_array().iter().copied().collect(),
                alpha.as_array().to_vec(),
                mean.as_array().to_vec(),
                &std.as_array().to_vec(),
                &lengthscale.as_array().to_vec(),
                GpScalars {
                    outputscale,
                    y_scale,
                    constant,
                    range,
                },
            )
            .map_err(value_err)?;
            Self::new(
                input_dim,
                feats,
                RewardModel::Gp(g),
                support_of(support, range)?,
            )
        })
    }

    #[getter]
    fn input_dim(&self) -> PyResult<usize> {
        guard(|| Ok(self.input_dim))
    }

    #[getter(feature_dim)]
    fn py_feature_dim(&self) -> PyResult<usize> {
        guard(|| Ok(self.feature_dim()))
    }

    /// R(x) of one reward-input vector (shape (input_dim,)).
    fn __call__(&self, x: PyReadonlyArray1<'_, f64>) -> PyResult<f64> {
        guard(|| {
            let x = x.as_array();
            self.check_width(x.len())?;
            // A strided view (a column slice of a 2-D array) is copied; a contiguous one is not.
            let owned;
            let v = match x.as_slice() {
                Some(v) => v,
                None => {
                    owned = x.to_vec();
                    &owned
                }
            };
            let f = self.featurize(v, 1)?;
            match &self.support {
                Some(s) => s.predict(&self.model, &f),
                None => self.model.predict(&f),
            }
            .map_err(value_err)
        })
    }

    /// R of every row of `x` (shape (B, input_dim)).
    fn predict<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        guard(|| {
            let shape = x.shape().to_vec();
            self.check_width(shape[1])?;
            let v: Vec<f64> = x.as_array().iter().copied().collect();
            let f = self.featurize(&v, shape[0])?;
            let (model, support) = (&self.model, &self.support);
            // Relabelling a replay buffer is 10⁵–10⁶ rows: no reason to hold the GIL.
            let out = py
                .detach(|| match support {
                    Some(s) => s.predict_rows(model, &f),
                    None => model.predict_rows(&f),
                })
                .map_err(value_err)?;
            Ok(PyArray1::from_vec(py, out))
        })
    }
}
