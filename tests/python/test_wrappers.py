"""SignalRecorder and LearnedReward: plain gymnasium wrappers around `stlc.envs.make`."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import stlc
import stlc.envs
from gymnasium.utils.env_checker import check_env
from stlc.wrappers import LearnedReward, SignalRecorder, Trajectory

ROOT = Path(__file__).resolve().parents[2]
TASKS = ROOT / "tasks"
LEFT, DOWN, RIGHT, UP = range(4)
PATH_4X4 = [DOWN, DOWN, RIGHT, DOWN, RIGHT, RIGHT]

TAIL = """
  demos { source = expert, count = 5 }
  reward { model = mlp[16, 16], range = 1.0 }
  learn { algo = ppo, timesteps = 1000 }
"""


def task_of(body: str) -> Any:
    return stlc.compile(f"task t {{\n{body}\n{TAIL}}}\n")


def episode(env: gym.Env[Any, Any], actions: list[Any], seed: int = 0) -> list[tuple[Any, ...]]:
    out: list[tuple[Any, ...]] = [env.reset(seed=seed)]
    for a in actions:
        out.append(env.step(a))
        if out[-1][2] or out[-1][3]:
            break
    return out


def checked(env: gym.Env[Any, Any]) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env, skip_render_check=True)


@pytest.fixture(scope="module")
def lake() -> Any:
    return stlc.load(TASKS / "frozenlake4x4.task")


@pytest.fixture(scope="module")
def reach() -> Any:
    return stlc.load(TASKS / "panda_reach.task")


@pytest.fixture(scope="module")
def reach_env(reach: Any) -> Any:
    env = stlc.envs.make(reach, seed=0)
    yield env
    env.close()


DOOR = """
  env robosuite "Door" { horizon = 12 }
  signal hinge: scalar = obs.hinge_qpos
  signal to_handle: vec3 = obs.handle_to_eef_pos
  signal d: scalar = norm(obs.handle_pos - obs.robot0_eef_pos)
  spec open  = eventually (hinge >= 0.3)
  spec reach = eventually (norm(to_handle) < 0.2)
  spec near  = always[0, 5] (d < 2.0)
