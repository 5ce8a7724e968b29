//! Arrays against declared types. A task declares each signal's type (and the env schema
//! each observation field's), so a wrong shape is caught here with the shape given and
//! the shape expected; without it a (N, 4) array for a `vec3` was read as its first
//! three columns, and an (N, 1) array for a `scalar` came out as "signal missing".

use numpy::{PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use stlc_compiler::types::Ty;

/// A numpy shape as Python prints it: `(5,)`, `(5, 3)`.
pub(crate) fn py_shape(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => {
            let parts: Vec<String> = shape.iter().map(usize::to_string).collect();
            format!("({})", parts.join(", "))
        }
    }
}

/// The shape of `n` samples of a value of type `ty`.
fn expected_shape(ty: Ty, n: usize) -> Vec<usize> {
    match ty {
        Ty::Vec(k) => vec![n, k],
        _ => vec![n],
    }
}

/// Checks every given array whose name is declared (`declared`: name and type) against
/// its declaration; names not declared are left to the caller. `what` is "signal" or
/// "observation field". Booleans: a bool array, or numbers that are all 0 or 1 (what
/// `signals_from_obs` returns); a bool array for anything else is a `TypeError`.
pub(crate) fn check_declared<'a>(
    what: &str,
    declared: impl Iterator<Item = (&'a str, Ty)> + Clone,
    names: &[String],
    arrays: &[PyReadonlyArrayDyn<'_, f64>],
    is_bool: &[bool],
) -> PyResult<()> {
    if names.len() != arrays.len() || names.len() != is_bool.len() {
        return Err(PyValueError::new_err(
            "names, arrays and kinds must have the same length",
        ));
    }
    for ((name, arr), &given_bool) in names.iter().zip(arrays).zip(is_bool) {
        let Some((_, ty)) = declared.clone().find(|(d, _)| *d == name.as_str()) else {
            continue;
        };
        let shape = arr.shape();
        let n = shape.first().copied().unwrap_or(0);
        let want = expected_shape(ty, n);
        if shape != want.as_slice() {
            return Err(PyValueError::new_err(format!(
                "{what} `{name}` has shape {}, but it is declared `{ty}`: expected {}",
                py_shape(shape),
                py_shape(&want)
            )));
        }
        if given_bool && ty != Ty::Bool {
            return Err(PyTypeError::new_err(format!(
                "{what} `{name}` is declared `{ty}`, but a bool array was given: pass numbers \
                 (e.g. `x.astype(float)` if 0/1 is meant)"
            )));
        }
        if ty == Ty::Bool && !given_bool {
            // NaN is left to the trace checks, which name its index the same way.
            let view = arr.as_array();
            if let Some((i, v)) = view
                .iter()
                .enumerate()
                .find(|(_, v)| !v.is_nan() && **v != 0.0 && **v != 1.0)
            {
                return Err(PyValueError::new_err(format!(
                    "{what} `{name}` is declared `bool`: expected True/False or 0/1, got {v} at sample {i}"
                )));
            }
        }
    }
    Ok(())
}
