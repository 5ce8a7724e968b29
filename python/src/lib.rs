//! The `stlc._stlc` extension: the compiler front end and the runtime on numpy arrays.
//! The pure-Python package `stlc` wraps it (argument normalisation, docstrings).

use std::borrow::Cow;

use numpy::{PyArray1, PyArrayDyn, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyList;

use stlc_compiler::{compile_formula, ir, render, types::Ty, Diagnostic, SourceFile};
use stlc_runtime::{evaluate, Program, Trace};

pyo3::create_exception!(stlc, CompileError, PyValueError, "A task or formula does not compile; `diagnostics` holds the structured diagnostics and `rendered` the text with line:col.");

/// Raises `CompileError` with the rendered text and the diagnostics as dicts.
fn compile_error(py: Python<'_>, file: &SourceFile, diags: &[Diagnostic]) -> PyErr {
    let rendered = render::render_plain(file, diags);
    let err = CompileError::new_err(rendered.clone());
    let list = PyList::empty(py);
    for d in diags {
        let json = render::diagnostic_json(file, d).to_string();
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

fn run(py: Python<'_>, program: &Program, cols: &Columns<'_>) -> PyResult<Vec<Vec<f64>>> {
    let len = cols.len.unwrap_or(0);
    if len == 0 {
        return Err(PyValueError::new_err(
            "the trace is empty: robustness needs at least one sample",
        ));
    }
    let lookup = |name: &str| {
        cols.cols
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, c)| c.as_ref())
    };
    let trace = if program.inputs.is_empty() {
        Trace::empty_columns(len)
    } else {
        Trace::from_lookup(program, lookup).map_err(|e| PyValueError::new_err(e.to_string()))?
    };
    Ok(py.detach(|| evaluate(program, &trace)))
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

#[pymodule]
fn _stlc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("CompileError", m.py().get_type::<CompileError>())?;
    m.add_function(wrap_pyfunction!(_robustness_signal, m)?)?;
    m.add_function(wrap_pyfunction!(_check_array, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
