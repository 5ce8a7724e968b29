"""The Task API: loading, typed settings, robustness, prefix robustness, the monitor and
signals from observations."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import stlc

ROOT = Path(__file__).resolve().parents[2]
TASKS = ROOT / "tasks"


def door_trace(n: int = 60) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(1)
    return {
        "hinge": np.cumsum(rng.uniform(0, 0.02, n)),
        "to_handle": rng.normal(0, 0.2, (n, 3)),
        "handle": np.cumsum(rng.uniform(0, 0.03, n)),
    }


def test_load_and_typed_settings() -> None:
    t = stlc.load(TASKS / "door.task")
    # The paper's two specs and the `turn` subgoal (not in the paper; docs/results.md).
    assert t.name == "door" and t.spec_names == ["open", "reach", "turn"]
    assert t.env.kind == "robosuite" and t.env.id == "Door"
    assert t.env.sample_period == pytest.approx(0.05)
    assert t.env.action_kind == "box" and t.env.action_size == 7
    assert t.env.field("hinge_qpos").type == "scalar"
    assert t.env.field("robot0_proprio_state").source_key == "robot0_proprio-state"
    # The budget-sized Door (2.5 h on two cores) and the paper's table.
    assert t.learn.algo == "tqc" and t.learn.timesteps == 200_000 and t.learn.gamma == 0.99
    assert t.learn.backend == "sbx" and t.learn.demo_buffer == "symmetric" and t.learn.threads == 1
    assert t.learn.curve_every == 10_000 and t.learn.curve_episodes == 1
    assert t.learn.frontier == "merge(mean)" and t.learn.frontier_size == 10
    assert t.learn.eval_seeds == (17, 59, 83, 129, 251)
    paper = stlc.load(TASKS / "door_paper.task")
    assert paper.learn.timesteps == 5_000_000 and paper.learn.gamma == 0.97 and paper.learn.tau == 0.5
    assert paper.learn.frontier_size == 20 and paper.learn.backend == "sb3"
    assert paper.learn.demo_buffer == "off"
    assert paper.spec_names == ["open", "reach"] and paper.demos.path == t.demos.path
    assert t.reward.model == "mlp[16, 16, 16]" and "hinge_qpos" in t.reward.inputs
    assert t.demos.count == 5 and t.demos.successful == 3
    reach = stlc.load(TASKS / "panda_reach.task")
    assert reach.env.goal_env and reach.learn.her
    assert reach.env.field("ee_pos").source_start == 0 and reach.env.field("ee_pos").source_len == 3
    lake = stlc.load(TASKS / "frozenlake8x8.task")
    assert lake.env.action_kind == "discrete" and lake.env.sample_period is None
    assert lake.env.field("goal_dist").derived


def test_errors_name_the_culprit(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError) as info:
        stlc.load(tmp_path / "missing.task")
    assert "missing.task" in str(info.value)
    bad = (TASKS / "door.task").read_text().replace("obs.hinge_qpos", "obs.hinge_qpoz")
    with pytest.raises(stlc.CompileError) as err:
        stlc.compile(bad, name="door.task")
    assert err.value.diagnostics[0]["code"] == "E0023"
    assert "door.task:" in err.value.rendered and "hinge_qpos" in err.value.rendered
    t = stlc.load(TASKS / "door.task")
    with pytest.raises(ValueError, match="signal `to_handle` is missing from the trace.*declared `vec3`"):
        t.robustness({"hinge": np.zeros(3)})
    with pytest.raises(ValueError, match="`hinge` is NaN at sample 2"):
        t.robustness(
            {"hinge": np.array([0, 0, np.nan]), "to_handle": np.zeros((3, 3)), "handle": np.zeros(3)}
        )
    with pytest.raises(ValueError, match="no spec `nope`"):
        t.robustness_signal(door_trace(), "nope")
    with pytest.raises(
        ValueError,
        match=r"`handle_to_eef_pos` has shape \(3, 2\), but it is declared `vec3`: expected \(3, 3\)",
    ):
        t.signals_from_obs({"hinge_qpos": np.zeros(3), "handle_to_eef_pos": np.zeros((3, 2))})


def test_robustness_matches_ad_hoc_formulas() -> None:
    t = stlc.load(TASKS / "door.task")
    tr = door_trace()
    # A mapping spec -> ρ (np.asarray gives the values in spec order).
    raw = t.robustness(tr)
    assert raw["open"] == pytest.approx(stlc.robustness("eventually (hinge >= 0.3)", tr))
    assert raw["reach"] == pytest.approx(stlc.robustness("eventually (norm(to_handle) < 0.2)", tr))
    assert raw["turn"] == pytest.approx(stlc.robustness("eventually (handle >= 0.8)", tr))
    norm = t.robustness(tr, normalized=True)
    scales = [s.scale for s in t.specs]
    np.testing.assert_allclose(norm, t.learn.delta * np.tanh(np.asarray(raw) / scales))
    sig = t.robustness_signal(tr, "open")
    assert sig.shape == (60,) and sig[0] == raw["open"]


def test_prefix_robustness_is_robustness_of_each_prefix() -> None:
    for name in ["door", "panda_reach", "frozenlake4x4"]:
        t = stlc.load(TASKS / f"{name}.task")
        rng = np.random.default_rng(5)
        n = 30
        tr = {
            s.name: (
                rng.normal(0.3, 0.3, (n, int(s.type[3:])))
                if s.type.startswith("vec")
                else rng.uniform(0, 1, n)
            )
            for s in t.signals
        }
        p = t.prefix_robustness(tr)
        assert p.shape == (len(t.specs), n)
        for k in range(n):
            cut = {key: v[: k + 1] for key, v in tr.items()}
            np.testing.assert_array_equal(p[:, k], t.robustness(cut), err_msg=f"{name} t={k}")


def test_monitor_push_push_many_and_offline_agree() -> None:
    t = stlc.compile(
        (TASKS / "door.task")
        .read_text()
        .replace(
            "eventually (hinge >= 0.3)", "always[0, 5] (hinge >= 0.3 -> once[0,3] (norm(to_handle) < 0.2))"
        )
    )
    tr = door_trace(50)
    offline = {s: t.robustness_signal(tr, s) for s in t.spec_names}
    one = t.monitor()
    assert one.delays()["open"] == 5 and one.delays()["reach"] is None
    got: dict[str, list[float]] = {s: [] for s in t.spec_names}
    for k in range(50):
        one.push({name: v[k] for name, v in tr.items()})
        for s, v in one.verdicts().items():
            got[s].extend(v)
    # Bounded spec: all but the last 5 values are final, and equal the offline ones.
    assert len(got["open"]) == 45 and len(got["reach"]) == 0
    np.testing.assert_array_equal(got["open"], offline["open"][:45])
    one.finish()
    for s, v in one.verdicts().items():
        got[s].extend(v)
    many = t.monitor()
    many.push_many({k: v[:20] for k, v in tr.items()})
    many.push_many({k: v[20:] for k, v in tr.items()})
    many.finish()
    for s in t.spec_names:
        np.testing.assert_array_equal(got[s], offline[s])
        np.testing.assert_array_equal(many.current()[s], offline[s])


def test_signals_from_observations() -> None:
    t = stlc.load(TASKS / "panda_reach.task")
    assert t.fields_read == ["achieved_goal", "desired_goal"]
    rng = np.random.default_rng(2)
    ag, dg = rng.normal(size=(20, 3)), rng.normal(size=(20, 3))
    sig = t.signals_from_obs({"achieved_goal": ag, "desired_goal": dg})
    np.testing.assert_allclose(sig["d"], np.linalg.norm(ag - dg, axis=1))
    lake = stlc.compile(
        (TASKS / "frozenlake4x4.task")
        .read_text()
        .replace("signal hole_dist", "signal bad: bool = obs.hole\n  signal hole_dist")
        .replace("spec safe  = always (hole_dist > 0.5)", "spec safe  = always (hole_dist > 0.5 && !bad)")
    )
    s = lake.signals_from_obs(
        {"goal_dist": np.array([6.0, 5.0]), "hole_dist": np.array([1.0, 0.0]), "hole": np.array([0.0, 1.0])}
    )
    np.testing.assert_array_equal(s["bad"], [0.0, 1.0])


def test_tasks_pickle() -> None:
    import pickle

    for t in [stlc.load(TASKS / "door.task"), stlc.compile((TASKS / "panda_reach.task").read_text())]:
        u = pickle.loads(pickle.dumps(t))
        assert u.name == t.name and u.spec_names == t.spec_names and u.learn == t.learn
