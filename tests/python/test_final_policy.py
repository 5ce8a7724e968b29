"""`learn.final_policy`: the last policy (the paper's algorithm) or the best cycle's, chosen
by the candidate rollouts' spec satisfaction, never by the evaluation seeds."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
TASKS = ROOT / "tasks"
STLC = Path(sys.executable).with_name("stlc")


class _Task:
    class learn:  # noqa: N801 - the attribute path the code reads
        final_policy = "best"


def row(cycle: int, satisfied: float, pga: float) -> dict[str, Any]:
    return {"cycle": cycle, "candidate_satisfied": satisfied, "candidate_pga_mean": pga}


def test_the_best_cycle_is_by_satisfaction_then_pga_then_the_later() -> None:
    from stlc.learn.alstl import chosen_cycle

    rows = [row(1, 0.2, 3.0), row(2, 0.8, -1.0), row(3, 0.8, 0.5), row(4, 0.4, 9.0)]
    assert chosen_cycle(_Task, rows) == 3
    assert chosen_cycle(_Task, [row(1, 0.6, 1.0), row(2, 0.6, 1.0)]) == 2
    assert chosen_cycle(_Task, [row(1, 0.0, float("nan")), row(2, 0.0, -4.0)]) == 2
    assert chosen_cycle(_Task, []) is None

    class Last:
        class learn:  # noqa: N801
            final_policy = "last"

    assert chosen_cycle(Last, rows) is None


def test_final_policy_best_evaluates_and_keeps_that_cycles_policy(tmp_path: Path) -> None:
    out = tmp_path / "run"
    cmd = [
        str(STLC), "run", str(TASKS / "frozenlake4x4.task"), "--out", str(out), "--no-progress",
        "--set", "learn.timesteps=1500", "--set", "learn.cycles=3", "--set", "learn.final_policy=best",
        "--set", "learn.eval_seeds=[0]", "--set", "learn.eval_episodes=5",
    ]  # fmt: skip
    env = {**os.environ, "STLC_PYTHON": sys.executable}
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 0, p.stderr
    s = json.loads((out / "summary.json").read_text())
    with open(out / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    want = max(
        rows, key=lambda r: (float(r["candidate_satisfied"]), float(r["candidate_pga_mean"]), int(r["cycle"]))
    )
    chosen = int(want["cycle"])
    assert s["final_policy"] == {"rule": "best", "cycle": chosen}
    final = out / "final" / "policy.zip"
    if chosen != 3:
        assert f"final policy: cycle {chosen}'s" in p.stdout + p.stderr
        assert final.read_bytes() == (out / "cycles" / f"cycle_{chosen:03d}" / "policy.zip").read_bytes()
    report = (out / "report.md").read_text()
    assert f"policy evaluated: cycle {chosen}'s" in report
    # The report's trajectory replays that policy too, not the last cycle's (the report
    # is written after final/ and before summary.json).
    assert "replayed with the final policy" in report and "replayed with the policy of cycle" not in report
    # `stlc enjoy` replays what final/ holds: the policy that was evaluated.
    e = subprocess.run(
        [str(STLC), "enjoy", str(out), "--episodes", "5", "--seed", "0"],
        capture_output=True, text=True, env=env, timeout=300,
    )  # fmt: skip
    assert e.returncode == 0, e.stderr
    (seed0,) = s["evaluation"]["per_seed"]
    assert f"success {round(5 * seed0['success_rate'])}/5" in e.stdout


@pytest.mark.parametrize("value", ["last", "best"])
def test_final_policy_is_a_setting_like_any_other(value: str) -> None:
    import stlc

    t = stlc.load(TASKS / "door.task", overrides=[f"learn.final_policy={value}"])
    assert t.learn.final_policy == value
    assert stlc.load(TASKS / "panda_reach.task").learn.final_policy == "last"
    with pytest.raises(stlc.CompileError) as e:
        stlc.load(TASKS / "door.task", overrides=["learn.final_policy=first"])
    assert "final_policy" in str(e.value)
