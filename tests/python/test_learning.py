"""AL-STL end to end on the real environments, through `stlc run` (no mocks).

Seeds are fixed and torch uses one thread (`stlc.learn.alstl.run` sets it). Thresholds
are far above chance: an untrained Reach policy succeeds 15–35 % of the time, a random
FrozenLake walk almost never reaches the goal of the 8x8 map.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
TASKS = ROOT / "tasks"
STLC = Path(sys.executable).with_name("stlc")


def stlc_run(
    *args: str, out: Path, check: bool = True, timeout: float = 1200
) -> subprocess.CompletedProcess[str]:
    cmd = [str(STLC), "run", *args, "--out", str(out), "--no-progress"]
    env = {**os.environ, "STLC_PYTHON": sys.executable}
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout)
    if check and p.returncode != 0:
        raise AssertionError(f"stlc run failed ({p.returncode}):\n{p.stdout}\n{p.stderr}")
    return p


def summary(out: Path) -> dict[str, Any]:
    return dict(json.loads((out / "summary.json").read_text()))


def metrics(out: Path) -> list[dict[str, str]]:
    import csv

    with open(out / "metrics.csv") as f:
        return list(csv.DictReader(f))


def assert_complete_run_dir(out: Path, cycles: int) -> None:
    for name in (
        "task.task",
        "config.json",
        "demos.npz",
        "demos.json",
        "metrics.csv",
        "summary.json",
        "report.md",
    ):
        assert (out / name).is_file(), name
    s = summary(out)
    for key in ("success_rate", "episodes", "spec_satisfaction", "timesteps", "wall_s"):
        assert key in s, key
    assert len(metrics(out)) == cycles
    for c in range(1, cycles + 1):
        d = out / "cycles" / f"cycle_{c:03d}"
        for name in (
            "reward_model.npz",
            "policy.zip",
            "vecnormalize.pkl",
            "frontier.npz",
            "frontier.json",
            "candidate.npz",
            "candidate.json",
            "graph.json",
            "reward_profile.json",
            "cycle.json",
        ):
            assert (d / name).is_file(), f"{d.name}/{name}"
        cand = json.loads((d / "candidate.json").read_text())
        assert all("pga" in e for e in cand["episodes"])
    report = (out / "report.md").read_text()
    for png in ("pga.png", "weights.png", "success.png", "reward.png"):
        assert (out / "plots" / png).stat().st_size > 1000
        assert f"plots/{png}" in report
    assert any((out / "tb").rglob("events.out.tfevents*")), "TensorBoard logs"


def weights(row: dict[str, str], names: list[str]) -> np.ndarray:
    return np.array([float(row[f"weight_{n}"]) for n in names])


@pytest.mark.parametrize(("task", "steps"), [("frozenlake4x4", 20000), ("frozenlake8x8", 60000)])
def test_frozenlake_learns_and_weights_become_uniform(tmp_path: Path, task: str, steps: int) -> None:
    out = tmp_path / task
    stlc_run(
        str(TASKS / f"{task}.task"), "--set", f"learn.timesteps={steps}", "--set", "learn.cycles=5", out=out
    )
    assert_complete_run_dir(out, 5)
    s = summary(out)
    assert s["episodes"] == 100
    assert s["success_rate"] == 1.0
    assert s["spec_satisfaction"] == 1.0
    names = ["reach", "safe", "quick"]
    rows = metrics(out)
    first, last = weights(rows[0], names), weights(rows[-1], names)
    uniform = np.full(3, 1 / 3)
    # The paper's FrozenLake figure: the weights move towards uniform as every spec is met.
    assert np.abs(last - uniform).max() < np.abs(first - uniform).max()


@pytest.mark.parametrize("task", ["frozenlake4x4", "frozenlake8x8"])
def test_an_optimal_frontier_gives_uniform_weights(task: str) -> None:
    """Where the weights of the test above head: once every rollout is optimal, every spec
    is met equally well (the task's scales are chosen so), and PeGLearn on such a frontier
    gives uniform weights. Checked on the scripted optimal demonstration, deterministically."""
    import stlc
    from stlc.learn.episode import load_episodes
    from stlc.learn.frontier import score, spec_graph

    t = stlc.load(TASKS / f"{task}.task")
    demos, _ = load_episodes(TASKS / "demos" / f"{task}.npz")
    optimal = [e for e in demos if e.meta.get("optimality") == {}]
    assert optimal, "the committed set has its optimal demonstration"
    sc = score(t, [optimal[0]] * 5)
    assert np.ptp(sc.normalized[0]) < 1e-9, sc.normalized[0]
    np.testing.assert_allclose(spec_graph(t, sc)["spec_weights"], np.full(3, 1 / 3), atol=1e-9)


def _npz(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def _same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def test_a_cycle_keeps_the_reward_model_while_its_data_stay_the_same(tmp_path: Path) -> None:
    """`reward.refit = changed`: a cycle fits a new model exactly when the pool (frontier
    and demonstrations) or the weights changed; otherwise it keeps the last one, byte for
    for value, also across a resume. `every_cycle` fits in every cycle. 200 A2C steps a
    cycle do not beat the demonstrations, so a `merge(mean)` frontier stays as it was.
    The first run bounds its reward by the data (`reward.support = box`): the box is saved
    with every cycle's model and kept, and resumed, with it."""
    lake = str(TASKS / "frozenlake4x4.task")
    short = [
        *("--set", "learn.timesteps=600", "--set", "learn.cycles=3", "--set", "learn.curve_every=0"),
        *("--set", "learn.frontier=merge(mean)"),
    ]
    out = tmp_path / "changed"
    stlc_run(lake, *short, "--set", "reward.support=box", out=out)
    rows = metrics(out)
    refit = [r["reward_refit"] == "True" for r in rows]
    pools = [r["reward_pool"] for r in rows]
    assert refit[0]
    assert refit[1:] == [a != b for a, b in zip(pools, pools[1:])]
    assert not all(refit), "the frontier changed in every cycle: the test needs fewer steps"
    models = [_npz(out / "cycles" / f"cycle_{c:03d}" / "reward_model.npz") for c in (1, 2, 3)]
    for m in models:
        assert json.loads(str(m["meta"]))["support"] == "box"
        assert np.all(m["support_lo"] <= m["support_hi"]) and np.all(m["support_spread"] > 0)
    for c in (1, 2):
        assert _same(models[c], models[c - 1]) == (not refit[c]), c
        if not refit[c]:
            assert float(rows[c]["reward_fit_s"]) == 0.0
            assert rows[c]["reward_loss"] == rows[c - 1]["reward_loss"]

    # Resumed for a fourth cycle: the digest of cycle 3 is read back from its checkpoint.
    stlc_run("--resume", str(out), "--set", "learn.cycles=4", "--set", "learn.timesteps=800", out=out)
    rows = metrics(out)
    assert len(rows) == 4
    kept = rows[3]["reward_pool"] == rows[2]["reward_pool"]
    assert (rows[3]["reward_refit"] == "True") == (not kept)
    assert _same(_npz(out / "cycles" / "cycle_004" / "reward_model.npz"), models[2]) == kept
    from stlc.learn.reward import RewardModel

    assert RewardModel.load(out / "final" / "reward_model.npz").support == "box"

    every = tmp_path / "every_cycle"
    stlc_run(lake, *short, "--set", "reward.refit=every_cycle", out=every)
    rows = metrics(every)
    assert [r["reward_refit"] for r in rows] == ["True"] * 3
    assert len({r["reward_pool"] for r in rows}) == 1  # refitted on the same data
    assert float(rows[1]["reward_fit_s"]) > 0


def test_panda_reach_from_five_demos(tmp_path: Path) -> None:
    out = tmp_path / "reach"
    stlc_run(str(TASKS / "panda_reach.task"), "--set", "learn.timesteps=10000", out=out)
    s = summary(out)
    assert_complete_run_dir(out, 5)
    assert s["episodes"] == 100
    assert s["success_rate"] >= 0.95, s["evaluation"]


SHORT = [
    "--set",
    "learn.timesteps=300",
    "--set",
    "learn.cycles=1",
    "--set",
    "learn.candidate_size=2",
    "--set",
    "learn.eval_episodes=1",
    "--set",
    "learn.eval_seeds=[17]",
    "--set",
    "learn.replay_size=5000",
]


@pytest.mark.parametrize("task", ["door", "pick_place"])
def test_one_short_cycle_end_to_end(tmp_path: Path, task: str) -> None:
    out = tmp_path / task
    # Pick-and-Place's GP takes 200 Adam steps over 2 000 points, ~6 of this test's 6.5
    # minutes on 2 cores; 20 go through the same code (Door's MLP has 20 epochs already).
    fast_fit = ["--set", "reward.epochs=20"] if task == "pick_place" else []
    stlc_run(str(TASKS / f"{task}.task"), *SHORT, *fast_fit, out=out)
    assert_complete_run_dir(out, 1)
    s = summary(out)
    assert s["episodes"] == 1 and s["timesteps"] >= 300
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["task"]["learn"]["timesteps"] == 300
    assert "learn.timesteps=300" in cfg["overrides"]
    # The replay buffer and its tape are committed with the cycle they belong to.
    assert (out / "cycles" / "cycle_001" / "replay.pkl").is_file()
    assert (out / "cycles" / "cycle_001" / "tape.npz").is_file()
    # 300 steps do not open the door or place the cube: the report says why, per spec.
    failures = s["evaluation"]["failures"]
    assert failures and failures[0]["episode"] == "seed 17, episode 1"
    assert all(not e["holds"] for e in failures[0]["explanations"])
    report = (out / "report.md").read_text()
    assert "## Why evaluation episodes failed" in report and "violated" in report


def lake_run_past_its_first_cycle(out: Path, timesteps: int, cycles: int) -> subprocess.Popen[bytes]:
    """A FrozenLake 4x4 `stlc run` in a child process, returned once its first cycle is on
    disk (the run is still going: the tests below stop it there). Its stderr goes to
    `out`'s sibling `stderr.txt` (a file, not a pipe nobody reads while it runs)."""
    cmd = [
        str(STLC),
        "run",
        str(TASKS / "frozenlake4x4.task"),
        "--set",
        f"learn.timesteps={timesteps}",
        "--set",
        f"learn.cycles={cycles}",
        "--out",
        str(out),
        "--no-progress",
    ]
    env = {**os.environ, "STLC_PYTHON": sys.executable}
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out.parent / "stderr.txt", "wb") as err:
        p = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=err)
    state = out / "state.json"
    deadline = time.time() + 600
    while time.time() < deadline and p.poll() is None:
        if state.is_file() and json.loads(state.read_text())["cycle"] >= 1:
            break
        time.sleep(0.05)
    assert p.poll() is None, "the run finished before it could be stopped"
    return p


