"""Gymnasium ids for task files: `gym.make("stlc/door")`, `gym.make("stlc/Task-v0", task=path)`.

>>> import gymnasium as gym, stlc
>>> env = gym.make("stlc/frozenlake4x4")                 # a task shipped with stlc, by name
>>> env = gym.make("stlc/Task-v0", task="my/reach.task")  # any task file
>>> env.spec.id
'stlc/Task-v0'

Each id builds a `stlc.gym_env.TaskGymEnv`: the environment the task declares (`stlc.envs.make`) inside a
`SignalRecorder`, so the last step of an episode has the task's robustness in `info`
(`stl/<spec>`, floats a `Monitor` CSV holds). The reward is the environment's own.

Gymnasium 1.x has no plugin entry points (1.0 removed them), so the ids exist once `stlc`
is imported: `import stlc` registers them when gymnasium is already imported, else as soon
as gymnasium is (an import hook, so `import stlc` stays light). `gym.make("stlc:stlc/door")`
imports stlc itself; rl-zoo: `--gym-packages stlc`.

Named ids are the task files in `$STLC_TASK_PATH` (directories separated by `os.pathsep`),
then those shipped with stlc (the paper's tasks).
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import importlib.util
import os
import re
import sys
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType

NAMESPACE = "stlc"
TASK_ID = f"{NAMESPACE}/Task-v0"
ENTRY_POINT = "stlc.gym_env:TaskGymEnv"

__all__ = [
    "NAMESPACE",
    "TASK_ID",
    "named_tasks",
    "register_envs",
    "register_when_gymnasium_is_imported",
    "task_dirs",
]

TASK_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def task_dirs() -> list[Path]:
    """Where named tasks are looked for, in order: `$STLC_TASK_PATH`, then the tasks shipped
    with stlc (`stlc/tasks` in an installed wheel, `tasks/` of a source checkout)."""
    dirs = [Path(p) for p in os.environ.get("STLC_TASK_PATH", "").split(os.pathsep) if p]
    here = Path(__file__).resolve().parent
    dirs += [here / "tasks", here.parent.parent / "tasks"]
    return [d for d in dirs if d.is_dir()]


def named_tasks() -> dict[str, Path]:
    """Task name (the file's stem) -> task file; the first directory that has a name wins."""
    found: dict[str, Path] = {}
    for d in task_dirs():
        for p in sorted(d.glob("*.task")):
            # A stem that is not an identifier would not read back as the same id.
            if TASK_NAME.fullmatch(p.stem) and p.stem != "Task":
                found.setdefault(p.stem, p.resolve())
    return found


def register_envs() -> list[str]:
    """Register `stlc/Task-v0` and `stlc/<name>` for each named task not yet registered;
    returns the ids this call added. Safe to call any number of times."""
    from gymnasium.envs.registration import register, registry

    added: list[str] = []
    if TASK_ID not in registry:
        register(TASK_ID, entry_point=ENTRY_POINT)
        added.append(TASK_ID)
    for name, path in named_tasks().items():
        env_id = f"{NAMESPACE}/{name}"
        if env_id not in registry:
            register(env_id, entry_point=ENTRY_POINT, kwargs={"task": str(path)})
            added.append(env_id)
    return added


class _RegisterAfterGymnasium(importlib.abc.MetaPathFinder):
    """Registers the ids right after `gymnasium` is first imported, without importing it
    before anyone asks for it."""

    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        if fullname != "gymnasium":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(fullname)
        loader = spec.loader if spec is not None else None
        if loader is None:
            return spec
        run = loader.exec_module

        def exec_module(module: ModuleType) -> None:
            run(module)
            import stlc.registration

            stlc.registration.register_envs()

        loader.exec_module = exec_module  # type: ignore[method-assign]
        return spec


def register_when_gymnasium_is_imported() -> None:
    """`register_envs()` now if gymnasium is imported, else right after it is."""
    if "gymnasium" in sys.modules:
        # None: blocked (a `sys.modules[name] = None`), nothing to register with.
        if sys.modules["gymnasium"] is not None:
            register_envs()
    elif not any(isinstance(f, _RegisterAfterGymnasium) for f in sys.meta_path):
        sys.meta_path.insert(0, _RegisterAfterGymnasium())
