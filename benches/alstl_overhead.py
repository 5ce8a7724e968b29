"""What the STL machinery costs per environment step in training: the training env of
`stlc run` (signal recording, the learned reward model on every step, the end-of-episode
robustness and PGA bonus) against the bare environment, on the same random actions.

    .venv/bin/python benches/alstl_overhead.py [--steps N] [--tasks door panda_reach ...]

Prints µs per step for both and the overhead in % of the bare step (target: under 5 %).
No thresholds: timings on a shared machine are noisy, so each is the best of `--repeats`
alternating runs.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np
import stlc
import torch
from stlc.envs import make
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
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--tasks", nargs="*", default=["door", "panda_reach", "pick_place"])
    args = ap.parse_args()
    torch.set_num_threads(1)
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)  # as `stlc run` does
    print(f"{'task':<12} {'bare µs/step':>13} {'training env µs/step':>21} {'overhead':>9}")
    for name in args.tasks:
        task = stlc.load(ROOT / "tasks" / f"{name}.task")
        holder = training.RewardHolder(fitted_model(task))
        bare = make(task, seed=0)
        full = training.make_train_env(task, 0, holder, training.reward_settings(task))
        # Alternate bare and full runs so drifts in machine load hit both alike.
        tb, tf = float("inf"), float("inf")
        for s in range(args.repeats):
            tb = min(tb, time_steps(bare, args.steps, s))
            tf = min(tf, time_steps(full, args.steps, s))
        print(f"{name:<12} {tb * 1e6:>13.1f} {tf * 1e6:>21.1f} {100 * (tf - tb) / tb:>8.2f}%")
        bare.close()
        full.close()


if __name__ == "__main__":
    main()
