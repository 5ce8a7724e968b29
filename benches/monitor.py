"""Online monitoring from Python: stlc's Monitor (per-sample push and push_many in chunks
of 1024) side by side with sentil's OnlineMonitor, on the same signal, one core.

    .venv/bin/python benches/monitor.py      # about 20 seconds
"""

from __future__ import annotations

import os

# One core for every tool: keep numpy's BLAS threads from spinning beside them.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import time

import numpy as np
import sentil
import stlc

FORMULAS = ["always[0,100](x > 0.1)", "eventually[0,20](x > 0.5) && historically[0,10](x < 3)"]


def task_for(formula: str) -> stlc.Task:
    return stlc.compile(
        'task m {\n env panda_gym "PandaReach-v3"\n signal x: scalar = obs.ee_pos[0]\n'
        f" spec a = {formula}\n demos {{}} reward {{}} learn {{ algo = sac, timesteps = 1000 }}\n}}"
    )


def rate(n: int, fn) -> float:
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return n / best / 1e6


def main() -> None:
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    except (AttributeError, OSError):
        pass
    rng = np.random.default_rng(0)
    x = rng.normal(0.3, 1.0, 1_000_000)
    per_sample = x[:200_000].tolist()
    print(f"{'formula':55} {'push M/s':>9} {'push_many M/s':>14} {'sentil M/s':>11}  ratios")
    for formula in FORMULAS:
        task = task_for(formula)

        def push() -> None:
            m = task.monitor()
            pf = m.push_floats
            for v in per_sample:
                pf(v)

        def push_many() -> None:
            m = task.monitor()
            xs = x.reshape(1, -1)
            for k in range(0, xs.shape[1], 1024):
                m.push_many_values(xs[:, k : k + 1024])

        def sentil_update() -> None:
            om = sentil.OnlineMonitor(formula)
            for i, v in enumerate(per_sample):
                om.update(float(i), {"x": v})

        a = rate(len(per_sample), push)
        b = rate(len(x), push_many)
        c = rate(len(per_sample), sentil_update)
        print(f"{formula:55} {a:9.2f} {b:14.1f} {c:11.2f}  push {a / c:.1f}x, push_many {b / c:.0f}x")


if __name__ == "__main__":
    main()
