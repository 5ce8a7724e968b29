"""The environment adapters against the REAL environments: the built-in schemas of
compiler/src/envs.rs (`task.env`) must match the observations robosuite 1.5.2, panda-gym
3.0.7 and Gymnasium's FrozenLake return: names, shapes, key order, action spaces, sample
periods, episode ends; and the signals of tasks/*.task must come out as hand-computed."""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import stlc
import stlc.envs
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env
from stlc.envs import TaskEnv, field_shape

ROOT = Path(__file__).resolve().parents[2]
TASKS = ROOT / "tasks"

TAIL = """
  demos { source = expert, count = 5 }
  reward { model = mlp[16, 16], range = 1.0 }
  learn { algo = ppo, timesteps = 1000 }
"""


def task_of(env: str, signals: str = "", specs: str = "") -> Any:
    """A small task around an environment declaration, for ids no task in tasks/ uses."""
    return stlc.compile(f"task t {{\n  {env}\n  {signals}\n  {specs}\n{TAIL}}}\n")


ROBOSUITE_TASKS = {
    "Door": lambda: stlc.load(TASKS / "door.task"),
    "Door-nolatch": lambda: task_of(
        'env robosuite "Door" { use_latch = false, horizon = 8 }',
        "signal h: scalar = obs.hinge_qpos",
        "spec open = eventually (h > 0.3)",
    ),
    "Lift": lambda: task_of(
        'env robosuite "Lift" { horizon = 8 }',
        "signal z: scalar = obs.cube_pos[2]",
        "spec up = eventually (z > 0.9)",
    ),
    "PickPlace": lambda: task_of(
        'env robosuite "PickPlace" { horizon = 8 }',
        "signal d: scalar = norm(obs.Can_to_robot0_eef_pos)",
        "spec reach = eventually (d < 0.05)",
    ),
    "PickPlaceCan": lambda: task_of(
        'env robosuite "PickPlaceCan" { horizon = 8 }',
        "signal d: scalar = norm(obs.Can_to_robot0_eef_pos)",
        "spec reach = eventually (d < 0.05)",
    ),
    "PickPlaceMilk": lambda: task_of(
        'env robosuite "PickPlaceMilk" { horizon = 8 }',
        "signal p: vec3 = obs.Milk_pos",
        "spec high = eventually (p[2] > 1.2)",
    ),
    "PickPlaceBread": lambda: task_of(
        'env robosuite "PickPlaceBread" { horizon = 8 }',
        "signal p: vec3 = obs.Bread_pos",
        "spec high = eventually (p[2] > 1.2)",
    ),
    "PickPlaceCereal": lambda: task_of(
        'env robosuite "PickPlaceCereal" { horizon = 8 }',
        "signal p: vec3 = obs.Cereal_pos",
        "spec high = eventually (p[2] > 1.2)",
    ),
}
PANDA_TASKS = {
    "PandaReach-v3": lambda: stlc.load(TASKS / "panda_reach.task"),
    "PandaPickAndPlace-v3": lambda: stlc.load(TASKS / "pick_place.task"),
}
LAKE_TASKS = {
    "4x4": lambda: stlc.load(TASKS / "frozenlake4x4.task"),
    "8x8": lambda: stlc.load(TASKS / "frozenlake8x8.task"),
}

_cache: dict[str, tuple[Any, TaskEnv]] = {}


def built(name: str) -> tuple[Any, TaskEnv]:
    """(task, env) for a key of the tables above, built once per test session."""
    if name not in _cache:
        table = {**ROBOSUITE_TASKS, **PANDA_TASKS, **LAKE_TASKS}
        task = table[name]()
        _cache[name] = (task, stlc.envs.make(task, seed=0))
    return _cache[name]


@pytest.fixture(scope="module", autouse=True)
def _close() -> Iterator[None]:
    yield
    for _, env in _cache.values():
        env.close()
    _cache.clear()


