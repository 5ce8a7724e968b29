"""What a run shows and leaves while it runs: the progress lines on stderr, report.md and
the plots after every cycle, one Monitor CSV per training env, the TensorBoard scalars,
and the `learn.device` / `learn.n_envs` settings.

Real short runs (FrozenLake 4x4 A2C, 8 envs in process; PandaReach SAC + HER in 2 worker
processes), killed with `STLC_LEARN_CRASH_AT` (rundir.py) after their first cycle and
resumed; every test reads back what the run wrote.
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import stlc
from stlc.learn.__main__ import main
from stlc.learn.progress import HEARTBEAT_S, RunProgress, format_seconds

ROOT = Path(__file__).resolve().parents[2]
TASKS = ROOT / "tasks"
LAKE = TASKS / "frozenlake4x4.task"
REACH = TASKS / "panda_reach.task"
TINY = ["learn.eval_episodes=2", "learn.eval_seeds=[0, 1]", "learn.candidate_size=2"]
LINE = re.compile(r"^\[stlc run\] (.*)$")


def sets(values: list[str]) -> list[str]:
    return [a for v in values for a in ("--set", v)]


def run_cli(*args: str, crash: str | None = None) -> subprocess.CompletedProcess[str]:
    """`python -m stlc.learn run ...` with stderr a pipe (no terminal), no --no-progress."""
    env = {**os.environ, "PYTHONPATH": str(ROOT / "python")}
    env.pop("STLC_LEARN_CRASH_AT", None)
    if crash:
        env["STLC_LEARN_CRASH_AT"] = crash
    cmd = [sys.executable, "-m", "stlc.learn", "run", *args]
    return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)


def progress_lines(err: str) -> list[str]:
    return [m.group(1) for line in err.splitlines() if (m := LINE.match(line))]


def monitor_rows(out: Path, i: int) -> tuple[str, list[str], list[dict[str, str]]]:
    text = (out / "monitor" / f"train_{i}.monitor.csv").read_text()
    first, rest = text.split("\n", 1)
    rows = list(csv.DictReader(io.StringIO(rest)))
    return first, rest.splitlines()[0].split(","), rows


@pytest.fixture(scope="module")
def lake(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """A 2-cycle FrozenLake run that makes its demonstrations, is killed while committing
    cycle 2 (report.md then shows cycle 1 only) and is resumed to its end."""
    tmp = tmp_path_factory.mktemp("lake")
    out = tmp / "run"
    values = [
        "learn.timesteps=400",
        "learn.cycles=2",
        "learn.curve_every=200",
        f'demos.path="{tmp / "demos.npz"}"',
        *TINY,
    ]
    killed = run_cli(str(LAKE), *sets(values), "--out", str(out), crash="cycle-written:2")
    assert killed.returncode == 86, killed.stderr
    after_one = {
        "report": (out / "report.md").read_text(),
        "plots": sorted(p.name for p in (out / "plots").iterdir()),
        "monitor": [monitor_rows(out, i)[2] for i in range(8)],
    }
    resumed = run_cli("--resume", str(out), "--no-progress")
    assert resumed.returncode == 0, resumed.stderr
    return {"out": out, "killed": killed, "resumed": resumed, "after_one": after_one}


def test_progress_lines_without_a_terminal(lake: dict[str, Any]) -> None:
    lines = progress_lines(lake["killed"].stderr)
    # The demonstrations first (the run made them), counted.
    assert lines[0].startswith("demonstrations, 0/5, elapsed ")
    assert lines[1].startswith("cycle 1/2 reward refit, 0/400 steps (0%), elapsed ")
    trained = [m for s in lines if (m := re.fullmatch(r"cycle (\d)/2 training, (\d+)/400 steps .*", s))]
    steps = [int(m.group(2)) for m in trained]
    # One line at every 5 % of the run's steps, in order, over both cycles, with an ETA.
    assert steps == sorted(steps) and len(steps) >= 19 and steps[-1] <= 400
    marks = {int(100 * n / 400) // 5 for n in steps}
    assert marks >= set(range(1, 20))
    assert all(", ETA " in m.group(0) for m in trained)
    assert any(s.startswith("cycle 2/2 reward refit, 200/400 steps (50%)") for s in lines)
    assert [m.group(1) for m in trained] == ["1" if n <= 200 else "2" for n in steps]
    # Killed while committing cycle 2: no final evaluation yet. The resumed run goes on
    # from cycle 2, evaluates, and says it is done (plain lines with --no-progress too).
    assert not any("final evaluation" in s for s in lines)
    again = progress_lines(lake["resumed"].stderr)
    assert again[0].startswith("cycle 2/2 reward refit, 200/400 steps (50%)")
    final = [s for s in again if s.startswith("final evaluation, ")]
    assert len(final) == 1 and final[0].startswith("final evaluation, 0/4 episodes, 400/400 steps (100%)")
    assert re.fullmatch(r"done: 400 steps, 2 cycles, 4 evaluation episodes, \S+ in all", again[-1])


def test_report_is_written_after_every_cycle(lake: dict[str, Any]) -> None:
    one = lake["after_one"]["report"]
    assert "run (in progress)" in one and "200 of 400 steps in 1 of 2 cycles so far" in one
    assert "## Evaluation" not in one and "| 1 | 200 |" in one and "| 2 | 400 |" not in one
    assert "| 200 |" in one.split("## Learning curve")[1]  # the curve point of cycle 1
    assert lake["after_one"]["plots"] == ["curve.png", "pga.png", "reward.png", "success.png", "weights.png"]
    final = (lake["out"] / "report.md").read_text()
    assert "(in progress)" not in final and "## Evaluation" in final
    assert "| 1 | 200 |" in final and "| 2 | 400 |" in final
    # Atomic writes leave no temporary file behind.
    assert not [p for p in lake["out"].rglob(".*.tmp")]


def test_monitor_csv_per_env_logs_the_env_reward_apart(lake: dict[str, Any]) -> None:
    out = lake["out"]
    task = stlc.load(LAKE)
    specs = task.spec_names
    want = [
        "r",
        "l",
        "t",
        "is_success",
        "env_return",
        *(f"stl/{s}" for s in specs),
        *(f"stl/{s}/normalized" for s in specs),
        "stl_pga",
    ]
    assert sorted(p.name for p in (out / "monitor").iterdir()) == [f"train_{i}.monitor.csv" for i in range(8)]
    episodes = 0
    for i in range(8):
        first, header, rows = monitor_rows(out, i)
        assert json.loads(first[1:])["env_id"] == "FrozenLake-v1"
        assert header == want
        # The resumed run appended to the file its first part began: one header, the
        # rows of the killed run first.
        text = (out / "monitor" / f"train_{i}.monitor.csv").read_text()
        assert text.count("r,l,t,") == 1
        before = lake["after_one"]["monitor"][i]
        assert rows[: len(before)] == before and len(rows) >= len(before)
        for r in rows:
            # FrozenLake pays 1 on the goal tile and 0 elsewhere: env_return is its own
            # reward, and says success exactly when is_success does.
            assert float(r["env_return"]) in (0.0, 1.0)
            assert (r["is_success"] == "True") == (float(r["env_return"]) == 1.0)
            assert 1 <= int(r["l"]) <= 100
            assert np.isfinite(float(r["stl/safe"])) and float(r["stl_pga"]) <= 3.0
        episodes += len(rows)
    # 8 envs × (25 steps of cycle 1 + 25 of the killed cycle 2 + 25 again), an episode
    # at least 2 steps long (the nearest hole).
    assert 8 <= episodes <= 8 * 75 // 2


def test_env_reward_never_reaches_the_training_reward() -> None:
    """The training env of an AL-STL run pays the learned reward (here a holder that pays
    0) plus the PGA end bonus, whatever FrozenLake pays; its reward is only in info."""
    from stlc.learn import training

    task = stlc.load(LAKE)
    settings = training.reward_settings(task)
    env = training.make_train_env(task, 0, training.RewardHolder(constant=True), settings)
    env.reset(seed=0)
    down, right = 1, 2
    rewards, infos = [], []
    for a in (down, down, right, right, down, right):  # the shortest path to the goal
        _, r, terminated, truncated, info = env.step(a)
        rewards.append(float(r))
        infos.append(info)
    assert terminated and infos[-1]["env_return"] == 1.0 and infos[-1]["env_reward"] == 1.0
    assert infos[-1]["is_success"]
    assert rewards[:-1] == [0.0] * 5  # the learned reward, 0 here, on every step before the end
    bonus = settings.beta * infos[-1]["stl_bonus"]
    assert rewards[-1] == pytest.approx(bonus) and bonus > 0
    env.close()


def test_tensorboard_scalars_name_what_they_are(lake: dict[str, Any]) -> None:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    (run,) = list((lake["out"] / "tb").iterdir())
    ea = EventAccumulator(str(run))
    ea.Reload()
    tags = set(ea.Tags()["scalars"])
    specs = stlc.load(LAKE).spec_names
    for s in specs:
        assert {f"stl/{s}", f"stl/{s}/normalized", f"stl/{s}/satisfied"} <= tags
    assert {
        "episode/pga",
        "episode/success_rate",
        "episode/env_return",
        "rollout/learned_reward_mean",
    } <= tags
    # Logged once per cycle (the cycle's dump), at its step count; the killed cycle 2 is
    # written again by the resumed run.
    steps = {e.step for e in ea.Scalars("episode/env_return")}
    assert {200, 400} <= steps
    for e in ea.Scalars("episode/success_rate"):
        assert 0.0 <= e.value <= 1.0
    # FrozenLake's own return is its success: the same mean.
    ok = [(e.step, e.value) for e in ea.Scalars("episode/success_rate")]
    ret = [(e.step, e.value) for e in ea.Scalars("episode/env_return")]
    assert len(ret) == len(ok)
    for (n, a), (m, b) in zip(ret, ok):
        assert n == m and a == pytest.approx(b)


# ---------------------------------------------------------------------------------------
# The display itself, with a clock the test sets


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_lines_mode_eta_and_heartbeat() -> None:
    clock, out = Clock(), io.StringIO()
    p = RunProgress("lines", out, clock)
    p.plan(total_steps=1000, done_steps=0, cycles=2, eval_episodes=10)
    p.start_cycle(1)
    p.phase("candidate rollouts", 2)
    clock.t = 2.0
    p.episode_done()  # 2 s per episode
    p.phase("training")
    clock.t = 10.0
    p.steps(50)  # 5 %: 10 s for 50 steps, 950 to go and 10 evaluation episodes of 2 s
    lines = progress_lines(out.getvalue())
    assert lines[-1] == "cycle 1/2 training, 50/1000 steps (5%), elapsed 10s, ETA 3m30s"
    n = len(lines)
    clock.t = 10.0 + HEARTBEAT_S - 1
    p.steps(60)
    assert len(progress_lines(out.getvalue())) == n  # neither 10 % nor a minute
    clock.t = 10.0 + HEARTBEAT_S
    p.steps(61)
    assert len(progress_lines(out.getvalue())) == n + 1  # a minute without a line
    p.phase("final evaluation", 10, announce=True)
    assert progress_lines(out.getvalue())[-1].startswith("final evaluation, 0/10 episodes, 61/1000 steps")
    assert format_seconds(7322) == "2h02m" and format_seconds(59.6) == "1m00s"


def test_live_mode_redraws_one_line_and_clears_it_for_the_log() -> None:
    clock, out = Clock(), io.StringIO()
    p = RunProgress("live", out, clock)
    p.plan(total_steps=100, done_steps=50, cycles=4, eval_episodes=0)
    p.start_cycle(3)
    printed: list[str] = []
    p.wrap(printed.append)("cycle 3/4 done")
    clock.t = 1.0
    p.steps(75)
    text = out.getvalue()
    assert "\n" not in text and printed == ["cycle 3/4 done"]
    # Each redraw returns to the start of the line and erases it.
    assert text.split("\r\x1b[K")[-1].startswith("[stlc run] [###############.....] cycle 3/4 reward refit")
    assert "75/100 steps (75%)" in text.split("\r\x1b[K")[-1]
    p.close()
    assert out.getvalue().endswith("\r\x1b[K")


# ---------------------------------------------------------------------------------------
# learn.device and learn.n_envs


def codes(path: Path, *overrides: str) -> list[tuple[str, str]]:
    with pytest.raises(stlc.CompileError) as e:
        stlc.load(path, overrides=list(overrides))  # type: ignore[call-arg]
    return [(d["code"], d["message"]) for d in e.value.diagnostics]


def test_device_and_n_envs_are_checked() -> None:
    assert stlc.load(LAKE).learn.n_envs == 8 and stlc.load(REACH).learn.n_envs == 1
    assert stlc.load(REACH).learn.device == "cpu"
    t = stlc.load(REACH, overrides=["learn.n_envs=4", "learn.device=auto"])  # type: ignore[call-arg]
    assert (t.learn.n_envs, t.learn.device) == (4, "auto")
    assert codes(REACH, "learn.n_envs=0")[0][0] == "E0061"
    assert codes(REACH, "learn.n_envs=65")[0][0] == "E0061"
    assert codes(REACH, "learn.device=gpu")[0][0] == "E0065"
    (c, m), *_ = codes(REACH, "learn.n_envs=2", "learn.demo_buffer=prefill")
    assert c == "E0069" and "`demo_buffer = prefill` needs one training env" in m
    (c, m), *_ = codes(REACH, "learn.device=cuda", "learn.backend=sbx")
    assert c == "E0069" and "JAX" in m
    # The environment-reward baseline keeps the demonstrations out of the replay buffer:
    # they were recorded without the environment's reward.
    (c, m), *_ = codes(REACH, "reward.source=env_dense", "learn.demo_buffer=symmetric")
    assert c == "E0069" and "reward.source = env_dense" in m
    ok = stlc.load(REACH, overrides=["reward.source=env_dense", "learn.demo_buffer=off"])  # type: ignore[call-arg]
    assert ok.learn.demo_buffer == "off"


def test_a_gpu_torch_cannot_see_is_one_line(tmp_path: Path, capsys: Any) -> None:
    import torch

    if torch.cuda.is_available():
        pytest.skip("this machine has a GPU: learn.device = cuda is valid here")
    out = tmp_path / "run"
    rc = main(["run", str(LAKE), "--set", "learn.device=cuda", "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2 and "error: learn.device = cuda, but torch sees no CUDA device" in err
    assert not (out / "config.json").exists()  # refused before anything was written


#: PandaReach SAC + HER in two cycles of 100 steps, the smallest settings that still train
#: (test_overlap.py runs it too).
SHORT_REACH = [
    "learn.timesteps=200",
    "learn.cycles=2",
    "learn.learning_starts=50",
    "learn.replay_size=1000",
    "learn.batch=32",
    "learn.eval_episodes=1",
    "learn.eval_seeds=[0]",
    "learn.candidate_size=1",
]


def test_two_envs_in_workers_with_her_resume(tmp_path: Path) -> None:
    """PandaReach, SAC + HER (the shaped-reward HER buffer, the reward tape, VecNormalize)
    with 2 envs in worker processes: killed while committing cycle 2, resumed to the end."""
    out = tmp_path / "reach"
    values = [*SHORT_REACH, "learn.n_envs=2"]
    r = run_cli(str(REACH), *sets(values), "--out", str(out), "--no-progress", crash="cycle-written:2")
    assert r.returncode == 86, r.stderr
    r = run_cli("--resume", str(out), "--no-progress")
    assert r.returncode == 0, r.stderr
    assert "after cycle 1 (100 steps done)" in r.stdout
    s = json.loads((out / "summary.json").read_text())
    assert s["timesteps"] == 200 and s["cycles"] == 2
    from stable_baselines3.common.save_util import load_from_pkl

    d = out / "cycles" / "cycle_002"
    buf = load_from_pkl(str(d / "replay.pkl"))
    assert buf.n_envs == 2 and buf.pos == 100 and buf.buffer_size == 500
    with np.load(d / "tape.npz") as tape:
        assert tape["bonus"].shape == (500, 2)
        # Both workers' transitions carry the learned reward's inputs.
        assert np.abs(tape["x"][:100]).sum(axis=(0, 2)).min() > 0
    for i in range(2):
        _, _, rows = monitor_rows(out, i)
        assert rows and all(float(x["env_return"]) <= 0 for x in rows)  # panda-gym: −1 per step
