//! The `stlc._stlc` extension: the compiler front end and the runtime on numpy arrays.
//! The pure-Python package `stlc` wraps it (argument normalisation, docstrings).

use std::borrow::Cow;

mod reward_kernel;

use numpy::{PyArray1, PyArrayDyn, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyList;

use numpy::{PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::{PyFileNotFoundError, PyOSError};
use stlc_compiler::{
    bindings, check_source_with, compile_formula, hir, ir, render, show, types::Ty, Diagnostic,
    Overrides, SourceFile,
};
use stlc_runtime::{
    normalize, prefix_robustness, try_evaluate, try_evaluate_with, Monitor, Program, Trace,
};

pyo3::create_exception!(stlc, CompileError, PyValueError, "A task or formula does not compile; `diagnostics` holds the structured diagnostics and `rendered` the text with line:col.");

/// Raises `CompileError` with the rendered text and the diagnostics as dicts.
fn compile_error<'a>(
    py: Python<'_>,
    sources: impl Into<render::Sources<'a>>,
    diags: &[Diagnostic],
) -> PyErr {
    let sources = sources.into();
    let rendered = render::render_plain(sources, diags);
    let err = CompileError::new_err(rendered.clone());
    let list = PyList::empty(py);
    for d in diags {
        let json = render::diagnostic_json(sources, d).to_string();
        if let Ok(obj) = py
            .import("json")
            .and_then(|m| m.call_method1("loads", (json,)))
        {
            let _ = list.append(obj);
        }
    }
    let value = err.value(py);
    let _ = value.setattr("diagnostics", list);
    let _ = value.setattr("rendered", rendered);
    err
}

/// A signal's samples as one or more contiguous columns.
struct Columns<'a> {
    names: Vec<(String, Ty)>,
    cols: Vec<(String, Cow<'a, [f64]>)>,
    len: Option<usize>,
}

fn columns<'a>(
    names: &[String],
    arrays: &'a [PyReadonlyArrayDyn<'_, f64>],
    bools: &[bool],
) -> PyResult<Columns<'a>> {
    if names.len() != arrays.len() || names.len() != bools.len() {
        return Err(PyValueError::new_err(
            "names, arrays and kinds must have the same length",
        ));
    }
    let mut out = Columns {
        names: Vec::new(),
        cols: Vec::new(),
        len: None,
    };
    for ((name, arr), &is_bool) in names.iter().zip(arrays).zip(bools) {
        let shape = arr.shape().to_vec();
        let n = shape.first().copied().unwrap_or(0);
        if let Some(len) = out.len {
            if n != len {
                return Err(PyValueError::new_err(format!(
                    "signal `{name}` has {n} samples, but the other signals have {len}"
                )));
            }
        }
        out.len = Some(n);
        match shape.len() {
            1 => {
                let data: Cow<'a, [f64]> = match arr.as_slice() {
                    Ok(s) => Cow::Borrowed(s),
                    Err(_) => Cow::Owned(arr.as_array().iter().copied().collect()),
                };
                out.names
                    .push((name.clone(), if is_bool { Ty::Bool } else { Ty::Scalar }));
                out.cols.push((name.clone(), data));
            }
            2 => {
                let k = shape[1];
                if k == 0 || k > 64 {
                    return Err(PyValueError::new_err(format!(
                        "signal `{name}` has shape {shape:?}; a vector signal has 1 to 64 components"
                    )));
                }
                let view = arr.as_array();
                for j in 0..k {
                    let col: Vec<f64> = (0..n).map(|i| view[[i, j]]).collect();
                    out.cols.push((format!("{name}[{j}]"), Cow::Owned(col)));
                }
                out.names.push((name.clone(), Ty::Vec(k)));
            }
            _ => {
                return Err(PyValueError::new_err(format!(
                    "signal `{name}` has shape {shape:?}; expected (N,) or (N, k)"
                )))
            }
        }
    }
    Ok(out)
}

