"""robosuite 1.5 manipulation (Door, Lift, PickPlace*) with the Panda arm, as Gymnasium envs.

What this adds to robosuite's own `GymWrapper`:
- the horizon is a truncation: robosuite runs with `ignore_done=True` and a Gymnasium
  `TimeLimit(episode_steps)` ends the episode (`truncated=True`); robosuite never
  terminates on its own (it has no termination on success either);
- observations are float32 (robosuite's are float64 in a float32 space, which SB3's
  `check_env` rejects), flattened in GymWrapper's key order: `object-state`, then
  `robot0_proprio-state`;
- `info["is_success"]` is robosuite's `_check_success()` at every step;
- `reset(seed=...)` reseeds robosuite's generator (object placement, initial joint noise);
- resets are soft (`hard_reset=False`: the MuJoCo model is not recompiled; 2 ms, not 200 ms).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import Adapter

# GymWrapper's default keys, in its order.
POLICY_KEYS = ("object-state", "robot0_proprio-state")


def controller_config(robot: str = "Panda", controller: str = "OSC_POSE") -> dict[str, Any]:
    """The BASIC composite controller with `controller` on the arm and the GRIP gripper,
    restricted to the parts a single-arm robot has (robosuite warns about the others)."""
    from robosuite.controllers import load_composite_controller_config, load_part_controller_config

    cfg = copy.deepcopy(load_composite_controller_config(controller="BASIC", robot=robot))
    right = cfg["body_parts"]["right"]
    if controller != right["type"]:
        gripper = right.get("gripper")
        right = dict(load_part_controller_config(default_controller=controller))
        if gripper is not None:
            right["gripper"] = gripper
    cfg["body_parts"] = {"right": right}
    return cfg


class RobosuiteEnv(gym.Env[np.ndarray, np.ndarray]):
    """A robosuite environment with the Gymnasium API. Wrap it in `TimeLimit`."""

    def __init__(
        self,
        env_id: str,
        *,
        robots: str = "Panda",
        controller: str = "OSC_POSE",
        control_freq: float = 20.0,
        horizon: int = 1000,
        use_latch: bool = True,
        reward_shaping: bool = False,
        seed: int | None = None,
        render_mode: str | None = None,
        camera: str = "frontview",
        width: int = 256,
        height: int = 256,
        keys: Sequence[str] = POLICY_KEYS,
        hard_reset: bool = False,
        **kwargs: Any,
    ) -> None:
        import robosuite

        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if env_id == "Door":
            kwargs["use_latch"] = use_latch
        self.render_mode = render_mode
        self.camera, self.width, self.height = camera, width, height
        self.keys = tuple(keys)
        self.env = robosuite.make(
            env_id,
            robots=robots,
            controller_configs=controller_config(robots, controller),
            use_camera_obs=False,
            use_object_obs=True,
            has_renderer=False,
            has_offscreen_renderer=render_mode == "rgb_array",
            control_freq=control_freq,
            horizon=int(horizon),
            ignore_done=True,
            reward_shaping=reward_shaping,
            hard_reset=hard_reset,
            seed=seed,
            **kwargs,
        )
        self.raw: Mapping[str, Any] = self.env.observation_spec()
        n = self._flat(self.raw).shape[0]
        self.observation_space = spaces.Box(-np.inf, np.inf, (n,), np.float32)
        low, high = self.env.action_spec
        self.action_space = spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)
        self.metadata = {"render_modes": ["rgb_array"], "render_fps": control_freq}
        self.control_timestep: float = self.env.control_timestep

    def _flat(self, raw: Mapping[str, Any]) -> np.ndarray:
        return np.concatenate([np.ravel(raw[k]) for k in self.keys]).astype(np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if seed is not None:
            # The placement samplers hold this generator: reseed it in place.
            self.env.rng.bit_generator.state = np.random.default_rng(seed).bit_generator.state
            np.random.seed(seed)
        self.raw = self.env.reset()
        return self._flat(self.raw), {"is_success": bool(self.env._check_success())}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self.raw, reward, _, info = self.env.step(np.asarray(action, dtype=np.float64))
        info = dict(info)
        info["is_success"] = bool(self.env._check_success())
        return self._flat(self.raw), float(reward), False, False, info

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        if self.render_mode != "rgb_array":
            return None
        img = self.env.sim.render(camera_name=self.camera, width=self.width, height=self.height)
        return np.asarray(img[::-1])

    def close(self) -> None:
        self.env.close()


class RobosuiteAdapter(Adapter):
    kind = "robosuite"
    defaults = {
        "robots": "Panda",
        "controller": "OSC_POSE",
        "horizon": 1000,
        "control_freq": 20.0,
        "use_latch": True,
        "reward_shaping": False,
    }

    def build(self, seed: int | None = None, render: bool = False) -> gym.Env[Any, Any]:
        o = self.options
        env = RobosuiteEnv(
            self.spec.id,
            robots=str(o["robots"]),
            controller=str(o["controller"]),
            control_freq=float(o["control_freq"]),
            horizon=int(self.spec.episode_steps),
            use_latch=bool(o["use_latch"]),
            reward_shaping=bool(o["reward_shaping"]),
            seed=seed,
            render_mode="rgb_array" if render else None,
        )
        return gym.wrappers.TimeLimit(env, max_episode_steps=int(self.spec.episode_steps))

    def raw_observation(self, env: gym.Env[Any, Any], obs: Any) -> Any:
        return env.unwrapped.raw  # type: ignore[attr-defined]
