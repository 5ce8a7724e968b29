"""Gymnasium FrozenLake (4x4, 8x8), deterministic by default.

The policy sees FrozenLake's own observation (`Discrete(rows*cols)`, the tile index).
Every field is derived from the tile and the map (`env.unwrapped.desc`, Gymnasium's
`MAPS`): `row`, `col` (0 = top/left), `goal_dist` (Manhattan distance to G),
`hole_dist` (Manhattan distance to the nearest H, 0 in a hole), `hole`, `goal`.
`info["is_success"]` is "the agent is on G"; the episode terminates on H or G and
`TimeLimit(max_episode_steps)` truncates it.

`render=True` draws the lake with Pillow (`_LakePicture`, 64 px a tile): Gymnasium's own
rgb_array renderer needs pygame, which the pinned stack does not have.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from . import Adapter, Getter

DERIVED = ("row", "col", "goal_dist", "hole_dist", "hole", "goal")


def lake_table(desc: Sequence[str] | np.ndarray) -> np.ndarray:
    """One row per tile (index row*cols+col), one column per derived field (DERIVED)."""
    rows = ["".join(c.decode() if isinstance(c, bytes) else str(c) for c in line) for line in desc]
    nrow, ncol = len(rows), len(rows[0])
    holes = [(r, c) for r in range(nrow) for c in range(ncol) if rows[r][c] == "H"]
    goals = [(r, c) for r in range(nrow) for c in range(ncol) if rows[r][c] == "G"]
    far = float(nrow + ncol)
    table = np.zeros((nrow * ncol, len(DERIVED)))
    for r in range(nrow):
        for c in range(ncol):
            goal_dist = min((abs(r - gr) + abs(c - gc) for gr, gc in goals), default=far)
            hole_dist = min((abs(r - hr) + abs(c - hc) for hr, hc in holes), default=far)
            table[r * ncol + c] = (r, c, goal_dist, hole_dist, rows[r][c] == "H", rows[r][c] == "G")
    return table


class _Success(gym.Wrapper[Any, Any, Any, Any], gym.utils.RecordConstructorArgs):
    """Adds `info["is_success"]`: the agent is on the goal tile."""

    def __init__(self, env: gym.Env[Any, Any], goal: np.ndarray) -> None:
        gym.utils.RecordConstructorArgs.__init__(self, goal=goal)
        gym.Wrapper.__init__(self, env)
        self._goal = goal

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        info["is_success"] = bool(self._goal[int(obs)])
        return obs, info

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["is_success"] = bool(self._goal[int(obs)])
        return obs, reward, terminated, truncated, info


# Tile colours of the picture: frozen, hole, start, goal; and the agent.
_TILE = {"F": (196, 226, 250), "H": (32, 58, 104), "S": (214, 214, 214), "G": (88, 184, 96)}
_AGENT = (214, 48, 48)
TILE_PX = 64


class _LakePicture(gym.Wrapper[Any, Any, Any, Any], gym.utils.RecordConstructorArgs):
    """`render()` as an RGB array, drawn from the map and the agent's tile."""

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.Wrapper.__init__(self, env)
        desc = env.unwrapped.desc  # type: ignore[attr-defined]
        self._rows = ["".join(c.decode() if isinstance(c, bytes) else str(c) for c in r) for r in desc]

    @property
    def render_mode(self) -> str | None:  # type: ignore[override]
        return "rgb_array"

    def render(self) -> Any:
        from PIL import Image, ImageDraw

        nrow, ncol = len(self._rows), len(self._rows[0])
        img = Image.new("RGB", (ncol * TILE_PX, nrow * TILE_PX), (255, 255, 255))
        draw = ImageDraw.Draw(img)
        for r, line in enumerate(self._rows):
            for c, tile in enumerate(line):
                box = (c * TILE_PX, r * TILE_PX, (c + 1) * TILE_PX - 1, (r + 1) * TILE_PX - 1)
                draw.rectangle(box, fill=_TILE.get(tile, _TILE["F"]), outline=(255, 255, 255))
        s = int(self.env.unwrapped.s)  # type: ignore[attr-defined]
        r, c = divmod(s, ncol)
        m = TILE_PX // 4
        draw.ellipse(
            (c * TILE_PX + m, r * TILE_PX + m, (c + 1) * TILE_PX - m, (r + 1) * TILE_PX - m), fill=_AGENT
        )
        return np.asarray(img)


class FrozenLakeAdapter(Adapter):
    kind = "gymnasium"
    defaults = {"is_slippery": False}

    def __init__(self, spec: Any) -> None:
        super().__init__(spec)
        if not spec.id.startswith("FrozenLake"):
            raise ValueError(f"no adapter for gymnasium `{spec.id}` (FrozenLake-v1, FrozenLake8x8-v1)")
        self.options.setdefault("map", "8x8" if spec.id == "FrozenLake8x8-v1" else "4x4")
        from gymnasium.envs.toy_text.frozen_lake import MAPS

        self.table = lake_table(MAPS[str(self.options["map"])])

    def build(self, seed: int | None = None, render: bool = False) -> gym.Env[Any, Any]:
        env = gym.make(
            self.spec.id,
            map_name=str(self.options["map"]),
            is_slippery=bool(self.options["is_slippery"]),
            max_episode_steps=int(self.spec.episode_steps),
        )
        if render:
            env = _LakePicture(env)
        self.table = lake_table(env.unwrapped.desc)  # type: ignore[attr-defined]
        if seed is not None:
            env.action_space.seed(seed)
            env.reset(seed=seed)
        return _Success(env, self.table[:, DERIVED.index("goal")] > 0)

    def derived_getter(self, name: str) -> Getter:
        if name not in DERIVED:
            raise KeyError(f"FrozenLake has no derived field `{name}`")
        j = DERIVED.index(name)
        if name in ("hole", "goal"):
            return lambda s: bool(self.table[int(s), j])
        return lambda s: self.table[int(s), j]