/// The trace of `program`'s inputs from the given columns (no copy).
/// The trace of the program's inputs. `deferred`: leave the NaN/±∞ checks of real
/// columns to the evaluator ([`try_evaluate`]), which does them while its kernels read
/// the values instead of in a pass of their own.
fn make_trace<'a>(program: &Program, cols: &'a Columns<'_>, deferred: bool) -> PyResult<Trace<'a>> {
    let len = cols.len.unwrap_or(0);
    if len == 0 {
        return Err(PyValueError::new_err(
            "the trace is empty: robustness needs at least one sample",
        ));
    }
    if program.inputs.is_empty() {
        return Ok(Trace::empty_columns(len));
    }
    let lookup = |name: &str| {
        cols.cols
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, c)| c.as_ref())
    };
    if deferred {
        Trace::from_lookup_deferred(program, lookup).map_err(value_err)
    } else {
        Trace::from_lookup(program, lookup).map_err(value_err)
    }
}

fn run(py: Python<'_>, program: &Program, cols: &Columns<'_>) -> PyResult<Vec<Vec<f64>>> {
    let trace = make_trace(program, cols, true)?;
    py.detach(|| try_evaluate(program, &trace))
        .map_err(value_err)
}

/// `_robustness_signal(formula, names, arrays, is_bool, dt)`: the whole robustness
/// signal of an ad-hoc formula. Arrays are float64, (N,) or (N, k).
#[pyfunction]
fn _robustness_signal<'py>(
    py: Python<'py>,
    formula: &str,
    names: Vec<String>,
    arrays: Vec<PyReadonlyArrayDyn<'py, f64>>,
    is_bool: Vec<bool>,
    dt: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(PyValueError::new_err(format!(
            "dt must be a positive number of seconds, got {dt}"
        )));
    }
    let cols = columns(&names, &arrays, &is_bool)?;
    let adhoc = compile_formula(formula, &cols.names, Some(dt))
        .map_err(|diags| compile_error(py, &SourceFile::new("<formula>", formula), &diags))?;
    let program = ir::lower_formula(&adhoc, true);
    let mut out = run(py, &program, &cols)?;
    Ok(PyArray1::from_vec(py, out.remove(0)))
}

/// Accepts only float64 arrays (the wrapper converts); anything else is a TypeError
/// naming the signal.
#[pyfunction]
fn _check_array(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<()> {
    if obj.cast::<PyArrayDyn<f64>>().is_err() {
        return Err(PyTypeError::new_err(format!(
            "signal `{name}` must be a float64 numpy array"
        )));
    }
    Ok(())
}

/// A checked task: its specs lowered once to the optimised program.
#[pyclass(module = "stlc", frozen, name = "_Task")]
struct PyTask {
    task: hir::Task,
    program: Program,
}

/// The name the override text is shown under in a `CompileError`.
const OVERRIDES_NAME: &str = "<overrides>";

fn task_from_source(
    py: Python<'_>,
    name: &str,
    text: &str,
    base: Option<&std::path::Path>,
    overrides: Option<Vec<String>>,
) -> PyResult<PyTask> {
    let overrides = Overrides::new(OVERRIDES_NAME, overrides.unwrap_or_default());
    let out = check_source_with(text, base, &overrides);
    let file = SourceFile::new(name, text);
    match out.task {
        Some(task) => {
            let program = ir::lower_task(&task, true);
            Ok(PyTask { task, program })
        }
        None => Err(compile_error(
            py,
            render::Sources::new(&file, out.overrides.as_ref()),
            &out.diagnostics,
        )),
    }
}

/// `_load(path, overrides=None)`: reads and checks a task file; `overrides` are
/// `block.key=value` strings.
#[pyfunction]
#[pyo3(signature = (path, overrides=None))]
fn _load(
    py: Python<'_>,
    path: std::path::PathBuf,
    overrides: Option<Vec<String>>,
) -> PyResult<PyTask> {
    let file = stlc_compiler::load(&path).map_err(|e| match &e {
        stlc_compiler::LoadError::Io(_, io) if io.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err((
                2,
                "No such file or directory",
                path.display().to_string(),
            ))
        }
        other => PyOSError::new_err(other.to_string()),
    })?;
    let dir = stlc_compiler::task_dir(&path);
    task_from_source(py, &file.name, &file.text, Some(dir), overrides)
}

