"""`stlc.Formula` (compile once, evaluate many, monitor without a task), timestamps for
irregular sampling (against RTAMT's dense-time monitor where the semantics coincide), the
one result type (`Robustness`), and explanations (`Task.explain`, `Formula.explain`)."""

from __future__ import annotations

import random
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rtamt
import stlc
from formulas import SIGNALS, formula
from hypothesis import given, settings
from hypothesis import strategies as st

TASKS = Path(__file__).resolve().parents[2] / "tasks"


def random_trace(rng: random.Random, n: int) -> dict[str, np.ndarray]:
    return {s: np.round(np.array([rng.uniform(-3, 3) for _ in range(n)]), 2) for s in SIGNALS}


# ---------------------------------------------------------------- Formula


def test_formula_compiles_once_and_agrees_with_the_module_functions() -> None:
    rng = random.Random(3)
    for _ in range(40):
        src = formula(rng, rng.randint(1, 4))
        f = stlc.Formula(src, {"x": "scalar", "y": "scalar"})
        for _ in range(3):
            tr = random_trace(rng, rng.randint(1, 15))
            assert f.robustness(tr) == stlc.robustness(src, tr), src
            np.testing.assert_array_equal(
                f.robustness_signal(tr), stlc.robustness_signal(src, tr), err_msg=src
            )


def test_formula_types_from_names_or_example_arrays() -> None:
    f = stlc.Formula(
        "norm(v) < 1 && b && x > 0", {"v": np.zeros((2, 3)), "b": np.array([True]), "x": "scalar"}
    )
    assert [(s.name, s.type) for s in f.signals] == [("v", "vec3"), ("b", "bool"), ("x", "scalar")]
    assert f.inputs == ["v[0]", "v[1]", "v[2]", "b", "x"] or set(f.inputs) == {
        "v[0]",
        "v[1]",
        "v[2]",
        "b",
        "x",
    }
    tr = {"v": np.full((3, 3), 0.1), "b": np.array([True, True, False]), "x": np.array([1.0, 2.0, 3.0])}
    assert f.robustness(tr) == stlc.robustness("norm(v) < 1 && b && x > 0", tr)
    with pytest.raises(
        ValueError, match=r"signals: `x` has type `matrix`; a signal is `scalar`, `bool` or `vecN`"
    ):
        stlc.Formula("x > 0", {"x": "matrix"})
    with pytest.raises(
        ValueError, match=r"`v` has shape \(3, 2\), but it is declared `vec3`: expected \(3, 3\)"
    ):
        f.robustness({**tr, "v": np.zeros((3, 2))})
    with pytest.raises(ValueError, match=r"signal `x` is missing from the trace.*declared `scalar`"):
        f.robustness({"v": tr["v"], "b": tr["b"]})
    with pytest.raises(TypeError, match="signals must be a dict"):
        stlc.Formula("x > 0", ["x"])  # type: ignore[arg-type]


def test_formula_hints_for_short_operators_and_colon_intervals() -> None:
    # `F`/`G` are the operators: as signal names they are refused up front, and in a
    # formula they get the hint.
    assert stlc.Formula("F(x > 0)", {"x": "scalar"}).robustness({"x": np.array([-1.0, 2.0])}) == 2.0
    with pytest.raises(
        ValueError, match="signals: `F` is the operator `eventually`, so it cannot name a signal"
    ):
        stlc.Formula("x > 0", {"F": "scalar", "x": "scalar"})
    with pytest.raises(stlc.CompileError) as e:
        stlc.Formula("always(G > 0)", {"x": "scalar"})
    assert "`G` is the operator `always`, so it cannot name a signal" in e.value.rendered
    with pytest.raises(stlc.CompileError) as e:
        stlc.Formula("always[0:10](x > 0)", {"x": "scalar"})
    assert "intervals are written with a comma: `[a, b]`" in e.value.rendered


def test_formula_monitor_needs_no_task() -> None:
    f = stlc.Formula("always[0,3](x > 0.1) || eventually[0,2](y < 0)", {"x": "scalar", "y": "scalar"})
    rng = random.Random(11)
    tr = random_trace(rng, 25)
    m = f.monitor()
    assert m.inputs == f.inputs
    for k in range(25):
        m.push({"x": tr["x"][k], "y": tr["y"][k]})
    m.finish()
    np.testing.assert_array_equal(m.current()["formula"], f.robustness_signal(tr))
    r = m.robustness()
    assert isinstance(r, stlc.Robustness) and r["formula"] == f.robustness(tr)


