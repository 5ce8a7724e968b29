"""stlc: STL task files, robustness and monitors on numpy arrays.

>>> import numpy as np, stlc
>>> stlc.robustness("always[0,2](x > 0.1)", {"x": np.array([0.5, 0.2, 0.3])})
0.09999999999999998
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Union

import numpy as np
import numpy.typing as npt

from ._stlc import CompileError, __version__, _robustness_signal, peglearn, pga, update_frontier

__all__ = [
    "CompileError",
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


def _columns(signals: Mapping[str, ArrayLike]) -> tuple[list[str], list[np.ndarray], list[bool]]:
    if not isinstance(signals, Mapping):
        raise TypeError(f"signals must be a dict of name -> array, got {type(signals).__name__}")
    names: list[str] = []
    arrays: list[np.ndarray] = []
    kinds: list[bool] = []
    for name, values in signals.items():
        if not isinstance(name, str):
            raise TypeError(f"signal names must be strings, got {name!r}")
        try:
            a = np.asarray(values)
        except Exception as e:  # ragged lists and the like
            raise ValueError(f"signal `{name}`: cannot be read as an array ({e})") from None
        is_bool = a.dtype == np.bool_
        if not (is_bool or np.issubdtype(a.dtype, np.number)) or np.issubdtype(a.dtype, np.complexfloating):
            raise ValueError(f"signal `{name}`: expected real numbers, got dtype {a.dtype}")
        if a.ndim not in (1, 2):
            raise ValueError(f"signal `{name}` has shape {a.shape}; expected (N,) or (N, k)")
        # No copy when the input is already contiguous float64.
        a = np.ascontiguousarray(a, dtype=np.float64)
        names.append(name)
        arrays.append(a)
        kinds.append(bool(is_bool))
    return names, arrays, kinds


def robustness_signal(formula: str, signals: Mapping[str, ArrayLike], dt: float = 1.0) -> np.ndarray:
    """The whole robustness signal ρ(φ, τ, t) for t = 0 … N−1.

    ``signals`` maps each signal name to its samples: a 1-d array (N,) for a scalar or a
    boolean, a 2-d array (N, k) for a vector. ``dt`` is the sample period in seconds,
    used for durations such as ``[0s, 2.5s]``.

    Raises ``CompileError`` (a ``ValueError``) for a formula that does not compile, and
    ``ValueError`` naming the signal for missing signals, length mismatches, NaN or
    infinite values (with the sample index), empty traces and wrong shapes.
    """
    if not isinstance(formula, str):
        raise TypeError(f"formula must be a string, got {type(formula).__name__}")
    names, arrays, kinds = _columns(signals)
    return _robustness_signal(formula, names, arrays, kinds, float(dt))


def robustness(formula: str, signals: Mapping[str, ArrayLike], dt: float = 1.0) -> float:
    """ρ(φ, τ, 0): the robustness of the formula on the trace. See ``robustness_signal``."""
    return float(robustness_signal(formula, signals, dt)[0])


from .task import Monitor, Task, compile, load  # noqa: E402  (task.py uses _columns above)


def __getattr__(name: str) -> object:
    # `stlc.envs` and `stlc.wrappers` import gymnasium and the simulators: load them only
    # when used, so `import stlc` stays light.
    if name in ("envs", "wrappers"):
        import importlib

        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'stlc' has no attribute {name!r}")
