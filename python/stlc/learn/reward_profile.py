"""What the learned reward says along each of its features: `reward_profile.json` of every
cycle and `plots/reward.png` of the last one.

A reward model fitted on five demonstrations can contradict the specs it was inferred
from, and nothing else in a run shows it: Pick-and-Place's GP over d = ‖cube − target‖
rewarded the cube's starting distance above every distance on the way to the target,
because the demonstrations sit still at their starting d for most of their length while
their targets ramp up with time, and the one failed demonstration sat at d ≈ 0.1 while
its targets ramped down (docs/results.md, "Why the cube does not move"). The profile is
the model's prediction along one feature with the others held at the demonstrated
states' median (a slice, not an average over them), next to the targets that the
inference gave those states, so a reader sees at once where the reward points.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["is_profile", "plot", "profile", "satisfied_rows"]

GRID = 65  # points along each feature
MAX_STATES = 1500  # states drawn in the scatter (a Door pool has ~5 000)
MAX_PANELS = 8  # raw-input models can have dozens of features; the first eight are drawn


def profile(model: Any, feat: Any, data: Any, satisfied_rows: np.ndarray, cycle: int) -> dict[str, Any]:
    """The profile of `model` (fitted on `feat(data.X)`) on the states of `data`.

    `satisfied_rows[i]`: whether row i of `data` belongs to an episode that satisfied
    every spec. Returns plain lists, ready for JSON."""
    states = np.asarray(data.from_state, dtype=bool)
    F = np.asarray(feat(data.X[states]), dtype=np.float64)
    y = np.asarray(data.y[states], dtype=np.float64)
    sat = np.asarray(satisfied_rows, dtype=bool)[states]
    names = feat.column_names()
    base = np.median(F, axis=0)
    panels = []
    for j in range(min(F.shape[1], MAX_PANELS)):
        lo, hi = float(F[:, j].min()), float(F[:, j].max())
        pad = 0.1 * (hi - lo) if hi > lo else max(abs(lo), 1.0) * 0.1
        grid = np.linspace(lo - pad, hi + pad, GRID)
        Q = np.repeat(base[None, :], GRID, axis=0)
        Q[:, j] = grid
        panels.append(
            {
                "feature": names[j],
                "grid": grid.tolist(),
                "reward": np.asarray(model.predict(Q), dtype=np.float64).tolist(),
            }
        )
    keep = np.arange(len(y))
    if len(keep) > MAX_STATES:  # evenly spaced, so every episode keeps its share
        keep = np.linspace(0, len(y) - 1, MAX_STATES).round().astype(np.int64)
    return {
        "cycle": int(cycle),
        "features": names,
        "median": base.tolist(),
        "panels": panels,
        "states": {
            "features": F[keep, : len(panels)].tolist(),
            "target": y[keep].tolist(),
            "satisfied": sat[keep].tolist(),
        },
    }


def is_profile(doc: Any) -> bool:
    """Whether `doc` (read back from a `reward_profile.json`) has the shape `plot` needs."""
    try:
        panels, st = doc["panels"], doc["states"]
        n = len(st["target"])
        rows = np.asarray(st["features"], dtype=np.float64).reshape(n, -1)
        ok = len(st["satisfied"]) == n and isinstance(doc["cycle"], int)
        for p in panels:
            ok = ok and len(p["grid"]) == len(p["reward"]) and isinstance(p["feature"], str)
        return bool(ok and (n == 0 or rows.shape[1] >= len(panels)))
    except (KeyError, TypeError, ValueError):
        return False


def satisfied_rows(data: Any) -> np.ndarray:
    """Per row of `data`: whether its episode satisfied every spec."""
    out = np.zeros(len(data.y), dtype=bool)
    for e in data.episodes:
        out[e.rows] = e.satisfied
    return out


def plot(path: str | Path, task_name: str, prof: Mapping[str, Any]) -> bool:
    """plots/reward.png from a profile; False when it has no panel."""
    panels: Sequence[Mapping[str, Any]] = prof.get("panels", [])
    if not panels:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .plotting import save_png

    n = len(panels)
    cols = min(n, 4)
    rows = (n + cols - 1) // cols
    # At least 5 inches wide, so that the two-line title fits above a single panel.
    fig, axes = plt.subplots(rows, cols, figsize=(max(3.4 * cols, 5.0), 2.9 * rows), squeeze=False)
    st = prof["states"]
    F = np.asarray(st["features"], dtype=np.float64).reshape(len(st["target"]), -1)
    y = np.asarray(st["target"], dtype=np.float64)
    sat = np.asarray(st["satisfied"], dtype=bool)
    for j, p in enumerate(panels):
        ax = axes[j // cols][j % cols]
        for mask, color, label in ((sat, "tab:green", "satisfying"), (~sat, "tab:red", "violating")):
            if mask.any():
                ax.scatter(F[mask, j], y[mask], s=6, alpha=0.35, color=color, label=f"targets, {label}")
        ax.plot(p["grid"], p["reward"], color="black", lw=1.6, label="learned reward")
        ax.set_xlabel(p["feature"])
        ax.axhline(0.0, color="grey", lw=0.6, ls=":")
        if j % cols == 0:
            ax.set_ylabel("reward")
    for k in range(n, rows * cols):
        axes[k // cols][k % cols].axis("off")
    axes[0][0].legend(fontsize=7, loc="best")
    fig.suptitle(
        f"{task_name}: learned reward of cycle {prof['cycle']}\nalong each feature "
        "(others at the states' median)",
        fontsize=9,
    )
    fig.tight_layout()
    save_png(fig, Path(path))
    return True
