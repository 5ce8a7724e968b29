"""The run directory of `stlc run`, and how a run survives `kill -9`.

    DIR/task.task            the task file as run
    DIR/config.json          the effective configuration (overrides applied), seed, versions
    DIR/demos.npz (+ .json)  the demonstrations used
    DIR/cycles/cycle_NNN/    per finished cycle: reward_model, policy.zip, vecnormalize.pkl,
                             frontier.npz/.json, candidate.npz/.json, graph.json, cycle.json
    DIR/checkpoint/          the replay buffer and its reward tape after the last cycle
    DIR/state.json           the last finished cycle (written last, atomically)
    DIR/metrics.csv          one row per cycle
    DIR/tb/                  TensorBoard logs
    DIR/plots/*.png, DIR/report.md, DIR/summary.json

A cycle is committed in this order: replay buffer into `checkpoint/`, the cycle's files
into a temporary directory renamed to `cycles/cycle_NNN`, then `state.json`. A crash
before `state.json` leaves the previous cycle as the last finished one; on `--resume`,
cycle directories after it are removed and that cycle is run again.
"""

from __future__ import annotations

import csv
import io
import json
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .episode import write_atomic

__all__ = ["RunDir"]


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
        return self.root / "checkpoint"

    @property
    def plots(self) -> Path:
        return self.root / "plots"

    @property
    def tensorboard(self) -> Path:
        return self.root / "tb"

    # -- state
    def state(self) -> dict[str, Any] | None:
        p = self.root / "state.json"
        if not p.is_file():
            return None
        return dict(json.loads(p.read_text()))

    def write_json(self, path: Path, doc: Any) -> None:
        write_atomic(path, lambda f: f.write(json.dumps(doc, indent=2, default=_default) + "\n"), mode="w")

    def commit_cycle(self, c: int, fill: Any, state: Mapping[str, Any]) -> Path:
        """Write cycle `c`: `fill(tmp_dir)` writes its files; then the directory is renamed
        into place and `state.json` records it as the last finished cycle."""
        self.cycles.mkdir(parents=True, exist_ok=True)
        tmp = self.cycles / f".cycle_{c:03d}.tmp"
        if tmp.exists():
            shutil.rmtree(tmp)
        tmp.mkdir()
        fill(tmp)
        final = self.cycle(c)
        if final.exists():
            shutil.rmtree(final)
        tmp.rename(final)
        self.write_json(self.root / "state.json", dict(state))
        return final

    def discard_after(self, c: int) -> None:
        """Remove what a crashed run left after cycle `c` (unfinished or uncommitted)."""
        if not self.cycles.is_dir():
            return
        for d in self.cycles.iterdir():
            name = d.name.lstrip(".").removesuffix(".tmp")
            if name.startswith("cycle_") and (d.name.startswith(".") or int(name[6:]) > c):
                shutil.rmtree(d)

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
