"""stlc: STL task files, robustness and monitors on numpy arrays.

>>> import numpy as np, stlc
>>> stlc.robustness("always[0,2](x > 0.1)", {"x": np.array([0.5, 0.2, 0.3])})
0.09999999999999998
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Union

import numpy as np
import numpy.typing as npt

from . import _checks, _stlc
from ._stlc import CompileError, InternalError, __version__, _robustness_signal

__all__ = [
    "CompileError",
    "Comparison",
    "Explanation",
    "Formula",
    "Robustness",
    "InternalError",
    "Monitor",
    "Task",
    "compile",
    "load",
    "peglearn",
    "pga",
    "update_frontier",
    "robustness",
    "robustness_signal",
    "__version__",
]

ArrayLike = Union[npt.ArrayLike, "np.ndarray"]


def _columns(
    signals: Mapping[str, ArrayLike], what: str = "signal", arg: str = "signals"
) -> tuple[list[str], list[np.ndarray], list[bool]]:
    """Names, contiguous float64 arrays ((N,) or (N, k)) and which were bool arrays.
    Shapes against declared types are checked in Rust, where the declarations are."""
    if not isinstance(signals, Mapping):
        raise TypeError(f"{arg} must be a dict of name -> array, got {type(signals).__name__}")
    names: list[str] = []
    arrays: list[np.ndarray] = []
    kinds: list[bool] = []
    for name, values in signals.items():
        if not isinstance(name, str):
            raise TypeError(f"{what} names must be strings, got {name!r}")
        a, is_bool = _checks.array(f"{what} `{name}`", values)
        if a.ndim not in (1, 2):
            raise ValueError(f"{what} `{name}` has shape {a.shape}; expected (N,) or (N, k)")
        # No copy when the input is already contiguous float64.
        names.append(name)
        arrays.append(np.ascontiguousarray(a, dtype=np.float64))
        kinds.append(is_bool)
    return names, arrays, kinds


def robustness_signal(formula: str, signals: Mapping[str, ArrayLike], dt: float = 1.0) -> np.ndarray:
    """The whole robustness signal ρ(φ, τ, t) for t = 0 … N−1.

    ``signals`` maps each signal name to its samples: a 1-d array (N,) for a scalar or a
    boolean, a 2-d array (N, k) for a vector. ``dt`` is the sample period in seconds,
    used for durations such as ``[0s, 2.5s]``.

    Raises ``CompileError`` (a ``ValueError``) for a formula that does not compile,
    ``ValueError`` naming the signal for missing signals, length mismatches, NaN or
    infinite values (with the sample index), masked samples, empty traces and wrong
    shapes, and ``TypeError`` for arguments of the wrong kind (a string ``dt``, an array
    of strings).
    """
    _checks.string("formula", formula)
    step = _checks.number("dt", dt)
    names, arrays, kinds = _columns(signals)
    return _robustness_signal(formula, names, arrays, kinds, step)


def robustness(formula: str, signals: Mapping[str, ArrayLike], dt: float = 1.0) -> float:
    """ρ(φ, τ, 0): the robustness of the formula on the trace. See ``robustness_signal``."""
    return float(robustness_signal(formula, signals, dt)[0])


def pga(values: Sequence[float] | np.ndarray, lam: float) -> float:
    """PGA(τ) = Σν − λ·Σ_{i<j}|ν_i − ν_j| of one trajectory's normalised robustness ν."""
    return float(_stlc.pga(_checks.float_list("values", values), _checks.number("lam", lam)))


def peglearn(trajectories: Sequence[Sequence[float]] | np.ndarray, eps: float) -> dict[str, Any]:
    """PeGLearn over trajectories (rows: one normalised robustness per spec): the global
    graph's edges (from, to, weight), node weights |Φ| − |ancestors|, softmax spec
    weights, and each trajectory's cumulative fitness ρ̃ᵀw."""
    if isinstance(trajectories, (str, bytes)) or not isinstance(trajectories, (Sequence, np.ndarray)):
        raise TypeError(f"trajectories must be a sequence of rows, got {type(trajectories).__name__}")
    rows = [_checks.float_list(f"trajectories[{i}]", r) for i, r in enumerate(trajectories)]
    return _stlc.peglearn(rows, _checks.number("eps", eps))


def update_frontier(
    frontier: Sequence[float] | np.ndarray,
    candidate: Sequence[float] | np.ndarray,
    strategy: str,
    buffer_size: int,
    eta: float,
) -> dict[str, Any]:
    """Algorithm 1's frontier update from the PGAs of the frontier and the candidate.
    `strategy`: "replace", "merge(min|max|mean)" or "naive_merge". Returns the indices kept
    (into frontier followed by candidate), and the statistics and convergence verdict."""
    return _stlc.update_frontier(
        _checks.float_list("frontier", frontier),
        _checks.float_list("candidate", candidate),
        _checks.string("strategy", strategy),
        _checks.integer("buffer_size", buffer_size, minimum=1),
        _checks.number("eta", eta),
    )


from .formula import Formula  # noqa: E402
from .registration import register_when_gymnasium_is_imported  # noqa: E402
from .results import Comparison, Explanation, Robustness  # noqa: E402
from .task import Monitor, Task, compile, load  # noqa: E402  (task.py uses _columns above)

# The Gymnasium ids `stlc/<task>` (gymnasium 1.x has no plugin entry points).
register_when_gymnasium_is_imported()


def __getattr__(name: str) -> object:
    # `stlc.envs`, `stlc.wrappers` and `stlc.callbacks` import gymnasium, the simulators or
    # SB3: load them only when used, so `import stlc` stays light.
    if name in ("envs", "wrappers", "callbacks"):
        import importlib

        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'stlc' has no attribute {name!r}")