# ---------------------------------------------------------------- one result type


def test_task_robustness_is_a_mapping_by_spec_in_spec_order() -> None:
    door = stlc.load(TASKS / "door.task")
    tr = {
        "hinge": np.array([0.0, 0.1, 0.21, 0.15]),
        "to_handle": np.full((4, 3), 0.05),
        "handle": np.array([0.0, 0.5, 0.9, 0.9]),
    }
    r = door.robustness(tr)
    assert isinstance(r, stlc.Robustness)
    assert list(r) == door.spec_names == ["open", "reach", "turn"]
    assert r["open"] == pytest.approx(0.21 - 0.3)
    assert r["turn"] == pytest.approx(0.9 - 0.8)
    assert r.holds == {"open": False, "reach": True, "turn": True}
    np.testing.assert_array_equal(np.asarray(r), [r["open"], r["reach"], r["turn"]])
    # What the wrappers put in `info["stl_robustness"]` is the same items as a plain dict.
    assert dict(r) == {"open": r["open"], "reach": r["reach"], "turn": r["turn"]}
    norm = door.robustness(tr, normalized=True)
    np.testing.assert_array_equal(np.asarray(norm), door.normalize(r))
    m = door.monitor()
    m.push_many(tr)
    m.finish()
    assert m.robustness() == r
    with pytest.raises(KeyError, match="no spec 'nope'; the specs are open, reach, turn"):
        r["nope"]


# ---------------------------------------------------------------- timestamps


def test_regular_timestamps_give_the_sample_semantics() -> None:
    rng = random.Random(5)
    dt = 0.1
    for _ in range(40):
        src = formula(rng, rng.randint(1, 4))
        if "next" in src or "prev" in src or "until[" in src or "since[" in src:
            continue
        f = stlc.Formula(src, {"x": "scalar", "y": "scalar"}, dt=dt)
        tr = random_trace(rng, rng.randint(1, 15))
        n = len(tr["x"])
        times = 7.0 + np.arange(n) * dt
        np.testing.assert_array_equal(
            f.robustness_signal(tr, times=times), f.robustness_signal(tr), err_msg=src
        )


def test_bad_timestamps_are_value_errors_naming_times() -> None:
    f = stlc.Formula("eventually[0s, 1s](x > 0)", {"x": "scalar"}, dt=0.5)
    x = {"x": np.array([0.1, 0.2, 0.3])}
    cases: list[tuple[Any, str]] = [
        ([0.0, 1.0, 1.0], r"times must be strictly increasing, but times\[2\] = 1 follows 1"),
        ([0.0, 2.0, 1.0], r"times must be strictly increasing"),
        ([0.0, np.nan, 1.0], "times is NaN at sample 1"),
        ([0.0, 1.0], "times has 2 values, but the signals have 3 samples"),
        (np.zeros((3, 1)), r"times has shape \(3, 1\); expected \(N,\)"),
    ]
    for times, message in cases:
        with pytest.raises(ValueError, match=message):
            f.robustness(x, times=times)
    with pytest.raises(TypeError, match="times"):
        f.robustness(x, times=["a", "b", "c"])
    with pytest.raises(
        ValueError, match="times: this formula cannot be evaluated on a trace with timestamps: `next`"
    ):
        stlc.Formula("next (x > 0)", {"x": "scalar"}).robustness(x, times=[0.0, 1.0, 2.5])
    with pytest.raises(ValueError, match="`until` and `since` with a lower bound above 0"):
        stlc.Formula("(x > 0) until[1, 3] (x > 1)", {"x": "scalar"}).robustness(x, times=[0.0, 1.0, 2.5])


