"""Hostile input to every Python entry point: a clear TypeError / ValueError naming the
argument, never a Rust panic (`PanicException`, a BaseException), never a NaN out."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest
import stlc
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from stlc import _stlc

ROOT = Path(__file__).resolve().parents[2]
# The paper's Door (two specs on hinge and to_handle: four input values per sample).
DOOR = stlc.load(ROOT / "tasks" / "door_paper.task")
# A task with a bool signal (FrozenLake's `hole`), for the bool rules.
LAKE = stlc.compile(
    """task t {
  env gymnasium "FrozenLake-v1" { max_episode_steps = 4 }
  signal h: bool = obs.hole
  signal rc: scalar = obs.row + obs.col
  spec safe = always (not h)
  spec far = eventually (rc >= 3)
  demos { source = expert, count = 5 }
  reward { model = mlp[16, 16], range = 1.0 }
  learn { algo = ppo, timesteps = 1000 }
}
"""
)


def door_trace(n: int = 4) -> dict[str, np.ndarray]:
    return {"hinge": np.linspace(0, 0.5, n), "to_handle": np.full((n, 3), 0.1)}


# --- the findings, one test each ------------------------------------------------------


def test_push_after_finish_is_a_value_error_not_a_panic() -> None:
    m = DOOR.monitor()
    m.push_floats(0, 0.3, 0.1, 0.2)
    m.finish()
    first = m.verdicts()
    for push in (
        lambda: m.push_floats(0.9, 0, 0, 0),
        lambda: m.push({"hinge": 0.9, "to_handle": [0, 0, 0]}),
        lambda: m.push_values([0.9, 0, 0, 0]),
        lambda: m.push_many({"hinge": [0.9], "to_handle": [[0, 0, 0]]}),
        lambda: m.push_many_values(np.zeros((4, 2))),
    ):
        with pytest.raises(ValueError, match="the monitor is finished"):
            push()
    # The verdicts stay final: nothing new, nothing changed.
    assert all(len(v) == 0 for v in m.verdicts().values())
    assert len(m) == 1
    assert {k: v.tolist() for k, v in m.current().items()} == {k: v.tolist() for k, v in first.items()}


def test_a_panic_is_an_internal_error() -> None:
    with pytest.raises(stlc.InternalError) as info:
        _stlc._panic_for_tests("boom")
    assert isinstance(info.value, RuntimeError) and "boom" in str(info.value)
    assert "please report it" in str(info.value)


def test_a_monitor_that_panicked_refuses_further_use() -> None:
    m = DOOR.monitor()
    m.push_floats(0, 0.3, 0.1, 0.2)
    with pytest.raises(stlc.InternalError):
        m._m._panic_for_tests()
    # Its state is unknown now: no number comes out of it any more.
    for call in (m.verdicts, m.current, lambda: m.push_floats(0, 0, 0, 0), lambda: len(m)):
        with pytest.raises(stlc.InternalError, match="unreliable"):
            call()


ENTRY = re.compile(r"#\[(pyfunction|pymodule|pymethods)\]")


def _body(src: str, open_brace: int) -> tuple[str, int]:
    """The text between `src[open_brace]` ("{") and its matching brace, skipping strings
    and comments, and the index after the closing brace."""
    depth, i = 0, open_brace
    while i < len(src):
        c = src[i]
        if src.startswith("//", i):
            i = src.index("\n", i)
            continue
        if c == '"':
            i += 1
            while src[i] != '"':
                i += 2 if src[i] == "\\" else 1
        elif c == "{":
            depth += 1
        elif c == "}":
            depth -= 1
            if depth == 0:
                return src[open_brace + 1 : i], i + 1
        i += 1
    raise AssertionError("unbalanced braces")


FN = re.compile(r"\bfn\s+(\w+)")


def _fn_bodies(block: str) -> list[tuple[str, str]]:
    """(name, body) of the functions at the top level of an impl block; a function's
    body starts at the first `{` after its name (signatures have no braces)."""
    out, at = [], 0
    while (m := FN.search(block, at)) is not None:
        body, at = _body(block, block.index("{", m.end()))
        out.append((m.group(1), body))
    return out


def entry_points() -> list[tuple[str, str, str]]:
    """(file, name, body) of every #[pyfunction], #[pymodule] and #[pymethods] method."""
    found: list[tuple[str, str, str]] = []
    for path in sorted((ROOT / "python" / "src").glob("*.rs")):
        src = path.read_text()
        for m in ENTRY.finditer(src):
            if m.group(1) == "pymethods":
                block, _ = _body(src, src.index("{", m.end()))
                found.extend((path.name, name, body) for name, body in _fn_bodies(block))
            else:
                fn = FN.search(src, m.end())
                assert fn is not None
                found.append((path.name, fn.group(1), _body(src, src.index("{", fn.end()))[0]))
    return found