def checked(env: gym.Env[Any, Any]) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env, skip_render_check=True)


def assert_schema_fields(task: Any, env: TaskEnv, raw: Any) -> None:
    """Every schema field is in the raw observation with its declared shape."""
    for f in task.env.fields:
        shape = field_shape(f.type)
        if f.derived:
            continue
        assert f.source_key in raw, f"{task.env.id}: no key {f.source_key!r} for field {f.name}"
        value = np.asarray(raw[f.source_key])
        if f.source_start is None:
            assert value.shape == shape, f"{task.env.id}.{f.name}: {value.shape} != {shape} ({f.type})"
        else:
            assert value.ndim == 1 and f.source_start + f.source_len <= value.shape[0]
        got = env.fields([f.name])[f.name]
        assert got.shape == shape


# ---------------------------------------------------------------------------------------
# robosuite


@pytest.mark.parametrize("name", list(ROBOSUITE_TASKS))
def test_robosuite_schema_matches_observations(name: str) -> None:
    task, env = built(name)
    obs, info = env.reset(seed=1)
    raw = env.raw
    assert_schema_fields(task, env, raw)
    # The schema lists every key robosuite returns (no observation left out, none invented).
    keys = {f.source_key for f in task.env.fields}
    assert keys == set(raw), set(raw) ^ keys
    # robosuite unwraps one-element sensors to scalars (shape ()).
    scalars = [f.name for f in task.env.fields if f.type == "scalar"]
    for s in scalars:
        assert np.shape(raw[s]) == ()
    # robot0_proprio-state is the robot fields in schema order; object-state the object
    # fields in schema order.
    names = [f.name for f in task.env.fields]
    robot = [n for n in names if n.startswith("robot0_") and n != "robot0_proprio_state"]
    objects = [n for n in names if not n.startswith("robot0_") and n != "object_state"]
    fields = env.fields()
    np.testing.assert_array_equal(
        np.concatenate([np.ravel(fields[n]) for n in robot]), fields["robot0_proprio_state"]
    )
    np.testing.assert_array_equal(
        np.concatenate([np.ravel(fields[n]) for n in objects]), fields["object_state"]
    )
    assert fields["robot0_proprio_state"].shape == (50,)
    expected_object = {
        "Door": 14,
        "Door-nolatch": 13,
        "Lift": 10,
        "PickPlace": 56,
        "PickPlaceCan": 14,
        "PickPlaceMilk": 14,
        "PickPlaceBread": 14,
        "PickPlaceCereal": 14,
    }
    assert fields["object_state"].shape == (expected_object[name],)
    assert ("handle_qpos" in names) == (name == "Door")
    # Policy observation: float32, GymWrapper's order (object-state, then proprio).
    assert obs.dtype == np.float32 and env.observation_space.dtype == np.float32
    np.testing.assert_array_equal(
        obs, np.concatenate([fields["object_state"], fields["robot0_proprio_state"]]).astype(np.float32)
    )
    assert env.observation_space.shape == (expected_object[name] + 50,)
    # Actions, sample period.
    assert task.env.action_kind == "box"
    assert isinstance(env.action_space, spaces.Box)
    assert env.action_space.shape == (task.env.action_size,) == (7,)
    assert env.unwrapped.control_timestep == pytest.approx(task.env.sample_period)  # type: ignore[attr-defined]
    for _ in range(3):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert obs in env.observation_space
        assert isinstance(info["is_success"], bool)
        assert not terminated and not truncated
    assert_schema_fields(task, env, env.raw)


@pytest.mark.filterwarnings("ignore::UserWarning")  # GymWrapper's float64 -> float32 Box
def test_robosuite_flattening_is_gym_wrappers() -> None:
    from robosuite.wrappers import GymWrapper

    task, env = built("Door")
    obs, _ = env.reset(seed=2)
    inner = env.unwrapped.env  # type: ignore[attr-defined]
    gw = GymWrapper(inner)  # resets `inner`
    raw = inner._get_observations(force_update=True)
    ours = env.unwrapped._flat(raw)  # type: ignore[attr-defined]
    theirs = gw._flatten_obs(raw)
    np.testing.assert_allclose(ours, theirs.astype(np.float32))
    assert gw.observation_space.shape == env.observation_space.shape
    assert theirs.dtype == np.float64  # why the adapter casts


