"""How far does the learned reward move when a cycle refits it on an unchanged frontier?

    .venv/bin/python benches/reward_refit_drift.py [--task tasks/door.task] [--demos FILE]

Every AL-STL cycle infers the reward data anew from the frontier (its own random samples)
and fits a fresh reward model (its own initial weights), then relabels the whole replay
buffer with it (alstl.py). When the frontier did not change, the paper's algorithm would
give the same reward; what changes is only that randomness. This fits the task's reward
model three times on its committed demonstrations, with the weights of their own spec
graph, as cycle 1 would: (samples 1, weights 1), what the next cycle does with the same
frontier (samples 2, weights 2), and the initial weights alone changed (samples 1,
weights 2). It prints, on the demonstrated states and on the same states perturbed by
0.1 standard deviation per feature (a policy's states lie near them, not on them), the
correlation of the rewards and their mean and largest difference as a fraction of the
reward's range. Not a benchmark of speed: the fit times are printed only for scale.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np
import stlc
from stlc.learn import training
from stlc.learn.episode import load_episodes
from stlc.learn.features import Featurizer
from stlc.learn.frontier import score, spec_graph
from stlc.learn.reward import infer_rewards, make_reward_model

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--task", default=str(ROOT / "tasks/door.task"))
    ap.add_argument("--demos", help="default: tasks/demos/<task name>.npz")
    args = ap.parse_args()
    training.use_threads(1)
    task = stlc.load(args.task)
    demos, _ = load_episodes(args.demos or ROOT / f"tasks/demos/{task.name}.npz")
    feat = Featurizer(task)
    weights = np.asarray(spec_graph(task, score(task, demos))["spec_weights"])

    def fit(samples: int, init: int) -> tuple[Any, np.ndarray, float]:
        data = infer_rewards(task, demos, weights, rng=np.random.default_rng(samples), density=False)
        model = make_reward_model(task, seed=init)
        t = time.perf_counter()
        model.fit(feat(data.X), data.y)
        return model, feat(data.X), time.perf_counter() - t

    first, states, t1 = fit(1, 1)
    next_cycle, _, t2 = fit(2, 2)
    init_only, _, _ = fit(1, 2)
    rng = np.random.default_rng(0)
    perturbed = states + rng.normal(0.0, 0.1, states.shape) * states.std(0, keepdims=True)
    print(f"{task.name}: {task.reward.model} on {len(demos)} demonstrations, {len(states)} states")
    for label, x in (("demonstrated states", states), ("perturbed by 0.1 sd", perturbed)):
        a = np.asarray(first.predict(x)).ravel()
        span = float(np.ptp(a))
        print(f"  {label}: reward range {span:.3f}")
        for name, other in (("next cycle's refit", next_cycle), ("initial weights only", init_only)):
            b = np.asarray(other.predict(x)).ravel()
            d = np.abs(a - b) / span
            r = np.corrcoef(a, b)[0, 1]
            print(f"    {name:22s} r = {r:.3f}  mean |diff| {d.mean():.1%}  max {d.max():.1%}")
    print(f"  fit: {t1:.1f} s, {t2:.1f} s")


if __name__ == "__main__":
    main()
