"""sweep.json and sweep.md of a sweep directory, rebuilt from its run directories (so a
resumed or partly failed sweep always reports what is on disk).

`python -m stlc.learn.sweep_report DIR...` rebuilds them without running anything."""

from __future__ import annotations

import json
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .stats import t_interval
from .trials import Trial, trial_record

__all__ = ["summarize", "write"]

FORMAT = "stlc-sweep-results/1"


def summarize(records: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per variant, in the order first seen: n finished seeds, mean and 95 % t-interval of
    success and of spec satisfaction, mean env steps and wall time."""
    order: list[str] = []
    for r in records:
        if r["variant"] not in order:
            order.append(r["variant"])
    out = []
    for v in order:
        rs = [r for r in records if r["variant"] == v]
        ok = [r for r in rs if r["status"] == "finished"]
        succ = t_interval([float(r["success_rate"]) for r in ok])
        spec = t_interval([float(r["spec_satisfaction"]) for r in ok])
        out.append(
            {
                "variant": v,
                "method": next((r.get("method") for r in ok if r.get("method")), None),
                "overrides": rs[0]["overrides"] if rs else [],
                "trials": len(rs),
                **succ.as_dict(),
                "spec_satisfaction": spec.as_dict(),
                "timesteps": float(np.mean([r["timesteps"] for r in ok])) if ok else None,
                "wall_s": float(np.mean([r["wall_s"] for r in ok])) if ok else None,
            }
        )
    return out


def _curves(
    records: Sequence[Mapping[str, Any]], variant: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Mean and t-band of success against env steps over the finished seeds of a
    variant, on the points all of them share (the k-th point of every seed)."""
    curves = [r["curve"] for r in records if r["variant"] == variant and r.get("curve")]
    if not curves:
        return None
    k = min(len(c) for c in curves)
    xs, mean, lo, hi = [], [], [], []
    for i in range(k):
        xs.append(float(np.mean([c[i]["timesteps"] for c in curves])))
        iv = t_interval([c[i]["success"] for c in curves])
        mean.append(iv.mean)
        lo.append(iv.low if iv.low is not None else iv.mean)
        hi.append(iv.high if iv.high is not None else iv.mean)
    return np.array(xs), np.array(mean), np.vstack([lo, hi])


def _plot(root: Path, name: str, records: Sequence[Mapping[str, Any]], variants: Sequence[str]) -> str | None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    drawn = False
    for v in variants:
        c = _curves(records, v)
        if c is None:
            continue
        xs, mean, band = c
        (line,) = ax.plot(xs, 100 * mean, marker="o", ms=3, label=v)
        ax.fill_between(xs, 100 * band[0], 100 * band[1], color=line.get_color(), alpha=0.2)
        drawn = True
    if not drawn:
        plt.close(fig)
        return None
    ax.set_xlabel("environment steps")
    ax.set_ylabel("success (%)")
    ax.set_ylim(-3, 103)
    ax.set_title(f"{name}: success against env steps (mean, 95 % t-band over seeds)")
    ax.title.set_fontsize(9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    file = "sweep_success.png"
    fig.savefig(root / file, dpi=110)
    plt.close(fig)
    return file


def _pct(x: float | None) -> str:
    return "–" if x is None or x != x else f"{100 * x:.0f}"


def markdown(name: str, doc: Mapping[str, Any], plot: str | None) -> str:
    lines = [
        f"# Sweep: {name}",
        "",
        f"{len(doc['trials'])} trials ({len(doc['seeds'])} seeds × {len(doc['variants'])} variants). "
        "Success: the environment's criterion on the evaluation protocol (evaluate.py), per seed; "
        "mean and 95 % Student-t interval over seeds (stats.py).",
        "",
        "| variant | method | n | success % (95 % CI) | specs hold % | env steps | wall s | settings |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for v in doc["variants"]:
        ci = f" ({_pct(v['ci95_low'])}–{_pct(v['ci95_high'])})" if v["ci95_low"] is not None else ""
        steps = "–" if v["timesteps"] is None else f"{v['timesteps']:.0f}"
        wall = "–" if v["wall_s"] is None else f"{v['wall_s']:.0f}"
        sets = ", ".join(f"`{o}`" for o in v["overrides"]) or "(the task as it is)"
        lines.append(
            f"| {v['variant']} | {v['method'] or '–'} | {v['n']}/{v['trials']} | {_pct(v['mean'])}{ci} "
            f"| {_pct(v['spec_satisfaction']['mean'])} | {steps} | {wall} | {sets} |"
        )
    if plot:
        lines += ["", f"![success against env steps]({plot})"]
    bad = [t for t in doc["trials"] if t["status"] != "finished"]
    if bad:
        lines += [
            "",
            "Not finished: " + ", ".join(f"{t['variant']} seed {t['seed']} ({t['status']})" for t in bad),
        ]
    lines += ["", "Per trial: `sweep.json`; each run directory under `trials/` has its own report.md.", ""]
    return "\n".join(lines)


def write(
    root: Path, name: str, trials: Sequence[Trial], results: Mapping[str, Mapping[str, Any]]
) -> dict[str, Any]:
    from .episode import write_atomic

    records = [trial_record(t, dict(results[t.key]) if t.key in results else None) for t in trials]
    variants = summarize(records)
    seeds = sorted({t.seed for t in trials})
    doc = {"format": FORMAT, "task": name, "seeds": seeds, "variants": variants, "trials": records}
    write_atomic(root / "sweep.json", lambda f: f.write(json.dumps(doc, indent=2) + "\n"), mode="w")
    plot = _plot(root, name, records, [v["variant"] for v in variants])
    text = markdown(name, doc, plot)
    write_atomic(root / "sweep.md", lambda f: f.write(text), mode="w")
    return doc


def rebuild(root: Path) -> dict[str, Any]:
    """sweep.json / sweep.md of an existing sweep directory from its plan and run dirs."""
    from .trials import plan_trials

    plan = json.loads((root / "plan.json").read_text())
    variants = [(v["name"], list(v["overrides"])) for v in plan["variants"]]
    trials = plan_trials(root, plan["seeds"], plan["set"], variants)
    return write(root, root.name, trials, {})


if __name__ == "__main__":
    for d in sys.argv[1:]:
        rebuild(Path(d))
        print(f"{d}/sweep.json, sweep.md")
