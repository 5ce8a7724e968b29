"""The Gymnasium ids `stlc/<task>` and `stlc/Task-v0`: registered on `import stlc` in either
import order, built through `gym.make` with their own id, and the STL values in `info`."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import pytest
import stlc
import stlc.registration
from stlc.envs import find_task_env
from stlc.gym_env import TaskGymEnv

ROOT = Path(__file__).resolve().parents[2]
PYTHON_DIR = ROOT / "python"
LAKE = ROOT / "tasks" / "frozenlake4x4.task"
DOWN, RIGHT = 1, 2
PATH_4X4 = [DOWN, DOWN, RIGHT, DOWN, RIGHT, RIGHT]


def fresh(code: str, **env: str) -> Any:
    """What `code` prints (one JSON line), run in a new interpreter with this stlc."""
    environ = {**os.environ, "PYTHONPATH": str(PYTHON_DIR), **env}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=environ, timeout=120
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_import_stlc_stays_light_and_registers_once_gymnasium_is_imported() -> None:
    got = fresh(
        "import sys, json, stlc\n"
        "light = 'gymnasium' not in sys.modules\n"
        "import gymnasium as gym\n"
        "env = gym.make('stlc/frozenlake4x4')\n"
        "print(json.dumps([light, env.spec.id, sorted(k for k in gym.registry if k.startswith('stlc/'))]))"
    )
    assert got[0] is True
    assert got[1] == "stlc/frozenlake4x4"
    assert {"stlc/Task-v0", "stlc/door", "stlc/frozenlake4x4", "stlc/panda_reach"} <= set(got[2])


def test_gymnasium_first_then_stlc_and_the_module_prefix() -> None:
    got = fresh(
        "import json, gymnasium as gym\n"
        "a = gym.make('stlc:stlc/frozenlake4x4').spec.id\n"  # gym imports stlc itself
        f"b = gym.make('stlc/Task-v0', task={str(ROOT / 'tasks' / 'frozenlake8x8.task')!r}).spec.id\n"
        "print(json.dumps([a, b]))",
    )
    assert got == ["stlc/frozenlake4x4", "stlc/Task-v0"]


def test_named_tasks_from_stlc_task_path(tmp_path: Path) -> None:
    shutil.copy(LAKE, tmp_path / "my_lake.task")
    got = fresh(
        "import json, stlc, gymnasium as gym\n"
        "env = gym.make('stlc/my_lake')\n"
        "print(json.dumps([env.spec.id, env.spec.kwargs['task']]))",
        STLC_TASK_PATH=str(tmp_path),
    )
    assert got == ["stlc/my_lake", str((tmp_path / "my_lake.task").resolve())]


def test_an_episode_through_gym_make_has_the_task_values() -> None:
    env = gym.make("stlc/Task-v0", task=str(LAKE))
    assert env.spec is not None and env.spec.id == "stlc/Task-v0"
    assert isinstance(env.unwrapped, TaskGymEnv)
    assert find_task_env(env.unwrapped.env).env_spec.id == "FrozenLake-v1"
    env.reset(seed=0)
    for a in PATH_4X4:
        _, _, terminated, truncated, info = env.step(a)
    assert terminated and info["is_success"]
    assert info["stl/reach"] == pytest.approx(0.5)
    assert info["stl/quick"] == pytest.approx(6.0)
    assert isinstance(info["stl_pga"], float)
    # The spec re-creates the same env (no wrapper applied twice).
    again = gym.make(env.spec)
    assert again.spec is not None and again.spec.id == "stlc/Task-v0"
    again.reset(seed=0)
    env.close()
    again.close()


def test_bad_arguments_name_the_argument() -> None:
    with pytest.raises(ValueError, match="task: no task file `nope` and no named task `nope`"):
        TaskGymEnv("nope")
    with pytest.raises(TypeError, match="task must be"):
        TaskGymEnv(3)
    with pytest.raises(ValueError, match="render_mode"):
        TaskGymEnv(str(LAKE), render_mode="human")
    with pytest.raises(FileNotFoundError):
        TaskGymEnv(str(LAKE.with_name("missing.task")))


def test_register_envs_is_idempotent() -> None:
    stlc.registration.register_envs()
    assert stlc.registration.register_envs() == []
    assert stlc.registration.named_tasks()["door"] == (ROOT / "tasks" / "door.task").resolve()


def test_a_goal_task_keeps_compute_reward() -> None:
    env = gym.make("stlc/panda_reach")
    obs, _ = env.reset(seed=0)
    r = env.unwrapped.compute_reward(obs["achieved_goal"], obs["desired_goal"], {})  # type: ignore[attr-defined]
    assert float(r) in (-1.0, 0.0)
    env.close()
