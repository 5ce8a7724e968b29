"""The Rust reward kernel (`_RewardKernel`: the one prediction a run uses, per step and in
batches) against independent references: the task's signals computed by the numpy
featurizer, then the fitting library's own forward pass (torch for the MLP, GPyTorch for
the GP), for every task of the paper, both model kinds and both feature modes; and the
errors on bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import stlc
import torch
from stlc._stlc import _RewardKernel
from stlc.learn.features import FeatureModel, Featurizer
from stlc.learn.reward import GPReward, MLPReward, RewardModel

torch.set_num_threads(1)

ROOT = Path(__file__).resolve().parents[2]
TASKS = ["door", "panda_reach", "pick_place", "frozenlake4x4", "frozenlake8x8"]


def fitted(
    task: stlc.Task, kind: str, mode: str | None = None, seed: int = 0, support: str = "off"
) -> FeatureModel:
    feat = Featurizer(task, mode)
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(300, feat.input_dim))
    F = feat(X)
    y = np.tanh(F @ rng.normal(size=F.shape[1]))
    model = (
        MLPReward([16, 24], 1.0, epochs=5, seed=seed, support=support)
        if kind == "mlp"
        else GPReward(1.0, iterations=5, support=support)
    )
    model.fit(F, y)
    return FeatureModel(model, feat, offset=0.25)


@pytest.mark.parametrize("name", TASKS)
@pytest.mark.parametrize("kind", ["mlp", "gp"])
@pytest.mark.parametrize("mode", ["signals", "inputs"])
@pytest.mark.parametrize("support", ["off", "box"])
def test_kernel_agrees_with_the_fitting_library(name: str, kind: str, mode: str, support: str) -> None:
    task = stlc.load(ROOT / "tasks" / f"{name}.task")
    fm = fitted(task, kind, mode, support=support)
    assert fm.kernel is not None
    assert fm.kernel.input_dim == fm.featurizer.input_dim
    rng = np.random.default_rng(7)
    X = rng.normal(size=(40, fm.featurizer.input_dim)) * 2.0
    F = fm.featurizer(X)
    if support == "box":
        # The references apply the box in numpy; rows on both sides of it are compared.
        assert fm.model.box is not None
        lo, hi, _ = fm.model.box
        outside = np.any((F < lo) | (F > hi), axis=1)
        assert 0 < outside.sum() < len(F) or name.startswith("frozenlake")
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


def test_support_box_bounds_the_reward_outside_the_training_features(tmp_path: Path) -> None:
    """`reward.support = box`: inside the box of the fitted features the reward is the
    model's own; outside it falls by `range` per training spread, to −range far away,
    wherever the model itself would extrapolate to. It survives a save and a load."""
    rng = np.random.default_rng(3)
    F = rng.uniform(0.0, 1.0, size=(400, 2))
    y = np.clip(2.0 * F[:, 0] - 1.0, -1.0, 1.0)  # rises along feature 0
    for model in (
        MLPReward([16, 16], 1.0, epochs=30, support="box"),
        GPReward(1.0, iterations=20, support="box"),
    ):
        plain = MLPReward([16, 16], 1.0, epochs=30) if model.kind == "mlp" else GPReward(1.0, iterations=20)
        model.fit(F, y)
        plain.fit(F, y)
        assert model.box is not None and plain.box is None
        lo, hi, spread = model.box
        np.testing.assert_array_equal(lo, F.min(axis=0))
        np.testing.assert_array_equal(hi, F.max(axis=0))
        inside = rng.uniform(0.1, 0.9, size=(20, 2))
        np.testing.assert_allclose(model.predict(inside), plain.predict(inside), atol=1e-12)
        # Far along the direction the reward rises, the unbounded MLP gives its maximum.
        far = np.array([[50.0, 0.5], [-50.0, 0.5], [0.5, 1e6]])
        np.testing.assert_array_equal(model.predict(far), -1.0)
        if model.kind == "mlp":
            assert plain.predict(far[:1])[0] == pytest.approx(1.0)
        # Just past the edge: the edge's reward less range × (distance / spread).
        edge = np.array([[hi[0], 0.5]])
        step = 0.1 * spread[0]
        past = edge + [[step, 0.0]]
        assert model.predict(past)[0] == pytest.approx(max(-1.0, model.predict(edge)[0] - 0.1), abs=1e-6)
        path = tmp_path / f"{model.kind}.npz"
        model.save(path)
        back = RewardModel.load(path)
        assert back.support == "box"
        np.testing.assert_array_equal(
            back.predict(np.vstack([inside, far, past])), model.predict(np.vstack([inside, far, past]))
        )


def test_support_box_files_and_values_are_checked(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="support 'hull': expected one of 'off', 'box'"):
        MLPReward([4], 1.0, support="hull")
    m = MLPReward([4], 1.0, epochs=2, support="box")
    m.fit(np.random.default_rng(0).normal(size=(50, 3)), np.zeros(50))
    path = tmp_path / "m.npz"
    m.save(path)
    with np.load(path) as d:
        arrays = {k: d[k] for k in d.files if k != "support_hi"}
    broken = tmp_path / "broken.npz"
    np.savez(broken, **arrays)
    with pytest.raises(ValueError, match="support = box` model without its box for 3 features"):
        RewardModel.load(broken)
    for key, value, what in [
        ("support_lo", np.array([0.0, np.nan, 0.0]), "not finite"),
        ("support_lo", np.array([0.0, 9.0, 0.0]), "lower bound above its upper bound"),
        ("support_spread", np.array([1.0, 0.0, 1.0]), "spread that is not > 0"),
    ]:
        with np.load(path) as d:
            bad = {k: d[k] for k in d.files}
        bad[key] = value
        np.savez(broken, **bad)
        with pytest.raises(ValueError, match=f"broken.npz: the support box has .*{what}"):
            RewardModel.load(broken)
    # Code that predates the box reads format /1 only, so it refuses such a file.
    with np.load(path) as d:
        assert json.loads(str(d["meta"]))["format"] == "stlc-reward-model/2"
    # A model saved before the setting existed reads back as `off`.
    with np.load(path) as d:
        meta = json.loads(str(d["meta"]))
        meta.pop("support")
        meta["format"] = "stlc-reward-model/1"
        old = {k: d[k] for k in d.files if not k.startswith("support_") and k != "meta"}
    np.savez(tmp_path / "old.npz", meta=np.array(json.dumps(meta)), **old)
    assert RewardModel.load(tmp_path / "old.npz").support == "off"
    # The kernel refuses a box that does not fit the model or is not a box.
    last_w, last_b = m._fast[-1]
    layers = list(m._fast[:-1])
    with pytest.raises(ValueError, match="support box has 2 features, the model reads 3"):
        _RewardKernel.mlp(None, [("a", 3)], layers, last_w, 0.0, 1.0, (np.zeros(2), np.ones(2), np.ones(2)))
    with pytest.raises(ValueError, match="feature 1 has lower bound 2 above its upper bound 1"):
        _RewardKernel.mlp(
            None, [("a", 3)], layers, last_w, 0.0, 1.0, (np.array([0, 2.0, 0]), np.ones(3), np.ones(3))
        )
    with pytest.raises(ValueError, match="feature 0 has spread 0"):
        _RewardKernel.mlp(None, [("a", 3)], layers, last_w, 0.0, 1.0, (np.zeros(3), np.ones(3), np.zeros(3)))
    # An infinite feature is an error, not a point clamped onto the box.
    with pytest.raises(ValueError, match="feature 2 is not finite"):
        m.predict(np.array([0.0, 0.0, np.inf]))


def test_task_support_reaches_the_model() -> None:
    from stlc.learn.reward import make_reward_model

    door = stlc.load(ROOT / "tasks/door.task")
    assert door.reward.support == "off" and make_reward_model(door).support == "off"
    box = stlc.load(ROOT / "tasks/door.task", overrides=["reward.support=box"])
    assert make_reward_model(box).support == "box"
    reach = stlc.load(ROOT / "tasks/panda_reach.task", overrides=["reward.support=box"])
    assert make_reward_model(reach).support == "box"
    assert stlc.load(ROOT / "tasks/pick_place.task").reward.support == "off"
