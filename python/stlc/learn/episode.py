"""Episodes: the unit AL-STL works on (demonstrations, frontier and candidate rollouts).

An episode of n steps has T = n + 1 samples: the observation of `reset` (sample 0) and that
of every step. `fields` holds the task's observation fields (the schema of `task.env`) over
those T samples; everything the algorithm needs (signals, robustness, prefix robustness,
reward-model inputs) is computed from them, so demonstrations and rollouts are handled the
same way whichever expert or policy produced them.

On disk (`save_episodes` / `load_episodes`) a set of episodes is one `.npz` plus a JSON
sidecar (`FILE.json`) with the provenance; docs/demos.md describes the layout.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Union

import numpy as np

__all__ = [
    "Episode",
    "load_episodes",
    "reward_inputs",
    "rollout",
    "save_episodes",
    "signals_of",
    "write_atomic",
]

Observations = Union[np.ndarray, dict[str, np.ndarray], None]

FORMAT = "stlc-episodes/1"


@dataclass
class Episode:
    """One trajectory.

    `fields`: observation field name -> (T,) or (T, k) float64 array (bool fields as float).
    `actions`: (T-1, ...) array; `rewards`: the environment's own rewards, (T-1,).
    `success`: the environment's success criterion (`info["is_success"]`) at any step.
    `observations`: what the policy saw, T entries (an array, a dict of arrays for goal
    environments, or None when not recorded).
    `meta`: free-form JSON-able facts (seed, expert, robustness, ...).
    """

    fields: dict[str, np.ndarray]
    actions: np.ndarray
    rewards: np.ndarray
    success: bool
    observations: Observations = None
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def length(self) -> int:
        """T, the number of samples (steps + 1)."""
        return len(next(iter(self.fields.values()))) if self.fields else len(self.actions) + 1


Policy = Any  # Callable[[observation], action]


def rollout(env: Any, policy: Policy, seed: int | None = None, record_obs: bool = True) -> Episode:
    """Run one episode of `policy(observation) -> action` in `env` (a stack of wrappers
    around a `stlc.envs.TaskEnv`) and record every observation field of the schema.

    The episode ends when the env terminates or truncates (the TaskEnv's TimeLimit
    guarantees it does). `success` is True when any step's `info["is_success"]` was."""
    from ..envs import find_task_env

    task_env = find_task_env(env)
    names = [f.name for f in task_env.env_spec.fields]
    obs, info = env.reset(seed=seed)
    rows = [task_env.fields(names)]
    observations = [obs] if record_obs else []
    actions, rewards = [], []
    success = bool(info.get("is_success", False))
    while True:
        action = policy(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        rows.append(task_env.fields(names))
        if record_obs:
            observations.append(obs)
        actions.append(np.asarray(action))
        rewards.append(float(reward))
        success = success or bool(info.get("is_success", False))
        if terminated or truncated:
            break
    fields = {n: np.stack([np.asarray(r[n], dtype=np.float64) for r in rows]) for n in names}
    obs_out: Observations = None
    if record_obs:
        if isinstance(observations[0], Mapping):
            obs_out = {k: np.stack([np.asarray(o[k]) for o in observations]) for k in observations[0]}
        else:
            obs_out = np.stack([np.asarray(o) for o in observations])
    return Episode(
        fields=fields,
        actions=np.stack(actions),
        rewards=np.asarray(rewards),
        success=success,
        observations=obs_out,
        meta={} if seed is None else {"seed": int(seed)},
    )


def signals_of(task: Any, episode: Episode) -> dict[str, np.ndarray]:
    """The task's signals over the episode."""
    missing = [n for n in task.fields_read if n not in episode.fields]
    if missing:
        raise ValueError(
            f"the episode has no observation field {', '.join(f'`{m}`' for m in missing)} "
            f"that task `{task.name}` reads"
        )
    return dict(task.signals_from_obs({n: episode.fields[n] for n in task.fields_read}))


def reward_inputs(task: Any, fields: Mapping[str, np.ndarray]) -> np.ndarray:
    """The reward model's input x_t for every sample: the fields of `task.reward.inputs`,
    flattened and concatenated in that order, shape (T, D)."""
    cols = []
    for name in task.reward.inputs:
        if name not in fields:
            raise ValueError(f"reward input `{name}` is not among the recorded fields")
        a = np.asarray(fields[name], dtype=np.float64)
        cols.append(a.reshape(len(a), -1))
    return np.concatenate(cols, axis=1)


def write_atomic(path: str | Path, write: Any, mode: str = "wb") -> None:
    """Write a file atomically: `write(f)` fills a temporary file in the same directory,
    which then replaces `path` (a crash leaves the old file or the new one, never half)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        # mkstemp makes the file private (0600); the result should have the mode any
        # other file gets, 0666 less the umask, like those SB3 and torch write beside it.
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, mode) as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    # The only way to read the umask is to set it; set it straight back.
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def sidecar(path: str | Path) -> Path:
    """The JSON provenance file beside an episode file: `demos.npz` -> `demos.json`."""
    return Path(path).with_suffix(".json")


def save_episodes(path: str | Path, episodes: Sequence[Episode], provenance: Mapping[str, Any]) -> None:
    """Write episodes to `path` (.npz) and the provenance (plus each episode's `meta`) to
    the JSON sidecar. Both writes are atomic."""
    arrays: dict[str, np.ndarray] = {}
    for i, ep in enumerate(episodes):
        p = f"ep{i}"
        for name, a in ep.fields.items():
            arrays[f"{p}/fields/{name}"] = np.asarray(a)
        arrays[f"{p}/actions"] = np.asarray(ep.actions)
        arrays[f"{p}/rewards"] = np.asarray(ep.rewards, dtype=np.float64)
        if isinstance(ep.observations, Mapping):
            for k, a in ep.observations.items():
                arrays[f"{p}/obs/{k}"] = np.asarray(a)
        elif ep.observations is not None:
            arrays[f"{p}/obs"] = np.asarray(ep.observations)
    arrays["success"] = np.array([bool(ep.success) for ep in episodes], dtype=bool)
    write_atomic(path, lambda f: np.savez_compressed(f, **arrays))  # type: ignore[arg-type]
    doc = {
        "format": FORMAT,
        **dict(provenance),
        "episodes": [
            {"length": ep.length, "success": bool(ep.success), **_jsonable(ep.meta)} for ep in episodes
        ],
    }
    write_atomic(sidecar(path), lambda f: f.write(json.dumps(doc, indent=2) + "\n"), mode="w")


def load_episodes(path: str | Path) -> tuple[list[Episode], dict[str, Any]]:
    """Read a file written by `save_episodes`: the episodes and the provenance (the
    sidecar's content; {} when there is none). Raises FileNotFoundError naming the path,
    ValueError for a file that is not an episode set."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no demonstration file {str(path)!r}")
    try:
        data = np.load(path, allow_pickle=False)
    except Exception as e:
        raise ValueError(f"{path}: not a readable .npz episode file ({e})") from None
    with data:
        if "success" not in data.files:
            raise ValueError(f"{path}: not an stlc episode file (no `success` array)")
        success = data["success"]
        episodes = []
        for i in range(len(success)):
            p = f"ep{i}/"
            keys = [k for k in data.files if k.startswith(p)]
            fields = {k[len(p) + 7 :]: data[k] for k in keys if k.startswith(p + "fields/")}
            obs_keys = [k for k in keys if k.startswith(p + "obs/")]
            obs: Observations
            if obs_keys:
                obs = {k[len(p) + 4 :]: data[k] for k in obs_keys}
            else:
                obs = data[p + "obs"] if p + "obs" in data.files else None
            if p + "actions" not in data.files or not fields:
                raise ValueError(f"{path}: episode {i} is incomplete (no actions or no fields)")
            episodes.append(
                Episode(
                    fields=fields,
                    actions=data[p + "actions"],
                    rewards=data[p + "rewards"],
                    success=bool(success[i]),
                    observations=obs,
                )
            )
    prov: dict[str, Any] = {}
    side = sidecar(path)
    if side.is_file():
        try:
            prov = json.loads(side.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise ValueError(f"{side}: not a readable JSON sidecar ({e})") from None
        if not isinstance(prov, dict):
            raise ValueError(f"{side}: not an stlc episode sidecar (a JSON object is expected)")
        for ep, m in zip(episodes, prov.get("episodes", [])):
            ep.meta = {k: v for k, v in m.items() if k not in ("length", "success")}
    return episodes, prov


def _jsonable(x: Any) -> Any:
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return x
