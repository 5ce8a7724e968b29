"""`stlc sweep`: seeds × variants on a local Ray, kill and resume, variants checked first;
and the baselines it compares (environment reward, BC, GAIL) as ordinary runs."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
TASKS = ROOT / "tasks"
# The `stlc` on PATH (a fresh build first), else the one installed beside this Python.
STLC = Path(shutil.which("stlc") or Path(sys.executable).with_name("stlc"))


def stlc_run(*args: str, out: Path) -> None:
    cmd = [str(STLC), "run", *args, "--out", str(out), "--no-progress"]
    p = subprocess.run(cmd, capture_output=True, text=True, env=env(), timeout=600)
    assert p.returncode == 0, f"stlc run failed ({p.returncode}):\n{p.stdout}\n{p.stderr}"


def summary(out: Path) -> dict[str, Any]:
    return dict(json.loads((out / "summary.json").read_text()))


# FrozenLake 4x4 in two short cycles: seconds per trial, enough to tell the variants apart
# from the files they write (not from their success).
SMALL = [
    "--set",
    "learn.timesteps=800",
    "--set",
    "learn.cycles=2",
    "--set",
    "learn.eval_seeds=[0]",
    "--set",
    "learn.eval_episodes=2",
]


def sweep_cmd(*args: str) -> list[str]:
    return ["nice", "-n", "19", str(STLC), "sweep", str(TASKS / "frozenlake4x4.task"), *args]


def env() -> dict[str, str]:
    return {**os.environ, "STLC_PYTHON": sys.executable}


def run_sweep(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run(sweep_cmd(*args), capture_output=True, text=True, env=env(), timeout=timeout)


def sweep_json(out: Path) -> dict[str, Any]:
    return dict(json.loads((out / "sweep.json").read_text()))


def test_sweep_seeds_times_variants_on_local_ray(tmp_path: Path) -> None:
    out = tmp_path / "sw"
    p = run_sweep(
        "--seeds", "0-2", "--variant", "alstl:", "--variant", "rl_env:reward.source=env_sparse",
        *SMALL, "--out", str(out), "--cpus-per-trial", "1", "--max-cpus", "2",
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    assert "6 trials" in p.stderr and "sweep: 6 done, 0 running" in p.stderr
    doc = sweep_json(out)
    assert [t["status"] for t in doc["trials"]] == ["finished"] * 6
    assert [(t["variant"], t["seed"]) for t in doc["trials"]] == [
        (v, s) for v in ("alstl", "rl_env") for s in (0, 1, 2)
    ]
    for t in doc["trials"]:
        s = summary(Path(t["run_dir"]))
        assert t["success_rate"] == s["success_rate"] and t["timesteps"] == s["timesteps"] >= 800
        assert s["seed"] == t["seed"]
        assert t["curve"][-1] == {"timesteps": s["timesteps"], "success": s["success_rate"], "final": 1.0}
    by = {v["variant"]: v for v in doc["variants"]}
    assert by["alstl"]["n"] == by["rl_env"]["n"] == 3
    assert by["rl_env"]["method"] == "A2C on the environment's sparse reward (baseline)"
    assert by["alstl"]["method"] == "AL-STL, A2C"
    rates = [t["success_rate"] for t in doc["trials"] if t["variant"] == "alstl"]
    assert by["alstl"]["mean"] == pytest.approx(sum(rates) / 3)
    lo, hi = by["alstl"]["ci95_low"], by["alstl"]["ci95_high"]
    assert 0.0 <= lo <= by["alstl"]["mean"] <= hi <= 1.0
    # The env-reward baseline never saw the learned reward, and says so.
    s = summary(Path(by["rl_env"]["overrides"] and doc["trials"][3]["run_dir"]))
    assert s["reward_source"] == "env_sparse" and s["baseline"] is True
    md = (out / "sweep.md").read_text()
    assert "| rl_env | A2C on the environment's sparse reward (baseline) | 3/3 |" in md
    assert (out / "sweep_success.png").stat().st_size > 1000
    # Nothing left to do: a resume runs nothing and reports the same.
    p = run_sweep("--out", str(out), "--resume")
    assert p.returncode == 0, p.stderr
    assert "6 finished, 0 to run" in p.stderr
    assert sweep_json(out)["variants"] == doc["variants"]


def test_killed_sweep_resumes_only_unfinished_trials(tmp_path: Path) -> None:
    out = tmp_path / "sw"
    args = [
        "--seeds", "0-3", *SMALL[:2], "--set", "learn.cycles=4", *SMALL[4:],
        "--out", str(out), "--cpus-per-trial", "1", "--max-cpus", "1",
    ]  # fmt: skip
    p = subprocess.Popen(
        sweep_cmd(*args),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=env(),
        start_new_session=True,
    )
    trials = [out / "trials" / "task" / f"seed{s}" for s in range(4)]

    def finished() -> dict[Path, int]:
        """The trials with a summary, and when it was written."""
        return {t: (t / "summary.json").stat().st_mtime_ns for t in trials if (t / "summary.json").is_file()}

    try:
        deadline = time.time() + 300
        # Ray starts the trials in an order of its own (under load, seed 0 is not always
        # first): wait for whichever finishes first.
        while time.time() < deadline and not finished():
            time.sleep(0.5)
        assert finished(), "no trial finished"
        # Ctrl-C, as a terminal sends it: to the sweep, its Ray and every trial's process.
        os.killpg(p.pid, signal.SIGINT)
        _, err = p.communicate(timeout=120)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(p.pid, signal.SIGKILL)  # whatever the interrupt left behind
        p.wait()
    assert p.returncode == 130, err
    assert "Traceback" not in err and "interrupted: " in err and "--resume runs the other" in err
    kept = finished()
    assert 1 <= len(kept) < 4
    p2 = run_sweep("--out", str(out), "--resume")
    assert p2.returncode == 0, p2.stderr
    assert f"{len(kept)} finished, {4 - len(kept)} to run" in p2.stderr
    assert {t: finished()[t] for t in kept} == kept  # not run again
    doc = sweep_json(out)
    assert [t["status"] for t in doc["trials"]] == ["finished"] * 4
    assert doc["variants"][0]["n"] == 4


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--variant", "x:learn.cycels=2"], "unknown key `cycels` in the `learn` block"),
        (["--variant", "x:learn.algo=sacc"], "did you mean `sac`?"),
        (["--variant", "x:reward.source=env_dense"], "`FrozenLake-v1` has only a sparse reward"),
        (["--variant", "x:learn.cycles"], "`learn.cycles` is not `block.key=value`"),
        (["--variant", "a:", "--variant", "a:learn.cycles=2"], "--variant a: the name is given twice"),
        (["--seeds", "4-0"], "runs backwards"),
    ],
)
def test_bad_variants_are_rejected_before_anything_starts(
    tmp_path: Path, args: list[str], message: str
) -> None:
    out = tmp_path / "sw"
    p = run_sweep(*args, "--out", str(out))
    assert p.returncode in (1, 2)
    assert message in p.stderr
    assert "Traceback" not in p.stderr and "ray" not in p.stderr.lower()
    assert not out.exists()


def test_a_bad_ray_address_is_one_line(tmp_path: Path) -> None:
    out = tmp_path / "sw"
    p = run_sweep(*SMALL, "--seeds", "0", "--out", str(out), "--address", "127.0.0.1:1")
    assert p.returncode == 2
    assert "error: could not start the Ray cluster at 127.0.0.1:1" in p.stderr
    assert "Traceback" not in p.stderr


@pytest.mark.parametrize(("timeouts", "started"), [(1, True), (2, True), (3, False)])
def test_a_local_ray_that_times_out_starting_is_started_again(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], timeouts: int, started: bool
) -> None:
    """Ray's own 30 s for its raylet to register can pass on a busy machine (it did in
    this suite, beside two Door runs): the sweep starts it again, three tries in all,
    and any other failure is not retried."""
    import ray
    from stlc.learn import sweep

    calls: list[dict[str, Any]] = []
    shutdowns: list[int] = []

    def init(**kw: Any) -> None:
        calls.append(kw)
        if len(calls) <= timeouts:
            raise Exception(
                "The current node timed out during startup. This could happen because some of "
                "the raylet failed to startup or the GCS has become overloaded."
            )

    monkeypatch.setattr(ray, "init", init)
    monkeypatch.setattr(ray, "shutdown", lambda: shutdowns.append(1))
    if started:
        assert sweep._start_ray(None, 1) is ray
        assert len(calls) == timeouts + 1 and len(shutdowns) == timeouts
        assert capsys.readouterr().err.count("starting it again") == timeouts
    else:
        with pytest.raises(sweep.SweepError, match="could not start a local Ray: The current node timed out"):
            sweep._start_ray(None, 1)
        assert len(calls) == 3

    def refused(**kw: Any) -> None:
        calls.append(kw)
        raise ConnectionError("refused")

    calls.clear()
    monkeypatch.setattr(ray, "init", refused)
    with pytest.raises(sweep.SweepError, match="refused"):
        sweep._start_ray(None, 1)
    assert len(calls) == 1


def test_behaviour_cloning_trains_on_the_demonstrations_only(tmp_path: Path) -> None:
    out = tmp_path / "bc"
    stlc_run(
        str(TASKS / "frozenlake4x4.task"), "--set", "learn.algo=bc", "--set", "learn.bc_epochs=300", out=out
    )
    s = summary(out)
    assert s["method"] == "behaviour cloning (baseline)" and s["baseline"] is True
    assert s["timesteps"] == 0 and s["demos"] == 5 and s["episodes"] == 100
    # The scripted demonstrations wait at the start (action 3, "up", into the wall) more
    # often than they leave it, so the cloned policy's most likely action at the start is
    # to stay: behaviour cloning learns the demonstrations' habits, not their goal.
    assert s["success_rate"] == 0.0
    assert s["evaluation"]["mean_length"] == 100
    assert (out / "report.md").read_text().startswith("# frozenlake4x4: behaviour cloning (baseline) run")
    # A finished baseline run resumes to nothing, as an AL-STL run does.
    p = subprocess.run(
        [str(STLC), "run", "--resume", str(out), "--no-progress"], capture_output=True, text=True, env=env()
    )
    assert p.returncode == 0 and "the run is finished" in p.stdout
    assert summary(out) == s


def test_gail_runs_with_the_pinned_stack(tmp_path: Path) -> None:
    # imitation is pinned (`# no-deps:` in python/requirements.txt): this must not skip.
    import imitation  # noqa: F401

    out = tmp_path / "gail"
    stlc_run(
        str(TASKS / "frozenlake4x4.task"), "--set", "learn.algo=gail", "--set", "learn.timesteps=2048",
        *SMALL[4:], out=out,
    )  # fmt: skip
    s = summary(out)
    assert s["method"] == "GAIL of `imitation`, PPO generator (baseline)"
    assert s["timesteps"] >= 2048 and s["episodes"] == 2


def test_evaluation_does_not_replay_training_goals() -> None:
    pytest.importorskip("panda_gym")
    import numpy as np
    import stlc
    from stlc.envs import make
    from stlc.learn.evaluate import env_seed

    task = stlc.load(TASKS / "panda_reach.task")
    train = make(task, seed=0)
    goal_train, _ = train.reset(seed=0)
    ev = make(task, seed=env_seed(0))
    goal_eval, _ = ev.reset(seed=env_seed(0))
    assert not np.allclose(goal_train["desired_goal"], goal_eval["desired_goal"])
