"""`stlc enjoy RUN`: replaying a run's policy with the spec verdicts of each episode and a
video, and the report's figure of one evaluation trajectory against the specs' thresholds.

Real runs, kept tiny: FrozenLake 4x4 (A2C, 3000 steps in 2 cycles) and PandaReach (SAC +
HER, 100 steps, episodes cut to 8 steps so that rendering them takes a second)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import stlc
from PIL import Image
from stlc.learn.__main__ import main
from stlc.learn.enjoy import replay
from stlc.learn.evaluate import env_seed
from stlc.learn.saved_policy import load as load_policy
from test_run_recovery import LAKE, REACH, read, sets

ROOT = Path(__file__).resolve().parents[2]

LAKE_RUN = ["learn.timesteps=3000", "learn.cycles=2", "learn.eval_episodes=2", "learn.eval_seeds=[0]"]
REACH_RUN = [
    "learn.timesteps=100",
    "learn.cycles=1",
    "learn.learning_starts=50",
    "learn.replay_size=1000",
    "learn.batch=32",
    "learn.eval_episodes=1",
    "learn.eval_seeds=[0]",
    "learn.candidate_size=1",
    "env.max_episode_steps=8",
]

NUM = r"[+-](?:[0-9.e+-]+|inf)"
EPISODE = re.compile(
    r"^episode (\d+)/(\d+) \(seed (\d+), episode (\d+)\): (\d+) steps, success (yes|no); (.*)$"
)
SPEC = re.compile(rf"^(\w+) (holds|violated) \(ρ = ({NUM})\)$")
SUMMARY = re.compile(
    r"^summary: (\d+) episodes?, success (\d+)/(\d+) \([0-9.]+ %\), all specs hold (\d+)/(\d+) "
    r"\([0-9.]+ %\); holds: (.*); mean length ([0-9.]+) steps$"
)


@pytest.fixture(scope="module")
def lake_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("enjoy-lake") / "run"
    assert (
        main(
            [
                "run",
                str(LAKE),
                *sets(["learn.candidate_size=1", *LAKE_RUN]),
                "--out",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    return out


def enjoy(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    rc = main(["enjoy", *args])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def parse(out: str) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The episode lines (each with the `why:` lines under it) and the summary line."""
    episodes: list[dict[str, Any]] = []
    summary: dict[str, Any] = {}
    for line in out.splitlines():
        m = EPISODE.match(line)
        if m:
            specs = {}
            for part in m.group(7).split(", "):
                s = SPEC.match(part)
                assert s, part
                specs[s.group(1)] = (s.group(2) == "holds", float(s.group(3)))
            episodes.append(
                {
                    "index": int(m.group(1)),
                    "of": int(m.group(2)),
                    "seed": int(m.group(3)),
                    "steps": int(m.group(5)),
                    "success": m.group(6) == "yes",
                    "specs": specs,
                    "why": [],
                }
            )
        elif line.startswith("  why: "):
            episodes[-1]["why"].append(line[len("  why: ") :])
        elif line.startswith("summary: "):
            s = SUMMARY.match(line)
            assert s, line
            holds = dict(p.split(" ") for p in s.group(6).split(", "))
            summary = {
                "episodes": int(s.group(1)),
                "success": int(s.group(2)),
                "hold": int(s.group(4)),
                "holds": {k: int(v.split("/")[0]) for k, v in holds.items()},
                "length": float(s.group(7)),
            }
    return episodes, summary


def check_consistent(episodes: list[dict[str, Any]], summary: dict[str, Any], names: list[str]) -> None:
    """The summary counts what the episode lines say; a violated spec has its why line."""
    assert summary["episodes"] == len(episodes)
    assert summary["success"] == sum(e["success"] for e in episodes)
    assert summary["hold"] == sum(all(h for h, _ in e["specs"].values()) for e in episodes)
    assert summary["holds"] == {n: sum(e["specs"][n][0] for e in episodes) for n in names}
    assert summary["length"] == pytest.approx(np.mean([e["steps"] for e in episodes]), abs=0.05)
    for e in episodes:
        assert list(e["specs"]) == names
        assert all((rho >= 0) == holds for holds, rho in e["specs"].values())
        violated = [n for n, (holds, _) in e["specs"].items() if not holds]
        assert [w.split("`")[1] for w in e["why"]] == violated
        assert all(" violated: " in w for w in e["why"])