/// `_compile(source, name, base_dir=None, overrides=None)`: checks a task given as text.
#[pyfunction]
#[pyo3(signature = (source, name, base_dir=None, overrides=None))]
fn _compile(
    py: Python<'_>,
    source: &str,
    name: &str,
    base_dir: Option<std::path::PathBuf>,
    overrides: Option<Vec<String>>,
) -> PyResult<PyTask> {
    task_from_source(py, name, source, base_dir.as_deref(), overrides)
}

fn value_err(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

#[pymethods]
impl PyTask {
    /// The resolved task as JSON (the `stlc show --format json` document).
    fn describe(&self) -> String {
        show::json(&self.task).to_string()
    }

    /// Program input columns (signal names, vector components as `v[i]`).
    fn input_names(&self) -> Vec<String> {
        self.program.inputs.iter().map(|i| i.name.clone()).collect()
    }

    fn spec_names(&self) -> Vec<String> {
        self.task.specs.iter().map(|s| s.name.clone()).collect()
    }

    /// The optimised program, one node per line.
    fn ir(&self) -> String {
        self.program.to_string()
    }

    /// The observation fields the signal bindings read.
    fn fields_read(&self) -> Vec<String> {
        bindings::fields_read(&self.task)
    }

    /// ρ(φ, τ, 0) of every spec.
    fn robustness<'py>(
        &self,
        py: Python<'py>,
        names: Vec<String>,
        arrays: Vec<PyReadonlyArrayDyn<'py, f64>>,
        is_bool: Vec<bool>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let cols = columns(&names, &arrays, &is_bool)?;
        let program = &self.program;
        let trace = make_trace(program, &cols, true)?;
        // Only ρ at t = 0: the signals' buffers stay in the evaluator's pool.
        let rho = py
            .detach(|| try_evaluate_with(program, &trace, |s| s.iter().map(|s| s[0]).collect()))
            .map_err(value_err)?;
        Ok(PyArray1::from_vec(py, rho))
    }

    /// The whole robustness signal of one spec.
    fn robustness_signal<'py>(
        &self,
        py: Python<'py>,
        names: Vec<String>,
        arrays: Vec<PyReadonlyArrayDyn<'py, f64>>,
        is_bool: Vec<bool>,
        spec: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let Some(k) = self.task.specs.iter().position(|s| s.name == spec) else {
            let known = self.spec_names().join(", ");
            return Err(PyValueError::new_err(format!(
                "task `{}` has no spec `{spec}`; its specs are {known}",
                self.task.name
            )));
        };
        let cols = columns(&names, &arrays, &is_bool)?;
        let mut signals = run(py, &self.program, &cols)?;
        Ok(PyArray1::from_vec(py, signals.swap_remove(k)))
    }

    /// p_t = ρ(φ, τ[0..=t], 0) for every spec (rows) and t (columns).
    fn prefix_robustness<'py>(
        &self,
        py: Python<'py>,
        names: Vec<String>,
        arrays: Vec<PyReadonlyArrayDyn<'py, f64>>,
        is_bool: Vec<bool>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let cols = columns(&names, &arrays, &is_bool)?;
        let len = cols.len.unwrap_or(0);
        let program = &self.program;
        let trace = make_trace(program, &cols, false)?;
        let rows = py.detach(|| prefix_robustness(program, &trace));
        let flat: Vec<f64> = rows.concat();
        let arr = PyArray1::from_vec(py, flat);
        arr.reshape([rows.len(), len])
    }

    /// Normalised robustness Δ·tanh(ρ/scale) (or the piecewise-linear map), per spec.
    fn normalize<'py>(
        &self,
        py: Python<'py>,
        raw: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let raw = raw.as_slice()?;
        if raw.len() != self.task.specs.len() {
            return Err(PyValueError::new_err(format!(
                "expected {} values (one per spec), got {}",
                self.task.specs.len(),
                raw.len()
            )));
        }
        let l = &self.task.learn;
        let out = raw
            .iter()
            .zip(&self.task.specs)
            .map(|(r, s)| normalize(*r, s.scale, l.delta, l.normalize))
            .collect();
        Ok(PyArray1::from_vec(py, out))
    }

    /// The task's signals from observation fields over T samples.
    fn signals_from_obs<'py>(
        &self,
        py: Python<'py>,
        names: Vec<String>,
        arrays: Vec<PyReadonlyArrayDyn<'py, f64>>,
    ) -> PyResult<Vec<(String, Bound<'py, PyArrayDyn<f64>>)>> {
        let mut fields: Vec<(String, bindings::Columns)> = Vec::new();
        for (name, arr) in names.iter().zip(&arrays) {
            let shape = arr.shape().to_vec();
            let view = arr.as_array();
            let cols = match shape.len() {
                1 => vec![view.iter().copied().collect()],
                2 => (0..shape[1])
                    .map(|j| (0..shape[0]).map(|i| view[[i, j]]).collect())
                    .collect(),
                _ => {
                    return Err(PyValueError::new_err(format!(
                        "observation field `{name}` has shape {shape:?}; expected (T,) or (T, k)"
                    )))
                }
            };
            fields.push((name.clone(), bindings::Columns(cols)));
        }
        let values = bindings::compute_signals(&self.task, |n| {
            fields.iter().find(|(f, _)| f == n).map(|(_, c)| c)
        })
        .map_err(value_err)?;
        let mut out = Vec::new();
        for (sig, v) in self.task.signals.iter().zip(values) {
            let t = v.0.first().map_or(0, Vec::len);
            let arr = if matches!(sig.ty, Ty::Vec(_)) {
                let k = v.0.len();
                let mut flat = vec![0.0; t * k];
                for (j, c) in v.0.iter().enumerate() {
                    for (i, x) in c.iter().enumerate() {
                        flat[i * k + j] = *x;
                    }
                }
                PyArray1::from_vec(py, flat)
                    .reshape(vec![t, k])?
                    .to_dyn()
                    .clone()
            } else {
                PyArray1::from_vec(py, v.0.into_iter().next().unwrap_or_default())
                    .to_dyn()
                    .clone()
            };
            out.push((sig.name.clone(), arr));
        }
        Ok(out)
    }

    /// A fresh online monitor over the task's specs.
    fn monitor(&self) -> PyMonitor {
        PyMonitor {
            inner: Monitor::new(self.program.clone()),
        }
    }
}

