"""Overrides (`stlc.load(path, overrides=...)`, the CLI's `--set`) and `demos.path`."""

from __future__ import annotations

import pickle
import re
from pathlib import Path
from typing import Any

import pytest
import stlc

ROOT = Path(__file__).resolve().parents[2]
TASKS = ROOT / "tasks"
REACH = TASKS / "panda_reach.task"


def test_mapping_and_sequence_overrides() -> None:
    t = stlc.load(
        REACH,
        overrides={
            "learn.timesteps": 10000,
            "learn.frontier": "merge(min)",
            "learn.lr": 1e-3,
            "learn.her": False,
            "learn.algo": "sac",
            "learn.net": "[16, 16]",
            "reward.model": "mlp[8, 8]",
            "env.reward_type": '"dense"',
            "demos.count": 3,
        },
    )
    assert t.learn.timesteps == 10000 and t.learn.frontier == "merge(min)"
    assert t.learn.lr == pytest.approx(1e-3) and not t.learn.her and t.learn.net == (16, 16)
    assert t.reward.model == "mlp[8, 8]" and t.env.options["reward_type"] == "dense"
    assert t.demos.count == 3
    # Untouched settings keep the file's values.
    assert t.learn.gamma == 0.95 and t.learn.batch == 256
    u = stlc.load(REACH, overrides=["learn.timesteps=10000", "learn.cycles = 2", "learn.cycles=4"])
    assert u.learn.timesteps == 10000 and u.learn.cycles == 4
    v = stlc.compile(REACH.read_text(), name="reach.task", overrides=("learn.seed=9",))
    assert v.learn.seed == 9
    assert stlc.load(REACH, overrides={}).learn == stlc.load(REACH).learn


def test_python_values_become_task_language_text() -> None:
    t = stlc.load(REACH, overrides={"learn.her": True, "learn.gamma": 0.5, "learn.eval_seeds": [1, 2]})
    assert t.learn.her and t.learn.gamma == 0.5 and t.learn.eval_seeds == (1, 2)
    with pytest.raises(TypeError, match="learn.net"):
        stlc.load(REACH, overrides={"learn.net": object()})  # type: ignore[dict-item]
    with pytest.raises(TypeError, match="sequence"):
        stlc.load(REACH, overrides="learn.timesteps=5")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="block.key=value"):
        stlc.load(REACH, overrides=[5])  # type: ignore[list-item]


def bad(overrides: Any) -> stlc.CompileError:
    with pytest.raises(stlc.CompileError) as err:
        stlc.load(REACH, overrides=overrides)
    return err.value


def test_each_kind_of_bad_override_is_a_compile_error() -> None:
    cases = [
        # (override, code, column, message fragment)
        ("lern.timesteps=5", "E0070", 1, "unknown block `lern`"),
        ("learn.timestep=5", "E0026", 7, "unknown key `timestep`"),
        ("learn.timesteps", "E0070", 1, "has no `=`"),
        ("timesteps=5", "E0070", 1, "names no block"),
        ("learn.timesteps=fast", "E0060", 17, "expects an integer"),
        ("learn.gamma=2", "E0061", 13, "must be a number in (0, 1]"),
        ("learn.net=[64 64]", "E0003", 15, "unexpected"),
    ]
    for text, code, column, message in cases:
        e = bad([text])
        d = e.diagnostics[0]
        assert (d["code"], d["file"], d["range"]["start"]["line"], d["range"]["start"]["column"]) == (
            code,
            "<overrides>",
            1,
            column,
        ), (text, d)
        assert message in d["message"], (text, d)
        assert f"<overrides>:1:{column}" in e.rendered and text in e.rendered, e.rendered
    e = bad(["learn.timestep=5"])
    assert "did you mean `timesteps`?" in e.diagnostics[0]["hints"]
    # Several at once: every one is reported, each on its own line of the override text.
    e = bad(["learn.seed=1", "learn.gamma=0", "demos.count=x"])
    assert [(d["code"], d["range"]["start"]["line"]) for d in e.diagnostics] == [("E0061", 2), ("E0060", 3)]


def test_overrides_meet_the_rules_across_keys() -> None:
    e = bad({"learn.cycles": 300000})
    d = e.diagnostics[0]
    assert d["code"] == "E0061" and d["file"].endswith("panda_reach.task")
    assert d["labels"][0]["file"] == "<overrides>"
    assert bad({"learn.algo": "ppo"}).diagnostics[0]["code"] == "E0064"


def test_overridden_tasks_pickle() -> None:
    for t in [
        stlc.load(REACH, overrides={"learn.timesteps": 1234}),
        stlc.compile(REACH.read_text(), base_dir=TASKS, overrides=["learn.timesteps=1234"]),
    ]:
        u = pickle.loads(pickle.dumps(t))
        assert u.learn.timesteps == 1234 and u.learn == t.learn and u.demos == t.demos


def test_demos_path() -> None:
    door = stlc.load(TASKS / "door.task")
    assert Path(door.demos.path).is_absolute()
    assert Path(door.demos.path) == (TASKS / "demos" / "door.npz").resolve()
    assert stlc.compile(REACH.read_text()).demos.path == "demos/panda_reach.npz"
    t = stlc.compile(REACH.read_text(), base_dir=TASKS, overrides={"demos.path": '"mine/reach.npz"'})
    assert Path(t.demos.path) == (TASKS / "mine" / "reach.npz").resolve()
    assert t.to_dict()["demos"]["path"] == t.demos.path


def test_demos_path_with_a_recorded_file(tmp_path: Path) -> None:
    (tmp_path / "rec.npz").write_bytes(b"")
    src = re.sub(r"source = \w+", 'source = file("rec.npz")', REACH.read_text(), count=1)
    t = stlc.compile(src, base_dir=tmp_path)
    assert Path(t.demos.path) == (tmp_path / "rec.npz").resolve()
    with pytest.raises(stlc.CompileError) as err:
        stlc.compile(src, base_dir=tmp_path, overrides={"demos.path": '"other.npz"'})
    assert err.value.diagnostics[0]["code"] == "E0067"
    with pytest.raises(stlc.CompileError) as err:
        stlc.compile(REACH.read_text(), overrides={"demos.path": "other"})
    assert err.value.diagnostics[0]["code"] == "E0060"