def test_task_robustness_with_timestamps_counts_the_sample_period() -> None:
    text = (TASKS / "panda_reach.task").read_text()
    assert "spec reach = eventually (d <= 0.2)" in text
    reach = stlc.compile(
        text.replace("spec reach = eventually (d <= 0.2)", "spec near = eventually[0s, 0.2s] (d <= 0.1)"),
        base_dir=TASKS,
    )
    dt = reach.env.sample_period
    d = np.array([0.5, 0.4, 0.05, 0.3])
    # Sample 2 at 0.5 s is outside [0, 0.2 s] once the times are stretched.
    assert dt == 0.04
    assert reach.robustness({"d": d}, times=np.arange(4) * dt)["near"] == pytest.approx(0.05)
    assert reach.robustness({"d": d})["near"] == pytest.approx(0.05)
    assert reach.robustness({"d": d}, times=np.array([0.0, 0.1, 0.5, 0.6]))["near"] == pytest.approx(-0.3)
    sig = reach.robustness_signal({"d": d}, "near", times=np.array([0.0, 0.1, 0.5, 0.6]))
    np.testing.assert_allclose(sig, [-0.3, -0.3, 0.05, -0.2])


def rtamt_dense(src: str, times: np.ndarray, sig: dict[str, np.ndarray]) -> list[list[float]]:
    spec = rtamt.StlDenseTimeSpecification()
    for name in SIGNALS:
        spec.declare_var(name, "float")
    spec.spec = src
    spec.parse()
    args = [[name, [[float(t), float(v)] for t, v in zip(times, sig[name])]] for name in SIGNALS]
    return spec.evaluate(*args)


def dense_cases():
    """One temporal operator over a predicate, combined by and/or: there RTAMT's dense
    piecewise-constant semantics, sampled at the sample times, is ours."""
    rng = random.Random(20261216)
    for i in range(80):
        parts = []
        reach = 0
        for _ in range(rng.randint(1, 2)):
            op = rng.choice(["always", "eventually", "historically", "once"])
            a = rng.randint(0, 2)
            b = a + rng.randint(0, 3)
            bound = f"[{a},{b}]" if rng.random() < 0.8 else ""
            if op in ("always", "eventually") and bound:
                reach = max(reach, a)
            s = rng.choice(SIGNALS)
            cmp = rng.choice([">=", "<="])
            parts.append(f"{op}{bound}({s} {cmp} {rng.randint(-4, 4) / 2})")
        src = f" {rng.choice(['and', 'or'])} ".join(parts)
        n = rng.randint(2, 14)
        times = np.round(np.cumsum([0.0] + [rng.choice([0.3, 0.5, 0.7, 1.0, 1.6]) for _ in range(n - 1)]), 6)
        sig = {s: np.round(np.array([rng.uniform(-3, 3) for _ in range(n)]), 2) for s in SIGNALS}
        yield pytest.param(src, times, sig, reach, id=f"d{i}")


@pytest.mark.parametrize("src,times,sig,reach", list(dense_cases()))
def test_timestamps_match_rtamt_dense_time(
    src: str, times: np.ndarray, sig: dict[str, np.ndarray], reach: int
) -> None:
    got = stlc.Formula(
        src.replace(" and ", " && ").replace(" or ", " || "), {"x": "scalar", "y": "scalar"}
    ).robustness_signal(sig, times=times)
    out = rtamt_dense(src, times, sig)
    starts = np.array([t for t, _ in out])
    for i, t in enumerate(times):
        # RTAMT holds the last value for ever; stlc's windows end with the trace. They
        # agree wherever every future window starts inside the trace.
        if t + reach > times[-1]:
            continue
        expected = out[int(np.searchsorted(starts, t, side="right")) - 1][1]
        if np.isinf(expected):
            assert got[i] == expected, f"{src} at t={t}"
        else:
            assert got[i] == pytest.approx(expected, abs=1e-9), f"{src} at t={t}: {times.tolist()}"


# ---------------------------------------------------------------- explanations