/// The online monitor (see `stlc_runtime::Monitor`); inputs in `Task.input_names()` order.
#[pyclass(module = "stlc", name = "_Monitor")]
struct PyMonitor {
    inner: Monitor,
}

#[pymethods]
impl PyMonitor {
    /// One sample: one value per input column.
    fn push(&mut self, values: PyReadonlyArray1<'_, f64>) -> PyResult<()> {
        let v = values.as_slice()?;
        let need = self.inner.program().inputs.len();
        if v.len() != need {
            return Err(PyValueError::new_err(format!(
                "expected {need} values (one per input), got {}",
                v.len()
            )));
        }
        self.inner.push(v).map_err(value_err)
    }

    /// One sample as plain float arguments, one per input (the fastest path from Python).
    #[pyo3(signature = (*values))]
    fn push_floats(&mut self, values: Vec<f64>) -> PyResult<()> {
        let need = self.inner.program().inputs.len();
        if values.len() != need {
            return Err(PyValueError::new_err(format!(
                "expected {need} values (one per input), got {}",
                values.len()
            )));
        }
        self.inner.push(&values).map_err(value_err)
    }

    /// A chunk: shape (inputs, k), one row per input column.
    fn push_many(&mut self, py: Python<'_>, chunk: PyReadonlyArray2<'_, f64>) -> PyResult<()> {
        let shape = chunk.shape().to_vec();
        let need = self.inner.program().inputs.len();
        if shape[0] != need {
            return Err(PyValueError::new_err(format!(
                "expected {need} rows (one per input), got {}",
                shape[0]
            )));
        }
        let data = chunk.as_slice()?;
        let k = shape[1];
        let rows: Vec<&[f64]> = (0..need).map(|j| &data[j * k..(j + 1) * k]).collect();
        let inner = &mut self.inner;
        py.detach(|| inner.push_many(&rows)).map_err(value_err)
    }

