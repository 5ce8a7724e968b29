"""The trials of a sweep: one ordinary run directory per (variant, seed).

A trial runs `python -m stlc.learn run` in a child process (its output goes to the
trial's `run.log`), so a trial that crashes (a native library aborting) fails alone, and
a killed sweep leaves run directories that `stlc run --resume` continues. A trial is
finished iff its run directory has a summary.json of its last cycle (`finished`);
unfinished ones with a config.json are resumed, others started again.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["Trial", "finished", "run_trial", "trial_record"]


@dataclass(frozen=True)
class Trial:
    variant: str
    seed: int
    # `block.key=value` each: the sweep's --set ones, then the variant's.
    overrides: tuple[str, ...]
    run_dir: str

    @property
    def key(self) -> str:
        return f"{self.variant}/seed{self.seed}"


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def finished(run_dir: str | Path) -> bool:
    """The run left a summary.json of its last finished cycle (an AL-STL run) or of its
    one training (BC, GAIL, AIRL)."""
    root = Path(run_dir)
    summary = _read_json(root / "summary.json")
    if not isinstance(summary, dict) or "success_rate" not in summary:
        return False
    state = _read_json(root / "state.json")
    if isinstance(state, dict) and "cycle" in state:
        return bool(summary.get("cycles") == state["cycle"])
    return True


def command(trial: Trial, task_file: Path) -> list[str]:
    """The `stlc run` of a trial: a fresh run, or `--resume` of one that has set up."""
    base = [sys.executable, "-m", "stlc.learn", "run"]
    if (Path(trial.run_dir) / "config.json").is_file():
        return [*base, "--resume", trial.run_dir, "--no-progress"]
    sets = [a for o in trial.overrides for a in ("--set", o)]
    return [*base, str(task_file), "--out", trial.run_dir, "--seed", str(trial.seed), *sets, "--no-progress"]


def _die_with_parent() -> None:
    # A trial's process dies with the Ray worker that started it (a killed sweep kills its
    # workers): no orphan keeps training into a directory the resumed sweep writes.
    try:
        import ctypes

        ctypes.CDLL("libc.so.6").prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def run_trial(trial: Trial, task_file: str, cpus: int) -> dict[str, Any]:
    """Run (or resume) one trial to its end; what it returned. Runs inside a Ray task."""
    root = Path(trial.run_dir)
    root.parent.mkdir(parents=True, exist_ok=True)
    threads = str(max(1, int(cpus)))
    env = {
        **os.environ,
        "OMP_NUM_THREADS": threads,
        "MKL_NUM_THREADS": threads,
        "OPENBLAS_NUM_THREADS": threads,
    }
    cmd = command(trial, Path(task_file))
    t0 = time.time()
    log = root.parent / f"{root.name}.log"
    with open(log, "a") as f:
        f.write(f"$ {' '.join(cmd)}\n")
        f.flush()
        rc = subprocess.call(cmd, stdout=f, stderr=subprocess.STDOUT, env=env, preexec_fn=_die_with_parent)
    return {"key": trial.key, "rc": rc, "wall_s": round(time.time() - t0, 1), "log": str(log)}


def _curve(root: Path) -> list[dict[str, float]]:
    """(env steps, success) per cycle: the cycle's evaluation success where the run records
    one (`eval_success`), else its candidate rollouts' success; the final evaluation last."""
    points: list[dict[str, float]] = []
    try:
        with open(root / "metrics.csv") as f:
            for row in csv.DictReader(f):
                y = row.get("eval_success") or row.get("candidate_success")
                if y not in (None, "") and row.get("timesteps") not in (None, ""):
                    points.append({"timesteps": float(row["timesteps"]), "success": float(y)})
    except (OSError, ValueError, KeyError):
        pass
    return points


def trial_record(trial: Trial, result: dict[str, Any] | None = None) -> dict[str, Any]:
    """sweep.json's record of a trial, from what its run directory holds."""
    root = Path(trial.run_dir)
    rec: dict[str, Any] = {
        "variant": trial.variant,
        "seed": trial.seed,
        "overrides": list(trial.overrides),
        "run_dir": trial.run_dir,
        "status": "finished" if finished(root) else "unfinished",
    }
    if result is not None and result.get("rc") not in (0, None) and rec["status"] != "finished":
        rec["status"] = "failed"
        rec["rc"] = result["rc"]
        rec["log"] = result.get("log")
    s = _read_json(root / "summary.json") if rec["status"] == "finished" else None
    if isinstance(s, dict):
        rec.update(
            success_rate=s.get("success_rate"),
            spec_satisfaction=s.get("spec_satisfaction"),
            timesteps=s.get("timesteps"),
            wall_s=s.get("wall_s"),
            method=s.get("method"),
        )
        curve = _curve(root)
        if s.get("timesteps") is not None:
            curve.append(
                {"timesteps": float(s["timesteps"]), "success": float(s["success_rate"]), "final": 1.0}
            )
        rec["curve"] = curve
    return rec


def plan_trials(
    root: Path, seeds: Sequence[int], sets: Sequence[str], variants: Sequence[tuple[str, list[str]]]
) -> list[Trial]:
    return [
        Trial(name, int(s), (*sets, *overrides), str(root / "trials" / name / f"seed{s}"))
        for name, overrides in variants
        for s in seeds
    ]