"""


@pytest.fixture(scope="module")
def door() -> Any:
    return stlc.compile(
        "task door {"
        + DOOR
        + """
  demos { source = expert, count = 5 }
  reward { model = mlp[16], range = 1.0, inputs = [obs.robot0_eef_pos, obs.hinge_qpos] }
  learn { algo = sac, timesteps = 1000 }
}"""
    )


@pytest.fixture(scope="module")
def door_env(door: Any) -> Any:
    env = stlc.envs.make(door, seed=0)
    yield env
    env.close()


# ---------------------------------------------------------------------------------------
# SignalRecorder


def test_recorder_frozenlake_by_hand(lake: Any) -> None:
    env = SignalRecorder(stlc.envs.make(lake), lake)
    steps = episode(env, PATH_4X4)
    assert all("stl_signals" not in s[-1] for s in steps[:-1])
    info = steps[-1][-1]
    assert steps[-1][2] and info["is_success"]
    # Tiles visited: (0,0) (1,0) (2,0) (2,1) (3,1) (3,2) (3,3).
    np.testing.assert_array_equal(info["stl_signals"]["goal_dist"], [6, 5, 4, 3, 2, 1, 0])
    np.testing.assert_array_equal(info["stl_signals"]["hole_dist"], [2, 1, 1, 1, 1, 2, 1])
    assert info["stl_length"] == 7
    assert set(info["stl_fields"]) == {"goal_dist", "hole_dist"}
    rob = info["stl_robustness"]
    assert list(rob) == lake.spec_names
    assert rob["reach"] == pytest.approx(0.5)  # F(goal_dist < 0.5): 0.5 - 0
    assert rob["safe"] == pytest.approx(0.5)  # G(hole_dist > 0.5): 1 - 0.5
    offline = lake.robustness(info["stl_signals"])
    np.testing.assert_allclose([rob[s] for s in lake.spec_names], offline)
    np.testing.assert_allclose([info["stl_normalized"][s] for s in lake.spec_names], lake.normalize(offline))


@pytest.mark.parametrize("kwargs", [{"online": False}, {"chunk": 3}, {"chunk": 100}, {"fields": "all"}])
def test_recorder_modes_agree(lake: Any, kwargs: dict[str, Any]) -> None:
    ref = episode(SignalRecorder(stlc.envs.make(lake), lake), PATH_4X4)[-1][-1]
    got = episode(SignalRecorder(stlc.envs.make(lake), lake, **kwargs), PATH_4X4)[-1][-1]
    assert got["stl_robustness"] == pytest.approx(ref["stl_robustness"])
    for k, v in ref["stl_signals"].items():
        np.testing.assert_array_equal(got["stl_signals"][k], v)
    if kwargs.get("fields") == "all":
        assert set(got["stl_fields"]) == {"row", "col", "goal_dist", "hole_dist", "hole", "goal"}
        assert got["stl_fields"]["hole"].dtype == np.bool_
        np.testing.assert_array_equal(got["stl_fields"]["row"], [0, 1, 2, 2, 3, 3, 3])


def test_recorder_episodes_are_independent(lake: Any) -> None:
    env = SignalRecorder(stlc.envs.make(lake), lake)
    first = episode(env, PATH_4X4)[-1][-1]
    kept = first["stl_signals"]["goal_dist"].copy()
    # Interrupted episode (reset before its end) leaves nothing behind.
    env.reset(seed=0)
    env.step(RIGHT)
    second = episode(env, [DOWN, RIGHT])[-1][-1]  # into the hole at (1, 1)
    assert second["stl_length"] == 3
    np.testing.assert_array_equal(second["stl_signals"]["goal_dist"], [6, 5, 4])
    np.testing.assert_array_equal(second["stl_signals"]["hole_dist"], [2, 1, 0])
    assert second["stl_robustness"]["safe"] == pytest.approx(-0.5)
    np.testing.assert_array_equal(first["stl_signals"]["goal_dist"], kept)


def test_recorder_info_is_flat_floats_a_monitor_csv_holds(lake: Any, tmp_path: Path) -> None:
    import csv

    from stable_baselines3.common.monitor import Monitor

    recorder = SignalRecorder(stlc.envs.make(lake), lake)
    assert recorder.info_keywords == (
        "stl/reach",
        "stl/safe",
        "stl/quick",
        "stl/reach/normalized",
        "stl/safe/normalized",
        "stl/quick/normalized",
        "stl_pga",
    )
    env = Monitor(recorder, str(tmp_path / "lake"), info_keywords=recorder.info_keywords)
    done = episode(env, PATH_4X4)[-1][-1]
    hole = episode(env, [RIGHT, DOWN])[-1][-1]  # into the hole at (1, 1): never at the goal
    for info in (done, hole):
        for key in recorder.info_keywords:
            assert type(info[key]) is float, key
        assert [info[f"stl/{s}"] for s in lake.spec_names] == list(info["stl_robustness"].values())
        values = [info[f"stl/{s}/normalized"] for s in lake.spec_names]
        assert info["stl_pga"] == pytest.approx(stlc.pga(values, lake.learn.pga_lambda))
    assert done["stl/reach"] == pytest.approx(0.5) and done["stl/quick"] == pytest.approx(6.0)
    # `quick` = G(first_time(goal) <= 12): the goal never reached, first_time is +inf.
    assert hole["stl/quick"] == -np.inf and hole["stl/safe"] == pytest.approx(-0.5)
    env.close()
    lines = (tmp_path / "lake.monitor.csv").read_text().splitlines()
    assert lines[0].startswith("#")  # Monitor's header: {"t_start": ..., "env_id": ...}
    rows = list(csv.DictReader(lines[1:]))
    assert len(rows) == 2
    for key in recorder.info_keywords:
        # Written as numbers ("-inf" included) that read back as the same floats.
        assert [float(r[key]) for r in rows] == [done[key], hole[key]], key


def test_recorder_buffers_grow(lake: Any) -> None:
    env = SignalRecorder(stlc.envs.make(lake), lake, fields="all")
    env.buffers.capacity = 2  # fewer samples than the episode has
    info = episode(env, PATH_4X4)[-1][-1]
    np.testing.assert_array_equal(info["stl_signals"]["goal_dist"], [6, 5, 4, 3, 2, 1, 0])
    np.testing.assert_array_equal(info["stl_fields"]["col"], [0, 0, 0, 1, 1, 2, 3])


def test_recorder_bool_and_expression_signals() -> None:
    task = task_of(
        """
  env gymnasium "FrozenLake-v1" { max_episode_steps = 4 }
  signal h: bool = obs.hole
  signal rc: scalar = obs.row + obs.col
  spec safe = always (not h)
  spec far = eventually (rc >= 3)