def test_task_explain_names_the_critical_predicate_and_time() -> None:
    door = stlc.load(TASKS / "door.task")
    tr = {
        "hinge": np.array([0.0, 0.1, 0.21, 0.15]),
        "to_handle": np.array([[0.5, 0.1, 0.1], [0.3, 0.1, 0], [0.1, 0.05, 0], [0.1, 0, 0]]),
        "handle": np.array([0.0, 0.3, 0.6, 0.7]),
    }
    ex = door.explain(tr)
    assert list(ex) == ["open", "reach", "turn"]
    e = ex["open"]
    assert (e.predicate, e.sample, e.cause, e.holds) == ("hinge >= 0.3", 2, "predicate", False)
    assert door.env.sample_period is not None
    assert e.time == pytest.approx(2 * door.env.sample_period)
    assert e.lhs is not None and e.rhs is not None
    assert (e.lhs.text, e.lhs.value, e.op, e.rhs.value) == ("hinge", 0.21, ">=", 0.3)
    assert e.value == e.robustness == door.robustness(tr)["open"]
    assert [p.op for p in e.path] == ["eventually", "predicate"]
    assert e.sentence() == f"`open` violated: hinge reached 0.21 at t = {e.time:.4g} s, needs ≥ 0.3"
    r = ex["reach"]
    assert r.holds and r.predicate == "norm(to_handle) <= 0.2" and r.sample == 3
    assert r.lhs is not None and r.lhs.value == pytest.approx(0.1)
    assert stlc.Explanation.from_json(e.to_dict()) == e


def test_explanations_value_is_the_robustness_on_random_formulas() -> None:
    rng = random.Random(17)
    for _ in range(120):
        src = formula(rng, rng.randint(1, 5))
        f = stlc.Formula(src, {"x": "scalar", "y": "scalar"}, dt=0.5)
        tr = random_trace(rng, rng.randint(1, 12))
        e = f.explain(tr)
        rho = f.robustness(tr)
        assert e.robustness == rho, src
        if e.cause == "predicate":
            assert (-e.value if e.negated else e.value) == rho, src
            assert e.time == e.sample * 0.5
        else:
            assert np.isinf(rho), src
        assert e.path[0].sample == 0 and e.path[-1].sample == e.sample
        assert isinstance(e.sentence(), str)


def test_explain_with_timestamps_reports_the_given_time() -> None:
    f = stlc.Formula("always(x >= 0.1)", {"x": "scalar"})
    e = f.explain({"x": np.array([0.5, 0.3, 0.05, 0.4])}, times=[0.0, 0.4, 1.7, 2.0])
    assert (e.sample, e.time, e.lhs and e.lhs.value) == (2, 1.7, 0.05)
    assert e.sentence() == "`formula` violated: x dropped to 0.05 at t = 1.7 s, needs ≥ 0.1"
    empty = stlc.Formula("always[5,6](x >= 0.1)", {"x": "scalar"}).explain({"x": np.array([0.5, 0.3])})
    assert empty.cause == "empty_window" and empty.robustness == np.inf


# ---------------------------------------------------------------- hostile input

SOME_FORMULAS = [
    "always[0,3](x > 0.1)",
    "eventually(x < y) && historically[1,2](y >= 0)",
    "next (x > 0)",
    "(x > 0) until[1,2] (y > 0)",
    "first_time(x > 0.5) <= 3",
]


@settings(max_examples=200, deadline=None)
@given(
    src=st.sampled_from(SOME_FORMULAS),
    n=st.integers(0, 6),
    times=st.one_of(
        st.none(),
        st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), max_size=7),
        st.lists(st.integers(-3, 10), max_size=7),
        st.just("abc"),
        st.just([[0.0, 1.0]]),
    ),
    dt=st.sampled_from([1.0, 0.1, 0.0, -1.0, float("nan")]),
)
def test_formula_with_any_times_raises_only_ordinary_errors(src: str, n: int, times: Any, dt: float) -> None:
    rng = np.random.default_rng(n)
    trace = {"x": rng.normal(size=n), "y": rng.normal(size=n)}

    def check(call: Any) -> None:
        try:
            out = call()
        except (TypeError, ValueError) as e:
            assert not isinstance(e, stlc.InternalError) and str(e)
            return
        if isinstance(out, stlc.Explanation):
            out = out.robustness
        assert not np.any(np.isnan(np.asarray(out, dtype=float)))

    try:
        f = stlc.Formula(src, {"x": "scalar", "y": "scalar"}, dt=dt)
    except ValueError as e:
        assert "dt" in str(e)
        return
    check(lambda: f.robustness(trace, times=times))
    check(lambda: f.robustness_signal(trace, times=times))
    check(lambda: f.explain(trace, times=times))