    /// Newly final values of every spec.
    fn verdicts<'py>(&mut self, py: Python<'py>) -> Vec<Bound<'py, PyArray1<f64>>> {
        (0..self.inner.program().roots.len())
            .map(|r| PyArray1::from_vec(py, self.inner.verdicts(r)))
            .collect()
    }

    /// Current values of every spec for the trace so far.
    fn current<'py>(&mut self, py: Python<'py>) -> Vec<Bound<'py, PyArray1<f64>>> {
        (0..self.inner.program().roots.len())
            .map(|r| PyArray1::from_slice(py, self.inner.current(r)))
            .collect()
    }

    fn finish(&mut self) {
        self.inner.finish();
    }

    /// Each spec's delay in samples (`None`: unbounded future).
    fn delays(&self) -> Vec<Option<u64>> {
        self.inner.delays().to_vec()
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }
}

/// PGA(τ) = Σν − λ·Σ_{i<j}|ν_i − ν_j| of one trajectory's normalised robustness.
#[pyfunction]
fn pga(values: Vec<f64>, lam: f64) -> PyResult<f64> {
    stlc_runtime::pga(&values, lam).map_err(value_err)
}

/// PeGLearn over trajectories (rows: one normalised robustness per spec): the global
/// graph's edges (from, to, weight), node weights |Φ| − |ancestors|, softmax spec
/// weights, and each trajectory's cumulative fitness ρ̃ᵀw.
#[pyfunction]
fn peglearn<'py>(
    py: Python<'py>,
    trajectories: Vec<Vec<f64>>,
    eps: f64,
) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    let r = stlc_runtime::peglearn(&trajectories, eps).map_err(value_err)?;
    let d = pyo3::types::PyDict::new(py);
    let edges: Vec<(usize, usize, f64)> = r
        .graph
        .edges
        .iter()
        .map(|e| (e.from, e.to, e.weight))
        .collect();
    d.set_item("edges", edges)?;
    d.set_item("node_weights", r.node_weights)?;
    d.set_item("spec_weights", PyArray1::from_vec(py, r.spec_weights))?;
    d.set_item("fitness", PyArray1::from_vec(py, r.fitness))?;
    Ok(d)
}

/// Algorithm 1's frontier update from the PGAs of the frontier and the candidate.
/// `strategy`: "replace", "merge(min|max|mean)" or "naive_merge". Returns the indices kept
/// (into frontier followed by candidate), and the statistics and convergence verdict.
#[pyfunction]
fn update_frontier<'py>(
    py: Python<'py>,
    frontier: Vec<f64>,
    candidate: Vec<f64>,
    strategy: &str,
    buffer_size: usize,
    eta: f64,
) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    use stlc_runtime::{Statistic, UpdateStrategy};
    let s = match strategy {
        "replace" => UpdateStrategy::Replace,
        "naive_merge" => UpdateStrategy::NaiveMerge,
        "merge(min)" => UpdateStrategy::StrategicMerge(Statistic::Min),
        "merge(max)" => UpdateStrategy::StrategicMerge(Statistic::Max),
        "merge(mean)" => UpdateStrategy::StrategicMerge(Statistic::Mean),
        other => {
            return Err(PyValueError::new_err(format!(
                "strategy `{other}` is not one of replace, merge(min), merge(max), merge(mean), naive_merge"
            )))
        }
    };
    let u = stlc_runtime::update_frontier(&frontier, &candidate, s, buffer_size, eta)
        .map_err(value_err)?;
    let d = pyo3::types::PyDict::new(py);
    d.set_item("selected", u.selected.clone())?;
    d.set_item("frontier_len", u.frontier_len)?;
    d.set_item("frontier_stat", u.frontier_stat)?;
    d.set_item("candidate_stat", u.candidate_stat)?;
    d.set_item("updated", u.updated)?;
    d.set_item("converged", u.converged)?;
    Ok(d)
}

#[pymodule]
fn _stlc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(pga, m)?)?;
    m.add_function(wrap_pyfunction!(peglearn, m)?)?;
    m.add_function(wrap_pyfunction!(update_frontier, m)?)?;
    m.add("CompileError", m.py().get_type::<CompileError>())?;
    m.add_function(wrap_pyfunction!(_robustness_signal, m)?)?;
    m.add_function(wrap_pyfunction!(_check_array, m)?)?;
    m.add_function(wrap_pyfunction!(_load, m)?)?;
    m.add_function(wrap_pyfunction!(_compile, m)?)?;
    m.add_class::<PyTask>()?;
    m.add_class::<PyMonitor>()?;
    m.add_class::<reward_kernel::PyRewardKernel>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