def test_enjoy_replays_the_evaluation_episodes_and_writes_a_gif(
    lake_run: Path, tmp_path: Path, capsys: Any
) -> None:
    gif = tmp_path / "lake.gif"
    rc, out, err = enjoy(capsys, str(lake_run), "--episodes", "3", "--video", str(gif))
    assert rc == 0, err
    lines = out.splitlines()
    assert (
        lines[0] == f"frozenlake4x4: the final policy ({lake_run / 'final'}), 3 episodes of evaluation seed 0"
    )
    task = stlc.load(LAKE)
    episodes, summary = parse(out)
    assert [e["index"] for e in episodes] == [1, 2, 3] and {e["of"] for e in episodes} == {3}
    assert {e["seed"] for e in episodes} == {0}
    check_consistent(episodes, summary, task.spec_names)
    # Its first two episodes are the evaluation's two of seed 0 (evaluate.env_seed).
    ev = read(lake_run / "summary.json")["evaluation"]["per_seed"][0]
    assert ev["seed"] == 0
    assert ev["success_rate"] == pytest.approx(np.mean([e["success"] for e in episodes[:2]]))
    # One frame per sample of every episode, of the size the env renders, 4 per second.
    frames = sum(e["steps"] + 1 for e in episodes)
    assert lines[-1] == f"video: {gif} ({frames} frames, 256x256)"
    env = stlc.envs.make(task, seed=0, render=True)
    env.reset(seed=0)
    shape = np.asarray(env.render()).shape
    env.close()
    with Image.open(gif) as im:
        assert im.format == "GIF" and im.n_frames == frames  # type: ignore[attr-defined]
        assert (im.height, im.width, 3) == shape
        im.seek(1)
        assert im.info["duration"] == 250


def test_enjoy_replays_a_chosen_cycle_and_says_why_a_spec_fails(
    lake_run: Path, tmp_path: Path, capsys: Any
) -> None:
    rc, out, err = enjoy(capsys, str(lake_run), "--cycle", "1", "--episodes", "2", "--seed", "3")
    assert rc == 0, err
    assert out.splitlines()[0].startswith(
        f"frozenlake4x4: the policy of cycle 1 ({lake_run / 'cycles' / 'cycle_001'}), 2 episodes of "
        "evaluation seed 3"
    )
    episodes, summary = parse(out)
    assert {e["seed"] for e in episodes} == {3}
    check_consistent(episodes, summary, stlc.load(LAKE).spec_names)
    # The same policy under a spec it cannot meet (the goal is 6 steps away): every
    # episode violates it, and says why with the explanation's numbers.
    run = tmp_path / "strict"
    shutil.copytree(lake_run, run)
    text = (run / "task.task").read_text()
    assert "first_time(goal_dist < 0.5) <= 12" in text
    (run / "task.task").write_text(
        text.replace("first_time(goal_dist < 0.5) <= 12", "first_time(goal_dist < 0.5) <= 1")
    )
    rc, out, err = enjoy(capsys, str(run), "--cycle", "2", "--episodes", "1")
    assert rc == 0, err
    (e,) = parse(out)[0]
    assert e["specs"]["quick"][0] is False
    assert any(
        w.startswith("`quick` violated: first_time(goal_dist <= 0.5) was ") and w.endswith("needs ≤ 1")
        for w in e["why"]
    )


def test_a_run_without_a_final_policy_replays_its_last_cycle(
    lake_run: Path, tmp_path: Path, capsys: Any
) -> None:
    run = tmp_path / "interrupted"
    shutil.copytree(lake_run, run)
    shutil.rmtree(run / "final")
    rc, out, err = enjoy(capsys, str(run), "--episodes", "1")
    assert rc == 0, err
    assert "note: the run is not finished: replaying cycle 2, its last finished cycle" in err
    assert "the policy of cycle 2" in out.splitlines()[0]


def test_bad_inputs_give_one_line_errors(lake_run: Path, tmp_path: Path, capsys: Any) -> None:
    setup = tmp_path / "setup"
    setup.mkdir()
    shutil.copy(lake_run / "task.task", setup / "task.task")
    nothing_yet = tmp_path / "nothing-yet"
    nothing_yet.mkdir()
    for name in ("task.task", "config.json"):
        shutil.copy(lake_run / name, nothing_yet / name)
    blocker = tmp_path / "file"
    blocker.write_text("")
    cases = [
        ([str(tmp_path / "missing")], "no such directory"),
        ([str(blocker)], "is a file, not a run directory"),
        ([str(tmp_path)], "is not a run directory (no task.task"),
        ([str(setup)], "has no policy yet: the run stopped while it was being set up"),
        ([str(nothing_yet)], "has no policy yet: no cycle has finished"),
        ([str(lake_run), "--cycle", "9"], "--cycle 9: " + str(lake_run) + " has finished cycles 1–2"),
        (
            [str(lake_run), "--video", str(tmp_path / "a.avi")],
            "unknown extension (`.avi`); write a .gif or an .mp4",
        ),
        ([str(lake_run), "--video", str(tmp_path / "a")], "unknown extension (none)"),
        ([str(lake_run), "--video", str(blocker / "a.gif")], "is a file, not a directory"),
    ]
    for args, message in cases:
        rc, out, err = enjoy(capsys, *args)
        assert rc == 2, (args, out, err)
        assert err.startswith("error: ") and message in err, (args, err)
        assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
        assert out == ""
    assert not (tmp_path / "a.avi").exists()


