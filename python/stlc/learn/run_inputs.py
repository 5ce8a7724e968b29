"""What a run starts from: the task with its `--set` overrides, and the demonstrations
(the committed set at `demos.path`, a set made for this run, or a refusal). `stlc run`
and each trial of `stlc sweep` start the same way.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["DemosFailed", "load_task"]


class DemosFailed(Exception):
    """The demonstrations could not be made (generate_demos gave up)."""


def load_task(path: str | Path, sets: Sequence[str]) -> Any:
    import stlc

    if sets:
        return stlc.load(path, overrides=list(sets))  # type: ignore[call-arg]
    return stlc.load(path)


def _demos_for(task: Any, log: Any, progress: Any = None) -> tuple[list[Any], Path | None]:
    """The demonstrations a new run starts from, and the file they came from (None: made
    for this run only). See docs/demos.md, "Which set a run uses".

    `source = file(...)`: that file, which must match the demos block (else ValueError
    saying what differs). Otherwise demos.path: used when it is this task's set as the
    demos block asks for it; generated into it only when it does not exist. A file that
    exists is never rewritten by a run (it may be the only copy of recorded data): when it
    is unreadable, has no sidecar, lacks a field the task reads or was made with other
    settings, a set is generated for this run only; another task's set is refused."""
    from . import demos as demos_mod
    from .episode import load_episodes

    path = Path(getattr(task.demos, "path", "") or "")
    named = demos_mod._file_source(task.demos.source) is not None
    if named:
        if not path.is_file():
            raise FileNotFoundError(f"the demonstration file {str(path)!r} the task names does not exist")
        episodes, _ = demos_mod.generate_demos(task)  # loads, validates and checks it
        return episodes, path
    if not path.is_file():
        n, source = task.demos.count, task.demos.source
        log(f"{path} does not exist: generating {n} demonstrations ({source} expert)")
        return _generate(task, path, write_to=path, progress=progress), path
    try:
        _, prov = load_episodes(path)
    except ValueError as e:
        return _for_this_run(task, path, str(e), log, progress), None
    if prov and prov.get("task") not in (None, task.name):
        # Another task's set: never overwritten. Its fields may not even fit (that error first).
        demos_mod.read_demos(path, task)
        raise ValueError(
            f"{path} holds the demonstrations of task `{prov.get('task')}`, not of `{task.name}`: "
            "move it away, or point demos.path at another file"
        )
    try:
        episodes, prov = demos_mod.read_demos(path, task)
    except ValueError as e:
        return _for_this_run(task, path, str(e), log, progress), None
    differs = demos_mod.demos_mismatch(task, episodes, prov, recorded=False)
    if not differs:
        return episodes, path
    if not prov:
        return _for_this_run(task, path, f"{path}: {differs[0]}", log, progress), None
    # This task's set, made with other settings (often a --set): a new set for this run
    # only, so that the shared file is not rewritten back and forth.
    why = f"{path} does not match the task's demos block ({'; '.join(differs)})"
    return _for_this_run(task, path, why, log, progress), None


def _for_this_run(task: Any, path: Path, why: str, log: Any, progress: Any = None) -> list[Any]:
    """A set generated for this run alone (the run directory keeps it as demos.npz), for
    when the file at demos.path exists but cannot serve: that file is left as it is."""
    from .episode import sidecar

    log(
        f"{why}: generating {task.demos.count} demonstrations for this run (kept in the run "
        f"directory; {path} and {sidecar(path).name} are left as they are; `stlc demos` "
        "with this task replaces them)"
    )
    return _generate(task, path, write_to=None, progress=progress)


def _generate(task: Any, path: Path, write_to: Path | None, progress: Any = None) -> list[Any]:
    from . import demos as demos_mod
    from .writable import check_file

    if write_to is not None:
        check_file(write_to, "demos.path")
    on_demo = None
    if progress is not None:
        progress.demos(int(task.demos.count), expert=str(task.demos.source) == "expert")
        on_demo = lambda n: progress.episode_done()  # noqa: E731
    try:
        episodes, provenance = demos_mod.generate_demos(task, on_demo=on_demo)
    except RuntimeError as e:  # its "gave up after N rollouts"; not a bug
        raise DemosFailed(str(e)) from None
    if write_to is not None:
        demos_mod.write_demos(write_to, episodes, provenance)
    return list(episodes)