def test_every_entry_point_runs_through_the_guard() -> None:
    points = entry_points()
    # A sanity floor: the scanner did find the extension's API.
    names = {n for _, n, _ in points}
    assert {"_robustness_signal", "robustness", "push_floats", "verdicts", "predict", "_stlc"} <= names
    assert len(points) >= 35
    # The body may bind fields first (`let inner = &mut self.inner;`), then must call the
    # guard; the scanner reads only the top level of each #[pymethods] block.
    unguarded = [
        f"{file}: fn {name}"
        for file, name, body in points
        if not re.match(r"\s*(let [^;]*;\s*)*(guard|guard_state)\(", body)
    ]
    assert not unguarded, (
        "these entry points do not run their body through guard()/guard_state() "
        f"(python/src/guard.rs), so a panic would reach Python as PanicException: {unguarded}"
    )


@pytest.mark.parametrize(
    "trace,message",
    [
        (
            {"to_handle": np.ones((4, 4))},
            r"`to_handle` has shape \(4, 4\), but it is declared `vec3`: expected \(4, 3\)",
        ),
        (
            {"to_handle": np.ones((4, 2))},
            r"`to_handle` has shape \(4, 2\), but it is declared `vec3`: expected \(4, 3\)",
        ),
        (
            {"to_handle": np.ones(4)},
            r"`to_handle` has shape \(4,\), but it is declared `vec3`: expected \(4, 3\)",
        ),
        (
            {"hinge": np.ones((4, 1))},
            r"`hinge` has shape \(4, 1\), but it is declared `scalar`: expected \(4,\)",
        ),
        (
            {"hinge": np.ones((4, 3))},
            r"`hinge` has shape \(4, 3\), but it is declared `scalar`: expected \(4,\)",
        ),
    ],
)
def test_wrong_shapes_say_given_and_expected(trace: dict[str, Any], message: str) -> None:
    tr = {**door_trace(), **trace}
    for call in (
        lambda: DOOR.robustness(tr),
        lambda: DOOR.robustness(tr, normalized=True),
        lambda: DOOR.robustness_signal(tr, "open"),
        lambda: DOOR.prefix_robustness(tr),
    ):
        with pytest.raises(ValueError, match=message):
            call()


def test_monitor_and_obs_fields_check_declared_shapes() -> None:
    m = DOOR.monitor()
    with pytest.raises(ValueError, match=r"`to_handle` has shape \(4,\), but it is declared `vec3`"):
        m.push({"hinge": 0.1, "to_handle": [1, 2, 3, 4]})
    with pytest.raises(ValueError, match=r"`to_handle` has shape \(2, 4\), but it is declared `vec3`"):
        m.push_many({"hinge": [0.1, 0.2], "to_handle": np.ones((2, 4))})
    with pytest.raises(ValueError, match=r"values has shape \(5,\); expected \(4,\)"):
        m.push_values([0.1, 1, 2, 3, 4])
    with pytest.raises(ValueError, match=r"chunk has shape \(5, 2\); expected \(4, k\)"):
        m.push_many_values(np.ones((5, 2)))
    fields = {"hinge_qpos": np.zeros(3), "handle_to_eef_pos": np.zeros((3, 3))}
    for name, bad, msg in [
        (
            "handle_to_eef_pos",
            np.zeros((3, 4)),
            r"has shape \(3, 4\), but it is declared `vec3`: expected \(3, 3\)",
        ),
        ("hinge_qpos", np.zeros((3, 1)), r"has shape \(3, 1\), but it is declared `scalar`: expected \(3,\)"),
    ]:
        with pytest.raises(ValueError, match=f"observation field `{name}` " + msg):
            DOOR.signals_from_obs({**fields, name: bad})


