"""Plots like the paper's figures (PGA statistics, spec weights, success rate and episode
length over cycles), one evaluation trajectory against the specs' thresholds
(trajectory_plot.py), and `report.md`, which shows them."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from .explain import failure_section
from .rundir import RunDir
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
        fig.savefig(rd.plots / name, dpi=110)
        plt.close(fig)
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
    return out


def write(rd: RunDir, task: Any, metrics: Sequence[Mapping[str, Any]], summary: Mapping[str, Any]) -> None:
    from . import curve as learning_curve

    plots = plot_cycles(rd, task, metrics) if metrics else []
    ev = summary.get("evaluation", {})
    points = list(summary.get("curve", []))
    final = {
        "timesteps": summary["timesteps"],
        "wall_s": summary.get("train_wall_s", summary["wall_s"]),
        "success_rate": summary["success_rate"],
        "episodes": summary["episodes"],
    }
    has_curve = learning_curve.plot(rd.plots / "curve.png", task.name, points, final)
    lines = [
        f"# {task.name}: {summary.get('method', 'AL-STL')} run",
        "",
        f"Environment `{task.env.id}` ({task.env.kind}), {summary['algo'].upper()}"
        f"{' + HER' if summary.get('her') else ''}, {summary['timesteps']} steps in "
        f"{summary['cycles']} cycles, {summary['wall_s']} s wall time, seed {summary['seed']}.",
        "",
        "## Evaluation",
        "",
        f"- success rate (the environment's criterion): **{100 * summary['success_rate']:.1f} %** over "
        f"{summary['episodes']} episodes ({len(ev.get('per_seed', []))} seeds)",
        f"- all specs hold: **{100 * summary['spec_satisfaction']:.1f} %**",
        f"- mean episode length: {ev.get('mean_length', float('nan')):.1f} steps",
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
    # One evaluation episode against the specs' thresholds (trajectory_plot.py).
    lines += ["", *trajectory_section(rd, task)]
    if has_curve:
        lines += [
            "",
            "## Learning curve",
            "",
            "The deterministic policy on the evaluation seeds during training "
            f"({'every ' + str(task.learn.curve_every) + ' steps, ' if points else ''}the star is the final "
            "evaluation); `curve.csv` has the points.",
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
        "frontier and candidate with PGAs, PeGLearn graph), `tb/` (TensorBoard: `tensorboard --logdir tb`).",
        "",
    ]
    text = "\n".join(lines)
    from .episode import write_atomic

    write_atomic(rd.root / "report.md", lambda f: f.write(text), mode="w")
