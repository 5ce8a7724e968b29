"""Plots like the paper's figures (PGA statistics, spec weights, success rate and episode
length over cycles), one evaluation trajectory against the specs' thresholds
(trajectory_plot.py, in the final report), and `report.md`, which shows them.

A run writes both after every cycle (`final=False`: the cycles so far and the learning
curve, no evaluation yet), so that a reader of a long run sees them grow, and once more at
the end with the evaluation. Every file is replaced atomically (written beside and
renamed), so a reader never sees half a report or half a PNG."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from . import reward_profile
from .explain import failure_section
from .plotting import save_png
from .rundir import DamagedFile, RunDir
from .trajectory_plot import section as trajectory_section

__all__ = ["plot_cycles", "write"]


def plot_cycles(rd: RunDir, task: Any, metrics: Sequence[Mapping[str, Any]]) -> list[str]:
    """One PNG per figure in `rd.plots`; returns their names."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rd.plots.mkdir(parents=True, exist_ok=True)
    cycles = [int(m["cycle"]) for m in metrics]
    out: list[str] = []

    from matplotlib.ticker import MaxNLocator

    def save(fig: Any, name: str) -> None:
        for ax in fig.axes:
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        fig.tight_layout()
        save_png(fig, rd.plots / name)
        out.append(name)

    fig, ax = plt.subplots(figsize=(6, 3.4))
    for role, color in (("frontier", "tab:blue"), ("candidate", "tab:orange")):
        lo = [m[f"{role}_pga_min"] for m in metrics]
        mean = [m[f"{role}_pga_mean"] for m in metrics]
        hi = [m[f"{role}_pga_max"] for m in metrics]
        ax.plot(cycles, mean, marker="o", color=color, label=f"{role} mean")
        ax.fill_between(cycles, lo, hi, color=color, alpha=0.2, label=f"{role} min–max")
    ax.set_xlabel("cycle")
    ax.set_ylabel("PGA")
    ax.set_title(f"{task.name}: PGA of frontier and candidate")
    ax.legend(fontsize=8)
    save(fig, "pga.png")

    fig, ax = plt.subplots(figsize=(6, 3.4))
    for name in task.spec_names:
        ax.plot(cycles, [m[f"weight_{name}"] for m in metrics], marker="o", label=name)
    ax.set_ylim(0, 1)
    ax.set_xlabel("cycle")
    ax.set_ylabel("spec weight")
    ax.set_title(f"{task.name}: spec weights (softmax of PeGLearn node weights)")
    ax.legend(fontsize=8)
    save(fig, "weights.png")

    fig, axes = plt.subplots(1, 2, figsize=(8, 3.2))
    axes[0].plot(cycles, [100 * m["candidate_success"] for m in metrics], marker="o", label="success")
    axes[0].plot(
        cycles, [100 * m["candidate_satisfied"] for m in metrics], marker="s", label="all specs hold"
    )
    axes[0].set_ylim(-5, 105)
    axes[0].set_xlabel("cycle")
    axes[0].set_ylabel("% of candidate rollouts")
    axes[0].legend(fontsize=8)
    axes[1].plot(cycles, [m["candidate_length"] for m in metrics], marker="o", color="tab:green")
    axes[1].set_xlabel("cycle")
    axes[1].set_ylabel("episode length (steps)")
    fig.suptitle(f"{task.name}: candidate rollouts")
    save(fig, "success.png")
    profile = _last_profile(rd)
    if profile is not None and reward_profile.plot(rd.plots / "reward.png", task.name, profile):
        out.append("reward.png")
    return out


def _last_profile(rd: RunDir) -> dict[str, Any] | None:
    """The reward profile of the last finished cycle that has a readable one (runs with
    no learned reward, and runs made before profiles were written, have none). A
    damaged one is passed over: it is a figure, nothing a later cycle reads, and a run
    must not fail to write its report, and so its summary, over it."""
    for c in sorted(rd.finished_cycles(), reverse=True):
        path = rd.cycle(c) / "reward_profile.json"
        if not path.exists():
            continue
        try:
            doc = rd.read_json(path)
        except DamagedFile:
            continue
        if reward_profile.is_profile(doc):
            return dict(doc)
    return None


