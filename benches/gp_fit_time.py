"""The GP reward's refit, with and without early stopping (docs/algorithm.md, "Models"):
AL-STL's first Pick-and-Place cycle on the committed demonstrations (targets as `stlc run
--seed 0` infers them), fitted once with every Adam step (`tol = 0`) and once with the
default rule, plus a second all-steps fit on another seed's 2 000 rows for the spread
that the row subset alone gives. Prints the steps, the wall time and the ratio, the final
loss, and how far each posterior mean is from the all-steps one on 400 states near the
data.

    .venv/bin/python benches/gp_fit_time.py [--threads N]

About 10 minutes on an idle core (each all-steps fit is ~4)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import stlc
import torch
from stlc.learn.episode import load_episodes
from stlc.learn.features import Featurizer
from stlc.learn.frontier import score, spec_graph
from stlc.learn.reward import DEFAULT_GP_TOL, GPReward, infer_rewards

ROOT = Path(__file__).resolve().parents[1]
# The task as it was when the numbers in the docs were measured: tasks/pick_place.task
# before it gained the gripper feature g (a GP over d alone).
TASK = ROOT / "docs/results/pick_place_progress/task.task"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=1, help="torch threads (a run's `learn.threads`)")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    task = stlc.load(TASK)
    demos, _ = load_episodes(ROOT / "tasks/demos/pick_place.npz")
    w = np.asarray(spec_graph(task, score(task, demos))["spec_weights"])
    data = infer_rewards(task, demos, w, rng=np.random.default_rng(1), density=False)
    X, y = Featurizer(task)(data.X), data.y
    rng = np.random.default_rng(0)
    Q = X[rng.choice(len(X), 400)] + rng.normal(0.0, 0.01, (400, X.shape[1]))
    print(f"pick_place, cycle 1: {len(X)} rows, {X.shape[1]} feature(s), Adam cap {task.reward.epochs} steps")
    ref: np.ndarray | None = None
    ref_s = 0.0
    fits = [
        ("every step", 0.0, 1),
        (f"tol {DEFAULT_GP_TOL:g}", DEFAULT_GP_TOL, 1),
        ("every step, other rows", 0.0, 2),
    ]
    for label, tol, seed in fits:
        m = GPReward(task.reward.range, iterations=task.reward.epochs, tol=tol, seed=seed)
        t = time.perf_counter()
        info = m.fit(X, y)
        dt = time.perf_counter() - t
        p = m.predict(Q)
        if ref is None:
            ref, ref_s = p, dt
        d = p - ref
        print(
            f"{label:24s} steps {info['steps']:4d}  {dt:7.1f} s  ({ref_s / dt:4.1f}x)  "
            f"loss {info['loss']:.5f}  "
            f"vs every step: rms {np.sqrt(np.mean(d**2)):.4f}, max {np.abs(d).max():.3f}",
            flush=True,
        )


if __name__ == "__main__":
    main()