def test_robosuite_horizon_is_truncation() -> None:
    task, env = built("Lift")
    assert task.env.episode_steps == 8
    env.reset(seed=0)
    for t in range(1, 9):
        _, _, terminated, truncated, _ = env.step(np.zeros(7, np.float32))
        assert not terminated
        assert truncated == (t == 8), t


def test_robosuite_options() -> None:
    task = task_of(
        'env robosuite "Lift" { controller = "OSC_POSITION", control_freq = 10, horizon = 3 }',
        "signal z: scalar = obs.cube_pos[2]",
        "spec up = eventually (z > 0.9)",
    )
    env = stlc.envs.make(task)
    try:
        assert task.env.action_size == 4
        assert env.action_space.shape == (4,)
        assert task.env.sample_period == pytest.approx(0.1)
        assert env.unwrapped.control_timestep == pytest.approx(0.1)  # type: ignore[attr-defined]
        env.reset(seed=0)
        env.step(np.zeros(4, np.float32))
    finally:
        env.close()


def test_robosuite_sample_period_when_control_freq_does_not_divide_500() -> None:
    # robosuite steps int(500 / control_freq) substeps of 0.002 s: 30 Hz is 0.032 s.
    task = task_of(
        'env robosuite "Lift" { control_freq = 30, horizon = 3 }',
        "signal z: scalar = obs.cube_pos[2]",
        "spec up = eventually (z > 0.9)",
    )
    env = stlc.envs.make(task)
    try:
        env.reset(seed=0)
        sim = env.unwrapped.env.sim  # type: ignore[attr-defined]
        t0 = sim.data.time
        env.step(np.zeros(7, np.float32))
        assert sim.data.time - t0 == pytest.approx(task.env.sample_period)
    finally:
        env.close()


def test_robosuite_door_success_and_hinge() -> None:
    task, env = built("Door")
    env.reset(seed=0)
    inner = env.unwrapped.env  # type: ignore[attr-defined]
    sim = inner.sim
    sim.data.qpos[inner.hinge_qpos_addr] = 0.5
    sim.forward()
    _, _, terminated, truncated, info = env.step(np.zeros(7, np.float32))
    hinge = float(env.fields(["hinge_qpos"])["hinge_qpos"])
    assert hinge == pytest.approx(float(sim.data.qpos[inner.hinge_qpos_addr]))
    assert hinge > 0.3
    assert info["is_success"] is True
    assert not terminated  # robosuite does not end the episode on success
    sig = task.signals_from_obs({k: v[None] for k, v in env.fields(task.fields_read).items()})
    assert set(sig) == {"hinge", "to_handle", "handle"}


def test_robosuite_seeding_is_reproducible() -> None:
    task, env = built("Lift")
    a, _ = env.reset(seed=5)
    b, _ = env.reset(seed=5)
    c, _ = env.reset(seed=6)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)  # the cube is placed at random


@pytest.mark.parametrize("name", ["Door", "PickPlaceCan"])
def test_robosuite_check_env(name: str) -> None:
    checked(built(name)[1])


def test_door_signals_by_hand() -> None:
    task, env = built("Door")
    env.reset(seed=3)
    rows = [env.fields(task.fields_read)]
    for _ in range(4):
        env.step(env.action_space.sample())
        rows.append(env.fields(task.fields_read))
    fields = {n: np.stack([r[n] for r in rows]) for n in task.fields_read}
    sig = task.signals_from_obs(fields)
    np.testing.assert_array_equal(sig["hinge"], fields["hinge_qpos"])
    np.testing.assert_array_equal(sig["to_handle"], fields["handle_to_eef_pos"])
    np.testing.assert_array_equal(sig["handle"], fields["handle_qpos"])
    # handle_to_eef_pos is the handle minus the end effector.
    f = env.fields()
    np.testing.assert_allclose(f["handle_to_eef_pos"], f["handle_pos"] - f["robot0_eef_pos"], atol=1e-9)