def write(
    rd: RunDir,
    task: Any,
    metrics: Sequence[Mapping[str, Any]],
    summary: Mapping[str, Any],
    *,
    final: bool = True,
) -> None:
    """report.md and its plots. `final=False`: the run so far, after a cycle; `summary`
    then has the run's header fields (algo, her, timesteps, cycles, wall_s, seed, curve)
    and `planned_timesteps` / `planned_cycles`, and no evaluation."""
    from . import curve as learning_curve

    plots = plot_cycles(rd, task, metrics) if metrics else []
    ev = summary.get("evaluation", {})
    points = list(summary.get("curve", []))
    last = (
        {
            "timesteps": summary["timesteps"],
            "wall_s": summary.get("train_wall_s", summary["wall_s"]),
            "success_rate": summary["success_rate"],
            "episodes": summary["episodes"],
        }
        if final
        else None
    )
    has_curve = learning_curve.plot(rd.plots / "curve.png", task.name, points, last)
    algo = f"{summary['algo'].upper()}{' + HER' if summary.get('her') else ''}"
    if final:
        size = f"{summary['timesteps']} steps in {summary['cycles']} cycles"
    else:
        size = (
            f"{summary['timesteps']} of {summary['planned_timesteps']} steps in {summary['cycles']} of "
            f"{summary['planned_cycles']} cycles so far"
        )
    lines = [
        f"# {task.name}: {summary.get('method', 'AL-STL')} run{'' if final else ' (in progress)'}",
        "",
        f"Environment `{task.env.id}` ({task.env.kind}), {algo}, {size}, {summary['wall_s']} s wall time, "
        f"seed {summary['seed']}.",
        "",
    ]
    if not final:
        lines += [
            "This report is rewritten after every cycle; the evaluation of the final policy "
            "comes when the run ends.",
        ]
    else:
        lines += _evaluation(task, summary, ev)
        # One evaluation episode against the specs' thresholds (trajectory_plot.py); only
        # in the final report, since it replays the policy (10-20 s for Door).
        lines += ["", *trajectory_section(rd, task)]
    if has_curve:
        how = [f"every {task.learn.curve_every} steps"] if points else []
        how += ["the star is the final evaluation"] if final else []
        lines += [
            "",
            "## Learning curve",
            "",
            "The deterministic policy on the evaluation seeds during training "
            f"({', '.join(how)}); `curve.csv` has the points.",
            "",
            "![curve](plots/curve.png)",
            "",
        ]
        if points:
            lines += ["| steps | wall s | success | specs hold |", "|---|---|---|---|"]
            for r in points:
                ok, hold = 100 * float(r["success_rate"]), 100 * float(r["spec_satisfaction"])
                lines.append(
                    f"| {int(r['timesteps'])} | {float(r['wall_s']):.0f} | {ok:.0f} % | {hold:.0f} % |"
                )
    lines.append("")
    # Filled when the evaluation kept its failed episodes' explanations (learn/explain.py).
    lines += failure_section(ev.get("failures", []))
    lines += _cycles(task, metrics, plots)
    text = "\n".join(lines)
    from .episode import write_atomic

    write_atomic(rd.root / "report.md", lambda f: f.write(text), mode="w")


def _which_policy(summary: Mapping[str, Any]) -> list[str]:
    fp = summary.get("final_policy") or {}
    if fp.get("rule") != "best":
        return []
    return [
        f"- policy evaluated: cycle {fp.get('cycle')}'s (`learn.final_policy = best`: the cycle "
        "whose candidate rollouts satisfied all specs most often)"
    ]


def _evaluation(task: Any, summary: Mapping[str, Any], ev: Mapping[str, Any]) -> list[str]:
    lines = [
        "## Evaluation",
        "",
        f"- success rate (the environment's criterion): **{100 * summary['success_rate']:.1f} %** over "
        f"{summary['episodes']} episodes ({len(ev.get('per_seed', []))} seeds)",
        f"- all specs hold: **{100 * summary['spec_satisfaction']:.1f} %**",
        f"- mean episode length: {ev.get('mean_length', float('nan')):.1f} steps",
        *_which_policy(summary),
        "",
        "| spec | holds | mean normalised robustness |",
        "|---|---|---|",
    ]
    for name in task.spec_names:
        holds = ev.get("spec_holds", {}).get(name, float("nan"))
        rob = ev.get("mean_robustness", {}).get(name, float("nan"))
        lines.append(f"| `{name}` | {100 * holds:.1f} % | {rob:+.3f} |")
    lines += ["", "| seed | success | specs hold | length |", "|---|---|---|---|"]
    for p in ev.get("per_seed", []):
        lines.append(
            f"| {p['seed']} | {100 * p['success_rate']:.0f} % | {100 * p['spec_satisfaction']:.0f} % "
            f"| {p['mean_length']:.1f} |"
        )
    return lines


def _cycles(task: Any, metrics: Sequence[Mapping[str, Any]], plots: Sequence[str]) -> list[str]:
    lines: list[str] = []
    lines += ["## Cycles", ""]
    for name in plots:
        lines += [f"![{name[:-4]}](plots/{name})", ""]
    if metrics:
        lines += [
            "| cycle | steps | frontier PGA min/mean/max | candidate PGA min/mean/max | success | weights |",
            "|---|---|---|---|---|---|",
        ]
        for m in metrics:
            w = ", ".join(f"{n} {m[f'weight_{n}']:.2f}" for n in task.spec_names)
            pga = " | ".join(
                " / ".join(f"{m[f'{role}_pga_{k}']:+.2f}" for k in ("min", "mean", "max"))
                for role in ("frontier", "candidate")
            )
            lines.append(
                f"| {m['cycle']} | {m['timesteps']} | {pga} | {100 * m['candidate_success']:.0f} % | {w} |"
            )
    lines += [
        "",
        "Files: `metrics.csv` (per cycle), `summary.json`, `cycles/cycle_NNN/` (reward model, policy, "
        "frontier and candidate with PGAs, PeGLearn graph), `monitor/` (one Monitor CSV per training env: "
        "`r` is the learned reward the policy was trained on, `env_return` the environment's own, logged "
        "only), `tb/` (TensorBoard: `tensorboard --logdir tb`).",
        "",
    ]
    return lines
