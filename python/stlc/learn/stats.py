"""Means and 95 % confidence intervals over seeds.

The interval is Student's t: mean ± t₀.₉₇₅,ₙ₋₁ · s/√n, s the sample standard deviation
over the n seeds (each seed's success rate is one observation). It assumes the seeds'
success rates are roughly normal, which rates near 0 or 1 are not: there the interval is
clipped to [0, 1] and says little beyond "all seeds agree". With one seed there is no
interval (None)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["Interval", "t_interval"]


@dataclass(frozen=True)
class Interval:
    n: int
    mean: float
    low: float | None
    high: float | None

    def as_dict(self) -> dict[str, float | int | None]:
        return {"n": self.n, "mean": self.mean, "ci95_low": self.low, "ci95_high": self.high}


def t_interval(values: Sequence[float], lo: float = 0.0, hi: float = 1.0) -> Interval:
    """The mean of `values` and its 95 % t-interval, clipped to [lo, hi]."""
    xs = [float(v) for v in values]
    n = len(xs)
    if n == 0:
        return Interval(0, math.nan, None, None)
    mean = sum(xs) / n
    if n == 1:
        return Interval(1, mean, None, None)
    from scipy.stats import t

    s = math.sqrt(sum((x - mean) ** 2 for x in xs) / (n - 1))
    half = float(t.ppf(0.975, n - 1)) * s / math.sqrt(n)
    return Interval(n, mean, max(lo, mean - half), min(hi, mean + half))
