"""`stlc.Formula`: an STL formula compiled once against declared signals, then evaluated,
explained and monitored on many traces without a task file."""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import numpy as np

from . import _checks, _stlc
from .results import Explanation
from .task import ArrayLike, Monitor, Signal, Trace, _columns, _times

__all__ = ["Formula"]


def _type_of(name: str, value: Any) -> str:
    """A declared type: a type name as written in a task (`scalar`, `bool`, `vec3`), or
    taken from an example array ((N,) scalar, (N,) bool array, (N, k) vector)."""
    if isinstance(value, str):
        return value
    a, is_bool = _checks.array(f"signal `{name}`", value)
    if a.ndim == 1:
        return "bool" if is_bool else "scalar"
    if a.ndim == 2 and not is_bool:
        return f"vec{a.shape[1]}"
    raise ValueError(f"signal `{name}` has shape {a.shape}; an example is (N,) or (N, k)")


class Formula:
    """An STL formula compiled once: evaluate it on many traces (no compile per call),
    explain its value, or monitor it online.

    >>> f = stlc.Formula("always[0s, 2s](x > 0.1)", {"x": "scalar"}, dt=0.5)
    >>> f.robustness({"x": np.array([0.5, 0.2, 0.3, 0.4, 0.9])})

    `signals` declares each signal the formula may read: name -> type (`"scalar"`,
    `"bool"`, `"vecN"`), or an example array to take the type from. `dt` is the sample
    period in seconds: durations such as `[0s, 2.5s]` become samples of `dt`, and with
    `times` a window of k samples is k·dt seconds.

    `times` (optional, every evaluating method): the samples' timestamps in seconds,
    strictly increasing, for irregular sampling. Each sample holds its value until the
    next; a window covers every sample whose hold meets it, and temporal operators are
    evaluated at the sample times (docs/python.md, "Timestamps"). `next`/`prev` and
    `until`/`since` with a lower bound above 0 count samples and are refused with
    `times`.
    """

    def __init__(self, formula: str, signals: Mapping[str, Any], dt: float = 1.0) -> None:
        _checks.string("formula", formula)
        step = _checks.number("dt", dt)
        if not isinstance(signals, Mapping):
            raise TypeError(f"signals must be a dict of name -> type, got {type(signals).__name__}")
        names, types = [], []
        for name, value in signals.items():
            if not isinstance(name, str):
                raise TypeError(f"signal names must be strings, got {name!r}")
            names.append(name)
            types.append(_type_of(name, value))
        self._t = _stlc._Formula(formula, names, types, step)
        self.text = formula
        self.dt = step
        self.signals = tuple(Signal(n, t, "") for n, t in self._t.signals())

    def __repr__(self) -> str:
        sigs = ", ".join(f"{s.name}: {s.type}" for s in self.signals)
        return f"<stlc.Formula {self.text!r} over {sigs}, dt={self.dt:g}>"

    @property
    def inputs(self) -> list[str]:
        """The input columns the formula reads (vector components as `v[i]`)."""
        return list(self._t.input_names())

    def robustness(self, trace: Trace, times: ArrayLike | None = None) -> float:
        """ρ(φ, τ, 0)."""
        return float(self._t.robustness(*_columns(trace), _times(times)))

    def robustness_signal(self, trace: Trace, times: ArrayLike | None = None) -> np.ndarray:
        """ρ(φ, τ, t) for every sample t."""
        return self._t.robustness_signal(*_columns(trace), _times(times))

    def explain(self, trace: Trace, times: ArrayLike | None = None) -> Explanation:
        """The predicate and the sample that decide ρ(φ, τ, 0) (see `Explanation`)."""
        (doc,) = json.loads(self._t.explain(*_columns(trace), _times(times)))
        return Explanation.from_json(doc)

    def monitor(self) -> Monitor:
        """An online monitor of the formula (one spec, named `formula`)."""
        return Monitor(self)

    def ir(self) -> str:
        """The optimised program (one node per line)."""
        return str(self._t.ir())