def test_missing_vector_is_named_as_the_signal() -> None:
    with pytest.raises(ValueError, match=r"signal `to_handle` is missing .* declared `vec3`.*\(N, 3\)"):
        DOOR.robustness({"hinge": np.zeros(3)})


def test_masked_arrays_are_refused_when_masked() -> None:
    masked = np.ma.array([1.0, -5.0], mask=[False, True])
    with pytest.raises(
        ValueError, match=r"signal `x` is a masked array with 1 masked value\(s\), the first at 1"
    ):
        stlc.robustness("x > 0", {"x": masked})
    with pytest.raises(ValueError, match="observation field `hinge_qpos` is a masked array"):
        DOOR.signals_from_obs({"hinge_qpos": np.ma.array([1.0, 2.0], mask=[True, False])})
    # Nothing masked: the data is used as it is.
    assert stlc.robustness("x > 0", {"x": np.ma.array([1.0, 2.0])}) == 1.0


def test_wrong_kinds_are_type_errors_naming_the_argument() -> None:
    tr = door_trace()
    cases: list[tuple[Callable[[], object], str]] = [
        (lambda: stlc.robustness("x > 0", {"x": [1.0]}, dt="0.1"), "dt must be a number, got str"),  # type: ignore[arg-type]
        (lambda: stlc.robustness("x > 0", {"x": [1.0]}, dt=True), "dt must be a number, got bool"),
        (lambda: DOOR.robustness(tr, normalized="no"), "normalized must be True or False, got str"),  # type: ignore[arg-type]
        (lambda: DOOR.robustness(tr, normalized=0), "normalized must be True or False, got int"),  # type: ignore[arg-type]
        (
            lambda: DOOR.robustness({**tr, "hinge": np.array([True] * 4)}),
            "`hinge` is declared `scalar`, but a bool",
        ),
        (lambda: DOOR.robustness_signal(tr, 3), "spec must be a string, got int"),  # type: ignore[arg-type]
        (lambda: DOOR.normalize(["a", "b"]), "raw: expected real numbers"),
        (lambda: DOOR.normalize([True, False]), "raw: expected numbers, got a bool array"),
        (
            lambda: DOOR.signals_from_obs({"hinge_qpos": ["0.1"]}),
            "observation field `hinge_qpos`: expected real",
        ),
        (
            lambda: DOOR.monitor().push({"hinge": "0.1", "to_handle": [1, 2, 3]}),
            "signal `hinge`: expected real",
        ),
        (
            lambda: DOOR.monitor().push({"hinge": True, "to_handle": [1, 2, 3]}),
            "`hinge` is declared `scalar`",
        ),
        (lambda: DOOR.monitor().push_floats(True, 0, 0, 0), "input `hinge` must be a number, got bool"),
        (lambda: DOOR.monitor().push_floats("0.1", 0, 0, 0), "input `hinge` must be a number, got str"),
        (lambda: DOOR.monitor().push([0.1, 1, 2, 3]), "sample must be a dict"),  # type: ignore[arg-type]
        (lambda: stlc.pga([True, False], 0.5), "values: expected numbers, got a bool array"),
        (lambda: stlc.pga([0.1], "0.5"), "lam must be a number, got str"),  # type: ignore[arg-type]
        (lambda: stlc.peglearn("ab", 0.1), "trajectories must be a sequence"),  # type: ignore[arg-type]
        (lambda: stlc.update_frontier([1.0], [2.0], "replace", 1.5, 0.1), "buffer_size must be an int"),  # type: ignore[arg-type]
        (lambda: stlc.compile("task x {}", name=3), "name must be a string, got int"),  # type: ignore[arg-type]
        (lambda: stlc.compile("task x {}", base_dir=3), "base_dir must be a str"),  # type: ignore[arg-type]
        (lambda: stlc.load(3), "path must be a str or a Path"),  # type: ignore[arg-type]
    ]
    for call, message in cases:
        with pytest.raises(TypeError, match=re.escape(message)):
            call()


