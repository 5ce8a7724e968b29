"""stlc agrees with RTAMT's discrete-time offline monitor on random formulas: whole
robustness signals, infinities included, to 1e-9."""

from __future__ import annotations

import random

import numpy as np
import pytest
import rtamt
import stlc
from formulas import SIGNALS, formula

N_FORMULAS = 600


def rtamt_signal(src: str, sig: dict[str, np.ndarray]) -> np.ndarray:
    spec = rtamt.StlDiscreteTimeSpecification()
    for name in SIGNALS:
        spec.declare_var(name, "float")
    spec.spec = src
    spec.parse()
    n = len(sig["x"])
    data: dict[str, list[float]] = {"time": [float(t) for t in range(n)]}
    data.update({k: [float(v) for v in vals] for k, vals in sig.items()})
    return np.array([v for _, v in spec.evaluate(data)], dtype=float)


def cases():
    rng = random.Random(20261214)
    for i in range(N_FORMULAS):
        src = formula(rng, rng.randint(1, 5))
        # RTAMT cannot evaluate a single sample (it needs a duration); the Rust
        # property tests cover length 1.
        n = rng.randint(2, 20)
        sig = {s: np.round(np.array([rng.uniform(-3, 3) for _ in range(n)]), 2) for s in SIGNALS}
        yield pytest.param(src, sig, id=f"f{i}")


@pytest.mark.parametrize("src,sig", list(cases()))
def test_whole_signal_matches_rtamt(src: str, sig: dict[str, np.ndarray]) -> None:
    expected = rtamt_signal(src, sig)
    got = stlc.robustness_signal(src, sig)
    assert got.shape == expected.shape
    np.testing.assert_array_equal(np.isposinf(got), np.isposinf(expected), err_msg=src)
    np.testing.assert_array_equal(np.isneginf(got), np.isneginf(expected), err_msg=src)
    finite = np.isfinite(expected)
    np.testing.assert_allclose(got[finite], expected[finite], rtol=0, atol=1e-9, err_msg=src)
