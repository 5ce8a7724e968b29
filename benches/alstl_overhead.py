"""What the STL machinery costs per environment step in training: the training env of
`stlc run` (signal recording, the learned reward model on every step, the end-of-episode
robustness and PGA bonus) against the bare environment, on the same random actions.

    .venv/bin/python benches/alstl_overhead.py [--steps N] [--tasks door panda_reach ...]

Prints µs per step for both and the overhead in % of the bare step (target: under 5 %),
measured two ways:
- `A/B`: the training env against its own bare env (the same simulator instance, stepped
  without the layers above it), the median over `--repeats` alternating pairs of runs.
  It includes what the layers cost indirectly (the simulator's data they push out of
  the caches), but the simulator's own step varies by a few % from run to run, as much
  as the overhead itself, so this column is noisy.
- `inside`: in the same run of the training env, the time spent in the bare env's
  `step`/`reset` (timed from the inside) against the total; the difference is exactly
  what the layers above it cost, without run-to-run noise. The best of the repeats.
No thresholds (timings on a shared machine are noisy).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np
import stlc
import torch
from stlc.learn import training
from stlc.learn.features import FeatureModel, Featurizer
from stlc.learn.reward import make_reward_model

ROOT = Path(__file__).resolve().parents[1]


def time_steps(env: Any, steps: int, seed: int) -> float:
    rng = np.random.default_rng(seed)
    space = env.action_space
    actions = [space.sample() for _ in range(steps)] if rng is not None else []
    env.reset(seed=seed)
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return (time.perf_counter() - t0) / steps


class Stopwatch:
    """Wraps an env's `step` and `reset` and adds up the time spent in them."""

    def __init__(self, env: Any) -> None:
        self.total = 0.0
        for name in ("step", "reset"):
            inner = getattr(env, name)

            def timed(*a: Any, _inner: Any = inner, **kw: Any) -> Any:
                t0 = time.perf_counter()
                try:
                    return _inner(*a, **kw)
                finally:
                    self.total += time.perf_counter() - t0

            setattr(env, name, timed)


def innermost(env: Any) -> Any:
    """The task env under the wrappers of the training env."""
    from stlc.envs import TaskEnv

    while not isinstance(env, TaskEnv):
        env = env.env
    return env


def fitted_model(task: Any) -> FeatureModel:
    feat = Featurizer(task)
    rng = np.random.default_rng(0)
    X = rng.normal(size=(2000, feat.input_dim))
    y = np.tanh(rng.normal(size=2000))
    model = make_reward_model(task, seed=0)
    if hasattr(model, "epochs"):
        model.epochs = 2  # the cost of prediction does not depend on how long it trained
    model.fit(feat(X), y)
    return FeatureModel(model, feat, training.reward_settings(task).offset)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--tasks", nargs="*", default=["door", "panda_reach", "pick_place"])
    args = ap.parse_args()
    torch.set_num_threads(1)
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)  # as `stlc run` does
    print(
        f"{'task':<12} {'bare µs/step':>13} {'training env µs/step':>21} {'A/B':>8}"
        f" {'inside: env µs':>15} {'ours µs':>8} {'overhead':>9}"
    )
    for name in args.tasks:
        task = stlc.load(ROOT / "tasks" / f"{name}.task")
        holder = training.RewardHolder(fitted_model(task))
        full = training.make_train_env(task, 0, holder, training.reward_settings(task))
        bare = innermost(full)
        watch = Stopwatch(bare)
        # Alternate bare and full runs so drifts in machine load hit both alike.
        tb, tf = float("inf"), float("inf")
        inside = (float("inf"), 0.0)
        pairs = []
        for s in range(args.repeats):
            t_bare = time_steps(bare, args.steps, s)
            tb = min(tb, t_bare)
            watch.total = 0.0
            t_full = time_steps(full, args.steps, s)
            tf = min(tf, t_full)
            pairs.append(t_full / t_bare - 1.0)
            env_part = watch.total / args.steps
            ours = t_full - env_part
            if ours / env_part < inside[1] / inside[0] or s == 0:
                inside = (env_part, ours)
        env_part, ours = inside
        print(
            f"{name:<12} {tb * 1e6:>13.1f} {tf * 1e6:>21.1f} {100 * float(np.median(pairs)):>7.2f}%"
            f" {env_part * 1e6:>15.1f} {ours * 1e6:>8.1f} {100 * ours / env_part:>8.2f}%"
        )
        full.close()


if __name__ == "__main__":
    main()