def test_right_kind_wrong_value_is_a_value_error() -> None:
    with pytest.raises(ValueError, match="buffer_size must be at least 1, got -1"):
        stlc.update_frontier([1.0], [2.0], "replace", -1, 0.1)
    with pytest.raises(ValueError, match="raw robustness of spec `open` is NaN"):
        DOOR.normalize([np.nan, 0.0])
    with pytest.raises(ValueError, match=r"raw has shape \(2, 1\)"):
        DOOR.normalize([[0.0], [0.0]])


def test_bool_signals_take_bools_or_zero_one() -> None:
    n = 3
    good = {"h": np.array([False, False, True]), "rc": np.array([0.0, 1.0, 3.0])}
    ref = LAKE.robustness(good)
    np.testing.assert_array_equal(LAKE.robustness({**good, "h": np.array([0.0, 0.0, 1.0])}), ref)
    with pytest.raises(
        ValueError, match="`h` is declared `bool`: expected True/False or 0/1, got 0.5 at sample 1"
    ):
        LAKE.robustness({**good, "h": np.array([0.0, 0.5, 1.0])})
    m = LAKE.monitor()
    m.push({"h": True, "rc": 1.0})
    m.push_floats(False, 2.0)
    with pytest.raises(ValueError, match="`h` is declared `bool`: expected True/False or 0/1, got 2.0"):
        m.push({"h": 2.0, "rc": 1.0})
    assert len(m) == 2 and n == 3


def test_wrapper_arguments_are_checked() -> None:
    import stlc.envs
    from stlc.wrappers import LearnedReward, SignalRecorder

    env = stlc.envs.make(LAKE)
    with pytest.raises(TypeError, match="online must be True or False, got str"):
        SignalRecorder(env, LAKE, online="no")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="chunk must be an int, got str"):
        SignalRecorder(env, LAKE, chunk="3")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="chunk must be at least 1, got 0"):
        SignalRecorder(env, LAKE, chunk=0)
    with pytest.raises(ValueError, match="fields must be None, 'all' or a list"):
        SignalRecorder(env, LAKE, fields="hole")
    with pytest.raises(TypeError, match="beta must be a number, got str"):
        LearnedReward(env, None, beta="1")  # type: ignore[arg-type]


# --- properties over the whole input space ----------------------------------------------

# Finite values stay within ±1e6: the formulas below then compute no ∞ − ∞ (the NaN
# semantics of such formulas are the runtime's, not this API's, and tested there).
BIG = 1e6
finite_or_special = st.one_of(
    st.floats(-BIG, BIG, allow_nan=False),
    st.sampled_from([np.nan, np.inf, -np.inf, 0.0, -0.0]),
)
dtypes = st.sampled_from(
    [
        np.float64,
        np.float32,
        np.float16,
        np.int64,
        np.int8,
        np.uint16,
        np.bool_,
        np.complex128,
        np.str_,
        object,
    ]
)
shapes = st.one_of(
    st.just(()),
    st.tuples(st.sampled_from([0, 1, 5])),
    st.tuples(st.sampled_from([0, 1, 5]), st.integers(0, 5)),
    st.tuples(st.sampled_from([1, 5]), st.integers(1, 3), st.integers(1, 2)),
)


