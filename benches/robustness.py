"""Offline robustness speed: stlc vs sentil 0.3.1 vs RTAMT 0.4.10, in one process, on
the same signals, pinned to one core. Prints throughput (samples/s) and ratios, checks
that the three tools agree at t = 0, and writes docs/performance.json + a plot.

    make bench-robustness        # about 10 seconds on a 2-core laptop VM
    .venv/bin/python benches/robustness.py --quick   # smaller sizes, about 1 minute
"""

from __future__ import annotations

import os

# One core for every tool: keep numpy's BLAS threads from spinning beside them.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
import rtamt
import sentil
import stlc

FORMULAS = {
    "a": "always[0,100](x > 0.1)",
    "b": "eventually[0,50](always[0,20](x < y))",
    "c": "(x > 0) until[0,100] (y > 0.5)",
    "d": "always(eventually[0,10](x > 0.2))",
}
# RTAMT is O(N·w) per window (O(N·w²) for until): beyond these sizes one run takes
# minutes, so it is measured up to here and the ratio is taken at the largest size.
RTAMT_MAX = {"a": 100_000, "b": 30_000, "c": 3_000, "d": 100_000}


def best_time(fn, min_time: float = 0.3, max_runs: int = 20) -> float:
    """Best wall time of repeated runs (at least one, until min_time has passed)."""
    best = math.inf
    spent = 0.0
    runs = 0
    while runs < 1 or (spent < min_time and runs < max_runs):
        t0 = time.perf_counter()
        fn()
        dt = time.perf_counter() - t0
        best = min(best, dt)
        spent += dt
        runs += 1
    return best


def rtamt_signal(src: str, x: np.ndarray, y: np.ndarray) -> list[float]:
    spec = rtamt.StlDiscreteTimeSpecification()
    spec.declare_var("x", "float")
    spec.declare_var("y", "float")
    spec.spec = src
    spec.parse()
    data = {"time": list(range(len(x))), "x": x.tolist(), "y": y.tolist()}
    return [v for _, v in spec.evaluate(data)]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="N up to 1e5, fewer repeats")
    ap.add_argument("--out", default="docs/performance.json")
    args = ap.parse_args()
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    except (AttributeError, OSError):
        pass
    sizes = [1_000, 10_000, 100_000] if args.quick else [1_000, 10_000, 100_000, 1_000_000]
    rng = np.random.default_rng(7)
    results: list[dict] = []
    print(f"stlc {stlc.__version__}, sentil {sentil.__version__}, rtamt 0.4.10; one core\n")
    print(
        f"{'':2} {'N':>9} {'stlc M/s':>10} {'sentil M/s':>11} {'rtamt M/s':>10}"
        f" {'vs sentil':>10} {'vs rtamt':>10}  rho(0) agrees"
    )
    for key, src in FORMULAS.items():
        for n in sizes:
            x = rng.normal(0.3, 1.0, n)
            y = rng.normal(0.5, 1.0, n)
            sig = {"x": x, "y": y}
            t_stlc = best_time(lambda: stlc.robustness_signal(src, sig))
            ours = stlc.robustness_signal(src, sig)
            trace = sentil.Trace(np.arange(n, dtype=float), sig)
            mon = sentil.Monitor(src)
            t_sentil = best_time(lambda: mon.robustness_signal(trace))
            theirs = mon.robustness_signal(trace)
            row = {"formula": key, "src": src, "n": n, "stlc_s": t_stlc, "sentil_s": t_sentil}
            agree = [math.isclose(ours[0], theirs[0], abs_tol=1e-9)]
            if n <= RTAMT_MAX[key]:
                t_rtamt = best_time(lambda: rtamt_signal(src, x, y), min_time=0.0, max_runs=1)
                row["rtamt_s"] = t_rtamt
                agree.append(math.isclose(ours[0], rtamt_signal(src, x[:n], y[:n])[0], abs_tol=1e-9))
            results.append(row)
            mps = lambda t: n / t / 1e6  # noqa: E731
            rt = f"{mps(row['rtamt_s']):10.3f}" if "rtamt_s" in row else f"{'-':>10}"
            vs_rt = f"{row['rtamt_s'] / t_stlc:9.0f}x" if "rtamt_s" in row else f"{'-':>10}"
            print(
                f"{key:2} {n:9d} {mps(t_stlc):10.1f} {mps(t_sentil):11.1f} {rt} "
                f"{t_sentil / t_stlc:9.1f}x {vs_rt}  {all(agree)}"
            )
    print("\nwindow width (always[0,w](x > 0.1), N = 1e5 or 1e6): samples/s should stay flat")
    n = sizes[-1]
    x = rng.normal(0.3, 1.0, n)
    widths = []
    for w in [10, 100, 1_000, 10_000]:
        src = f"always[0,{w}](x > 0.1)"
        t_stlc = best_time(lambda: stlc.robustness_signal(src, {"x": x}))
        trace = sentil.Trace(np.arange(n, dtype=float), {"x": x})
        mon = sentil.Monitor(src)
        t_sentil = best_time(lambda: mon.robustness_signal(trace))
        widths.append({"w": w, "n": n, "stlc_s": t_stlc, "sentil_s": t_sentil})
        print(f"  w = {w:6d}: stlc {n / t_stlc / 1e6:8.1f} M/s   sentil {n / t_sentil / 1e6:8.1f} M/s")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"sizes": results, "widths": widths}, indent=1))
    plot(results, widths, out.with_suffix(".png"))
    print(f"\nwrote {out} and {out.with_suffix('.png')}")


def plot(results: list[dict], widths: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 5, figsize=(20, 4))
    for ax, key in zip(axes[:4], FORMULAS):
        rows = [r for r in results if r["formula"] == key]
        for tool, style in [("stlc", "o-"), ("sentil", "s--"), ("rtamt", "^:")]:
            pts = [(r["n"], r["n"] / r[f"{tool}_s"]) for r in rows if f"{tool}_s" in r]
            if pts:
                ax.loglog(*zip(*pts), style, label=tool)
        ax.set_title(f"({key}) {FORMULAS[key]}", fontsize=8)
        ax.set_xlabel("N (samples)")
        ax.set_ylabel("samples / s")
        ax.legend()
    ax = axes[4]
    for tool, style in [("stlc", "o-"), ("sentil", "s--")]:
        ax.loglog([w["w"] for w in widths], [w["n"] / w[f"{tool}_s"] for w in widths], style, label=tool)
    ax.set_title("always[0,w](x > 0.1): window width", fontsize=8)
    ax.set_xlabel("w (samples)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=90)


if __name__ == "__main__":
    main()
