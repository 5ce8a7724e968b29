"""Per-step cost of stlc's Gymnasium wrappers on robosuite Door (tasks/door.task).

The wrapped env is `LearnedReward(SignalRecorder(env, task), reward_fn)` with a trivial
numpy reward (a dot product with the observation), around `env = stlc.envs.make(task)`.
Three measurements, all on the same seeded random actions:

1. in place: inside each wrapped step, the time spent in the inner env's `step` is timed
   too; the wrappers' cost is the difference, step by step, so machine load cancels out;
2. replayed: the wrappers around recorded Door observations, with no simulator at all;
3. end to end: runs of 250 steps, bare and wrapped in alternating order; the median of
   the paired differences. Single pairs scatter by milliseconds on a shared machine, so
   this one is the noisiest; it agrees with 1. on a quiet machine.

The target: the wrappers' cost is under 2 % of a Door step.

    .venv/bin/python benches/wrapper_overhead.py [--steps 2000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import stlc
import stlc.envs
from stlc.wrappers import LearnedReward, SignalRecorder

ROOT = Path(__file__).resolve().parent.parent


class Timed(gym.Wrapper[Any, Any, Any, Any]):
    """Accumulates the time spent in the wrapped env's step."""

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        super().__init__(env)
        self.inner = 0.0

    def step(self, action: Any) -> Any:
        t0 = time.perf_counter()
        out = self.env.step(action)
        self.inner += time.perf_counter() - t0
        return out


class Replay(gym.Env[Any, Any]):
    """Replays recorded robosuite observations, raw dicts included (no physics)."""

    def __init__(self, like: gym.Env[Any, Any], raws: list[Any], obs: list[np.ndarray]) -> None:
        self.observation_space, self.action_space = like.observation_space, like.action_space
        self.raws, self.obs, self.t = raws, obs, 0
        self.raw: Any = raws[0]

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        self.t, self.raw = 0, self.raws[0]
        return self.obs[0], {"is_success": False}

    def step(self, action: Any) -> Any:
        self.t = (self.t + 1) % len(self.raws)
        self.raw = self.raws[self.t]
        return self.obs[self.t], 0.0, False, False, {"is_success": False}


def run(env: gym.Env[Any, Any], actions: np.ndarray, seed: int) -> float:
    """Seconds per step (resets excluded)."""
    env.reset(seed=seed)
    total = 0.0
    for a in actions:
        t0 = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(a)
        total += time.perf_counter() - t0
        if terminated or truncated:
            env.reset()
    return total / len(actions)


def wrap(env: gym.Env[Any, Any], task: Any, reward_fn: Any) -> gym.Env[Any, Any]:
    return LearnedReward(SignalRecorder(env, task), reward_fn)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--task", default=str(ROOT / "tasks" / "door.task"))
    args = ap.parse_args()

    task = stlc.load(args.task)
    steps = task.env.episode_steps
    actions = np.random.default_rng(0).uniform(-1, 1, (args.steps, task.env.action_size)).astype(np.float32)
    bare = stlc.envs.make(task, seed=0)
    w = np.full(bare.observation_space.shape or (), 0.01, dtype=np.float32)

    def reward_fn(obs: np.ndarray) -> float:
        return float(obs @ w)

    # 1. In place.
    timed = Timed(bare)
    wrapped = wrap(timed, task, reward_fn)
    run(wrapped, actions[:50], 0)
    own, step = [], []
    for r in range(args.repeats):
        timed.inner = 0.0
        total = run(wrapped, actions, r)
        own.append(total - timed.inner / len(actions))
        step.append(timed.inner / len(actions))
    door, inplace = float(np.median(step)), float(np.median(own))

    # 2. Replayed observations.
    raws, obs = [], []
    o, _ = bare.reset(seed=1)
    for a in actions[:steps]:
        raws.append(dict(bare.unwrapped.raw))  # type: ignore[attr-defined]
        obs.append(o)
        o, *_ = bare.step(a)
    adapter = stlc.envs.adapter(task)
    adapter.raw_observation = lambda env, obs: env.unwrapped.raw  # type: ignore[method-assign,attr-defined]

    def replay() -> stlc.envs.TaskEnv:
        return stlc.envs.TaskEnv(gym.wrappers.TimeLimit(Replay(bare, raws, obs), steps), adapter, task)

    many = np.resize(actions, (max(args.steps, 5 * steps), actions.shape[1]))
    r_bare = min(run(replay(), many, 0) for _ in range(args.repeats))
    r_wrapped = min(run(wrap(replay(), task, reward_fn), many, 0) for _ in range(args.repeats))
    replayed = r_wrapped - r_bare

    # 3. End to end: short runs, bare and wrapped in alternating order, paired.
    pairs = []
    chunk = actions[: min(len(actions), 250)]
    for r in range(4 * args.repeats):
        first, second = (bare, wrapped) if r % 2 else (wrapped, bare)
        t1, t2 = run(first, chunk, r), run(second, chunk, r)
        pairs.append((t2 - t1) if first is bare else (t1 - t2))
    e2e = float(np.median(pairs))

    print(f"{Path(args.task).name}: {task.env.kind} {task.env.id}, episodes of {steps} steps")
    print(f"{args.steps} seeded random actions, {args.repeats} repeats")
    print(f"Door step (TaskEnv, simulator included):  {door * 1e6:8.1f} µs")
    pct = 100 * inplace / door
    print(f"wrappers, in place:                       {inplace * 1e6:8.1f} µs  = {pct:.2f} % of a Door step")
    print(
        f"wrappers, replayed observations:          {replayed * 1e6:8.1f} µs  = {100 * replayed / door:.2f} %"
    )
    print(
        f"end to end, paired (noisy):               {e2e * 1e6:8.1f} µs  = {100 * e2e / door:.2f} %"
        f" (median of {len(pairs)} pairs of {len(chunk)} steps)"
    )
    ok = max(inplace, replayed) / door < 0.02
    print(f"target < 2 %: {'met' if ok else 'NOT met'}")


if __name__ == "__main__":
    main()