def test_kill_9_then_resume(tmp_path: Path) -> None:
    out = tmp_path / "lake"
    state = out / "state.json"
    p = lake_run_past_its_first_cycle(out, timesteps=16000, cycles=4)
    time.sleep(0.5)  # somewhere inside the next cycle
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    done = json.loads(state.read_text())["cycle"]
    assert 1 <= done < 4
    first = (out / "cycles" / "cycle_001" / "policy.zip").read_bytes()
    r = stlc_run("--resume", str(out), out=out, check=False)
    # `--out` is ignored with --resume; the run continues in place.
    assert r.returncode == 0, r.stderr
    assert_complete_run_dir(out, 4)
    assert [int(m["cycle"]) for m in metrics(out)] == [1, 2, 3, 4]
    assert (out / "cycles" / "cycle_001" / "policy.zip").read_bytes() == first
    assert summary(out)["timesteps"] >= 16000


def test_sigterm_stops_a_run_like_ctrl_c(tmp_path: Path) -> None:
    # A run in the background (`nohup stlc run ... &`) ignores SIGINT: `kill PID` is how
    # it is stopped, and it must say how to go on, like Ctrl-C, not die without a word.
    out = tmp_path / "lake"
    state = out / "state.json"
    p = lake_run_past_its_first_cycle(out, timesteps=40000, cycles=10)
    p.send_signal(signal.SIGTERM)
    p.wait(timeout=120)
    err = (tmp_path / "stderr.txt").read_text()
    assert p.returncode == 130, err
    assert f"interrupted: stlc run --resume {out} goes on from the last finished cycle" in err
    assert "Traceback" not in err
    # What it had finished is intact: the state names a cycle whose checkpoint is there.
    done = json.loads(state.read_text())["cycle"]
    assert 1 <= done < 10
    assert (out / "cycles" / f"cycle_{done:03d}" / "policy.zip").is_file()


