"""A run directory's trained policy, read back to act: the final one (`DIR/final/`) or
a finished cycle's (`DIR/cycles/cycle_NNN/`), with the observation normaliser it was
trained with. `stlc enjoy` replays it; the report's trajectory figure rolls it out.

Only what acting needs is read: `policy.zip` and, where the run normalised
observations, `vecnormalize.pkl` (the statistics, without the training env). An
off-policy agent is loaded without its replay buffer: HER's buffer needs the training
env to be built, and acting needs no buffer at all, so the saved buffer settings are
replaced by a one-transition plain buffer (`_NO_BUFFER`). BC, GAIL and AIRL runs
(baselines.py) keep only a final PPO policy, with no normaliser.
"""

from __future__ import annotations

import pickle
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import _checks
from .rundir import RunDir, RunDirError

__all__ = ["SavedPolicy", "load", "open_run"]

# What replaces an off-policy agent's buffer settings when it is loaded to act.
_NO_BUFFER: dict[str, Any] = {"replay_buffer_class": None, "replay_buffer_kwargs": {}, "buffer_size": 1}


@dataclass
class SavedPolicy:
    """A policy ready to act (`act(observation) -> action`, deterministic)."""

    task: Any
    # "the final policy" or "the policy of cycle 3"
    source: str
    # The cycle it comes from (None: final/).
    cycle: int | None
    directory: Path
    act: Callable[[Any], Any]
    # Set when the final policy was asked for and the run has none yet: what was used instead.
    note: str = ""


def open_run(root: str | Path, task: Any = None) -> tuple[RunDir, Any]:
    """The run directory and its task (as it ran: task.task with config.json's
    overrides), or RunDirError with one line saying what is missing."""
    import stlc

    rd = RunDir(root)
    if not rd.root.exists():
        raise RunDirError(f"{rd.root}: no such directory")
    if not rd.root.is_dir():
        raise RunDirError(f"{rd.root} is a file, not a run directory")
    if not (rd.root / "task.task").is_file():
        raise RunDirError(
            f"{rd.root} is not a run directory (no task.task; `stlc run TASK --out DIR` makes one)"
        )
    if not (rd.root / "config.json").is_file():
        raise RunDirError(
            f"{rd.root} has no policy yet: the run stopped while it was being set up (no config.json)"
        )
    if task is None:
        overrides = [str(o) for o in rd.config().get("overrides", [])]
        task = stlc.load(rd.root / "task.task", overrides=overrides or None)
    return rd, task


def _imitation(task: Any) -> bool:
    from .methods import IMITATION

    return bool(task.learn.algo in IMITATION)


def _span(cycles: list[int]) -> str:
    return f"cycle {cycles[0]}" if len(cycles) == 1 else f"cycles {cycles[0]}–{cycles[-1]}"


def locate(rd: RunDir, task: Any, cycle: int | None, finishing: bool = False) -> tuple[Path, int | None, str]:
    """The directory holding the policy to replay, its cycle, and a note when the final
    policy was asked for but the run is not finished. RunDirError when there is none.
    `finishing`: the caller is the run itself, which has written final/ and not yet
    summary.json (its final report)."""
    done = rd.finished_cycles()
    if cycle is not None:
        if _imitation(task):
            raise RunDirError(
                f"--cycle {cycle}: a {task.learn.algo.upper()} run has no cycles, only its final "
                f"policy (leave out --cycle)"
            )
        if not done:
            raise RunDirError(f"--cycle {cycle}: {rd.root} has no finished cycle yet")
        if cycle not in done:
            raise RunDirError(f"--cycle {cycle}: {rd.root} has finished {_span(done)}")
        return rd.cycle(cycle), cycle, ""
    # final/ is written in place before summary.json, which is written last: without
    # it a final policy may be half-written (a run stopped while it finished). The final
    # report is written between the two, by the run that has just written final/.
    if (rd.root / "final" / "policy.zip").is_file() and (finishing or (rd.root / "summary.json").is_file()):
        return rd.root / "final", None, ""
    if done and not _imitation(task):
        last = done[-1]
        note = f"the run is not finished: replaying cycle {last}, its last finished cycle"
        return rd.cycle(last), last, note
    raise RunDirError(
        f"{rd.root} has no policy yet: no cycle has finished (stlc run --resume {rd.root} goes on)"
    )


def _read(path: Path, reader: Callable[[Path], Any]) -> Any:
    from .checkpoint import _read as read_checked

    return read_checked(path, reader)


def _normaliser(path: Path) -> Any:
    """The VecNormalize statistics alone (`VecNormalize.load` would also want the env)."""
    with open(path, "rb") as f:
        vn = pickle.load(f)
    if not hasattr(vn, "normalize_obs"):
        raise ValueError(f"not a VecNormalize ({type(vn).__name__})")
    return vn


def load(
    root: str | Path, cycle: int | None = None, task: Any = None, finishing: bool = False
) -> SavedPolicy:
    """The policy of the run in `root`: the final one, or cycle `cycle`'s. Without
    `cycle` and without a final policy (a run still going, or interrupted), the last
    finished cycle's, with a `note` saying so. `task`: the run's task when the caller
    has it already (the report); `finishing`: the final report of the run that has just
    written final/ (which then is the policy to replay, though summary.json is not yet
    written)."""
    from . import training

    if cycle is not None:
        # `True` would be "cycle True", `1.0` a format error deep in a message.
        cycle = _checks.integer("cycle", cycle, 1)
    rd, task = open_run(root, task)
    where, c, note = locate(rd, task, cycle, finishing)
    training.use_threads(int(task.learn.threads))
    if _imitation(task):
        from stable_baselines3 import PPO

        cls: Any = PPO
        custom: dict[str, Any] = {}
    else:
        cls = training.agent_class(task)
        custom = dict(_NO_BUFFER) if training.is_off_policy(task.learn.algo) else {}
    model = _read(where / "policy.zip", lambda p: cls.load(str(p), device="cpu", custom_objects=custom))
    vn = where / "vecnormalize.pkl"
    norm = _read(vn, _normaliser) if vn.is_file() or not _imitation(task) else None
    source = "the final policy" if c is None else f"the policy of cycle {c}"
    return SavedPolicy(
        task=task,
        source=source,
        cycle=c,
        directory=where,
        act=training.policy_fn(model, norm, deterministic=True),
        note=note,
    )
