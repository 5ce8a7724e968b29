"""Reading a run back for `--resume`: the last finished cycle whose files are intact.

Every file a resumed run needs is read before it trains: the cycle's frontier, the
observation normaliser, the policy, the reward model and, off-policy, the replay buffer
and its reward tape, which must belong to that policy (as many transitions as it took
steps). A file that is missing or unreadable sets its cycle aside (`damaged/`) with a
warning naming the file, and the cycle before is tried; with none left the run starts
over from its saved task and demonstrations. Earlier cycles keep no replay buffer (see
rundir.py), so an off-policy run that falls back goes on with an empty one, and says so.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .episode import Episode, load_episodes
from .rundir import DamagedFile, RunDir, reason_of

__all__ = ["Checkpoint", "committed_state", "load_latest"]

Warn = Callable[[str], None]


@dataclass
class Checkpoint:
    cycle: int
    frontier: list[Episode]
    venv: Any
    agent: Any
    reward_model: Any
    tape: Any
    metrics: list[dict[str, Any]] = field(default_factory=list)
    wall_s: float = 0.0
    converged: bool = False
    planned_steps: int | None = None


def committed_state(rd: RunDir, warn: Warn) -> dict[str, Any] | None:
    """state.json; when it is unreadable, the same rebuilt from the cycle directories
    (each cycle's cycle.json holds its metrics row), with a warning. None: no cycle
    finished."""
    try:
        return rd.state()
    except DamagedFile as e:
        rows = []
        for c in rd.finished_cycles():
            try:
                rows.append(rd.cycle_record(c))
            except DamagedFile:
                break
        if not rows or [int(r.get("cycle", -1)) for r in rows] != list(range(1, len(rows) + 1)):
            warn(f"warning: {e}; no cycle directory to rebuild it from")
            return None
        warn(f"warning: {e}; rebuilt it from cycles/ (last finished cycle {len(rows)})")
        state = _state_from(rows)
        rd.write_json(rd.root / "state.json", state)
        return state


def _state_from(records: list[dict[str, Any]]) -> dict[str, Any]:
    metrics = [{k: v for k, v in r.items() if k not in ("update", "planned_steps")} for r in records]
    last = records[-1]
    return {
        "cycle": int(last["cycle"]),
        "metrics": metrics,
        "wall_s": float(last.get("wall_s", 0.0)),
        "converged": bool(last.get("converged", False)),
    }


def _read(path: Path, reader: Callable[[Path], Any]) -> Any:
    if not path.is_file():
        raise DamagedFile(path, "missing")
    try:
        return reader(path)
    except (ModuleNotFoundError, DamagedFile):
        raise  # a missing package is not a damaged file (the caller names the package)
    except Exception as e:  # pickle, zip, numpy, json, SB3: each has its own errors
        raise DamagedFile(path, reason_of(e)) from None


def load_cycle(
    rd: RunDir, task: Any, c: int, base_venv: Any, off_policy: bool, *, last: bool, warn: Warn
) -> Checkpoint:
    """Everything cycle `c` left, read and checked; DamagedFile names the first bad file."""
    from stable_baselines3.common.vec_env import VecNormalize

    from . import training
    from .methods import learns_reward
    from .reward import load_reward_model

    d = rd.cycle(c)
    record = _read(d / "cycle.json", lambda p: rd.cycle_record(c))
    _read(d / "frontier_next.json", rd.read_json)  # named itself, not through the .npz
    frontier = _read(d / "frontier_next.npz", lambda p: load_episodes(p)[0])
    if not frontier:
        raise DamagedFile(d / "frontier_next.npz", "no episodes in it")
    venv = _read(d / "vecnormalize.pkl", lambda p: VecNormalize.load(str(p), base_venv))
    cls = training.agent_class(task)
    device = training.device_for(task)
    agent = _read(d / "policy.zip", lambda p: cls.load(str(p), env=venv, device=device))
    # A run with no learned reward (environment reward, constant) fits none (alstl.py).
    model = _read(d / "reward_model.npz", load_reward_model) if learns_reward(task) else None
    tape = training.RewardTape(1, venv.num_envs)
    if off_policy:
        replay, tape_path = d / "replay.pkl", d / "tape.npz"
        if last and not replay.is_file() and (rd.checkpoint / "replay.pkl").is_file():
            # A run directory from before the buffer moved into the cycle's directory.
            replay, tape_path = rd.checkpoint / "replay.pkl", rd.checkpoint / "tape.npz"
        if replay.is_file() or tape_path.is_file():
            _read(replay, lambda p: _load_replay(agent, p))
            tape = _read(tape_path, training.RewardTape.load)
            _check_buffer(agent, tape, replay, tape_path)
        else:
            # SB3 trains from the buffer as soon as learning_starts is behind it, and HER
            # cannot sample before an episode is complete: fill it again first.
            agent.learning_starts = int(agent.num_timesteps) + int(task.learn.learning_starts)
            warn(
                f"warning: cycle {c} kept no replay buffer (only the last cycle does): training "
                f"goes on with an empty one, refilled for learn.learning_starts = "
                f"{task.learn.learning_starts} steps first"
            )
            tape = training.RewardTape(int(agent.replay_buffer.buffer_size), venv.num_envs)
    return Checkpoint(
        cycle=c,
        frontier=list(frontier),
        venv=venv,
        agent=agent,
        reward_model=model,
        tape=tape,
        planned_steps=record.get("planned_steps"),
    )


def _check_buffer(agent: Any, tape: Any, replay: Path, tape_path: Path) -> None:
    """The buffer must be the one this policy was trained with: SB3 stores one transition
    per env step, so after n steps per env it holds n (mod its size)."""
    buf = agent.replay_buffer
    # Demonstrations stored before the first step (learn.demo_buffer = prefill) are
    # transitions beyond the env steps.
    per_env = int(agent.num_timesteps) // max(1, int(buf.n_envs)) + int(getattr(buf, "stlc_prefilled", 0))
    size = int(buf.buffer_size)
    want_full, want_pos = per_env >= size, per_env % size
    if bool(buf.full) != want_full or int(buf.pos) != want_pos:
        held = size if buf.full else int(buf.pos)
        raise DamagedFile(
            replay,
            f"it holds {held} transitions per env, but the policy beside it took {per_env} steps: "
            "it belongs to another cycle",
        )
    if tuple(tape.bonus.shape) != (size, int(buf.n_envs)):
        raise DamagedFile(
            tape_path,
            f"its shape {tuple(tape.bonus.shape)} does not match the buffer's ({size}, {buf.n_envs})",
        )


def load_latest(
    rd: RunDir, task: Any, base_venv: Any, off_policy: bool, state: dict[str, Any], warn: Warn
) -> Checkpoint | None:
    """The last finished cycle that reads back intact (see the module's docstring), with
    the run's metrics up to it; None when there is none."""
    c = int(state["cycle"])
    rd.discard_after(c)
    metrics = list(state.get("metrics", []))
    while c >= 1:
        try:
            ck = load_cycle(rd, task, c, base_venv, off_policy, last=c == int(state["cycle"]), warn=warn)
        except DamagedFile as e:
            dest = rd.put_aside(c)
            then = f"resuming from cycle {c - 1} instead" if c > 1 else "starting over"
            moved = f"cycle {c} moved to {dest}, " if dest is not None else ""
            warn(f"warning: {e}; {moved}{then}")
            c -= 1
            continue
        rows = [m for m in metrics if int(m.get("cycle", 0)) <= c]
        ck.metrics = rows
        if c == int(state["cycle"]):
            ck.wall_s, ck.converged = float(state.get("wall_s", 0.0)), bool(state.get("converged", False))
            return ck
        if rows:
            ck.wall_s = float(rows[-1].get("wall_s", 0.0))
            ck.converged = bool(rows[-1].get("converged", False))
        # Record the fallback at once: a crash before the next commit resumes from here too.
        doc = {"cycle": c, "metrics": rows, "wall_s": ck.wall_s, "converged": ck.converged}
        rd.write_json(rd.root / "state.json", doc)
        return ck
    return None


def _load_replay(agent: Any, path: Path) -> None:
    """SB3's `load_replay_buffer`, without HER's warning that the last trajectory will be
    truncated: a resumed run starts from a fresh reset, so the unfinished episode of the
    checkpoint must end there, which is what the truncation does. The warning tells the
    user to pass an argument that `stlc run --resume` does not take."""
    import warnings

    with warnings.catch_warnings():
        warnings.filterwarnings(
            "ignore", message="The last trajectory in the replay buffer will be truncated"
        )
        agent.load_replay_buffer(str(path))