# ---------------------------------------------------------------------------------------
# panda-gym


@pytest.mark.parametrize("name", list(PANDA_TASKS))
def test_panda_schema_matches_observations(name: str) -> None:
    task, env = built(name)
    obs, info = env.reset(seed=1)
    assert_schema_fields(task, env, obs)
    assert set(obs) == {"observation", "achieved_goal", "desired_goal"}
    assert isinstance(env.observation_space, spaces.Dict)
    pick = name.startswith("PandaPickAndPlace")
    n = 19 if pick else 6
    assert obs["observation"].shape == (n,) and obs["observation"].dtype == np.float32
    # The slices tile `observation` exactly, in order.
    slices = sorted(
        (f.source_start, f.source_len)
        for f in task.env.fields
        if f.source_key == "observation" and f.source_start is not None
    )
    ends = [0] + [s + ln for s, ln in slices]
    assert [s for s, _ in slices] == ends[:-1] and ends[-1] == n
    fields = env.fields()
    # ee_pos is the end effector: Reach's achieved goal; object_pos is PickAndPlace's.
    robot: Any = env.unwrapped.robot  # type: ignore[attr-defined]
    np.testing.assert_allclose(fields["ee_pos"], robot.get_ee_position(), atol=1e-6)
    if pick:
        np.testing.assert_allclose(fields["object_pos"], obs["achieved_goal"], atol=1e-6)
        assert fields["fingers_width"].shape == ()
        np.testing.assert_allclose(fields["fingers_width"], robot.get_fingers_width(), atol=1e-6)
    else:
        np.testing.assert_allclose(fields["ee_pos"], obs["achieved_goal"], atol=1e-6)
    # Actions, sample period, goal env.
    assert isinstance(env.action_space, spaces.Box)
    assert env.action_space.shape == (task.env.action_size,) == ((4,) if pick else (3,))
    sim = env.unwrapped.sim  # type: ignore[attr-defined]
    assert sim.timestep * sim.n_substeps == pytest.approx(task.env.sample_period) == pytest.approx(0.04)
    assert task.env.goal_env
    ag = np.stack([obs["achieved_goal"]] * 2)
    dg = np.stack([obs["desired_goal"], obs["achieved_goal"]])
    np.testing.assert_array_equal(env.compute_reward(ag, dg, {}), [-1.0, 0.0])


@pytest.mark.parametrize(("env_id", "size"), [("PandaReach-v3", 7), ("PandaPickAndPlace-v3", 8)])
def test_panda_joint_control(env_id: str, size: int) -> None:
    task = task_of(
        f'env panda_gym "{env_id}" '
        '{ control_type = "joints", reward_type = "dense", max_episode_steps = 2 }',
        "signal d: scalar = norm(obs.achieved_goal - obs.desired_goal)",
        "spec reach = eventually (d < 0.05)",
    )
    env = stlc.envs.make(task)
    try:
        assert task.env.action_size == size and env.action_space.shape == (size,)
        obs, _ = env.reset(seed=0)
        obs, reward, terminated, truncated, _ = env.step(np.zeros(size, np.float32))
        d = np.linalg.norm(obs["achieved_goal"] - obs["desired_goal"])
        assert reward == pytest.approx(-d, rel=1e-5)  # dense: -distance
        assert env.step(np.zeros(size, np.float32))[3]  # truncated after max_episode_steps = 2
    finally:
        env.close()


