"""Demonstrations on the REAL environments: the scripted experts succeed when asked for an
optimal demo and make the requested mix of successes and failures; demo files round-trip;
`load_demos` rejects broken or foreign files naming the field; the committed sets in
tasks/demos/ load, validate and carry the robustness their fields give; the RL expert
works end to end on FrozenLake with a tiny budget. About 40 s on two cores."""

from __future__ import annotations

import io
import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import stlc
import stlc.envs
from stlc.learn.demos import (
    default_demos_path,
    demo_fields,
    demo_robustness,
    generate_demos,
    load_demos,
    main_demos,
    read_demos,
    write_demos,
)
from stlc.learn.episode import Episode, rollout, signals_of
from stlc.learn.experts import Optimality, family, plan, scripted_policy

ROOT = Path(__file__).resolve().parents[2]
TASKS = ROOT / "tasks"
COMMITTED = ["frozenlake4x4", "frozenlake8x8", "panda_reach", "pick_place", "door"]
SHORTEST = {"frozenlake4x4": 6, "frozenlake8x8": 14}


def task(name: str) -> Any:
    return stlc.load(TASKS / f"{name}.task")


def optimal_episode(t: Any, seed: int = 0) -> Episode:
    env = stlc.envs.make(t, seed=seed)
    try:
        return rollout(env, scripted_policy(t, env, Optimality(), np.random.default_rng(seed)), seed=seed)
    finally:
        env.close()


def check_mix(t: Any, episodes: list[Episode], count: int, successful: int) -> None:
    assert len(episodes) == count
    assert [ep.success for ep in episodes] == [True] * successful + [False] * (count - successful)
    seeds = [ep.meta["seed"] for ep in episodes]
    assert len(set(seeds)) == count, "every demo has its own seed"
    for ep in episodes:
        assert ep.meta["target"] == ep.success
        raw, norm = demo_robustness(t, ep)
        assert ep.meta["robustness"] == raw and ep.meta["robustness_normalized"] == norm
        assert set(ep.fields) == set(demo_fields(t))
        assert len(ep.actions) == len(ep.rewards) == ep.length - 1


# ---------------------------------------------------------------------------------------
# The scripted experts


@pytest.mark.parametrize("name", ["frozenlake4x4", "frozenlake8x8"])
def test_frozenlake_optimal_is_a_shortest_path(name: str) -> None:
    t = task(name)
    ep = optimal_episode(t)
    assert ep.success
    assert ep.length - 1 == SHORTEST[name]
    raw, _ = demo_robustness(t, ep)
    # quick = 2·shortest − steps: the shortest path meets it with margin `shortest`.
    assert raw["reach"] > 0 and raw["safe"] > 0 and raw["quick"] == SHORTEST[name]


@pytest.mark.parametrize("name", ["frozenlake4x4", "frozenlake8x8"])
def test_frozenlake_mix_as_the_task_asks(name: str) -> None:
    t = task(name)
    episodes, prov = generate_demos(t)
    check_mix(t, episodes, t.demos.count, t.demos.successful)
    lengths = [ep.length for ep in episodes if ep.success]
    assert lengths == sorted(lengths) and len(set(lengths)) == len(lengths), "detours get longer"
    assert prov["expert"] == {"source": "scripted", "name": "scripted:frozenlake"}
    failures = [ep for ep in episodes if not ep.success]
    assert all(demo_robustness(t, ep)[0]["reach"] < 0 for ep in failures)


def test_frozenlake_failure_modes() -> None:
    t = task("frozenlake4x4")
    env = stlc.envs.make(t, seed=0)
    hole = rollout(env, scripted_policy(t, env, Optimality(fail="hole"), np.random.default_rng(0)), seed=0)
    assert not hole.success and hole.fields["hole_dist"][-1] == 0.0
    wander = rollout(
        env, scripted_policy(t, env, Optimality(fail="wander"), np.random.default_rng(0)), seed=0
    )
    assert not wander.success and wander.length - 1 == t.env.episode_steps  # truncated
    assert np.all(wander.fields["hole_dist"] > 0)


def test_reach_optimal_and_mix() -> None:
    t = task("panda_reach")
    ep = optimal_episode(t)
    assert ep.success and ep.length - 1 < 15
    assert demo_robustness(t, ep)[0]["reach"] > 0.14  # ends within 5 cm of the target; δ = 0.2
    episodes, _ = generate_demos(t, source="scripted", count=3, successful=2, seed=5)
    check_mix(t, episodes, 3, 2)
    assert episodes[1].length > episodes[0].length, "the slower demo takes longer"


def test_pick_place_optimal_and_mix() -> None:
    t = task("pick_place")
    ep = optimal_episode(t)
    assert ep.success and ep.length - 1 < 40
    d = np.linalg.norm(ep.fields["achieved_goal"] - ep.fields["desired_goal"], axis=1)
    assert d[-1] < 0.05
    episodes, _ = generate_demos(t, source="scripted", count=3, successful=2, seed=11)
    check_mix(t, episodes, 3, 2)
    assert demo_robustness(t, episodes[2])[0]["place"] < 0