@st.composite
def arrays(draw: st.DrawFn) -> Any:
    dtype = draw(dtypes)
    shape = draw(shapes)
    if dtype in (np.str_, object):
        a: Any = np.full(shape, draw(st.sampled_from(["0.1", "x", None])), dtype=dtype)
    elif dtype in (np.float64, np.float32, np.float16, np.complex128):
        a = draw(hnp.arrays(np.float64, shape, elements=finite_or_special))
        with np.errstate(over="ignore"):  # float16 overflows to ±inf: a special value too
            a = a.astype(dtype)
    else:
        a = draw(hnp.arrays(dtype, shape))
    kind = draw(st.sampled_from(["array", "list", "masked", "scalar"]))
    if kind == "list":
        return a.tolist()
    if kind == "masked":
        return np.ma.array(a, mask=draw(hnp.arrays(np.bool_, a.shape)))
    if kind == "scalar" and a.size:
        return a.flat[0]
    return a


args = st.one_of(st.none(), st.booleans(), st.integers(-3, 3), st.floats(), st.text(max_size=3), arrays())

FORMULAS = [
    "x > 0.1",
    "always[0,3](x > 0.1)",
    "eventually[1,2](x < 0.5) or (norm(v) < 2)",
    "(x > 0) until[0,5] (x > 0.5)",
    "once[0,2](x > 0) and historically(v[0] >= 0)",
    "b and eventually (x > 0)",
]


def no_nan(out: Any) -> None:
    """No NaN anywhere in a result (arrays, dicts, lists, floats)."""
    if isinstance(out, dict):
        for v in out.values():
            no_nan(v)
    elif isinstance(out, (list, tuple)):
        for v in out:
            no_nan(v)
    elif isinstance(out, (float, np.ndarray, np.floating)):
        assert not np.isnan(np.asarray(out, dtype=np.float64)).any(), out


def only_ordinary_errors(call: Callable[[], Any]) -> None:
    """Runs `call`: a result has no NaN; an exception is a TypeError or ValueError. A
    PanicException (a BaseException) or an InternalError fails the test."""
    try:
        out = call()
    except (TypeError, ValueError) as e:
        assert not isinstance(e, stlc.InternalError)
        assert str(e), "an error without a message"
        return
    no_nan(out)


@settings(max_examples=300, deadline=None)
@given(
    formula=st.sampled_from(FORMULAS) | st.text(max_size=12),
    x=arrays(),
    v=arrays(),
    b=arrays(),
    dt=args,
)
def test_module_functions_on_hostile_input(formula: str, x: Any, v: Any, b: Any, dt: Any) -> None:
    signals = {"x": x, "v": v, "b": b}
    only_ordinary_errors(lambda: stlc.robustness_signal(formula, signals, dt))
    only_ordinary_errors(lambda: stlc.robustness(formula, signals))
    only_ordinary_errors(lambda: stlc.robustness(formula, {"x": x}, dt))


@settings(max_examples=300, deadline=None)
@given(hinge=arrays(), to_handle=arrays(), spec=st.sampled_from(["open", "reach", "nope"]) | args, flag=args)
def test_task_methods_on_hostile_input(hinge: Any, to_handle: Any, spec: Any, flag: Any) -> None:
    trace = {"hinge": hinge, "to_handle": to_handle}
    only_ordinary_errors(lambda: DOOR.robustness(trace))
    only_ordinary_errors(lambda: DOOR.robustness(trace, normalized=flag))
    only_ordinary_errors(lambda: DOOR.robustness_signal(trace, spec))
    only_ordinary_errors(lambda: DOOR.prefix_robustness(trace))
    only_ordinary_errors(lambda: DOOR.normalize(hinge))
    only_ordinary_errors(lambda: DOOR.signals_from_obs({"hinge_qpos": hinge, "handle_to_eef_pos": to_handle}))
    only_ordinary_errors(lambda: LAKE.robustness({"h": hinge, "rc": to_handle}))


