//! No Rust panic reaches Python. PyO3 turns a panic into `pyo3_runtime.PanicException`,
//! a `BaseException` that `except Exception` does not catch, so a bug would take down a
//! training loop that guards its calls the ordinary way. Every exported function and
//! method therefore runs its body through [`guard`] (or [`guard_state`] when it mutates
//! state that a panic could leave half-updated), which turns a panic into
//! `stlc.InternalError`, a `RuntimeError`. `tests/python/test_hostile_api.py` scans this
//! crate and fails when an entry point's body does not start with one of the two.

use std::panic::{catch_unwind, AssertUnwindSafe};

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

pyo3::create_exception!(
    stlc,
    InternalError,
    PyRuntimeError,
    "A bug in stlc (a Rust panic caught at the Python boundary); please report it with the call that caused it."
);

/// The text of a panic payload (`panic!` with a literal or with a format string).
fn panic_message(payload: &(dyn std::any::Any + Send)) -> &str {
    if let Some(s) = payload.downcast_ref::<&str>() {
        s
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s
    } else {
        "(no message)"
    }
}

fn internal_error(payload: &(dyn std::any::Any + Send)) -> PyErr {
    InternalError::new_err(format!(
        "internal error in stlc: {}. This is a bug, not a problem with your input; please \
         report it with the call that caused it",
        panic_message(payload)
    ))
}

/// Runs an entry point's body; a panic becomes `InternalError`. `AssertUnwindSafe` is
/// sound here because the bodies guarded this way only read shared state (frozen
/// classes, arguments): a panic cannot leave anything half-updated behind.
pub(crate) fn guard<T>(body: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    catch_unwind(AssertUnwindSafe(body)).unwrap_or_else(|p| Err(internal_error(&*p)))
}

/// [`guard`] for a body that mutates an object: after a panic the object's state is
/// unknown, so `broken` is set and every later call raises `InternalError` instead of
/// computing from that state (a silently wrong number).
pub(crate) fn guard_state<T>(broken: &mut bool, body: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    if *broken {
        return Err(InternalError::new_err(
            "this object hit an internal error in stlc earlier and its state is unreliable; \
             build a new one (and please report the first error)",
        ));
    }
    catch_unwind(AssertUnwindSafe(body)).unwrap_or_else(|p| {
        *broken = true;
        Err(internal_error(&*p))
    })
}