def test_door_optimal_opens_the_door() -> None:
    t = task("door")
    ep = optimal_episode(t, seed=3)
    assert ep.success
    hinge = ep.fields["hinge_qpos"]
    assert hinge.max() > 0.3 and int(np.argmax(hinge > 0.3)) < 250
    raw, _ = demo_robustness(t, ep)
    assert raw["open"] > 0 and raw["reach"] > 0


def test_plan_and_optimality() -> None:
    assert Optimality().to_dict() == {} and Optimality().optimal
    assert Optimality(gain=0.5, fail="drop").to_dict() == {"gain": 0.5, "fail": "drop"}
    p = plan("door", 3, 2)
    assert [ok for ok, _ in p] == [True, True, True, False, False]
    assert p[0][1].optimal and not p[1][1].optimal
    assert family(task("pick_place")) == "pick_place"
    odd = stlc.compile(
        'task t { env robosuite "Lift" { horizon = 8 }\n signal z: scalar = obs.cube_pos[2]\n'
        " spec up = eventually (z > 0.9)\n demos { } reward { } learn { algo = sac, timesteps = 10 } }"
    )
    with pytest.raises(ValueError, match="no scripted expert"):
        family(odd)


def test_gives_up_with_a_clear_error() -> None:
    with pytest.raises(RuntimeError, match=r"gave up after 3 rollouts .* 3 of 5 demonstrations"):
        # An optimal FrozenLake demo never fails: the failure cannot be made in 3 tries.
        generate_demos(task("frozenlake4x4"), count=5, successful=5, max_tries=3)
    with pytest.raises(ValueError, match="successful <= count"):
        generate_demos(task("frozenlake4x4"), count=2, successful=3)


# ---------------------------------------------------------------------------------------
# Files


@pytest.fixture(scope="module")
def reach_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    t = task("panda_reach")
    episodes, prov = generate_demos(t, source="scripted", count=2, successful=1, seed=0)
    path = tmp_path_factory.mktemp("demos") / "reach.npz"
    write_demos(path, episodes, prov)
    return path


def test_round_trip(tmp_path: Path) -> None:
    t = task("pick_place")
    episodes, prov = generate_demos(t, source="scripted", count=2, successful=1, seed=3)
    path = tmp_path / "pp.npz"
    write_demos(path, episodes, prov)
    back, side = read_demos(path, t)
    assert len(back) == 2
    for a, b in zip(episodes, back):
        assert a.success == b.success and a.meta == b.meta
        assert set(a.fields) == set(b.fields)
        for n in a.fields:
            np.testing.assert_array_equal(a.fields[n], b.fields[n])
            assert b.fields[n].dtype == np.float64
        np.testing.assert_allclose(a.actions, b.actions, rtol=1e-6)
        np.testing.assert_array_equal(a.rewards, b.rewards)
        assert isinstance(a.observations, dict) and isinstance(b.observations, dict)
        for k in a.observations:
            assert b.observations[k].dtype == np.float32
            np.testing.assert_allclose(a.observations[k], b.observations[k], rtol=1e-6)
    assert side["task"] == "pick_place" and side["env"]["id"] == "PandaPickAndPlace-v3"
    assert side["expert"]["name"] == "scripted:pick_place" and side["fields"] == demo_fields(t)
    assert side["stlc_version"] == stlc.__version__ and side["created"]
    assert [e["success"] for e in side["episodes"]] == [True, False]
    assert set(side["episodes"][0]["robustness"]) == set(t.spec_names)


def rewrite(src: Path, dst: Path, edit: Any) -> Path:
    """A copy of a demo file with `edit(arrays)` applied to its arrays (sidecar kept)."""
    with np.load(src) as data:
        arrays = {k: data[k] for k in data.files}
    edit(arrays)
    np.savez(dst, **arrays)  # type: ignore[arg-type]
    shutil.copy(src.with_suffix(".json"), dst.with_suffix(".json"))
    return dst


def test_rejects_a_missing_field(reach_file: Path, tmp_path: Path) -> None:
    bad = rewrite(reach_file, tmp_path / "bad.npz", lambda a: a.pop("ep1/fields/desired_goal"))
    with pytest.raises(ValueError, match=r"demo 1 has no field `desired_goal`"):
        load_demos(bad, task("panda_reach"))


def test_rejects_a_wrong_width(reach_file: Path, tmp_path: Path) -> None:
    def narrow(a: dict[str, np.ndarray]) -> None:
        a["ep0/fields/achieved_goal"] = a["ep0/fields/achieved_goal"][:, :2]

    bad = rewrite(reach_file, tmp_path / "bad.npz", narrow)
    with pytest.raises(
        ValueError, match=r"demo 0 field `achieved_goal` has shape \(\d+, 2\), expected \(T, 3\)"
    ):
        load_demos(bad, task("panda_reach"))