def test_an_interrupt_handled_inside_a_string_exec_still_exits_130(tmp_path: Path) -> None:
    # The stop can land while a dataclass is being built (exec of a string); CPython then
    # remembers the interrupt and `python -m` exits by SIGINT (-2) after a clean 130. This
    # is the shape of `python -m stlc.learn`: the interrupt is handled, `exit_status` makes
    # CPython forget it. Without it this CPython exits -2 here.
    (tmp_path / "stopped.py").write_text(
        "import sys\n"
        "from stlc.learn.__main__ import exit_status\n"
        "try:\n"
        "    exec('raise KeyboardInterrupt')\n"
        "except KeyboardInterrupt:\n"
        "    pass\n"
        "sys.exit(exit_status(130) if sys.argv[1] == 'fixed' else 130)\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")])}
    fixed = subprocess.run([sys.executable, "-m", "stopped", "fixed"], env=env, cwd=tmp_path)
    assert fixed.returncode == 130
    bare = subprocess.run([sys.executable, "-m", "stopped", "bare"], env=env, cwd=tmp_path)
    # What the helper works around, on the CPython this project pins (3.11).
    if sys.version_info[:2] == (3, 11):
        assert bare.returncode == -signal.SIGINT


def test_bad_inputs_get_clear_messages(tmp_path: Path) -> None:
    broken = ROOT / "tests/fixtures/diagnostics/18_unknown_obs_field.task"
    r = stlc_run(str(broken), out=tmp_path / "a", check=False)
    assert r.returncode == 1 and "error" in r.stderr
    assert not (tmp_path / "a").exists()

    src = (TASKS / "frozenlake4x4.task").read_text().replace("source = scripted", 'source = file("nope.npz")')
    missing = tmp_path / "missing.task"
    missing.write_text(src)
    r = stlc_run(str(missing), out=tmp_path / "b", check=False)
    # The checker itself reports a demo file that does not exist (with its span).
    assert r.returncode == 1 and "nope.npz" in r.stderr

    # Demonstrations of another task: the message names the field that is missing.
    r = stlc_run(
        str(TASKS / "frozenlake4x4.task"),
        "--set",
        f'demos.path="{TASKS / "demos/panda_reach.npz"}"',
        out=tmp_path / "c",
        check=False,
    )
    assert r.returncode != 0 and "goal_dist" in r.stderr

    # The environment's package is missing: say which.
    code = (
        "import sys; sys.modules['panda_gym'] = None\n"
        "from stlc.learn.__main__ import main\n"
        f"sys.exit(main(['run', {str(TASKS / 'panda_reach.task')!r}, '--out', {str(tmp_path / 'd')!r},"
        " '--no-progress', '--set', 'learn.timesteps=10']))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "panda_gym" in r.stderr, r.stderr


def test_relabel_rewrites_the_replay_buffer(tmp_path: Path) -> None:
    import stlc
    import torch
    from reward_models import Linear
    from stlc.learn import training
    from stlc.learn.features import FeatureModel, Featurizer

    torch.set_num_threads(1)
    for her in (True, False):
        task = stlc.load(
            TASKS / "panda_reach.task",
            overrides=[f"learn.her={'true' if her else 'false'}", "learn.learning_starts=1000"],
        )
        settings = training.reward_settings(task)
        feat = Featurizer(task)

        holder = training.RewardHolder(FeatureModel(Linear(-1.0), feat, settings.offset))
        venv = training.build_vec_env(task, 0, holder)
        agent = training.build_agent(task, venv, 0, None)
        tape = training.RewardTape(task.learn.replay_size, venv.num_envs)
        agent.learn(300, callback=[training.tape_callback(tape, settings.beta)])
        buf = agent.replay_buffer
        n = buf.pos
        assert n == 300
        before = buf.rewards[:n].copy()
        # What the env paid is what the tape reproduces with the same model.
        assert training.relabel(agent, tape, holder, settings.shaping_gamma) == n
        np.testing.assert_allclose(buf.rewards[:n], before, rtol=1e-5, atol=1e-6)
        holder.model = FeatureModel(Linear(-3.0), feat, settings.offset)
        assert training.relabel(agent, tape, holder, settings.shaping_gamma) == n
        assert tape.x is not None
        d = np.asarray(feat(tape.x[:n, 0]))[:, 0]
        expect = -3.0 * d - settings.offset + tape.bonus[:n, 0]
        np.testing.assert_allclose(buf.rewards[:n, 0], expect, rtol=1e-5, atol=1e-5)
        assert not np.allclose(buf.rewards[:n], before)
        venv.close()
