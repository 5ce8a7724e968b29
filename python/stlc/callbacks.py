"""`STLCallback`: a Stable-Baselines3 callback that logs each finished episode's STL values.

>>> from stlc.callbacks import STLCallback
>>> model = SAC("MlpPolicy", gym.make("stlc/panda_reach"))
>>> model.learn(10_000, callback=STLCallback())

It reads what a `stlc.wrappers.SignalRecorder` (inside every `stlc/<task>` env) puts in the
info of an episode's last step, and records into the SB3 logger, averaged over the episodes
that ended since the last dump (CSV, TensorBoard, stdout, as the model's logger is set up):

| key | value |
|---|---|
| `stl/<spec>` | mean robustness ρ (−inf when an episode violated the spec without a finite margin) |
| `stl/<spec>/normalized` | mean normalised robustness ν (in [−1, 1], finite, comparable across specs) |
| `stl/<spec>/satisfied` | fraction of the episodes with ρ > 0 |
| `episode/pga` | mean PGA of the episodes (the task's `learn.pga_lambda`) |
| `episode/success_rate` | fraction of the episodes with `info["is_success"]` (the environment's criterion) |
| `episode/env_return` | mean return of the environment's own reward (where the info has `env_return`) |

`stlc run`'s training envs put `env_return` in the info: the environment's own reward is
logged there, never trained on. The `stl/` keys are those of the info; the aggregates
are under `episode/`, so no spec name can collide with them.
"""

from __future__ import annotations

from typing import Any

from stable_baselines3.common.callbacks import BaseCallback

__all__ = ["STLCallback", "episode_values"]

SUFFIX = "/normalized"


def episode_values(info: dict[str, Any]) -> dict[str, float]:
    """The logger values of one episode from its last step's info: empty when the info
    has no STL values (the episode was not recorded by a `SignalRecorder`)."""
    out: dict[str, float] = {}
    for key, value in info.items():
        if not (key.startswith("stl/") and key.endswith(SUFFIX)):
            continue
        spec = key[len("stl/") : -len(SUFFIX)]
        raw = float(info[f"stl/{spec}"])
        out[f"stl/{spec}"] = raw
        out[f"stl/{spec}/normalized"] = float(value)
        out[f"stl/{spec}/satisfied"] = float(raw > 0)
    if not out:
        return out
    if "stl_pga" in info:
        out["episode/pga"] = float(info["stl_pga"])
    if "is_success" in info:
        out["episode/success_rate"] = float(bool(info["is_success"]))
    if "env_return" in info:
        out["episode/env_return"] = float(info["env_return"])
    return out


class STLCallback(BaseCallback):
    """Logs the STL values of every finished episode (see the module's table).

    `verbose`: as SB3's. Works with any algorithm and any number of environments; an
    episode ends where `dones[i]` is true (SB3 puts the final info there)."""

    def __init__(self, verbose: int = 0) -> None:
        super().__init__(verbose)
        #: Episodes seen with STL values, over the whole run.
        self.episodes = 0

    def _on_step(self) -> bool:
        dones = self.locals.get("dones")
        infos = self.locals.get("infos")
        if dones is None or infos is None:
            return True
        for done, info in zip(dones, infos):
            if not done:
                continue
            values = episode_values(info)
            if not values:
                continue
            self.episodes += 1
            for key, value in values.items():
                # A mean over an episode at -inf stays -inf: what the episodes say.
                self.logger.record_mean(key, value)
        return True
