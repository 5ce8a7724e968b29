"""The Python API: values, errors that name the culprit, and no crash whatever is passed."""

from __future__ import annotations

import numpy as np
import pytest
import stlc
from hypothesis import given, settings
from hypothesis import strategies as st


def test_values_and_vectors() -> None:
    x = np.array([0.5, 0.2, -1.0, 0.3])
    assert stlc.robustness("always[0,10](x > 0.1)", {"x": x}) == pytest.approx(-1.1)
    sig = stlc.robustness_signal("eventually[1,2](x > 0.1)", {"x": x})
    assert sig.dtype == np.float64 and sig.shape == (4,)
    assert sig[-1] == -np.inf
    v = np.array([[3.0, 4.0], [0.0, 1.0]])
    assert stlc.robustness("norm(v) < 6", {"v": v}) == pytest.approx(1.0)
    assert stlc.robustness("v[1] > 3", {"v": v}) == pytest.approx(1.0)
    # Lists and integer arrays are converted; booleans are ±inf.
    assert stlc.robustness("x > 0", {"x": [1, 2]}) == 1.0
    assert stlc.robustness("b", {"b": np.array([True, False])}) == np.inf
    # Durations use dt.
    assert stlc.robustness("eventually[0s, 0.2s](x > 0.4)", {"x": x}, dt=0.1) == pytest.approx(0.1)


def test_compile_error_carries_diagnostics() -> None:
    with pytest.raises(stlc.CompileError) as info:
        stlc.robustness("always (z > 0)", {"x": [1.0]})
    err = info.value
    assert isinstance(err, ValueError)
    assert err.diagnostics[0]["code"] == "E0024"
    assert err.diagnostics[0]["range"]["start"]["column"] == 9
    assert "1:9" in err.rendered and "did you mean `x`?" in err.rendered
    with pytest.raises(stlc.CompileError):
        stlc.robustness("always[0, 1s](x > 0)", {"x": [1.0]}, dt=0.3)


@pytest.mark.parametrize(
    "signals,message",
    [
        ({"x": [1.0, np.nan]}, "signal `x` is NaN at sample 1"),
        ({"x": [1.0, np.inf, 2.0]}, "signal `x` is inf at sample 1"),
        ({"x": [1.0, 2.0], "y": [1.0]}, "signal `y` has 1 samples"),
        ({"x": []}, "empty"),
        ({"x": np.zeros((2, 2, 2))}, "signal `x` has shape (2, 2, 2)"),
        ({"y": [1.0]}, "unknown signal `x`"),
        ({"x": [[1.0], [2.0, 3.0]]}, "signal `x`"),
    ],
)
def test_bad_traces_name_the_signal(signals: dict, message: str) -> None:
    with pytest.raises(ValueError) as info:
        stlc.robustness("x > 0", signals)
    assert message in str(info.value)


def test_wrong_types() -> None:
    with pytest.raises(TypeError):
        stlc.robustness(42, {"x": [1.0]})  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        stlc.robustness("x > 0", [1.0])  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        stlc.robustness("x > 0", {3: [1.0]})  # type: ignore[dict-item]
    # Strings are the wrong kind of value (they used to be a ValueError).
    with pytest.raises(TypeError, match="signal `x`: expected real numbers"):
        stlc.robustness("x > 0", {"x": ["a", "b"]})
    with pytest.raises(ValueError):
        stlc.robustness("x > 0", {"x": [1.0]}, dt=0.0)


junk = st.recursive(
    st.none() | st.booleans() | st.floats(allow_nan=True) | st.integers() | st.text(max_size=5),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=3), inner, max_size=3),
    max_leaves=12,
)


@settings(max_examples=300, deadline=None)
@given(
    formula=st.text(max_size=40),
    signals=st.dictionaries(st.text(max_size=3), junk, max_size=3),
    dt=st.floats(),
)
def test_nothing_crashes_the_interpreter(formula: str, signals: dict, dt: float) -> None:
    try:
        stlc.robustness_signal(formula, signals, dt)
    except (ValueError, TypeError):
        pass


task_junk = st.dictionaries(
    st.sampled_from(["hinge", "to_handle", "x", ""]),
    st.one_of(
        junk,
        st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=6),
        st.lists(st.lists(st.floats(), min_size=0, max_size=4), max_size=4),
    ),
    max_size=3,
)


@settings(max_examples=300, deadline=None)
@given(trace=task_junk, spec=st.text(max_size=6))
def test_task_methods_never_crash(trace: dict, spec: str) -> None:
    from pathlib import Path

    t = stlc.load(Path(__file__).resolve().parents[2] / "tasks" / "door.task")
    for call in (
        lambda: t.robustness(trace),
        lambda: t.robustness(trace, normalized=True),
        lambda: t.robustness_signal(trace, spec),
        lambda: t.prefix_robustness(trace),
        lambda: t.signals_from_obs(trace),
        lambda: t.monitor().push_many(trace),
        lambda: t.monitor().push(trace),
    ):
        try:
            call()
        except (ValueError, TypeError):
            pass
