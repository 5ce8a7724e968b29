"""The Rust reward kernel (`_RewardKernel`: the one prediction a run uses, per step and in
batches) against independent references: the task's signals computed by the numpy
featurizer, then the fitting library's own forward pass (torch for the MLP, GPyTorch for
the GP), for every task of the paper, both model kinds and both feature modes; and the
errors on bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import stlc
import torch
from stlc._stlc import _RewardKernel
from stlc.learn.features import FeatureModel, Featurizer
from stlc.learn.reward import GPReward, MLPReward

torch.set_num_threads(1)

ROOT = Path(__file__).resolve().parents[2]
TASKS = ["door", "panda_reach", "pick_place", "frozenlake4x4", "frozenlake8x8"]


def fitted(task: stlc.Task, kind: str, mode: str | None = None, seed: int = 0) -> FeatureModel:
    feat = Featurizer(task, mode)
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(300, feat.input_dim))
    F = feat(X)
    y = np.tanh(F @ rng.normal(size=F.shape[1]))
    model = MLPReward([16, 24], 1.0, epochs=5, seed=seed) if kind == "mlp" else GPReward(1.0, iterations=5)
    model.fit(F, y)
    return FeatureModel(model, feat, offset=0.25)


@pytest.mark.parametrize("name", TASKS)
@pytest.mark.parametrize("kind", ["mlp", "gp"])
@pytest.mark.parametrize("mode", ["signals", "inputs"])
def test_kernel_agrees_with_the_fitting_library(name: str, kind: str, mode: str) -> None:
    task = stlc.load(ROOT / "tasks" / f"{name}.task")
    fm = fitted(task, kind, mode)
    assert fm.kernel is not None
    assert fm.kernel.input_dim == fm.featurizer.input_dim
    rng = np.random.default_rng(7)
    X = rng.normal(size=(40, fm.featurizer.input_dim)) * 2.0
    F = fm.featurizer(X)
    ref = fm.model.torch_predict(F) if kind == "mlp" else fm.model.gpytorch_predict(F)
    want = ref - fm.offset
    one = np.array([fm.predict(x) for x in X])
    many = fm.predict(X)
    # float32 MLP: torch's summation order differs; the GP: GPyTorch solves its own α.
    tol = 1e-5
    np.testing.assert_allclose(one, want, atol=tol, rtol=0)
    np.testing.assert_allclose(many, want, atol=tol, rtol=0)
    # One implementation: a row gets the same reward alone, in a batch, and from the model.
    np.testing.assert_array_equal(many, one)
    np.testing.assert_allclose(fm.model.predict(F) - fm.offset, many, atol=1e-12, rtol=0)
    assert isinstance(fm.predict(X[0]), float)


def test_kernel_reads_signals_not_inputs() -> None:
    """In signals mode the kernel evaluates the task's bindings: a Reach model fitted on
    d = ‖achieved − desired‖ gives the same reward to every pair at the same distance."""
    task = stlc.load(ROOT / "tasks/panda_reach.task")
    fm = fitted(task, "mlp")
    assert fm.featurizer.mode == "signals" and fm.kernel.feature_dim == 1
    a = fm.predict(np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.0]))
    b = fm.predict(np.array([0.3, 0.5, 0.2, 0.3, 0.5, 0.3]))
    assert a == pytest.approx(b, abs=1e-6)


def test_kernel_bad_input() -> None:
    task = stlc.load(ROOT / "tasks/panda_reach.task")
    fm = fitted(task, "gp")
    with pytest.raises(ValueError, match="width 5, expected 6"):
        fm.predict(np.zeros(5))
    with pytest.raises(ValueError, match="achieved_goal.*not finite"):
        fm.predict(np.array([np.nan, 0, 0, 0, 0, 0.0]))
    inputs = fitted(task, "mlp", "inputs")
    with pytest.raises(ValueError, match="feature 0 is not finite"):
        inputs.predict(np.array([np.inf, 0, 0, 0, 0, 0.0]))
    # Shapes that do not fit are refused when the kernel is built, not on the first step.
    m = inputs.model
    last_w, last_b = m._fast[-1]
    with pytest.raises(ValueError, match="model reads 6 features, the reward inputs give 4"):
        _RewardKernel.mlp(None, [("a", 4)], list(m._fast[:-1]), last_w, float(last_b[0]), 1.0)
    with pytest.raises(ValueError, match="output layer has 3 weights"):
        _RewardKernel.mlp(None, [("a", 6)], list(m._fast[:-1]), last_w[:3], 0.0, 1.0)
    with pytest.raises(ValueError, match="range must be finite and > 0"):
        _RewardKernel.mlp(None, [("a", 6)], list(m._fast[:-1]), last_w, 0.0, 0.0)
    bad = [(W.copy(), b) for W, b in m._fast[:-1]]
    bad[0][0][0, 0] = np.nan
    with pytest.raises(ValueError, match="layer 0 weights is not finite"):
        _RewardKernel.mlp(None, [("a", 6)], bad, last_w, 0.0, 1.0)
    with pytest.raises(ValueError, match="read `achieved_goal`, which is not among the reward inputs"):
        _RewardKernel.mlp(task._t, [("desired_goal", 3)], list(m._fast[:-1]), last_w, 0.0, 1.0)


def test_kernel_never_returns_nan_for_finite_features() -> None:
    # 1e39 is finite in float64 and inf in the MLP's float32: a ValueError naming the
    # feature, not a NaN reward.
    w = np.array([[0.5, 0.3], [0.1, 0.2]], np.float32)
    k = _RewardKernel.mlp(
        None, [("a", 2)], [(w, np.zeros(2, np.float32))], np.array([1.0, -1.0], np.float32), 0.0, 1.0
    )
    assert np.isfinite(k(np.array([0.1, 0.2])))
    with pytest.raises(
        ValueError, match=r"reward feature 0 \(1e39\) is beyond the range of the MLP's float32"
    ):
        k(np.array([1e39, 0.0]))
    with pytest.raises(ValueError, match=r"row 0: reward feature 0 \(1e39\)"):
        k.predict(np.array([[1e39, 0.0]]))
    # Widths that add up past any array size are refused when the kernel is built.
    with pytest.raises(ValueError, match="widths add up past any array size"):
        _RewardKernel.mlp(None, [("a", 2**64 - 1), ("b", 2)], [], np.ones(1, np.float32), 0.0, 1.0)
