"""Per-call cost of the reward models' `predict` (the Rust prediction: every environment
step, and every row of the replay buffer when a refit relabels it).

Fits each model the paper uses on random data of the task's input width, then times
`predict` on one input (D,), on a batch (256, D) and on a relabelling-sized batch
(20 000, D); prints µs per call and per row. No thresholds: the numbers are for the docs
and for spotting regressions by eye.

Runs twice: with numpy's default BLAS threads and limited to one (threadpoolctl). On a
busy machine a threaded BLAS can be many times slower for the batch case; batch 1 is a
matrix-vector product and hardly affected. For scale, the MLP is also timed through its
torch network (float32, built once, numpy -> tensor -> numpy per call).

    .venv/bin/python benches/reward_model.py [--calls 20000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from stlc.learn.reward import GPReward, MLPReward, RewardModel
from threadpoolctl import threadpool_limits


def per_call(fn: object, x: np.ndarray, calls: int, repeats: int = 5) -> float:
    """Best of `repeats` runs of `calls` calls, in µs per call."""
    f = fn  # type: ignore[assignment]
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            f(x)  # type: ignore[operator]
        best = min(best, (time.perf_counter() - t0) / calls)
    return best * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=20000)
    args = ap.parse_args()
    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    cases: list[tuple[str, RewardModel, int, int]] = [
        ("mlp[200, 200]  (Reach, D=6)", MLPReward([200, 200], 1.0, epochs=2), 6, 2000),
        ("mlp[16, 16, 16] (Door, D=11)", MLPReward([16, 16, 16], 1.0, epochs=2), 11, 2000),
        ("gp, 2000 points (Pick-and-Place, D=6)", GPReward(3.0, iterations=2), 6, 2000),
    ]
    fitted = []
    for name, model, d, n in cases:
        X = rng.normal(size=(n, d))
        model.fit(X, np.tanh(X[:, 0]))
        fitted.append((name, model, X))
    for threads in (None, 1):
        with threadpool_limits(limits=threads):
            print(f"\nBLAS threads: {'default' if threads is None else threads}")
            print(
                f"{'model':40s} {'batch 1 µs/call':>16s} {'batch 256 µs/call':>18s} {'µs/row':>8s}"
                f" {'20 000 rows µs/row':>19s}"
            )
            for name, model, X in fitted:
                one, batch = X[0].copy(), X[:256].copy()
                big = rng.normal(size=(20000, X.shape[1]))
                t1 = per_call(model.predict, one, args.calls)
                t256 = per_call(model.predict, batch, max(args.calls // 50, 20))
                tbig = per_call(model.predict, big, 1, repeats=3)
                print(f"{name:40s} {t1:16.1f} {t256:18.1f} {t256 / 256:8.2f} {tbig / len(big):19.2f}")
                if isinstance(model, MLPReward):
                    net = model.torch_network()
                    mean, std = model.mean, model.std

                    def torch_one(x: np.ndarray) -> float:
                        with torch.no_grad():
                            z = torch.from_numpy(((x - mean) / std).astype(np.float32))
                            return float(net(z)[0])

                    tt = per_call(torch_one, one, max(args.calls // 10, 100))
                    print(f"{'  torch forward, batch 1':40s} {tt:16.1f}")


if __name__ == "__main__":
    main()
