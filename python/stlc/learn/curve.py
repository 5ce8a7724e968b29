"""The learning curve of a run (`learn.curve_every`): the deterministic policy's success
rate, spec satisfaction and each spec's rate of holding and mean normalised robustness
(`holds_<spec>`, `robustness_<spec>`) on the task's evaluation seeds, first for the
untrained policy and then every `curve_every` env steps,
against env steps and wall seconds.

Each point replays the same episodes (episode j of seed s: the env built with seed s, its
first reset seeded with s, as the final evaluation does), so two points differ only by
the policy. The points go to `curve.csv` in the run directory as they are taken
(atomically); a resumed run keeps those up to its checkpoint and goes on from there.
"""

from __future__ import annotations

import csv
import io
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

__all__ = ["Curve", "curve_callback", "plot"]

COLUMNS = ("timesteps", "wall_s", "success_rate", "spec_satisfaction", "episodes", "eval_s")


def columns_for(specs: Sequence[str]) -> list[str]:
    """curve.csv's columns: the shared ones, then each spec's rate of holding and mean
    normalised robustness."""
    return [*COLUMNS, *(f"holds_{s}" for s in specs), *(f"robustness_{s}" for s in specs)]


class Curve:
    """The points of one run, in `path` (curve.csv)."""

    def __init__(self, path: Path, specs: Sequence[str], rows: Sequence[dict[str, Any]] = ()) -> None:
        self.path = path
        self.columns = columns_for(specs)
        self.rows: list[dict[str, Any]] = list(rows)

    @classmethod
    def resume(cls, path: Path, specs: Sequence[str], timesteps: int) -> Curve:
        """The points of `path` taken up to `timesteps` (those after it belong to training
        that the checkpoint lost)."""
        rows: list[dict[str, Any]] = []
        columns = columns_for(specs)
        if path.is_file():
            try:
                with path.open(newline="") as f:
                    for r in csv.DictReader(f):
                        row: dict[str, Any] = {k: float(r[k]) for k in columns}
                        row["timesteps"], row["episodes"] = int(row["timesteps"]), int(row["episodes"])
                        if row["timesteps"] <= timesteps:
                            rows.append(row)
            except (ValueError, KeyError, csv.Error):
                rows = []  # a damaged curve is rebuilt from here on, never fatal
        return cls(path, specs, rows)

    def add(self, row: dict[str, Any]) -> None:
        self.rows.append(row)
        self.save()

    def save(self) -> None:
        from .episode import write_atomic

        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=self.columns, extrasaction="ignore")
        w.writeheader()
        for r in self.rows:
            w.writerow(r)
        write_atomic(self.path, lambda f: f.write(buf.getvalue()), mode="w")


def curve_callback(
    task: Any,
    curve: Curve,
    policy: Callable[[], Any],
    wall: Callable[[], float],
    envs: dict[int, Any],
    log: Callable[[str], None] | None = None,
    progress: Any = None,
) -> Any:
    """An SB3 callback adding a point to `curve` each time the step count passes a multiple
    of `learn.curve_every`. `policy()` gives the current deterministic obs -> action;
    `wall()` the run's wall seconds so far; `envs` caches one evaluation env per seed;
    `progress` (a progress.RunProgress) shows each point's evaluation as its own phase."""
    from stable_baselines3.common.callbacks import BaseCallback

    from .evaluate import evaluate

    every = int(task.learn.curve_every)
    lc = task.learn

    def point(n: int, logger: Any) -> None:
        w = wall()
        t0 = time.time()
        if progress is not None:
            progress.phase("curve evaluation", len(lc.eval_seeds) * int(lc.curve_episodes))
        ev = evaluate(
            task,
            policy(),
            lc.eval_seeds,
            lc.curve_episodes,
            envs=envs,
            explain=False,
            on_episode=None if progress is None else progress.episode_done,
        )
        if progress is not None:
            progress.phase("training")
        row = {
            "timesteps": n,
            "wall_s": round(w, 1),
            "success_rate": ev["success_rate"],
            "spec_satisfaction": ev["spec_satisfaction"],
            "episodes": ev["episodes"],
            "eval_s": round(time.time() - t0, 1),
            **{f"holds_{s}": v for s, v in ev["spec_holds"].items()},
            **{f"robustness_{s}": v for s, v in ev["mean_robustness"].items()},
        }
        curve.add(row)
        for k in ("success_rate", "spec_satisfaction"):
            logger.record(f"eval/{k}", row[k])
        if log is not None:
            each = ", ".join(f"{k} {100 * v:.0f}%" for k, v in ev["spec_holds"].items())
            log(
                f"  step {n}: success {100 * row['success_rate']:.0f}%  specs hold "
                f"{100 * row['spec_satisfaction']:.0f}% ({each})  "
                f"({row['episodes']} episodes, wall {w:.0f}s)"
            )

    class Points(BaseCallback):  # type: ignore[misc]
        def _on_training_start(self) -> None:
            # The untrained policy is the curve's first point.
            if not curve.rows and int(self.model.num_timesteps) == 0:
                point(0, self.logger)

        def _on_step(self) -> bool:
            n = int(self.model.num_timesteps)
            last = int(curve.rows[-1]["timesteps"]) if curve.rows else 0
            if n // every > last // every:
                point(n, self.logger)
            return True

    return Points()


def plot(path: Path, task_name: str, rows: Sequence[dict[str, Any]], final: dict[str, Any] | None) -> bool:
    """Success rate against env steps and against wall seconds (the final evaluation as
    its own marker). False when there is nothing to draw."""
    if not rows and final is None:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import EngFormatter

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4), sharey=True)
    for ax, x in zip(axes, ("timesteps", "wall_s")):
        xs = [float(r[x]) for r in rows]
        ax.plot(xs, [100 * float(r["success_rate"]) for r in rows], marker="o", ms=3, label="success")
        ax.plot(
            xs,
            [100 * float(r["spec_satisfaction"]) for r in rows],
            marker="s",
            ms=5,
            ls="--",
            mfc="none",
            label="all specs hold",
        )
        if final is not None:
            ax.plot(
                [float(final[x])],
                [100 * float(final["success_rate"])],
                marker="*",
                ms=12,
                ls="none",
                color="tab:red",
                label=f"final ({final['episodes']} episodes)",
            )
        ax.set_xlabel("env steps" if x == "timesteps" else "wall seconds")
        # 50k, not 50000: six-digit tick labels run into each other.
        ax.xaxis.set_major_formatter(EngFormatter(sep=""))
        ax.set_ylim(-5, 105)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("% of evaluation episodes")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{task_name}: deterministic policy on the evaluation seeds")
    fig.tight_layout()
    from .plotting import save_png

    save_png(fig, path)
    return True