def test_rejects_nan(reach_file: Path, tmp_path: Path) -> None:
    def poison(a: dict[str, np.ndarray]) -> None:
        g = a["ep1/fields/desired_goal"].copy()
        g[4, 1] = np.nan
        a["ep1/fields/desired_goal"] = g

    bad = rewrite(reach_file, tmp_path / "bad.npz", poison)
    with pytest.raises(ValueError, match=r"demo 1 field `desired_goal` is not finite \(sample 4\)"):
        load_demos(bad, task("panda_reach"))


def test_rejects_inconsistent_lengths(reach_file: Path, tmp_path: Path) -> None:
    bad = rewrite(
        reach_file, tmp_path / "bad.npz", lambda a: a.update({"ep0/actions": a["ep0/actions"][:-1]})
    )
    with pytest.raises(ValueError, match=r"demo 0 has \d+ actions for \d+ samples"):
        load_demos(bad, task("panda_reach"))


def test_rejects_another_tasks_file(reach_file: Path) -> None:
    with pytest.raises(ValueError, match=r"demo 0 has no field `robot0_eef_pos`, which task `door` reads"):
        load_demos(reach_file, task("door"))
    with pytest.raises(ValueError, match=r"recorded on `FrozenLake-v1`.*runs `FrozenLake8x8-v1`"):
        load_demos(TASKS / "demos" / "frozenlake4x4.npz", task("frozenlake8x8"))


def test_a_missing_file_says_so(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="nope.npz"):
        load_demos(tmp_path / "nope.npz", task("panda_reach"))


# ---------------------------------------------------------------------------------------
# The committed sets


@pytest.mark.parametrize("name", COMMITTED)
def test_committed_set(name: str) -> None:
    t = task(name)
    path = default_demos_path(t)
    assert path == TASKS / "demos" / f"{name}.npz"
    episodes, prov = read_demos(path, t)
    assert len(episodes) == t.demos.count
    assert sum(ep.success for ep in episodes) == t.demos.successful
    assert prov["task"] == name and prov["env"]["id"] == t.env.id
    assert prov["command"].startswith(f"python -m stlc.learn demos tasks/{name}.task")
    side = json.loads(path.with_suffix(".json").read_text())
    assert [e["success"] for e in side["episodes"]] == [ep.success for ep in episodes]
    for ep in episodes:
        raw = np.asarray(t.robustness(signals_of(t, ep)))
        norm = np.asarray(t.robustness(signals_of(t, ep), normalized=True))
        np.testing.assert_allclose([ep.meta["robustness"][n] for n in t.spec_names], raw, rtol=1e-12)
        np.testing.assert_allclose(
            [ep.meta["robustness_normalized"][n] for n in t.spec_names], norm, rtol=1e-12
        )
        assert ep.meta["target"] == ep.success
    assert path.stat().st_size < 1_000_000


# ---------------------------------------------------------------------------------------
# The RL expert and the command


def test_rl_expert_frozenlake_end_to_end(tmp_path: Path) -> None:
    t = task("frozenlake4x4")
    episodes, prov = generate_demos(t, source="expert", count=2, successful=1, expert_steps=2000, seed=0)
    check_mix(t, episodes, 2, 1)
    assert episodes[0].length - 1 == SHORTEST["frozenlake4x4"], "the trained agent walks a shortest path"
    assert prov["expert"]["name"] == "rl:a2c" and prov["expert"]["steps"] == 2000
    assert prov["expert_steps"] == 2000
    write_demos(tmp_path / "rl.npz", episodes, prov)
    assert len(load_demos(tmp_path / "rl.npz", t)) == 2


def test_command(tmp_path: Path) -> None:
    out = io.StringIO()
    path = tmp_path / "fl.npz"
    argv = [str(TASKS / "frozenlake4x4.task"), "--count", "3", "--successful", "2", "--out", str(path)]
    assert main_demos(argv, out=out) == 0
    lines = out.getvalue().splitlines()
    demo_lines = [line for line in lines if line.startswith("demo ")]
    assert len(demo_lines) == 3
    assert demo_lines[0].startswith("demo 0  seed 0  T=7  success  reach=+0.500")
    assert "failure" in demo_lines[2]
    assert "3 demos (2 successful" in lines[-1]
    episodes = load_demos(path, task("frozenlake4x4"))
    assert [ep.success for ep in episodes] == [True, True, False]
    side = json.loads(path.with_suffix(".json").read_text())
    assert side["command"].endswith("--count 3 --successful 2 --out " + str(path))


def test_command_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main_demos(["--count"]) == 2
    assert main_demos([str(tmp_path / "none.task")]) == 1
    assert "error:" in capsys.readouterr().err


def test_generate_demos_checks_the_kinds_of_its_counts() -> None:
    # int() would have made 2.5 into 2 demonstrations, "3" into 3 and True into 1.
    from stlc.learn.demos import generate_demos

    task = stlc.load(TASKS / "frozenlake4x4.task")
    for kw, err in [({"count": 2.5}, TypeError), ({"count": "3"}, TypeError), ({"count": True}, TypeError)]:
        with pytest.raises(err, match="count must be an int"):
            generate_demos(task, **kw)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="seed must be at least 0"):
        generate_demos(task, seed=-1)