@settings(max_examples=200, deadline=None)
@given(values=arrays(), lam=args, rows=st.lists(arrays(), max_size=3), size=args, strategy=args)
def test_learning_functions_on_hostile_input(
    values: Any, lam: Any, rows: list[Any], size: Any, strategy: Any
) -> None:
    only_ordinary_errors(lambda: stlc.pga(values, lam))
    only_ordinary_errors(lambda: stlc.peglearn(rows, lam))
    only_ordinary_errors(lambda: stlc.update_frontier(values, values, strategy, size, lam))
    only_ordinary_errors(lambda: stlc.update_frontier([0.1], [0.2], "merge(mean)", size, 0.01))


monitor_ops = st.one_of(
    st.tuples(
        st.just("push_floats"),
        st.lists(st.one_of(finite_or_special, st.booleans(), st.text(max_size=2)), max_size=5),
    ),
    st.tuples(st.just("push"), st.fixed_dictionaries({"hinge": args, "to_handle": args})),
    st.tuples(st.just("push_values"), arrays()),
    st.tuples(st.just("push_many"), st.fixed_dictionaries({"hinge": arrays(), "to_handle": arrays()})),
    st.tuples(st.just("push_many_values"), arrays()),
    st.tuples(st.sampled_from(["verdicts", "current", "finish", "delays", "len"]), st.none()),
)


@settings(max_examples=300, deadline=None)
@given(ops=st.lists(monitor_ops, max_size=12), bounded=st.booleans())
def test_monitor_call_sequences(ops: list[tuple[str, Any]], bounded: bool) -> None:
    # The door task's specs have an unbounded future; `always[0,3]` a delay of 3.
    task = (
        DOOR
        if not bounded
        else stlc.compile(
            (ROOT / "tasks" / "door_paper.task")
            .read_text()
            .replace("eventually (hinge", "always[0,3] (hinge")
        )
    )
    m = task.monitor()
    finished = False
    for op, arg in ops:
        before = len(m)

        def call(op: str = op, arg: Any = arg) -> Any:
            if op == "push_floats":
                return m.push_floats(*arg)
            if op == "len":
                return len(m)
            if op in ("verdicts", "current", "finish", "delays"):
                return getattr(m, op)()
            return getattr(m, op)(arg)

        only_ordinary_errors(call)
        finished = finished or op == "finish"
        if finished:
            assert len(m) == before, "a finished monitor took a sample"


def test_numbers_too_large_and_text_that_is_not_utf8_are_value_errors() -> None:
    x = np.array([1.0, 2.0])
    with pytest.raises(ValueError, match="dt is too large"):
        stlc.robustness("x > 0", {"x": x}, dt=10**400)
    with pytest.raises(ValueError, match="formula is not valid text"):
        stlc.robustness("x > \ud800", {"x": x})


def test_norms_of_extreme_vectors_are_exact() -> None:
    tiny = stlc.robustness_signal("norm(v) > 1e-200", {"v": np.array([[2e-200, 0.0]])})
    assert tiny[0] == 1e-200
    huge = stlc.robustness_signal("norm(v) > 0", {"v": np.array([[1e200, 0.0]])})
    assert huge[0] == 1e200


def test_a_bound_shorter_than_one_sample_is_an_error_not_zero() -> None:
    x = np.linspace(0, 1, 5)
    # One second at a period of 1e308 s is 1e-308 samples: not the interval [0, 0].
    with pytest.raises(ValueError, match=r"1s is shorter than one sample"):
        stlc.robustness("eventually[0s, 1s] (x > 0.5)", {"x": x}, dt=1e308)
    # float32's 0.1 is 0.10000000149…: the suggested bounds are ones that fit it.
    with pytest.raises(ValueError, match=r"use 0\.9000000\d*s or 1\.000000\d*s"):
        stlc.robustness("eventually[0s, 1s] (x > 0.5)", {"x": x}, dt=float(np.float32(0.1)))


