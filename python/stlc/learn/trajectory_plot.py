"""The report's figure of one evaluation trajectory against the specs' thresholds.

Each panel is one comparison of a spec (`Task.comparisons`: every `lhs <= c` / `lhs >= c`
under the spec's temporal operators, as the compiler optimised it): the left side over
the episode, the threshold, and, where the spec's explanation is decided by that
comparison, the deciding sample (a star on a vertical line). Where the environment's own
success criterion is a threshold on the same quantity (`Adapter.success_threshold`:
panda-gym's `distance_threshold`), it is drawn too. The PandaReach quick start is the
case in point: its spec `reach` asks for d ≤ 0.2 while success needs d < 0.05, so every
spec can hold at 20 % success; the figure shows d(t) between the two lines.

The episode is the evaluation's (seed = the first of `learn.eval_seeds`), replayed with
the policy `stlc enjoy` would replay: the first of its first few episodes that fails
(the environment's criterion or a spec), else its first.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .rundir import RunDir, RunDirError

__all__ = ["FIGURE", "plot", "section"]

FIGURE = "trajectory.png"
# How many of the evaluation seed's episodes are replayed to find a failed one.
LOOK_AT = 5

_SYM = {"<=": "≤", ">=": "≥", "<": "<", ">": ">"}


def _finite(a: np.ndarray) -> np.ndarray:
    out = np.asarray(a, dtype=np.float64).copy()
    out[~np.isfinite(out)] = np.nan
    return out


def _same_quantity(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and bool(np.allclose(a, b, rtol=1e-6, atol=1e-9, equal_nan=True))


def _success_line(ax: Any, success: Any) -> None:
    ax.axhline(
        success.threshold,
        color="tab:green",
        linestyle=":",
        linewidth=2.2,
        label=f"environment's success: {success.quantity} {success.op} {success.threshold:g} "
        f"({success.source})",
    )


def plot(
    path: Path,
    task: Any,
    replayed: Any,
    comparisons: Mapping[str, Sequence[Any]],
    explanations: Mapping[str, Any],
    success: Any = None,
) -> bool:
    """Draw the figure of `replayed` (an enjoy.Replay) into `path`; False when no spec
    has a comparison to draw (specs of boolean signals only)."""
    panels = [(spec, c) for spec in task.spec_names for c in comparisons.get(spec, [])]
    if not panels:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ep = replayed.episode
    x = np.arange(ep.length)
    env_q = None if success is None else np.asarray(success.of(ep.fields), dtype=np.float64)
    # The environment's threshold goes on the panel of the same quantity; when no spec
    # compares it, on a panel of its own.
    shares = env_q is not None and any(_same_quantity(env_q, _finite(c.lhs_values)) for _, c in panels)
    extra = env_q is not None and not shares
    formulas = {s["name"]: s["formula"] for s in task.to_dict().get("specs", [])}
    rows = len(panels) + int(extra)
    fig, axes = plt.subplots(rows, 1, figsize=(7.5, 2.5 * rows + 0.8), sharex=True, squeeze=False)
    for ax, (spec, c) in zip(axes[:, 0], panels):
        lhs = _finite(c.lhs_values)
        ax.plot(x, lhs, color="tab:blue", marker="o", markersize=3, linewidth=1.5, label=c.lhs)
        if np.all(np.isnan(lhs)):
            ax.text(0.5, 0.5, f"{c.lhs} is ±∞ throughout (never)", transform=ax.transAxes, ha="center")
        sym = _SYM.get(c.op, c.op)
        label = f"`{spec}` needs {c.lhs} {sym} {c.rhs}" + (" (negated)" if c.negated else "")
        if c.threshold is not None:
            ax.axhline(c.threshold, color="tab:red", linestyle="--", linewidth=1.5, label=label)
        else:
            ax.plot(
                x,
                _finite(c.rhs_values),
                color="tab:red",
                linestyle="--",
                marker="x",
                markersize=4,
                label=label,
            )
        if env_q is not None and _same_quantity(env_q, lhs):
            _success_line(ax, success)
        e = explanations.get(spec)
        if e is not None and e.cause == "predicate" and e.predicate == c.predicate and e.sample < len(x):
            verdict = "holds" if e.holds else "violated"
            ax.axvline(e.sample, color="tab:purple", linestyle="-.", linewidth=1, alpha=0.8)
            y = lhs[e.sample] if np.isfinite(lhs[e.sample]) else (c.threshold or 0.0)
            ax.plot(
                [e.sample],
                [y],
                marker="*",
                markersize=15,
                color="tab:purple",
                linestyle="none",
                label=f"decides `{spec}` ({verdict}, ρ = {e.robustness:+.3g}) at step {e.sample}",
            )
        # The first panel carries the time axis on top: its title goes above it.
        pad = 20 if ax is axes[0, 0] and task.env.sample_period else 4
        ax.set_title(f"`{spec}` = {formulas.get(spec, '')}", fontsize=9, loc="left", pad=pad)
        ax.set_ylabel(c.lhs, fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best", framealpha=0.85)
    if extra and env_q is not None:
        ax = axes[-1, 0]
        ax.plot(x, env_q, color="tab:olive", marker="s", markersize=3, linewidth=1.5, label=success.quantity)
        _success_line(ax, success)
        ax.set_title(f"the environment's success criterion ({success.source})", fontsize=9, loc="left")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    bottom = axes[-1, 0]
    bottom.set_xlabel("env step")
    period = task.env.sample_period
    if period:
        top = axes[0, 0].secondary_xaxis("top", functions=(lambda k: k * period, lambda t: t / period))
        top.set_xlabel("time (s)", fontsize=8)
    ok = "yes" if ep.success else "no"
    fig.suptitle(
        f"{task.name}: evaluation seed {replayed.seed}, episode {replayed.index} (success {ok})", fontsize=10
    )
    fig.tight_layout()
    from .plotting import save_png  # atomic, like every plot of the run

    path.parent.mkdir(parents=True, exist_ok=True)
    save_png(fig, path)
    return True


def _fails(r: Any) -> bool:
    return not r.episode.success or not r.all_hold


def _pick(task: Any, act: Any, seed: int, env: Any) -> tuple[Any, int]:
    """The first of the seed's first episodes that fails, else the first; and how many
    were looked at."""
    from .enjoy import replay

    n = max(1, min(LOOK_AT, int(task.learn.eval_episodes)))
    rs = replay(task, act, seed, n, env)
    return next((r for r in rs if _fails(r)), rs[0]), n


def section(rd: RunDir, task: Any) -> list[str]:
    """Draw `plots/trajectory.png` for the run in `rd` and return the report's section
    about it (markdown lines). When it cannot be drawn (no policy yet, a damaged file, a
    missing package) the section says why, and so does stderr."""
    from ..envs import make as make_env
    from . import saved_policy
    from .evaluate import env_seed

    head = ["## One evaluation trajectory", ""]
    try:
        # The run's own final report: final/ is written, summary.json comes after it.
        saved = saved_policy.load(rd.root, task=task, finishing=True)
        seeds = list(task.learn.eval_seeds)
        seed = int(seeds[0]) if seeds else 0
        env: Any = make_env(task, seed=env_seed(seed))
        try:
            r, looked = _pick(task, saved.act, seed, env)
            success = env.adapter.success_threshold(env)
        finally:
            env.close()
        from .episode import signals_of

        signals = signals_of(task, r.episode)
        comparisons = task.comparisons(signals)
        explanations = task.explain(signals)
        drawn = plot(rd.plots / FIGURE, task, r, comparisons, explanations, success)
    except (RunDirError, OSError, ValueError, ModuleNotFoundError) as e:
        why = " ".join(str(e).split()) or type(e).__name__
        print(f"warning: the report's trajectory figure is not drawn: {why}", file=sys.stderr)
        return [*head, f"Not drawn: {why}."]
    which = (
        f"the first of its first {looked} episodes that fails"
        if _fails(r)
        else f"none of its first {looked} episodes fails"
    )
    verdicts = ", ".join(
        f"`{n}` {'holds' if v >= 0 else 'violated'} (ρ = {v:+.3g})" for n, v in r.robustness.items()
    )
    lines = [
        *head,
        f"Evaluation seed {seed}, episode {r.index}, replayed with {saved.source} "
        f"({which}; "
        f"`stlc enjoy {rd.root} --seed {seed}` replays them): {r.steps} steps, success "
        f"**{'yes' if r.episode.success else 'no'}**; {verdicts}.",
        "",
    ]
    if drawn:
        lines += [
            f"![trajectory](plots/{FIGURE})",
            "",
            "Each panel is one comparison of a spec: the signal (blue, circles) against the spec's "
            "threshold (red, dashed)"
            + (
                f", and the environment's own success threshold (green, dotted: {success.quantity} "
                f"{success.op} {success.threshold:g}, `{success.source}`)"
                if success is not None
                else ""
            )
            + "; the star on the dash-dotted line is the step that decides the spec (its explanation).",
            "",
        ]
    else:
        lines += ["No spec compares a signal with a threshold (boolean signals only): nothing to plot.", ""]
    return lines + [f"- {e.sentence()}" for e in explanations.values()]
