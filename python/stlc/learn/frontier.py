"""Scoring a set of episodes against the task's specs: normalised robustness, PGA,
PeGLearn's global graph and spec weights, and Algorithm 1's frontier update."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import peglearn, pga, update_frontier
from .episode import Episode, save_episodes, signals_of

__all__ = ["Scores", "save_scored", "score", "update"]


@dataclass
class Scores:
    """The specs' view of a set of episodes."""

    raw: np.ndarray  # (episodes, specs) ρ(φ, τ, 0)
    normalized: np.ndarray  # (episodes, specs) ρ̃ in [−Δ, Δ]
    pga: np.ndarray  # (episodes,)
    success: np.ndarray  # (episodes,) bool, the environment's criterion
    lengths: np.ndarray  # (episodes,) samples

    @property
    def satisfied(self) -> np.ndarray:
        """Episodes where every spec holds (ρ ≥ 0)."""
        return np.all(self.raw >= 0, axis=1)

    def stats(self) -> dict[str, float]:
        p = self.pga
        return {"min": float(p.min()), "mean": float(p.mean()), "max": float(p.max())}


def score(task: Any, episodes: Sequence[Episode]) -> Scores:
    if not episodes:
        raise ValueError("no episodes to score")
    raw = np.stack([np.asarray(task.robustness(signals_of(task, ep)), dtype=np.float64) for ep in episodes])
    norm = np.stack([np.asarray(task.normalize(r), dtype=np.float64) for r in raw])
    lam = float(task.learn.pga_lambda)
    return Scores(
        raw=raw,
        normalized=norm,
        pga=np.array([pga([float(v) for v in row], lam) for row in norm]),
        success=np.array([bool(ep.success) for ep in episodes]),
        lengths=np.array([ep.length for ep in episodes]),
    )


def spec_graph(task: Any, scores: Scores) -> dict[str, Any]:
    """PeGLearn over the episodes: the global graph, node weights, softmax spec weights and
    each episode's cumulative fitness (JSON-able)."""
    r = peglearn([[float(v) for v in row] for row in scores.normalized], float(task.learn.tolerance))
    names = list(task.spec_names)
    return {
        "specs": names,
        "edges": [{"from": names[a], "to": names[b], "weight": float(w)} for a, b, w in r["edges"]],
        "node_weights": [float(w) for w in r["node_weights"]],
        "spec_weights": [float(w) for w in r["spec_weights"]],
        "fitness": [float(f) for f in r["fitness"]],
    }


def update(
    task: Any, frontier: list[Episode], f_scores: Scores, candidate: list[Episode], c_scores: Scores
) -> tuple[list[Episode], dict[str, Any]]:
    """Algorithm 1's `Update(F, C)` with the task's strategy and sizes."""
    lc = task.learn
    u = dict(
        update_frontier(
            [float(p) for p in f_scores.pga],
            [float(p) for p in c_scores.pga],
            str(lc.frontier),
            int(lc.frontier_size),
            float(lc.convergence),
        )
    )
    pool = [*frontier, *candidate]
    return [pool[i] for i in u["selected"]], u


def save_scored(path: Any, task: Any, episodes: Sequence[Episode], s: Scores, extra: dict[str, Any]) -> None:
    """Save a scored set (frontier, candidates, demonstrations) with each episode's
    robustness, normalised robustness and PGA in its `meta`, and `extra` in the
    provenance."""
    for ep, raw, norm, p in zip(episodes, s.raw, s.normalized, s.pga):
        ep.meta = {
            **ep.meta,
            "robustness": dict(zip(task.spec_names, raw.tolist())),
            "normalized": dict(zip(task.spec_names, norm.tolist())),
            "pga": float(p),
        }
    save_episodes(path, episodes, {"task": task.name, **extra})