def test_specs_that_name_specs_cannot_exhaust_memory() -> None:
    # Each spec names the one above twice: 2^40 nodes by the last line if copied.
    lines = ["spec s0 = hinge > 0.3"] + [f"spec s{i} = s{i - 1} && eventually s{i - 1}" for i in range(1, 40)]
    src = (
        'task t {\n  env robosuite "Door"\n  signal hinge: scalar = obs.hinge_qpos\n  '
        + "\n  ".join(lines)
        + "\n  demos { source = scripted, count = 5 }\n  reward { model = mlp[16] }\n"
        "  learn { algo = tqc, timesteps = 1000 }\n}\n"
    )
    with pytest.raises(stlc.CompileError, match=r"E0015.*naming `s14` here makes the specs too large"):
        stlc.compile(src)


def test_a_monitor_shared_between_threads_says_so() -> None:
    # `push_many` runs without the GIL; a call from another thread meanwhile is refused
    # with a message that says why, and what it refused is not applied.
    import threading

    m = DOOR.monitor()
    n = 200_000
    chunk = {"hinge": np.linspace(0, 0.5, n), "to_handle": np.full((n, 3), 0.1)}
    errors: list[BaseException] = []
    pushed = 0
    done = threading.Event()

    def bulk() -> None:
        for _ in range(3):
            m.push_many(chunk)
        done.set()

    t = threading.Thread(target=bulk)
    t.start()
    while not done.is_set():
        try:
            m.push_floats(0.1, 0.1, 0.1, 0.1)
            pushed += 1
        except RuntimeError as e:
            errors.append(e)
    t.join()
    assert all("busy with a call from another thread" in str(e) for e in errors), errors[:1]
    assert len(m) == 3 * n + pushed


def test_names_the_language_cannot_read_are_refused() -> None:
    for bad in ["", "a b", "x\0", "é", "1x", "and", "not"]:
        with pytest.raises(ValueError, match="cannot name a signal"):
            stlc.Formula("x > 0", {bad: "scalar", "x": "scalar"})
    with pytest.raises(ValueError, match="has type `vec03`"):
        stlc.Formula("norm(v) > 0", {"v": "vec03"})
    with pytest.raises(ValueError, match="path is not a valid file name"):
        stlc.load("\ud800.task")
    with pytest.raises(ValueError, match="overrides is not valid text"):
        stlc.load(ROOT / "tasks" / "door_paper.task", overrides=["learn.timesteps=\ud800"])
    with pytest.raises(ValueError, match="overrides is not valid text"):
        stlc.load(ROOT / "tasks" / "door_paper.task", overrides={"learn.timesteps": "\ud800"})


def test_a_dot_product_with_an_undefined_term_and_a_duration_on_a_sample_boundary() -> None:
    # §7: 0·∞ is 0 per product, so ⟨(0, 1), (∞, ∞)⟩ = +∞ (a NaN sum mapped to 0 was 0).
    a, c, x = np.array([[0.0, 1.0]]), np.array([[-1.0, -1.0]]), np.array([1.0])
    r = stlc.robustness("dot(a, c * (x - inf)) > 0", {"a": a, "c": c, "x": x})
    assert r == np.inf
    v, w, z = np.array([[1.0, -1.0, 0.0]]), np.array([[0.0, -0.5, -1.0]]), np.array([0.0])
    assert stlc.robustness("dot(w, v / x) > 0", {"v": v, "w": w, "x": z}) == np.inf
    # 0.3 s at 0.1 s a sample is sample 3, as in an interval bound (not 2.9999999999999996).
    first_at_3 = {"x": np.array([-1.0, -1.0, -1.0, 1.0])}
    assert stlc.robustness("first_time(x >= 0) <= 0.3s", first_at_3, dt=0.1) == 0.0
    assert stlc.robustness("first_time(x >= 0) <= 300ms", first_at_3, dt=0.1) == 0.0
