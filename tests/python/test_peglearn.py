"""PeGLearn and PGA from Python reproduce the paper's numbers."""

from __future__ import annotations

import numpy as np
import pytest
import stlc


def test_pga_and_examples() -> None:
    assert stlc.pga([-1.0, 2.0, -1.0], 0.5) == pytest.approx(0.0 - 0.5 * 6.0)
    assert stlc.pga([1.0, 1.0, 1.0], 0.9) == pytest.approx(3.0)
    with pytest.raises(ValueError):
        stlc.pga([1.0], 1.0)
    with pytest.raises(ValueError):
        stlc.pga([float("nan")], 0.5)


def test_weights_curves() -> None:
    # Two specs where the first is always better: weights softmax(2, 1) = (0.73, 0.27).
    r = stlc.peglearn([[0.9, 0.1], [0.8, -0.2]], 1e-3)
    np.testing.assert_allclose(np.round(r["spec_weights"], 2), [0.73, 0.27])
    assert r["node_weights"] == [2, 1]
    assert r["edges"][0][:2] == (0, 1)
    # Converged frontier: no edges, uniform weights.
    r = stlc.peglearn([[1.0, 1.0, 1.0]], 1e-3)
    np.testing.assert_allclose(r["spec_weights"], [1 / 3] * 3)


def test_frontier_update() -> None:
    u = stlc.update_frontier([1.0, 2.0], [3.0, 4.0], "merge(mean)", 2, 1e-3)
    assert u["updated"] and u["selected"] == [2, 3]
    u = stlc.update_frontier([1.0, 2.0], [0.0, 0.5], "replace", 2, 1e-3)
    assert u["selected"] == [2, 3]
    with pytest.raises(ValueError, match="strategy"):
        stlc.update_frontier([1.0], [1.0], "median", 1, 0.0)
