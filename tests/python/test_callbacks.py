"""`stlc.callbacks.STLCallback` in a real (tiny) SB3 run: what it writes to the logger's CSV."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import gymnasium as gym
import stlc
from stable_baselines3 import A2C
from stable_baselines3.common.logger import configure
from stlc.callbacks import STLCallback, episode_values

ROOT = Path(__file__).resolve().parents[2]


def test_a2c_on_frozenlake_logs_flat_stl_values(tmp_path: Path) -> None:
    env = gym.make("stlc/frozenlake4x4")
    model = A2C("MlpPolicy", env, n_steps=5, seed=0, device="cpu")
    model.set_logger(configure(str(tmp_path), ["csv"]))
    callback = STLCallback()
    model.learn(total_timesteps=300, callback=callback, log_interval=10)
    rows = list(csv.DictReader((tmp_path / "progress.csv").open()))
    assert rows and callback.episodes > 0
    specs = stlc.load(ROOT / "tasks" / "frozenlake4x4.task").spec_names
    keys = [f"stl/{s}{suffix}" for s in specs for suffix in ("", "/normalized", "/satisfied")]
    for key in [*keys, "episode/pga", "episode/success_rate"]:
        assert key in rows[0], key
    logged = [r for r in rows if r["stl/reach"] != ""]
    assert logged
    for r in logged:
        for s in specs:
            assert -1.0 <= float(r[f"stl/{s}/normalized"]) <= 1.0
            assert 0.0 <= float(r[f"stl/{s}/satisfied"]) <= 1.0
            # ρ > 0 exactly when ν > 0, so a spec never satisfied has a mean ν <= 0.
            if float(r[f"stl/{s}/satisfied"]) == 0.0:
                assert float(r[f"stl/{s}/normalized"]) <= 0.0
        assert 0.0 <= float(r["episode/success_rate"]) <= 1.0
        assert math.isfinite(float(r["episode/pga"]))
    env.close()


def test_episode_values_of_one_info() -> None:
    info = {
        "stl/reach": 0.5,
        "stl/reach/normalized": 0.46,
        "stl/quick": -math.inf,
        "stl/quick/normalized": -1.0,
        "stl_pga": -0.8,
        "is_success": False,
        "TimeLimit.truncated": False,
    }
    assert episode_values(info) == {
        "stl/reach": 0.5,
        "stl/reach/normalized": 0.46,
        "stl/reach/satisfied": 1.0,
        "stl/quick": -math.inf,
        "stl/quick/normalized": -1.0,
        "stl/quick/satisfied": 0.0,
        "episode/pga": -0.8,
        "episode/success_rate": 0.0,
    }
    # An episode not recorded by a SignalRecorder: nothing (not a success rate alone).
    assert episode_values({"is_success": True}) == {}


def test_callback_ignores_steps_without_episode_ends() -> None:
    cb = STLCallback()
    cb.locals = {"dones": [False], "infos": [{"stl/reach/normalized": 1.0, "stl/reach": 1.0}]}
    assert cb._on_step() is True and cb.episodes == 0
