"""The run directory of `stlc run`, and how a run survives `kill -9`.

    DIR/task.task            the task file as run (a `file(...)` demo source points at DIR/demos.npz)
    DIR/config.json          the effective configuration (overrides applied), seed, versions,
                             and under `resumed` every --resume with its overrides
    DIR/demos.npz (+ .json)  the demonstrations used
    DIR/cycles/cycle_NNN/    per finished cycle: reward_model.npz, policy.zip, vecnormalize.pkl,
                             frontier.npz/.json, candidate.npz/.json, frontier_next.npz/.json,
                             graph.json, cycle.json; off-policy runs also replay.pkl and tape.npz
                             (the replay buffer and its reward tape, in the last cycle only);
                             a run with no learned reward (reward.source = env_* or
                             constant) fits no model, so it has no reward_model.npz
    DIR/state.json           the last finished cycle (written after its directory, atomically)
    DIR/.lock                held (flock) by the process working on the run
    DIR/metrics.csv          one row per cycle
    DIR/tb/                  TensorBoard logs
    DIR/monitor/             one SB3 Monitor CSV per training env (train_<i>.monitor.csv)
    DIR/damaged/cycle_NNN/   a cycle set aside by --resume because a file of it was unreadable
    DIR/plots/*.png, DIR/report.md   after every cycle (the evaluation added at the end)
    DIR/final/, DIR/summary.json     after the last cycle

A new run writes task.task and the demonstrations first and config.json last, so a
directory with config.json has everything a run starts from. A cycle is committed as one
unit: all its files, the replay buffer and its tape included, go into a temporary
directory that is renamed to `cycles/cycle_NNN`; then `state.json` records it, and only
then is the previous cycle's replay buffer removed. Whatever a kill interrupts, the last
cycle in `state.json` has its policy, its normaliser and the buffer it was trained with
side by side; on `--resume`, cycle directories after it are removed and the next cycle
is run again.

`STLC_LEARN_CRASH_AT=POINT:CYCLE` makes the process exit at once (`os._exit`) at that
point of committing that cycle: `cycle-written` (its files are complete, before the
rename), `cycle-renamed` (before state.json) or `state-written` (before the previous
buffer is removed). The tests use it to kill a run where a crash is hardest to survive.
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
import shutil
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .episode import write_atomic

__all__ = ["DamagedFile", "RunDir", "RunDirError", "RunResult"]


@dataclass
class RunResult:
    """What a finished (or resumed-and-finished) run returns: its directory, the cycles
    done, the metrics rows and the summary."""

    out: Path
    cycles_done: int
    metrics: list[dict[str, Any]] = field(default_factory=list)
    summary: dict[str, Any] = field(default_factory=dict)


CRASH_ENV = "STLC_LEARN_CRASH_AT"
BUFFER_FILES = ("replay.pkl", "tape.npz")
# What a new run writes before config.json; a directory holding only these was stopped
# while it was being set up, and a new run may take it over.
SETUP_FILES = ("task.task", "demos.npz", "demos.json")
# Held (flock) by the process working on the run: a second `stlc run --resume` of the same
# directory would write every cycle twice and leave config.json, state.json and the
# summary disagreeing. The kernel drops the lock when the process dies, however it dies.
LOCK_FILE = ".lock"
_HELD: dict[Path, Any] = {}
_CYCLE = re.compile(r"^cycle_(\d+)$")


class RunDirError(Exception):
    """A run directory that cannot be used as asked. The message is one line: what is
    wrong, and what to do."""


class DamagedFile(RunDirError):
    """A file of the run directory that is missing or cannot be read."""

    def __init__(self, path: Path, reason: str, hint: str = "") -> None:
        self.path = Path(path)
        self.reason = reason
        super().__init__(f"{path} is damaged ({reason}){'; ' + hint if hint else ''}")


def reason_of(e: BaseException) -> str:
    """One line for an exception from a reader (pickle, zip, json, numpy ...)."""
    text = str(e).strip().splitlines()
    return f"{type(e).__name__}: {text[0]}" if text and text[0] else type(e).__name__


def _crash_point(point: str, c: int) -> None:
    if os.environ.get(CRASH_ENV) == f"{point}:{c}":
        os._exit(86)


class RunDir:
    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)

    # -- layout
    @property
    def cycles(self) -> Path:
        return self.root / "cycles"

    def cycle(self, c: int) -> Path:
        return self.cycles / f"cycle_{c:03d}"

    @property
    def checkpoint(self) -> Path:
        """Where runs before the one-directory commit kept the replay buffer (read on resume)."""
        return self.root / "checkpoint"

    @property
    def plots(self) -> Path:
        return self.root / "plots"

    @property
    def tensorboard(self) -> Path:
        return self.root / "tb"

    # -- reading
    def read_json(self, path: Path, hint: str = "") -> Any:
        try:
            return json.loads(path.read_text())
        except FileNotFoundError:
            raise DamagedFile(path, "missing", hint) from None
        except (OSError, ValueError, UnicodeDecodeError) as e:  # JSONDecodeError is a ValueError
            raise DamagedFile(path, reason_of(e), hint) from None

    def config(self) -> dict[str, Any]:
        doc = self.read_json(
            self.root / "config.json", "it holds the run's settings and cannot be rebuilt; start a new run"
        )
        if not isinstance(doc, dict):
            raise DamagedFile(self.root / "config.json", "not a JSON object")
        return doc

    def state(self) -> dict[str, Any] | None:
        """state.json, or None when there is none (no cycle finished). Raises DamagedFile
        when it cannot be read; `committed_state` falls back to the cycle directories."""
        p = self.root / "state.json"
        if not p.exists():
            if self.finished_cycles():
                # Cycle directories are committed before state.json records them: with
                # one in place, a missing state.json is damage to rebuild, never a run
                # with nothing finished (which would train those cycles again).
                raise DamagedFile(p, "missing")
            return None
        doc = self.read_json(p)
        if not isinstance(doc, dict) or not isinstance(doc.get("cycle"), int) or doc["cycle"] < 1:
            raise DamagedFile(p, "no `cycle` in it")
        metrics = doc.get("metrics")
        rows = metrics if isinstance(metrics, list) else []
        cycles = [m.get("cycle") if isinstance(m, dict) else None for m in rows]
        if cycles != list(range(1, doc["cycle"] + 1)):
            raise DamagedFile(p, f"its metrics do not list cycles 1 to {doc['cycle']}")
        return doc

    def finished_cycles(self) -> list[int]:
        """The cycles with a committed directory (renamed into place), in order."""
        if not self.cycles.is_dir():
            return []
        out = []
        for d in self.cycles.iterdir():
            m = _CYCLE.match(d.name)
            if m and d.is_dir():
                out.append(int(m.group(1)))
        return sorted(out)

    def cycle_record(self, c: int) -> dict[str, Any]:
        doc = self.read_json(self.cycle(c) / "cycle.json")
        if not isinstance(doc, dict):
            raise DamagedFile(self.cycle(c) / "cycle.json", "not a JSON object")
        return doc

    # -- a new run
    def check_new(self) -> None:
        """A new run may go here: the directory is missing, empty, or holds only what a
        run stopped during its set-up left (no config.json)."""
        if not self.root.exists():
            return
        if not self.root.is_dir():
            raise RunDirError(f"--out {self.root} is a file, not a directory")
        left = [p.name for p in self.root.iterdir()]
        setup = (*SETUP_FILES, LOCK_FILE)
        if any(not (n in setup or (n.startswith(".") and n.endswith(".tmp"))) for n in left):
            raise FileExistsError(f"{self.root} exists and is not empty (pass --resume to continue it)")

    def setup(self, task_source: str | None, config: Mapping[str, Any], write_demos: Any) -> None:
        """Write what a run starts from; config.json last (see the module's docstring)."""
        self.root.mkdir(parents=True, exist_ok=True)
        if task_source is not None:
            write_atomic(self.root / "task.task", lambda f: f.write(task_source), mode="w")
        write_demos(self.root / "demos.npz")
        self.write_json(self.root / "config.json", dict(config))

    def restart(self) -> None:
        """Remove what an earlier attempt left beyond the set-up (cycles, state, results),
        for a run that starts over from its saved task and demonstrations."""
        for name in ("cycles", "checkpoint", "final", "plots", "monitor"):
            shutil.rmtree(self.root / name, ignore_errors=True)
        for name in ("state.json", "metrics.csv", "summary.json", "report.md"):
            (self.root / name).unlink(missing_ok=True)

    # -- one process at a time
    def lock(self) -> None:
        """Take the run's lock (the directory must exist), or raise RunDirError naming the
        process that holds it. Held until `unlock` or the end of the process."""
        import fcntl

        key = self.root.resolve()
        if key in _HELD:
            return
        f = open(self.root / LOCK_FILE, "a+")  # noqa: SIM115 (held past this function)
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.seek(0)
            pid = f.read().strip()
            f.close()
            who = f" (pid {pid})" if pid.isdigit() else ""
            raise RunDirError(
                f"{self.root} is in use by another stlc run{who}: let it finish or stop it first"
            ) from None
        f.seek(0)
        f.truncate()
        f.write(f"{os.getpid()}\n")
        f.flush()
        _HELD[key] = f

    def unlock(self) -> None:
        f = _HELD.pop(self.root.resolve(), None)
        if f is not None:
            f.close()

    # -- writing
    def write_json(self, path: Path, doc: Any) -> None:
        write_atomic(path, lambda f: f.write(json.dumps(doc, indent=2, default=_default) + "\n"), mode="w")

    def commit_cycle(self, c: int, fill: Any, state: Mapping[str, Any]) -> Path:
        """Write cycle `c`: `fill(tmp_dir)` writes all its files (the replay buffer too);
        then the directory is renamed into place, `state.json` records it as the last
        finished cycle, and the buffers of earlier cycles are removed."""
        self.cycles.mkdir(parents=True, exist_ok=True)
        tmp = self.cycles / f".cycle_{c:03d}.tmp"
        if tmp.exists():
            shutil.rmtree(tmp)
        tmp.mkdir()
        fill(tmp)
        _crash_point("cycle-written", c)
        final = self.cycle(c)
        if final.exists():
            shutil.rmtree(final)
        tmp.rename(final)
        _crash_point("cycle-renamed", c)
        self.write_json(self.root / "state.json", dict(state))
        _crash_point("state-written", c)
        self.drop_buffers_before(c)
        return final

    def drop_buffers_before(self, c: int) -> None:
        """A replay buffer can be gigabytes: only the last committed cycle keeps one."""
        for k in self.finished_cycles():
            if k < c:
                for name in BUFFER_FILES:
                    (self.cycle(k) / name).unlink(missing_ok=True)
        shutil.rmtree(self.checkpoint, ignore_errors=True)

    def discard_after(self, c: int) -> None:
        """Remove what a crashed run left after cycle `c` (unfinished or uncommitted)."""
        if not self.cycles.is_dir():
            return
        for d in self.cycles.iterdir():
            name = d.name.lstrip(".").removesuffix(".tmp")
            m = _CYCLE.match(name)
            if m and (d.name.startswith(".") or int(m.group(1)) > c):
                shutil.rmtree(d)

    def put_aside(self, c: int) -> Path | None:
        """Move cycle `c` out of the way into damaged/ (kept for inspection, not used)."""
        if not self.cycle(c).is_dir():
            return None
        dest = self.root / "damaged" / self.cycle(c).name
        k = 1
        while dest.exists():
            dest = self.root / "damaged" / f"{self.cycle(c).name}.{k}"
            k += 1
        dest.parent.mkdir(parents=True, exist_ok=True)
        self.cycle(c).rename(dest)
        return dest

    def write_metrics(self, rows: Sequence[Mapping[str, Any]]) -> None:
        if not rows:
            return
        keys: list[str] = []
        for r in rows:
            keys += [k for k in r if k not in keys]
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: _cell(r.get(k, "")) for k in keys})
        write_atomic(self.root / "metrics.csv", lambda f: f.write(buf.getvalue()), mode="w")


def _cell(v: Any) -> Any:
    if isinstance(v, float):
        return f"{v:.6g}"
    return v


def _default(o: Any) -> Any:
    import numpy as np

    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON-serialisable: {type(o).__name__}")
