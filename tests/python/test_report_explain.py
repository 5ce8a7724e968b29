"""The report explains failed evaluation episodes in words (`stlc.learn.explain`)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import stlc
from stlc.learn import report
from stlc.learn.episode import Episode
from stlc.learn.explain import failure_records, failure_section, sentences
from stlc.learn.rundir import RunDir

TASKS = Path(__file__).resolve().parents[2] / "tasks"


def door_episode(hinge: list[float], dist: float) -> Episode:
    # The handle turned (ψ = 1 rad throughout): the `turn` spec holds in every episode here.
    t = len(hinge)
    return Episode(
        fields={
            "hinge_qpos": np.array(hinge),
            "handle_to_eef_pos": np.full((t, 3), dist),
            "handle_qpos": np.ones(t),
        },
        actions=np.zeros((t - 1, 7)),
        rewards=np.zeros(t - 1),
        success=False,
    )


def test_failed_episodes_become_sentences_in_the_report(tmp_path: Path) -> None:
    door = stlc.load(TASKS / "door.task")
    dt = door.env.sample_period
    assert dt is not None
    episodes = [
        door_episode([0.0, 0.35, 0.4], 0.05),  # both specs hold: not a failure
        door_episode([0.0, 0.1, 0.21, 0.15], 0.05),  # `open` fails at sample 2
        door_episode([0.0, 0.5, 0.5], 0.3),  # `reach` fails
    ]
    records = failure_records(door, episodes, labels=["a", "b", "c"])
    assert [r["episode"] for r in records] == ["b", "c"]
    # Strict JSON (summary.json): ±∞ would be strings.
    json.loads(json.dumps(records, allow_nan=False))
    assert sentences(records[0]) == [
        f"`open` violated: hinge reached 0.21 at t = {2 * dt:.4g} s, needs ≥ 0.3"
    ]
    (reach,) = sentences(records[1])
    assert reach.startswith("`reach` violated: norm(to_handle) came down to 0.5196 at t = 0 s, needs ≤ 0.2")
    assert failure_records(door, episodes, labels=["a", "b", "c"], limit=1) == records[:1]
    lines = failure_section(records)
    assert lines[0] == "## Why evaluation episodes failed"
    assert f"- episode b: {sentences(records[0])[0]}" in lines
    assert failure_section([]) == []

    summary = {
        "algo": "tqc",
        "her": False,
        "timesteps": 10,
        "cycles": 1,
        "wall_s": 1,
        "seed": 0,
        "success_rate": 0.0,
        "spec_satisfaction": 0.0,
        "episodes": 3,
        "evaluation": {"per_seed": [], "mean_length": 3.0, "failures": records},
    }
    rd = RunDir(tmp_path)
    report.write(rd, door, [], summary)
    text = (tmp_path / "report.md").read_text()
    assert "## Why evaluation episodes failed" in text
    assert "hinge reached 0.21" in text
    # Without recorded failures the report has no such section.
    del summary["evaluation"]["failures"]  # type: ignore[attr-defined]
    report.write(rd, door, [], summary)
    assert "Why evaluation episodes failed" not in (tmp_path / "report.md").read_text()
