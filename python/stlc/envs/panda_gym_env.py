"""panda-gym 3 goal-conditioned tasks (PandaReach-v3, PandaPickAndPlace-v3), PyBullet.

panda-gym already speaks Gymnasium: the observation is the goal dict (`observation`,
`achieved_goal`, `desired_goal`, float32) HER needs, `compute_reward` is vectorised,
episodes terminate on success (`info["is_success"]`) and `TimeLimit(max_episode_steps)`
truncates them. The adapter passes the task's options and reads the schema's fields:
keys of the dict, and slices of `observation` (`ee_pos` = observation[0:3], ...).

panda-gym 3.0.7 draws a fresh random seed on every `reset()` without a seed
(qgallouedec/panda-gym#94), so a run seeded once with `reset(seed=s)`, as SB3 does, is not
reproducible and Gymnasium's `check_env` fails. `SeedContinuity` fixes that: after a seeded
reset, each unseeded reset passes on a seed drawn from a generator seeded with `s`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from . import Adapter, SuccessThreshold


class SeedContinuity(gym.Wrapper[Any, Any, Any, Any], gym.utils.RecordConstructorArgs):
    """After `reset(seed=s)`, every `reset()` gets the next seed of `default_rng(s)`."""

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.Wrapper.__init__(self, env)
        self._seeds: np.random.Generator | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        if seed is not None:
            self._seeds = np.random.default_rng(seed)
        elif self._seeds is not None:
            seed = int(self._seeds.integers(2**31 - 1))
        return self.env.reset(seed=seed, options=options)


def _goal_distance(fields: Any) -> np.ndarray:
    diff = np.asarray(fields["achieved_goal"], dtype=np.float64) - np.asarray(
        fields["desired_goal"], dtype=np.float64
    )
    return np.asarray(np.linalg.norm(diff.reshape(len(diff), -1), axis=1))


class PandaGymAdapter(Adapter):
    kind = "panda_gym"
    defaults = {"reward_type": "sparse", "control_type": "ee", "max_episode_steps": 50}

    def build(self, seed: int | None = None, render: bool = False) -> gym.Env[Any, Any]:
        import panda_gym  # noqa: F401  (registers the Panda* ids)

        kwargs: dict[str, Any] = {
            "reward_type": str(self.options["reward_type"]),
            "control_type": str(self.options["control_type"]),
        }
        if render:
            kwargs["render_mode"] = "rgb_array"
        env: gym.Env[Any, Any] = SeedContinuity(
            gym.make(self.spec.id, max_episode_steps=int(self.spec.episode_steps), **kwargs)
        )
        if self.spec.id.startswith("PandaPickAndPlace") and env.unwrapped.spec is not None:
            # The cube's motion after a seeded reset depends on the episodes before it (up
            # to ~1e-4 m, ~1e-2 rad/s after one step; PyBullet state that reset does not
            # clear), so the same seed and actions do not repeat exactly: say so, as
            # Gymnasium's spec flag means. A fresh env per evaluation episode repeats.
            env.unwrapped.spec.nondeterministic = True
        if seed is not None:
            env.action_space.seed(seed)
            env.reset(seed=seed)
        return env

    def success_threshold(self, env: gym.Env[Any, Any]) -> SuccessThreshold | None:
        # panda-gym's is_success: ‖achieved − desired‖ < task.distance_threshold (0.05 m).
        task = getattr(env.unwrapped, "task", None)
        threshold = getattr(task, "distance_threshold", None)
        if threshold is None:
            return None
        return SuccessThreshold(
            quantity="‖achieved_goal − desired_goal‖",
            op="<",
            threshold=float(threshold),
            source="distance_threshold",
            of=_goal_distance,
        )
