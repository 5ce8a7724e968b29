"""Reward inference (paper §3.2, docs/algorithm.md) and the reward models, on real tasks and episodes."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest
import stlc
import torch
from stlc.learn.episode import Episode, rollout
from stlc.learn.reward import (
    GPReward,
    MLPReward,
    RewardModel,
    infer_rewards,
    load_reward_model,
    make_reward_model,
)

torch.set_num_threads(1)

ROOT = Path(__file__).resolve().parents[2]
REACH = stlc.load(ROOT / "tasks/panda_reach.task")
GOAL = np.array([0.0, 0.0, 0.1])


def reach_task(reward: str) -> stlc.Task:
    """panda_reach with another `reward { ... }` block."""
    src = (ROOT / "tasks/panda_reach.task").read_text()
    old = "reward { model = mlp[200, 200], range = 1.0, form = offset }"
    assert old in src
    return stlc.compile(src.replace(old, f"reward {{ {reward} }}"), "panda_reach_variant")


def line_episode(dist: np.ndarray, goal: np.ndarray = GOAL) -> Episode:
    """A Reach episode whose end effector sits `dist[t]` from the goal along x."""
    dist = np.asarray(dist, dtype=np.float64)
    ag = goal + dist[:, None] * np.array([1.0, 0.0, 0.0])
    dg = np.tile(goal, (len(dist), 1))
    return Episode(
        fields={"achieved_goal": ag, "desired_goal": dg},
        actions=np.zeros((len(dist) - 1, 3)),
        rewards=np.zeros(len(dist) - 1),
        success=bool(dist.min() < 0.05),
    )


def approach(start: float, steps: int) -> np.ndarray:
    return np.linspace(start, 0.0, steps + 1)


# ---------------------------------------------------------------------------------------
# infer_rewards


def test_satisfied_ramp_and_ranks() -> None:
    # Three demos that reach the goal at different speeds: faster is better (quick spec).
    eps = [line_episode(approach(0.4, n)) for n in (30, 6, 15)]
    d = infer_rewards(REACH, eps, rng=0)
    assert list(d.ranks) == [2, 0, 1]
    assert d.satisfied.all()
    np.testing.assert_allclose(
        d.weights, stlc.peglearn([e.robustness.tolist() for e in d.episodes], 1e-3)["spec_weights"]
    )
    m = len(eps)
    for e, ep in zip(d.episodes, eps):
        assert e.r_tau == pytest.approx(float(e.robustness @ d.weights))
        kappa = (m - e.rank) / m
        assert e.factor == pytest.approx(kappa)
        y = e.raw_target
        assert y[0] == 0.0
        assert np.all(np.diff(y) >= -1e-15), "the ramp is monotone"
        assert y[-1] == pytest.approx(kappa * e.r_tau)
        # The ramp follows the partial fitness: flat where p̂ is, rising where it rises.
        ph = np.maximum.accumulate(e.fitness)
        ramp = 0.5 * ((ph - ph[0]) / (ph[-1] - ph[0]) + np.arange(len(ph)) / (len(ph) - 1))
        np.testing.assert_allclose(y, kappa * e.r_tau * ramp)
        # The episode's own rows hold the scaled curve.
        np.testing.assert_allclose(d.y[e.rows][: ep.length], e.target)
        np.testing.assert_allclose(e.target, e.raw_target * d.scale)
    # Better ranks end higher.
    ends = {e.rank: e.raw_target[-1] for e in d.episodes}
    assert ends[0] > ends[1] > ends[2] > 0


@pytest.mark.parametrize("progress", ["time", "features"])
def test_violators_descend_from_zero_where_they_lose_ground(progress: str) -> None:
    lake = stlc.load(ROOT / "tasks/frozenlake4x4.task")

    def walk(goal: list[float], hole: list[float]) -> Episode:
        n = len(goal)
        return Episode(
            fields={"goal_dist": np.array(goal, float), "hole_dist": np.array(hole, float)},
            actions=np.zeros(n - 1, dtype=np.int64),
            rewards=np.zeros(n - 1),
            success=goal[-1] == 0,
        )

    good = walk([6, 5, 4, 3, 2, 1, 0], [2, 2, 1, 1, 1, 1, 1])
    bad = walk([6, 5, 4, 4, 3], [2, 2, 1, 1, 0])  # next to a hole, then into it
    d = infer_rewards(lake, [good, bad], rng=0, progress=progress)
    e = d.episodes[1]
    assert not e.satisfied and e.rank == 1
    y = e.raw_target
    assert y[0] == 0.0 and np.all(np.diff(y) <= 1e-15) and np.all(y <= 0)
    assert y[-1] == pytest.approx(-((e.rank + 1) / 2) * abs(e.r_tau))
    # It falls only where the partial fitness reaches a new minimum.
    p = e.fitness
    new_min = np.concatenate([[False], p[1:] < np.minimum.accumulate(p)[:-1] - 1e-12])
    assert np.all((np.diff(y) < -1e-15) == new_min[1:])


def test_progress_features_moves_targets_only_where_the_model_sees_a_change() -> None:
    # A demonstration that waits at its starting distance, then approaches; a failed one
    # that sits still at another distance and never loses fitness (Pick-and-Place's shape).
    wait_then_go = line_episode(np.concatenate([np.full(10, 0.3), approach(0.3, 10)[1:]]))
    stuck = line_episode(np.full(20, 0.25))  # never within reach's 0.2
    timed = infer_rewards(REACH, [wait_then_go, stuck], rng=0, progress="time")
    seen = infer_rewards(reach_task("model = mlp[8], progress = features"), [wait_then_go, stuck], rng=0)
    assert seen.ranks.tolist() == timed.ranks.tolist() == [0, 1]
    good_t, good_f = timed.episodes[0].raw_target, seen.episodes[0].raw_target
    # With time, the waiting states (one and the same model input) get 0 … 0.45·κr_τ;
    # with features, all of them get 0, and the approach carries the whole ramp.
    assert np.ptp(good_t[:10]) > 0.1 * good_t[-1]
    np.testing.assert_array_equal(good_f[:10], 0.0)
    assert np.all(np.diff(good_f[9:]) > 0) and good_f[-1] == pytest.approx(good_t[-1])
    # The distance moved is the clock: equal steps in d, equal steps in the second half.
    ph = np.maximum.accumulate(seen.episodes[0].fitness)
    fit_ramp = (ph - ph[0]) / (ph[-1] - ph[0])
    clock = np.concatenate([np.zeros(10), np.arange(1, 11) / 10])
    k = seen.episodes[0].factor * seen.episodes[0].r_tau
    np.testing.assert_allclose(good_f, k * 0.5 * (fit_ramp + clock), atol=1e-12)
    # The failed episode never lost fitness: no sample where its violation happens.
    assert np.all(timed.episodes[1].raw_target[1:] < 0)
    np.testing.assert_array_equal(seen.episodes[1].raw_target, 0.0)
    # So it gives the data no rows (with time it has its own): its zeros would pull the
    # reward of the states it shares with the good episode down. It still counts in the
    # ranking (above).
    quiet, good = seen.episodes[1].rows, seen.episodes[0].rows
    assert quiet.start == quiet.stop and (good.start, good.stop) == (0, len(seen.y))
    timed_rows = timed.episodes[1].rows
    assert timed_rows.stop - timed_rows.start == 20 * (REACH.reward.samples + 1)
    # Alone, its zeros are kept: there is nothing else to fit.
    alone = infer_rewards(reach_task("model = mlp[8], progress = features"), [stuck], rng=0)
    assert len(alone.y) > 0 and not np.any(alone.y)
    with pytest.raises(ValueError, match="progress must be"):
        infer_rewards(REACH, [wait_then_go], rng=0, progress="sideways")
    # Satisfied from the first sample (flat fitness): the clock is the whole ramp, so the
    # waiting states still get 0 (time would give them 0 … 0.45).
    near = line_episode(np.concatenate([np.full(10, 0.1), np.linspace(0.1, 0.15, 6)[1:]]))
    e = infer_rewards(REACH, [wait_then_go, near], rng=0, progress="features").episodes[1]
    assert e.satisfied
    np.testing.assert_array_equal(e.raw_target[:10], 0.0)
    assert e.raw_target[-1] == pytest.approx(e.factor * e.r_tau)


def test_progress_features_refuses_features_that_are_not_finite() -> None:
    src = (ROOT / "tasks/panda_reach.task").read_text()
    src = src.replace(
        "reward { model = mlp[200, 200], range = 1.0, form = offset }", "reward { progress = features }"
    )
    src = src.replace(
        "  signal d:", "  signal q: scalar = 1 / norm(obs.achieved_goal - obs.desired_goal)\n  signal d:"
    )
    task = stlc.compile(src, "inverse")
    ep = line_episode(approach(0.3, 10))  # ends at d = 0: q = inf
    with pytest.raises(
        ValueError, match="episode 0: the reward model's features are not finite at sample 10"
    ):
        infer_rewards(task, [ep], rng=0)


def test_reward_profile_is_the_model_along_each_feature(tmp_path: Path) -> None:
    from stlc.learn import reward_profile
    from stlc.learn.features import Featurizer

    eps = [line_episode(approach(0.4, n)) for n in (30, 6, 15)] + [line_episode(np.full(20, 0.3))]
    data = infer_rewards(REACH, eps, rng=0)
    feat = Featurizer(REACH)
    model = MLPReward((16,), epochs=30, seed=0)
    model.fit(feat(data.X), data.y)
    prof = reward_profile.profile(model, feat, data, reward_profile.satisfied_rows(data), cycle=3)
    assert prof["cycle"] == 3 and prof["features"] == ["d"]
    (panel,) = prof["panels"]
    grid = np.asarray(panel["grid"])
    states = feat(data.X[data.from_state])[:, 0]
    assert grid[0] < states.min() and grid[-1] > states.max()
    np.testing.assert_allclose(panel["reward"], model.predict(grid[:, None]))
    st = prof["states"]
    assert len(st["target"]) == int(data.from_state.sum())
    np.testing.assert_allclose(st["target"], data.y[data.from_state])
    assert st["satisfied"].count(False) == 20  # the one violating episode's states
    assert reward_profile.plot(tmp_path / "reward.png", "reach", prof)
    assert (tmp_path / "reward.png").stat().st_size > 1000
    assert not reward_profile.plot(tmp_path / "none.png", "reach", {"panels": []})


def test_violators_negative_and_worse_ranks_more_negative() -> None:
    good = line_episode(approach(0.4, 10))
    near = line_episode(np.full(20, 0.3))  # never within 0.2: both specs violated
    far = line_episode(np.full(20, 0.5))
    d = infer_rewards(REACH, [far, good, near], rng=0, violations="spec")
    assert list(d.satisfied) == [False, True, False]
    assert list(d.ranks) == [2, 0, 1]
    m = 3
    for e in (d.episodes[0], d.episodes[2]):
        assert np.all(e.raw_target < 0)
        assert e.factor == pytest.approx((e.rank + 1) / m)
        np.testing.assert_allclose(e.raw_target, -e.factor * np.abs(e.fitness))
        # The rows of its Gaussian samples are negative (or 0 after density weighting) too.
        assert np.all(d.y[e.rows] <= 0)
    assert np.all(d.episodes[0].raw_target < d.episodes[2].raw_target)
    # quick is −∞ before the goal is reached: normalisation maps it to −Δ.
    rho_reach = np.tanh(-0.3 / 0.2)
    np.testing.assert_allclose(d.episodes[0].fitness, d.weights @ [rho_reach, -1.0])


def test_scaling_rows_and_density() -> None:
    task = stlc.load(ROOT / "tasks/pick_place.task")  # Δ_R = 3
    eps = [line_episode(approach(0.2, n)) for n in (8, 20)] + [line_episode(np.full(12, 0.3))]
    for ep in eps:  # the task's reward also reads the gripper (signal g): it holds the cube
        ep.fields["ee_pos"] = ep.fields["achieved_goal"].copy()
    d = infer_rewards(task, eps, rng=1)
    k, sigma = task.reward.samples, task.reward.sigma
    assert k == 20
    # The third never loses fitness, so with the task's `progress = features` it has no rows.
    assert [e.rows.stop - e.rows.start for e in d.episodes] == [ep.length * (k + 1) for ep in eps[:2]] + [0]
    fitted = eps[:2]
    assert d.X.shape == (sum(ep.length * (k + 1) for ep in fitted), 9)
    assert d.y.shape == (len(d.X),) and d.from_state.sum() == sum(ep.length for ep in fitted)
    assert np.max(np.abs(d.y)) == pytest.approx(task.reward.range)
    for e, ep in zip(d.episodes, fitted):
        T = ep.length
        X, y = d.X[e.rows], d.y[e.rows]
        xs, ys = X[T:].reshape(T, k, -1), y[T:].reshape(T, k)
        dist2 = np.sum((xs - X[:T, None, :]) ** 2, axis=2)
        np.testing.assert_allclose(ys, y[:T, None] * np.exp(-dist2 / (2 * sigma**2)), rtol=1e-12, atol=1e-15)
        assert np.all(np.abs(ys) <= np.abs(y[:T, None]) + 1e-15)
        # The noise is N(0, σ²) in the input space.
        assert np.std(xs - X[:T, None, :]) == pytest.approx(sigma, rel=0.15)
    plain = infer_rewards(task, eps, rng=1, density=False)
    np.testing.assert_array_equal(plain.X, d.X)
    for e, ep in zip(plain.episodes, fitted):
        T = ep.length
        np.testing.assert_allclose(plain.y[e.rows][T:], np.repeat(plain.y[e.rows][:T], k))
    # Reproducible: the same seed gives the same data; None means the task's seed.
    np.testing.assert_array_equal(infer_rewards(task, eps, rng=1).X, d.X)
    np.testing.assert_array_equal(infer_rewards(task, eps).X, infer_rewards(task, eps, rng=task.learn.seed).X)


def test_edge_cases() -> None:
    one = line_episode(approach(0.4, 10))
    d = infer_rewards(REACH, [one], rng=0)
    assert d.ranks.tolist() == [0] and d.episodes[0].factor == 1.0
    assert d.y.max() == pytest.approx(1.0)

    # All equal fitness: identical demos share rank 0 and targets.
    d = infer_rewards(REACH, [one, line_episode(approach(0.4, 10))], rng=0)
    assert d.ranks.tolist() == [0, 0]
    np.testing.assert_array_equal(d.episodes[0].target, d.episodes[1].target)

    # All violating, of different lengths: everything ≤ 0, the minimum is −Δ_R.
    d = infer_rewards(
        REACH,
        [line_episode(np.full(n, s)) for n, s in ((5, 0.3), (30, 0.4), (12, 0.6))],
        rng=0,
        violations="spec",
    )
    assert not d.satisfied.any() and np.all(d.y <= 0) and d.y.min() == pytest.approx(-1.0)
    assert d.ranks.tolist() == [0, 1, 2]

    # A flat partial fitness (at the goal from the start) ramps as t/L.
    d = infer_rewards(REACH, [line_episode(np.zeros(6))], rng=0)
    np.testing.assert_allclose(d.episodes[0].raw_target, d.episodes[0].r_tau * np.arange(6) / 5)

    # One sample: the ramp is its end value κ·r_τ.
    d = infer_rewards(REACH, [line_episode(np.zeros(1))], rng=0)
    assert d.episodes[0].raw_target[0] == pytest.approx(d.episodes[0].r_tau)

    # samples = 0: only the states.
    eps = [one, line_episode(np.full(7, 0.3))]
    d = infer_rewards(reach_task("model = mlp[8], samples = 0"), eps, rng=0)
    assert len(d.X) == sum(ep.length for ep in eps) and d.from_state.all()

    # Given weights are used as they are.
    d = infer_rewards(REACH, eps, weights=[1.0, 0.0], rng=0)
    assert d.r_tau[1] == pytest.approx(np.tanh(-0.1 / 0.2))


def test_bad_input() -> None:
    with pytest.raises(ValueError, match="at least one episode"):
        infer_rewards(REACH, [])
    task = reach_task("model = mlp[8], inputs = [obs.achieved_goal, obs.desired_goal, obs.ee_vel]")
    with pytest.raises(ValueError, match=r"episode 0: reward input `ee_vel`"):
        infer_rewards(task, [line_episode(approach(0.3, 5))])
    ep = line_episode(approach(0.3, 5))
    del ep.fields["desired_goal"]
    with pytest.raises(ValueError, match=r"episode 1: .*desired_goal"):
        infer_rewards(REACH, [line_episode(approach(0.3, 5)), ep])
    with pytest.raises(ValueError, match="weights: expected 2"):
        infer_rewards(REACH, [line_episode(approach(0.3, 5))], weights=[1.0])
    m = MLPReward([8], epochs=2)
    m.fit(np.zeros((4, 6)), np.zeros(4))
    with pytest.raises(ValueError, match="expected 6 reward inputs"):
        m.predict(np.zeros(5))
    with pytest.raises(ValueError, match="expected 6 reward inputs"):
        m.predict(np.zeros((3, 7)))
    with pytest.raises(ValueError, match=r"y must have shape \(4,\)"):
        m.fit(np.zeros((4, 6)), np.zeros(3))
    with pytest.raises(RuntimeError, match="not fitted"):
        GPReward().predict(np.zeros(3))


# ---------------------------------------------------------------------------------------
# Reward models


def toy_data(n: int = 600, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A smooth 3-input target in [−1, 1], inputs on an offset, unequal scale."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, size=(n, 3)) * [1.0, 0.1, 5.0] + [0.5, 2.0, -3.0]
    y = np.sin(2 * (X[:, 0] - 0.5)) * np.cos((X[:, 2] + 3) / 5)
    return X, y


def test_mlp_fits_predicts_and_round_trips(tmp_path: Path) -> None:
    X, y = toy_data()
    m = MLPReward([32, 32], 1.0, epochs=60, lr=3e-3, seed=3)
    info = m.fit(X, y)
    assert info["loss"] < 0.1 * info["initial_loss"] and info["points"] == len(X)
    assert len(info["losses"]) == 60
    pred = m.predict(X)
    assert pred.shape == (len(X),) and np.corrcoef(pred, y)[0, 1] > 0.95
    one = m.predict(X[0])
    assert isinstance(one, np.ndarray) and one.shape == () and float(one) == pytest.approx(pred[0])
    assert m(X[0]) == float(one)
    # The numpy forward pass is the trained torch network.
    np.testing.assert_allclose(pred, m.torch_predict(X), atol=1e-6)
    # Clamped to ±Δ_R far outside the data.
    far = np.array([[50.0, 2.0, -3.0], [-50.0, 2.0, -3.0], [0.5, 2.0, 500.0]])
    out = m.predict(far)
    assert np.all(np.abs(out) <= 1.0) and np.any(np.abs(out) == 1.0)
    # Deterministic given the seed.
    again = MLPReward([32, 32], 1.0, epochs=60, lr=3e-3, seed=3)
    again.fit(X, y)
    np.testing.assert_array_equal(again.predict(X), pred)
    # Save / load: identical predictions, without torch in the loaded model.
    path = tmp_path / "reward.npz"
    m.save(path)
    for loaded in (MLPReward.load(path), RewardModel.load(path), load_reward_model(path)):
        assert isinstance(loaded, MLPReward) and loaded.hidden == (32, 32)
        np.testing.assert_array_equal(loaded.predict(X), pred)
        np.testing.assert_array_equal(loaded.predict(far), out)
    with pytest.raises(ValueError, match="not a GPReward"):
        GPReward.load(path)
    assert not list(tmp_path.glob(".*tmp")), "the write is atomic (no temporary left)"


def test_gp_fits_predicts_and_round_trips(tmp_path: Path) -> None:
    X, y = toy_data(400, seed=1)
    g = GPReward(1.0, iterations=40, max_points=250, seed=2)
    info = g.fit(X, y)
    assert info["points"] == 250 and info["total_points"] == 400
    assert info["loss"] < info["initial_loss"]
    Xt, yt = toy_data(100, seed=5)  # held out
    pred = g.predict(Xt)
    assert np.corrcoef(pred, yt)[0, 1] > 0.95
    np.testing.assert_allclose(pred, g.gpytorch_predict(Xt), atol=1e-5)
    assert float(g.predict(Xt[3])) == pytest.approx(pred[3], abs=1e-12)
    assert np.all(np.abs(g.predict(Xt * 100)) <= 1.0)
    again = GPReward(1.0, iterations=40, max_points=250, seed=2)
    again.fit(X, y)
    np.testing.assert_array_equal(again.predict(Xt), pred)
    g.save(tmp_path / "gp.npz")
    loaded = load_reward_model(tmp_path / "gp.npz")
    assert isinstance(loaded, GPReward)
    np.testing.assert_array_equal(loaded.predict(Xt), pred)
    with pytest.raises(ValueError, match="expected 3 reward inputs"):
        loaded.predict(np.zeros(6))


def test_gp_stops_when_the_loss_stops_falling(tmp_path: Path) -> None:
    X, y = toy_data(300, seed=1)
    y = y + np.random.default_rng(7).normal(0.0, 0.3, len(y))  # noise the GP can settle on
    every = GPReward(1.0, iterations=300, tol=0.0, seed=2)
    full = every.fit(X, y)
    assert full["steps"] == 300 and len(full["losses"]) == 301
    early = GPReward(1.0, iterations=300, seed=2)  # the default tolerance
    info = early.fit(X, y)
    n = info["steps"]
    assert 10 < n < 300
    # It stopped at the first step where ten steps had gained less than `tol`, and the
    # steps it took are the full run's own.
    losses = full["losses"]  # the loss before step k is losses[k - 1]
    best = [min(losses[:k]) for k in range(1, 302)]  # best[k - 1]: of the first k
    assert n == next(k for k in range(21, 301) if best[k - 21] - min(losses[k - 20 : k]) < early.tol)
    np.testing.assert_allclose(info["losses"][:n], losses[:n], rtol=1e-9)
    assert info["loss"] - full["loss"] < 10 * early.tol
    Xt, _ = toy_data(100, seed=5)
    assert float(np.abs(early.predict(Xt) - every.predict(Xt)).max()) < 0.05
    early.save(tmp_path / "gp.npz")
    loaded = GPReward.load(tmp_path / "gp.npz")
    assert isinstance(loaded, GPReward) and loaded.tol == early.tol
    meta, arrays = early._arrays()
    del meta["tol"]  # a model saved before early stopping existed ran every step
    assert GPReward._from_arrays(meta, arrays).tol == 0.0
    with pytest.raises(ValueError, match="tol must be >= 0"):
        GPReward(tol=-1.0)


def test_make_reward_model() -> None:
    m = make_reward_model(REACH, seed=4)
    assert isinstance(m, MLPReward) and m.hidden == (200, 200) and m.range == 1.0 and m.seed == 4
    assert (m.epochs, m.lr) == (REACH.reward.epochs, REACH.reward.lr)
    door = make_reward_model(stlc.load(ROOT / "tasks/door.task"))
    assert isinstance(door, MLPReward) and door.hidden == (16, 16, 16)
    gp = make_reward_model(stlc.load(ROOT / "tasks/pick_place.task"))
    assert isinstance(gp, GPReward) and gp.range == 3.0 and gp.max_points == 2000
    svm = stlc.task.RewardModelSpec("svm")
    other = types.SimpleNamespace(reward=dataclasses.replace(REACH.reward, model=svm))
    with pytest.raises(ValueError, match="unknown reward model"):
        make_reward_model(other)  # type: ignore[arg-type]


def test_inference_import_is_light() -> None:
    code = (
        "import sys, stlc.learn.reward; assert 'torch' not in sys.modules and 'gpytorch' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


# ---------------------------------------------------------------------------------------
# End to end on PandaReach


def test_reach_demos_reward_prefers_the_goal() -> None:
    import stlc.envs

    env = stlc.envs.make(REACH, seed=0)

    def expert(o: dict[str, np.ndarray]) -> np.ndarray:
        return np.clip(10 * (o["desired_goal"] - o["achieved_goal"]), -1, 1)

    demos = [rollout(env, expert, seed=s) for s in range(5)]
    assert all(ep.success for ep in demos)
    data = infer_rewards(REACH, demos)
    model = make_reward_model(REACH, seed=0)  # mlp[200, 200], 200 epochs
    info = model.fit(data.X, data.y)
    assert info["loss"] < 0.2 * info["initial_loss"]

    rng = np.random.default_rng(7)

    def near_minus_far(seeds: range) -> tuple[float, float]:
        """Mean R(goal + 1 cm) − R(goal + 25 cm), random directions; and the fraction of
        near states scored above the mean far score."""
        diffs, wins = [], []
        for s in seeds:
            obs, _ = env.reset(seed=s)
            g = np.asarray(obs["desired_goal"], dtype=np.float64)
            u = rng.normal(size=(10, 3))
            u /= np.linalg.norm(u, axis=1, keepdims=True)
            near = model.predict(np.hstack([g + 0.01 * u, np.tile(g, (10, 1))]))
            far = model.predict(np.hstack([g + 0.25 * u, np.tile(g, (10, 1))]))
            diffs.append(near.mean() - far.mean())
            wins.append(np.mean(near > far.mean()))
        return float(np.mean(diffs)), float(np.mean(wins))

    diff, wins = near_minus_far(range(5))  # the demonstrated goals
    assert diff > 0.1 and wins > 0.9
    # Held-out goals: five demos in a 6-d input space do not generalise (observed: the
    # near-far gap is about 0, the ordering a coin flip); printed, not asserted.
    held_diff, held_wins = near_minus_far(range(100, 120))
    print(f"held-out goals: near - far = {held_diff:.3f}, near above far {100 * held_wins:.0f}%")


def test_a_damaged_reward_profile_is_passed_over(tmp_path: Path) -> None:
    # A figure's data: a torn or foreign reward_profile.json must not stop the report
    # (and with it the summary) of a run; the last readable one is drawn instead.
    import json

    from stlc.learn import report
    from stlc.learn.rundir import RunDir

    good = {
        "cycle": 1,
        "features": ["d"],
        "median": [0.1],
        "panels": [{"feature": "d", "grid": [0.0, 0.2], "reward": [1.0, 0.0]}],
        "states": {"features": [[0.1]], "target": [0.5], "satisfied": [True]},
    }
    rd = RunDir(tmp_path)
    for c, text in ((1, json.dumps(good)), (2, '{"cycle": 2, "panels": [{"feat'), (3, "null")):
        (rd.cycle(c)).mkdir(parents=True)
        (rd.cycle(c) / "reward_profile.json").write_text(text)
    assert report._last_profile(rd) == good
    (rd.cycle(1) / "reward_profile.json").write_text('{"cycle": 1, "panels": [], "states": {}}')
    assert report._last_profile(rd) is None
