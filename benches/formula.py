"""Compile once, evaluate many: `stlc.Formula.robustness` against `stlc.robustness`, which
compiles the formula on every call. Prints µs per call and the ratio for a few formulas
and trace lengths (no thresholds: a measurement, not a test).

    .venv/bin/python benches/formula.py [--repeat 2000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import stlc

FORMULAS = [
    "always[0,10](x > 0.1)",
    "eventually[0,50](x > 0.4 && y < 0.2) || always(y > -1)",
    "(x > 0) until[0,20] (y > 0.5) && historically[0,5](abs(x - y) < 2)",
]


def per_call(f, repeat: int) -> float:
    """µs per call: the best of 5 rounds (the machine is shared; the minimum is the
    least disturbed)."""
    f()
    best = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(max(1, repeat // 5)):
            f()
        best = min(best, (time.perf_counter() - t0) / max(1, repeat // 5))
    return best * 1e6


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=2000)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    print(f"{'formula':<70} {'N':>6} {'per call µs':>12} {'Formula µs':>11} {'ratio':>6}")
    for src in FORMULAS:
        compiled = stlc.Formula(src, {"x": "scalar", "y": "scalar"})
        for n in (100, 1000, 10000):
            tr = {"x": rng.uniform(-1, 1, n), "y": rng.uniform(-1, 1, n)}
            assert compiled.robustness(tr) == stlc.robustness(src, tr)
            a = per_call(lambda: stlc.robustness(src, tr), args.repeat)
            b = per_call(lambda: compiled.robustness(tr), args.repeat)
            print(f"{src:<70} {n:>6} {a:>12.1f} {b:>11.1f} {a / b:>6.1f}")


if __name__ == "__main__":
    main()