def test_the_stlc_command_hands_enjoy_to_python(lake_run: Path) -> None:
    exe = ROOT / ".venv" / "bin" / "stlc"
    stlc_bin = str(exe) if exe.exists() else shutil.which("stlc")
    assert stlc_bin is not None, "no stlc binary (.venv/bin/stlc or on PATH)"
    env = {**os.environ, "STLC_PYTHON": sys.executable, "PYTHONPATH": str(ROOT / "python")}
    done = subprocess.run(
        [stlc_bin, "enjoy", str(lake_run), "--episodes", "1"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    episodes, summary = parse(done.stdout)
    assert len(episodes) == 1 and summary["episodes"] == 1
    # Bounds are checked by the CLI, before Python starts.
    bad = subprocess.run(
        [stlc_bin, "enjoy", str(lake_run), "--cycle", "0"], capture_output=True, text=True, env=env
    )
    assert bad.returncode == 2 and "--cycle" in bad.stderr and bad.stdout == ""


def test_the_report_shows_one_evaluation_trajectory(lake_run: Path) -> None:
    text = (lake_run / "report.md").read_text()
    assert "## One evaluation trajectory" in text
    assert "![trajectory](plots/trajectory.png)" in text
    with Image.open(lake_run / "plots" / "trajectory.png") as im:
        assert im.format == "PNG" and im.width > 400 and im.height > 400
    # The episode it shows is the evaluation's seed 0 replayed: its explanations are listed.
    task = stlc.load(LAKE)
    saved = load_policy(lake_run)
    env = stlc.envs.make(task, seed=env_seed(0))
    (first,) = replay(task, saved.act, 0, 1, env)
    env.close()
    from stlc.learn.episode import signals_of

    for e in task.explain(signals_of(task, first.episode)).values():
        assert f"- {e.sentence()}" in text


def test_comparisons_name_every_threshold_of_a_spec() -> None:
    text = REACH.read_text().replace(
        "spec reach = eventually (d <= 0.2)",
        "spec band = always ((d <= 0.3) and not (d < 0.01)) || eventually[0, 2] (d >= 0.4)",
    )
    task = stlc.compile(text, base_dir=REACH.parent)
    d = np.array([0.5, 0.2, 0.005])
    found = task.comparisons({"d": d})
    assert list(found) == ["band", "quick"]
    band = [(c.lhs, c.op, c.threshold) for c in found["band"]]
    # The negation is pushed into its predicate by the compiler: d >= 0.01.
    assert band == [("d", "<=", 0.3), ("d", ">=", 0.01), ("d", ">=", 0.4)]
    for c in found["band"]:
        np.testing.assert_array_equal(c.lhs_values, d)
    (quick,) = found["quick"]
    assert (quick.lhs, quick.op, quick.threshold) == ("first_time(d <= 0.2)", "<=", 50.0)


def test_panda_gym_renders_a_gif_and_the_report_draws_its_success_radius(tmp_path: Path, capsys: Any) -> None:
    run = tmp_path / "reach"
    assert main(["run", str(REACH), *sets(REACH_RUN), "--out", str(run), "--no-progress"]) == 0
    capsys.readouterr()
    gif = tmp_path / "reach.gif"
    rc, out, err = enjoy(capsys, str(run), "--episodes", "1", "--video", str(gif))
    assert rc == 0, err
    episodes, summary = parse(out)
    check_consistent(episodes, summary, ["reach", "quick"])
    (e,) = episodes
    assert e["steps"] <= 8
    with Image.open(gif) as im:
        assert im.n_frames == e["steps"] + 1 and im.size == (720, 480)  # type: ignore[attr-defined]
    assert f"video: {gif} ({e['steps'] + 1} frames, 720x480)" in out
    text = (run / "report.md").read_text()
    assert "![trajectory](plots/trajectory.png)" in text
    # The environment's success radius, read from panda-gym, next to the spec's 0.2.
    assert "‖achieved_goal − desired_goal‖ < 0.05, `distance_threshold`" in text
    assert (run / "plots" / "trajectory.png").stat().st_size > 0
