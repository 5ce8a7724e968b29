"""Demonstrations in the replay buffer (`learn.demo_buffer`), SBX as the off-policy
backend and the learning curve, on the real environments and the committed demos."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from reward_models import Linear

ROOT = Path(__file__).resolve().parents[2]
TASKS = ROOT / "tasks"
STLC = Path(sys.executable).with_name("stlc")


def setup(overrides: list[str]) -> Any:
    import stlc
    import torch
    from stlc.learn import training
    from stlc.learn.episode import load_episodes
    from stlc.learn.features import FeatureModel, Featurizer

    torch.set_num_threads(1)
    task = stlc.load(TASKS / "panda_reach.task", overrides=overrides)
    settings = training.reward_settings(task)
    holder = training.RewardHolder(FeatureModel(Linear(-2.0), Featurizer(task), settings.offset))
    venv = training.build_vec_env(task, 0, holder)
    agent = training.build_agent(task, venv, 0, None)
    demos, _ = load_episodes(TASKS / "demos/panda_reach.npz")
    return task, settings, holder, venv, agent, demos


def test_transitions_follow_the_episodes() -> None:
    from stlc.learn import training

    task, settings, holder, venv, agent, demos = setup(["learn.her=false"])
    t = training.episode_transitions(task, agent, venv, demos)
    steps = [len(d.actions) for d in demos]
    assert len(t) == sum(steps)
    limit = training.time_limit(venv)
    assert limit == 50
    ends = np.cumsum(steps) - 1
    assert list(np.flatnonzero(t.last)) == list(ends)
    # An episode shorter than the time limit ended by termination (Reach ends on success).
    assert list(t.terminal[ends]) == [n < limit for n in steps]
    assert not t.terminal[~t.last].any()
    # The end bonus sits on the last step only, and is what the training env pays.
    assert np.all(t.bonus[~t.last] == 0) and np.all(t.bonus[ends] >= 0)
    first = demos[0]
    np.testing.assert_allclose(t.obs["observation"][: steps[0]], first.observations["observation"][:-1])
    np.testing.assert_allclose(t.next_obs["desired_goal"][: steps[0]], first.observations["desired_goal"][1:])
    r = t.rewards(holder, settings.shaping_gamma)
    np.testing.assert_allclose(r, np.asarray(holder(t.x)) + t.bonus)
    venv.close()


@pytest.mark.parametrize("her", [True, False])
def test_prefill_is_relabelled_like_the_rest(her: bool) -> None:
    from stlc.learn import training
    from stlc.learn.buffers import prefill
    from stlc.learn.features import FeatureModel, Featurizer

    flag = "true" if her else "false"
    task, settings, holder, venv, agent, demos = setup([f"learn.her={flag}", "learn.demo_buffer=prefill"])
    tape = training.RewardTape(task.learn.replay_size, venv.num_envs)
    t = training.episode_transitions(task, agent, venv, demos)
    n = prefill(agent.replay_buffer, tape, t)
    buf = agent.replay_buffer
    assert n == len(t) and buf.pos == n and buf.stlc_prefilled == n
    # Truncated ends are time-outs (bootstrapped through), terminated ends are not.
    assert list(buf.timeouts[:n, 0].astype(bool)) == list(t.last & ~t.terminal)
    assert training.relabel(agent, tape, holder, settings.shaping_gamma) == n
    np.testing.assert_allclose(buf.rewards[:n, 0], t.rewards(holder, settings.shaping_gamma), rtol=1e-5)
    holder.model = FeatureModel(Linear(-5.0), Featurizer(task), settings.offset)
    training.relabel(agent, tape, holder, settings.shaping_gamma)
    np.testing.assert_allclose(buf.rewards[:n, 0], t.rewards(holder, settings.shaping_gamma), rtol=1e-5)
    # Training goes on after them, and HER samples across demonstrations and own episodes.
    agent.learn(200, callback=[training.tape_callback(tape, settings.beta)])
    assert buf.pos == n + 200
    batch = buf.sample(64, env=venv)
    assert batch.rewards.shape == (64, 1)
    venv.close()


@pytest.mark.parametrize("her", [True, False])
def test_symmetric_batches_are_half_demonstrations(her: bool) -> None:
    from stlc.learn import training

    flag = "true" if her else "false"
    task, settings, holder, venv, agent, demos = setup(
        [f"learn.her={flag}", "learn.demo_buffer=symmetric", "learn.normalize_reward=false"]
    )
    agent.learn(300)
    buf = agent.replay_buffer
    t = training.episode_transitions(task, agent, venv, demos)
    # A reward no env step can get marks the side set's transitions in the batch.
    buf.set_side(t, np.full(len(t), 1234.0))
    batch = buf.sample(256, env=venv)
    marked = batch.rewards[:, 0].numpy() == 1234.0
    assert marked.sum() == 128
    # Shuffled, so that every minibatch an algorithm slices out of one sample is mixed.
    assert 0 < marked[:128].sum() < 128
    obs = batch.observations["observation"]  # a goal env: dict observations either way
    assert obs.shape[0] == 256 and batch.actions.shape == (256, 3) and batch.dones.shape == (256, 1)
    # The side set's done flags are its terminations.
    dones = batch.dones[:, 0].numpy()[marked]
    assert set(np.unique(dones)) <= {0.0, 1.0}
    buf.set_side(None, None)
    assert not (buf.sample(256, env=venv).rewards[:, 0].numpy() == 1234.0).any()
    venv.close()


def test_demo_buffer_and_sbx_need_an_off_policy_algorithm() -> None:
    import stlc

    for key, value in (("backend", "sbx"), ("demo_buffer", "prefill")):
        with pytest.raises(stlc.CompileError) as e:
            stlc.load(TASKS / "frozenlake4x4.task", overrides=[f"learn.{key}={value}"])
        assert "E0068" in str(e.value) and key in str(e.value)


def read_csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def read_curve(out: Path) -> list[dict[str, str]]:
    return read_csv(out / "curve.csv")


def test_sbx_run_with_curve_resumes(tmp_path: Path) -> None:
    """SBX TQC + HER + symmetric demonstrations + behaviour cloning of the actor
    (actor_bc.py), two cycles, then one more with --resume: the checkpoint (SBX policy,
    buffer with its side set, tape) reads back, the curve goes on from where the run was,
    the actor is pre-fitted on the fresh run only, and each cycle's metrics say how far
    the actor is from the demonstrations."""
    out = tmp_path / "reach"
    env = {**os.environ, "STLC_PYTHON": sys.executable}
    sets = [
        "learn.algo=tqc",
        "learn.backend=sbx",
        "learn.demo_buffer=symmetric",
        "learn.timesteps=600",
        "learn.cycles=2",
        "learn.curve_every=200",
        "learn.curve_episodes=2",
        "learn.eval_episodes=2",
        "learn.eval_seeds=[17,18]",
        "learn.net=[64,64]",
        "learn.bc_pretrain=200",
        "learn.bc_warmup=150",
        "learn.bc_weight=0.4",
        "learn.critic_norm=layer",
    ]
    args = [a for s in sets for a in ("--set", s)]
    cmd = [str(STLC), "run", str(TASKS / "panda_reach.task"), *args, "--out", str(out), "--no-progress"]
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=900)
    assert p.returncode == 0, p.stderr
    assert (p.stdout + p.stderr).count("actor pre-fitted to") == 1
    rows = read_curve(out)
    # The untrained policy first, then every 200 steps.
    assert [int(r["timesteps"]) for r in rows] == [0, 200, 400, 600]
    assert all(int(r["episodes"]) == 4 for r in rows)
    assert all(0.0 <= float(r["success_rate"]) <= 1.0 for r in rows)
    walls = [float(r["wall_s"]) for r in rows]
    assert walls == sorted(walls) and walls[0] > 0
    s = json.loads((out / "summary.json").read_text())
    assert s["backend"] == "sbx" and s["demo_buffer"] == "symmetric" and s["critic_norm"] == "layer"
    assert (s["bc_pretrain"], s["bc_warmup"], s["bc_weight"], s["bc_filter"]) == (200, 150, 0.4, False)
    for m in read_csv(out / "metrics.csv"):
        assert float(m["bc_action_error"]) >= 0.0 and 0.0 <= float(m["bc_filter_pass"]) <= 1.0
    assert [int(r["timesteps"]) for r in s["curve"]] == [0, 200, 400, 600]
    for r in rows:
        assert 0.0 <= float(r["holds_reach"]) <= 1.0 and -1.0 <= float(r["robustness_reach"]) <= 1.0
    report = (out / "report.md").read_text()
    assert "plots/curve.png" in report and (out / "plots/curve.png").stat().st_size > 1000
    assert "| 400 |" in report

    resumed = subprocess.run(
        [
            str(STLC),
            "run",
            "--resume",
            str(out),
            "--set",
            "learn.cycles=3",
            "--set",
            "learn.timesteps=900",
            "--no-progress",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=900,
    )
    assert resumed.returncode == 0, resumed.stderr
    assert "pre-fitted" not in resumed.stdout + resumed.stderr
    # HER's advice to pass truncate_last_trajectory=False is not one a user can follow.
    assert "will be truncated" not in resumed.stderr
    assert [int(r["timesteps"]) for r in read_curve(out)] == [0, 200, 400, 600, 800]
    assert float(read_csv(out / "metrics.csv")[-1]["bc_action_error"]) >= 0.0
    assert json.loads((out / "summary.json").read_text())["timesteps"] == 900


class Dot:
    """x·w: a reward model that reads every column of its input."""

    def __init__(self, w: np.ndarray) -> None:
        self.w = w

    def predict(self, x: Any) -> Any:
        return np.asarray(x) @ self.w

    def save(self, path: Any) -> None:
        pass


def test_her_relabels_a_reward_that_reads_more_than_the_goals() -> None:
    """A reward of the goals and the end effector's position (`ee_pos`, which a new goal
    does not change): HER's relabelled reward is the model on the stored row with only its
    goals replaced."""
    from stlc.learn.buffers import ShapedHerReplayBuffer
    from stlc.learn.features import FeatureModel, Featurizer

    inputs = "reward.inputs=[obs.desired_goal, obs.ee_pos, obs.achieved_goal]"
    task, settings, holder, venv, agent, _ = setup(["learn.her=true", inputs, "reward.features=inputs"])
    rng = np.random.default_rng(0)
    holder.model = FeatureModel(Dot(rng.normal(size=9)), Featurizer(task), settings.offset)
    agent.learn(150)
    buf = agent.replay_buffer
    assert isinstance(buf, ShapedHerReplayBuffer)
    n = int(buf.pos)
    infos = buf.infos[:n, 0]
    x = np.stack([np.asarray(i["reward_input"], dtype=np.float64) for i in infos])
    ag = buf.next_observations["achieved_goal"][:n, 0].astype(np.float64)
    np.testing.assert_allclose(x[:, 6:9], ag, atol=1e-6)  # the row is the step's own
    goals = rng.uniform(-0.15, 0.15, size=(n, 3))
    got = venv.env_method("compute_reward", ag, goals, infos, indices=[0])[0]
    want = x.copy()
    want[:, 0:3] = goals
    expect = np.asarray(holder(want))
    if settings.shaping_gamma is not None:
        prev = np.stack([np.asarray(i["reward_input_prev"], dtype=np.float64) for i in infos])
        prev[:, 0:3] = goals
        expect = settings.shaping_gamma * expect - np.asarray(holder(prev))
    np.testing.assert_allclose(got, expect, rtol=1e-5, atol=1e-6)
    # The ee_pos columns matter: the same goals on another step's row give other rewards.
    assert not np.allclose(expect[1:], np.asarray(holder(np.c_[goals[1:], x[:-1, 3:6], ag[1:]])))
    batch = buf.sample(64, env=venv)  # HER's own sampling goes through the same path
    assert batch.rewards.shape == (64, 1) and np.isfinite(batch.rewards.numpy()).all()
    venv.close()


def test_her_needs_the_goals_among_the_reward_inputs() -> None:
    import stlc

    with pytest.raises(stlc.CompileError) as e:
        stlc.load(TASKS / "panda_reach.task", overrides=["reward.inputs=[obs.ee_pos, obs.achieved_goal]"])
    assert "E0064" in str(e.value) and "`obs.desired_goal`" in str(e.value)