@pytest.mark.parametrize("name", list(PANDA_TASKS))
def test_panda_episode_ends(name: str) -> None:
    task, env = built(name)
    assert task.env.episode_steps == 50
    env.reset(seed=0)
    steps = 0
    while True:
        steps += 1
        _, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape, np.float32))
        if terminated or truncated:
            break
    assert truncated and not terminated and steps == 50 and not info["is_success"]


def test_panda_reach_terminates_on_success() -> None:
    task, env = built("PandaReach-v3")
    obs, _ = env.reset(seed=4)
    ds: list[float] = []
    terminated = truncated = False
    while not (terminated or truncated):
        action = np.clip(10 * (obs["desired_goal"] - obs["achieved_goal"]), -1, 1)
        obs, _, terminated, truncated, info = env.step(action)
        ds.append(float(np.linalg.norm(obs["achieved_goal"] - obs["desired_goal"])))
    steps = len(ds)
    assert terminated and not truncated and info["is_success"] and steps < 50
    assert ds[-1] < 0.05


@pytest.mark.parametrize("name", list(PANDA_TASKS))
def test_panda_signals_by_hand(name: str) -> None:
    task, env = built(name)
    obs, _ = env.reset(seed=2)
    obs_list = [obs]
    for _ in range(5):
        obs, *_ = env.step(env.action_space.sample())
        obs_list.append(obs)
    fields = {
        "achieved_goal": np.stack([o["achieved_goal"] for o in obs_list]),
        "desired_goal": np.stack([o["desired_goal"] for o in obs_list]),
        # panda-gym's observation starts with the end effector's position.
        "ee_pos": np.stack([o["observation"][0:3] for o in obs_list]),
    }
    signals = task.signals_from_obs(fields)
    np.testing.assert_allclose(
        signals["d"], np.linalg.norm(fields["achieved_goal"] - fields["desired_goal"], axis=1), rtol=1e-6
    )
    if "g" in signals:  # Pick-and-Place's gripper-to-cube distance
        np.testing.assert_allclose(
            signals["g"], np.linalg.norm(fields["ee_pos"] - fields["achieved_goal"], axis=1), rtol=1e-6
        )


@pytest.mark.parametrize("name", list(PANDA_TASKS))
def test_panda_check_env_and_seeding(name: str) -> None:
    task, env = built(name)
    checked(env)
    # After one seeded reset, the following resets repeat (panda-gym alone draws new seeds).
    a = [env.reset(seed=9)[0]["desired_goal"], env.reset()[0]["desired_goal"]]
    b = [env.reset(seed=9)[0]["desired_goal"], env.reset()[0]["desired_goal"]]
    np.testing.assert_array_equal(a, b)


# ---------------------------------------------------------------------------------------
# FrozenLake

MAPS = {
    "4x4": ["SFFF", "FHFH", "FFFH", "HFFG"],
    "8x8": ["SFFFFFFF", "FFFFFFFF", "FFFHFFFF", "FFFFFHFF", "FFFHFFFF", "FHHFFFHF", "FHFFHFHF", "FFFHFFFG"],
}
LEFT, DOWN, RIGHT, UP = range(4)
PATHS = {  # shortest paths to the goal
    "4x4": [DOWN, DOWN, RIGHT, DOWN, RIGHT, RIGHT],
    "8x8": [RIGHT] * 7 + [DOWN] * 7,
}


def by_hand(lake: list[str], row: int, col: int) -> dict[str, float]:
    tiles = [(r, c, ch) for r, line in enumerate(lake) for c, ch in enumerate(line)]
    goal = min(abs(row - r) + abs(col - c) for r, c, ch in tiles if ch == "G")
    hole = min(abs(row - r) + abs(col - c) for r, c, ch in tiles if ch == "H")
    return {
        "row": row,
        "col": col,
        "goal_dist": goal,
        "hole_dist": hole,
        "hole": lake[row][col] == "H",
        "goal": lake[row][col] == "G",
    }


