"""`TaskGymEnv`: the environment of the Gymnasium ids `stlc/<name>` and `stlc/Task-v0`
(registered by `stlc.registration`)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym

from .registration import TASK_NAME, named_tasks

__all__ = ["TaskGymEnv"]


def _resolve(task: Any) -> Any:
    """A stlc.Task from `task`: a Task, a task file, or the name of a named task."""
    import stlc

    if isinstance(task, stlc.Task):
        return task
    if not isinstance(task, (str, os.PathLike)):
        raise TypeError(f"task must be a task file, a task name or a stlc.Task, got {type(task).__name__}")
    text = os.fspath(task)
    path = Path(text)
    if not path.exists() and TASK_NAME.fullmatch(text):
        known = named_tasks()
        if text not in known:
            names = ", ".join(sorted(known)) or "none"
            raise ValueError(f"task: no task file `{text}` and no named task `{text}` (named tasks: {names})")
        path = known[text]
    return stlc.load(path)


class TaskGymEnv(gym.Env[Any, Any]):
    """The environment a task declares, as one Gymnasium env with the task's own id.

    `task`: a task file, the name of a named task, or a `stlc.Task`. `render_mode`:
    None or "rgb_array". `fields`, `online`: as `SignalRecorder`'s. `.env` is the
    `SignalRecorder` (around the `stlc.envs.TaskEnv`), so `stlc.envs.find_task_env`,
    `LearnedReward` and `STLCallback` work on it as on `stlc.envs.make`'s envs."""

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(
        self,
        task: Any,
        render_mode: str | None = None,
        *,
        fields: Sequence[str] | str | None = None,
        online: bool = True,
    ) -> None:
        from .envs import make
        from .wrappers import SignalRecorder

        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.task = _resolve(task)
        self.render_mode = render_mode
        self.env = SignalRecorder(
            make(self.task, render=render_mode is not None), self.task, fields=fields, online=online
        )
        self.observation_space = self.env.observation_space
        self.action_space = self.env.action_space

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        return self.env.reset(seed=seed, options=options)

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        return self.env.step(action)

    def render(self) -> Any:
        return self.env.render()

    def close(self) -> None:
        self.env.close()

    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any) -> Any:
        """The environment's goal reward (goal environments; for HER)."""
        from .envs import find_task_env

        return find_task_env(self.env).compute_reward(achieved_goal, desired_goal, info)