"""
    )
    env = SignalRecorder(stlc.envs.make(task), task)
    info = episode(env, [RIGHT, RIGHT, LEFT, LEFT])[-1][-1]  # truncated after 4 steps
    np.testing.assert_array_equal(info["stl_signals"]["rc"], [0, 1, 2, 1, 0])
    np.testing.assert_array_equal(info["stl_signals"]["h"], [0, 0, 0, 0, 0])
    np.testing.assert_allclose(
        [info["stl_robustness"][s] for s in task.spec_names], task.robustness(info["stl_signals"])
    )
    assert info["stl_robustness"]["far"] == pytest.approx(-1.0)


def test_recorder_panda_reach(reach: Any, reach_env: Any) -> None:
    env = SignalRecorder(reach_env, reach)
    obs, _ = env.reset(seed=4)
    ag, dg = [obs["achieved_goal"]], [obs["desired_goal"]]
    terminated = truncated = False
    while not (terminated or truncated):
        action = np.clip(10 * (obs["desired_goal"] - obs["achieved_goal"]), -1, 1)
        obs, _, terminated, truncated, info = env.step(action)
        ag.append(obs["achieved_goal"])
        dg.append(obs["desired_goal"])
    assert terminated and info["is_success"]
    d = np.linalg.norm(np.stack(ag).astype(np.float64) - np.stack(dg), axis=1)
    np.testing.assert_allclose(info["stl_signals"]["d"], d, rtol=1e-6)
    rob = info["stl_robustness"]
    assert rob["reach"] == pytest.approx(0.2 - d.min(), abs=1e-6)
    np.testing.assert_allclose([rob[s] for s in reach.spec_names], reach.robustness(info["stl_signals"]))
    assert set(env.current()) == set(reach.spec_names)


def test_recorder_door(door: Any, door_env: Any) -> None:
    env = SignalRecorder(door_env, door)
    obs, _ = env.reset(seed=1)
    truncated = False
    n = 0
    while not truncated:
        obs, _, terminated, truncated, info = env.step(env.action_space.sample())
        assert not terminated
        n += 1
        if n == 6:
            cur = env.current()
            assert set(cur) == {"open", "reach", "near"}
    assert n == 12 and info["stl_length"] == 13
    f = info["stl_fields"]
    # The signals' fields plus the reward model's inputs.
    assert set(f) == {"hinge_qpos", "handle_to_eef_pos", "handle_pos", "robot0_eef_pos"}
    assert f["handle_to_eef_pos"].shape == (13, 3) and f["hinge_qpos"].shape == (13,)
    np.testing.assert_array_equal(info["stl_signals"]["hinge"], f["hinge_qpos"])
    np.testing.assert_allclose(
        info["stl_signals"]["d"], np.linalg.norm(f["handle_pos"] - f["robot0_eef_pos"], axis=1)
    )
    np.testing.assert_array_equal(f["hinge_qpos"][-1], env.task_env.fields(["hinge_qpos"])["hinge_qpos"])
    np.testing.assert_allclose(
        [info["stl_robustness"][s] for s in door.spec_names], door.robustness(info["stl_signals"])
    )


def test_recorder_needs_a_task_env(lake: Any) -> None:
    with pytest.raises(ValueError, match="stlc.envs.make"):
        SignalRecorder(gym.make("FrozenLake-v1"), lake)
    env = stlc.envs.make(lake.env)  # built from the spec alone: no task
    with pytest.raises(ValueError, match="needs the task"):
        SignalRecorder(env)
    assert SignalRecorder(stlc.envs.make(lake)).task is lake


# ---------------------------------------------------------------------------------------
# LearnedReward


def test_learned_reward_replaces_the_reward_and_adds_the_bonus(lake: Any) -> None:
    seen: list[Trajectory] = []

    def bonus(traj: Trajectory) -> float:
        seen.append(traj)
        return traj.info["stl_robustness"]["reach"]

    env = LearnedReward(
        SignalRecorder(stlc.envs.make(lake), lake), lambda obs: -0.1 * obs, bonus_fn=bonus, beta=2.0
    )
    steps = episode(env, PATH_4X4)
    rewards = [s[1] for s in steps[1:]]
    states = [s[0] for s in steps[1:]]
    np.testing.assert_allclose(rewards[:-1], [-0.1 * s for s in states[:-1]])
    assert rewards[-1] == pytest.approx(-0.1 * 15 + 2.0 * 0.5)
    infos = [s[-1] for s in steps[1:]]
    assert [i["env_reward"] for i in infos] == [0, 0, 0, 0, 0, 1]
    assert infos[-1]["stl_bonus"] == pytest.approx(0.5) and "stl_bonus" not in infos[0]
    (traj,) = seen
    np.testing.assert_array_equal(traj.observations, [0, 4, 8, 9, 13, 14, 15])
    np.testing.assert_array_equal(traj.actions, PATH_4X4)
    np.testing.assert_array_equal(traj.env_rewards, [0, 0, 0, 0, 0, 1])
    assert traj.terminated and not traj.truncated
    assert all(isinstance(r, float) for r in rewards)


def test_learned_reward_on_fields(door: Any, door_env: Any) -> None:
    xs: list[np.ndarray] = []

    def reward_fn(x: np.ndarray) -> float:
        xs.append(x)
        return np.sum(x, axis=-1)  # type: ignore[no-any-return]

    env = LearnedReward(door_env, reward_fn, inputs=door.reward.inputs)
    env.reset(seed=0)
    _, r, *_ = env.step(np.zeros(7, np.float32))
    f = door_env.fields(["robot0_eef_pos", "hinge_qpos"])
    np.testing.assert_array_equal(xs[-1], np.concatenate([f["robot0_eef_pos"], [f["hinge_qpos"]]]))
    assert r == pytest.approx(xs[-1].sum())
    # Vectorisable: the same function on a batch.
    x = xs[-1]
    np.testing.assert_allclose(reward_fn(np.stack([x] * 3)), [x.sum()] * 3)
    with pytest.raises(ValueError):
        LearnedReward(door_env, reward_fn, inputs="fields")


def test_learned_reward_keeps_env_reward_and_swaps(lake: Any) -> None:
    env = LearnedReward(stlc.envs.make(lake), None)
    assert [s[1] for s in episode(env, PATH_4X4)[1:]] == [0, 0, 0, 0, 0, 1]
    env.set_reward(reward_fn=lambda obs: 3.0)
    assert [s[1] for s in episode(env, PATH_4X4)[1:]] == [3.0] * 6
    env.set_reward(bonus_fn=lambda traj: float(len(traj.actions)), beta=0.5)
    assert [s[1] for s in episode(env, [LEFT] * 3)[1:]] == [3.0, 3.0, 3.0]  # not the end yet
    rewards = [s[1] for s in episode(env, PATH_4X4)[1:]]
    assert rewards[-1] == pytest.approx(3.0 + 0.5 * 6)


def test_learned_reward_compute_reward_for_her(reach: Any, reach_env: Any) -> None:
    def goal_reward(achieved: np.ndarray, desired: np.ndarray, info: Any) -> np.ndarray:
        return -np.linalg.norm(achieved - desired, axis=-1)

    env = LearnedReward(SignalRecorder(reach_env, reach), lambda obs: 0.0, goal_reward_fn=goal_reward)
    ag = np.zeros((5, 3))
    dg = np.arange(15.0).reshape(5, 3)
    # SB3's HerReplayBuffer calls env_method("compute_reward", ...), i.e. get_wrapper_attr.
    got = env.get_wrapper_attr("compute_reward")(ag, dg, [{}] * 5)
    np.testing.assert_allclose(got, -np.linalg.norm(dg, axis=1))
    plain = LearnedReward(reach_env, lambda obs: 0.0)
    with pytest.raises(ValueError, match="goal_reward_fn"):
        plain.compute_reward(ag, dg, {})
    # The bare env keeps panda-gym's own.
    np.testing.assert_array_equal(reach_env.compute_reward(ag, ag, {}), np.zeros(5))


# ---------------------------------------------------------------------------------------
# Gymnasium / SB3 compatibility


def test_wrappers_pass_check_env(lake: Any, reach: Any, reach_env: Any, door: Any, door_env: Any) -> None:
    for task, env in [(lake, stlc.envs.make(lake)), (reach, reach_env), (door, door_env)]:
        wrapped = LearnedReward(SignalRecorder(env, task), lambda obs: 0.0, bonus_fn=lambda t: 1.0)
        assert isinstance(wrapped, gym.Wrapper)
        checked(wrapped)


def test_wrapped_spec_can_be_remade(reach: Any, reach_env: Any) -> None:
    wrapped = LearnedReward(SignalRecorder(reach_env, reach), lambda obs: 0.5)
    assert wrapped.spec is not None
    again = wrapped.spec.make()
    try:
        assert isinstance(again, LearnedReward)
        again.reset(seed=0)
        _, r, *_ = again.step(np.zeros(3, np.float32))
        assert r == 0.5
        assert stlc.envs.find_task_env(again).task is reach
    finally:
        again.close()