@pytest.mark.parametrize("size", list(LAKE_TASKS))
def test_frozenlake_schema_and_derived_fields(size: str) -> None:
    task, env = built(size)
    lake = MAPS[size]
    n = len(lake)
    desc = env.unwrapped.desc  # type: ignore[attr-defined]
    assert ["".join(c.decode() for c in line) for line in desc] == lake
    assert isinstance(env.observation_space, spaces.Discrete) and env.observation_space.n == n * n
    assert isinstance(env.action_space, spaces.Discrete) and env.action_space.n == task.env.action_size == 4
    assert task.env.action_kind == "discrete" and task.env.sample_period is None
    assert {f.name for f in task.env.fields} == {"row", "col", "goal_dist", "hole_dist", "hole", "goal"}
    assert all(f.derived for f in task.env.fields)
    assert task.env.episode_steps == {"4x4": 100, "8x8": 200}[size]
    obs, info = env.reset(seed=0)
    assert obs == 0 and not info["is_success"]
    rows = [env.fields()]
    for a in PATHS[size]:
        obs, reward, terminated, truncated, info = env.step(a)
        rows.append(env.fields())
        r, c = divmod(int(obs), n)
        expect = by_hand(lake, r, c)
        for k, v in expect.items():
            assert rows[-1][k] == v, (k, r, c)
            assert rows[-1][k].shape == ()
    assert terminated and not truncated and info["is_success"] and reward == 1.0
    # Every tile, against the hand computation.
    adapter = env.adapter
    for s in range(n * n):
        got = adapter.fields(s)
        for k, v in by_hand(lake, *divmod(s, n)).items():
            assert got[k] == v, (s, k)
    # tasks/frozenlake*.task signals are the distances.
    fields = {k: np.stack([r[k] for r in rows]) for k in task.fields_read}
    sig = task.signals_from_obs(fields)
    np.testing.assert_array_equal(sig["goal_dist"], fields["goal_dist"])
    np.testing.assert_array_equal(sig["hole_dist"], fields["hole_dist"])
    assert sig["goal_dist"][0] == 2 * (n - 1) and sig["goal_dist"][-1] == 0


def test_frozenlake_hole_and_truncation() -> None:
    task, env = built("4x4")
    env.reset(seed=0)
    _, _, _, _, _ = env.step(DOWN)
    _, reward, terminated, truncated, info = env.step(RIGHT)  # (1, 1) is a hole
    f = env.fields()
    assert terminated and not truncated and not info["is_success"] and reward == 0
    assert f["hole"] and f["hole_dist"] == 0
    short = task_of(
        'env gymnasium "FrozenLake-v1" { map = "8x8", max_episode_steps = 3 }',
        "signal g: scalar = obs.goal_dist",
        "spec reach = eventually (g < 0.5)",
    )
    env2 = stlc.envs.make(short)
    assert env2.observation_space.n == 64  # type: ignore[attr-defined]
    env2.reset(seed=0)
    ends = [env2.step(LEFT)[2:4] for _ in range(3)]
    assert ends == [(False, False), (False, False), (False, True)]
    # Deterministic: the intended move always happens.
    assert env2.unwrapped.P[0][RIGHT] == [(1.0, 1, 0.0, False)]  # type: ignore[attr-defined]


@pytest.mark.parametrize("size", list(LAKE_TASKS))
def test_frozenlake_check_env(size: str) -> None:
    checked(built(size)[1])


def test_render_off_screen() -> None:
    # FrozenLake is drawn by the adapter (Gymnasium's renderer needs pygame, not pinned).
    for name, shape in [("Door", (256, 256, 3)), ("PandaReach-v3", (480, 720, 3)), ("4x4", (256, 256, 3))]:
        task, _ = built(name)
        env = stlc.envs.make(task, render=True)
        try:
            env.reset(seed=0)
            try:
                img = env.render()
            except Exception as e:  # no EGL/OSMesa on this machine
                pytest.skip(f"{name}: no off-screen rendering here ({type(e).__name__}: {e})")
            assert isinstance(img, np.ndarray) and img.shape == shape and img.dtype == np.uint8
        finally:
            env.close()


# ---------------------------------------------------------------------------------------
# The registry


def test_registry_kinds_and_errors() -> None:
    assert {"robosuite", "panda_gym", "gymnasium"} <= set(stlc.envs.kinds())
    with pytest.raises(ValueError, match="already registered"):
        stlc.envs.register("robosuite", lambda spec: None)  # type: ignore[arg-type,return-value]
    with pytest.raises(TypeError):
        stlc.envs.make(42)


def test_make_from_a_path() -> None:
    env = stlc.envs.make(TASKS / "frozenlake4x4.task")
    assert env.task is not None and env.task.name == "frozenlake4x4"
    env.reset(seed=0)
    assert env.fields(["goal_dist"])["goal_dist"] == 6


class _Toy(gym.Env[np.ndarray, np.ndarray]):
    """A raw env with dict observations: a vector, a one-element array, a scalar counter."""

    def __init__(self) -> None:
        self.observation_space = spaces.Box(-np.inf, np.inf, (4,), np.float32)
        self.action_space = spaces.Box(-1, 1, (2,), np.float32)
        self.t = 0
        self.raw: dict[str, Any] = {}

    def _obs(self) -> np.ndarray:
        self.raw = {"pos": np.array([1.0, 2.0, 3.0]) * self.t, "one": np.array([0.5 * self.t]), "t": self.t}
        return np.array([*self.raw["pos"], self.t], dtype=np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self.t = 0
        return self._obs(), {"is_success": False}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self.t += 1
        return self._obs(), 0.0, False, False, {"is_success": False}


class _ToyAdapter(stlc.envs.Adapter):
    kind = "toy"

    def build(self, seed: int | None = None, render: bool = False) -> gym.Env[Any, Any]:
        return gym.wrappers.TimeLimit(_Toy(), self.spec.episode_steps)

    def raw_observation(self, env: gym.Env[Any, Any], obs: Any) -> Any:
        return env.unwrapped.raw  # type: ignore[attr-defined]

    def derived_getter(self, name: str) -> Any:
        assert name == "twice"
        return lambda raw: 2.0 * raw["t"]


def test_a_new_kind_is_one_adapter() -> None:
    from stlc.task import EnvSpec, ObsField

    spec = EnvSpec(
        kind="toy",
        id="Toy-v0",
        options={},
        sample_period=0.1,
        episode_steps=4,
        goal_env=False,
        terminates_on_success=False,
        success="never",
        action_kind="box",
        action_size=2,
        fields=(
            ObsField("pos", "vec3", "pos", None, None, False),
            ObsField("y", "scalar", "pos", 1, 1, False),
            ObsField("yz", "vec2", "pos", 1, 2, False),
            ObsField("one", "scalar", "one", None, None, False),
            ObsField("twice", "scalar", None, None, None, True),
        ),
    )
    stlc.envs.register("toy", _ToyAdapter, replace=True)
    try:
        assert "toy" in stlc.envs.kinds()
        env = stlc.envs.make(spec)
        env.reset(seed=0)
        env.step(np.zeros(2, np.float32))
        f = env.fields()
        np.testing.assert_array_equal(f["pos"], [1, 2, 3])
        assert f["y"] == 2 and f["y"].shape == ()
        np.testing.assert_array_equal(f["yz"], [2, 3])
        assert f["one"] == 0.5 and f["one"].shape == ()
        assert f["twice"] == 2.0
        assert env.getter("yz")().tolist() == [2.0, 3.0]
        assert env.sample_period == 0.1
        with pytest.raises(AttributeError, match="not a goal environment"):
            env.compute_reward(None, None, None)
        ends = [env.step(np.zeros(2, np.float32))[3] for _ in range(3)]
        assert ends == [False, False, True]
    finally:
        stlc.envs._REGISTRY.pop("toy", None)
