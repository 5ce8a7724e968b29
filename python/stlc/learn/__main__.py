"""`python -m stlc.learn run|demos|sweep|enjoy ...`: what `stlc run`, `stlc demos`,
`stlc sweep` and `stlc enjoy` start.

stlc run TASK [--out DIR] [--set key=value]... [--seed N] [--no-progress]
stlc run --resume DIR [--set learn.cycles=N] [--set learn.timesteps=N] [--no-progress]
stlc demos TASK [--count N] [--out FILE] [--source scripted|expert] [--seed N] ...
stlc sweep TASK [--seeds 0-4] [--variant NAME:key=value,...]... [--out DIR] [--resume] ...
stlc enjoy RUN [--episodes N] [--video FILE.gif|FILE.mp4] [--cycle K] [--seed S]

Exit status: 0 done (a finished run resumed: nothing to do), 1 a task that does not
check or demonstrations that cannot be made, 2 bad arguments, files or directories,
130 interrupted.
"""

from __future__ import annotations

import argparse
import pickle
import sys
import time
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

# The settings a resumed run may change: they extend it (more cycles, more steps) and
# change nothing already learnt. Everything else would make the cycles done and the
# cycles to come two different runs.
RESUMABLE = ("learn.cycles", "learn.timesteps")


class UsageError(Exception):
    """Arguments that cannot be honoured; the message is the one line to print."""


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


def _key(setting: str) -> str:
    return setting.split("=", 1)[0].strip()


def _parser() -> argparse.ArgumentParser:
    from .cli import parser

    return parser("run")


def cmd_run(argv: Sequence[str]) -> int:
    args = _parser().parse_args(list(argv))
    if args.resume:
        return _resume(args)
    if not args.task:
        _parser().error("a TASK is needed (or --resume DIR)")
    from .alstl import config_doc, run
    from .writable import check_dir

    task = load_task(args.task, args.set)
    out = Path(args.out) if args.out else Path("runs") / f"{task.name}-{time.strftime('%Y%m%d-%H%M%S')}"
    # Before the demonstrations are made and the env is built, not after.
    check_dir(out, "--out" if args.out else "the run directory")
    from .rundir import RunDir

    RunDir(out).check_new()
    progress = _progress(args)
    demos, demos_path = _demos_for(task, progress.wrap(print), progress)
    doc = config_doc(task, args.set)
    try:
        run(
            task,
            out,
            demos,
            seed=args.seed,
            progress=progress,
            task_source=Path(args.task).read_text(),
            config=doc,
            demos_path=demos_path,
        )
    except KeyboardInterrupt:
        return _interrupted(out)
    return 0


def _resume(args: Any) -> int:
    from .alstl import run
    from .episode import load_episodes
    from .rundir import DamagedFile, RunDir

    rd = RunDir(args.resume)
    if args.task:
        raise UsageError(
            f"give a TASK or --resume {rd.root}, not both: a resumed run goes on with its own task.task"
        )
    if args.out and Path(args.out).resolve() != rd.root.resolve():
        raise UsageError(f"--out {args.out} is not --resume {rd.root}: a resumed run stays in its directory")
    if not rd.root.is_dir():
        raise UsageError(f"--resume {rd.root}: no such directory")
    if not (rd.root / "task.task").is_file():
        raise UsageError(f"{rd.root} is not a run directory (no task.task)")
    if not (rd.root / "config.json").is_file():
        raise UsageError(
            f"{rd.root} holds no complete run (no config.json: it stopped while it was being set up); "
            f"start it again with stlc run TASK --out {rd.root}"
        )
    for s in args.set:
        if _key(s) not in RESUMABLE:
            raise UsageError(
                f"--set {s}: `{_key(s)}` cannot change when a run is resumed (only "
                f"{' and '.join(RESUMABLE)} can, to extend it); start a new run to change it"
            )
    cfg = rd.config()
    seed = cfg.get("seed")
    if args.seed is not None and seed is not None and args.seed != seed:
        raise UsageError(f"--seed {args.seed}: the run in {rd.root} has seed {seed}, which a resume keeps")
    task = load_task(rd.root / "task.task", [*cfg.get("overrides", []), *args.set])
    demos_file = rd.root / "demos.npz"
    try:
        demos, _ = load_episodes(demos_file)
    except (ValueError, FileNotFoundError) as e:
        # Not rebuilt from the task's demos.path: that file may have changed since, or the
        # set may have been made for this run only.
        hint = "the run cannot go on without the demonstrations it started from; start a new run"
        raise DamagedFile(demos_file, str(e).removeprefix(f"{demos_file}: "), hint) from None
    try:
        run(
            task,
            rd.root,
            demos,
            seed=seed if seed is None else int(seed),
            resume=True,
            progress=_progress(args),
            resume_overrides=args.set,
        )
    except KeyboardInterrupt:
        return _interrupted(rd.root)
    return 0


def _interrupted(out: Path) -> int:
    print(f"interrupted: stlc run --resume {out} goes on from the last finished cycle", file=sys.stderr)
    return 130


def _progress(args: Any) -> Any:
    """The run's progress display: live on a terminal, plain lines otherwise or with
    --no-progress (progress.py)."""
    from .progress import RunProgress, mode_for

    return RunProgress(mode_for(bool(args.no_progress)))


def cmd_demos(argv: Sequence[str]) -> int:
    from .demos import main_demos

    return int(main_demos(list(argv)))


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0 if argv else 2
    cmd, rest = argv[0], argv[1:]
    import stlc

    from .rundir import RunDirError
    from .sweep import SweepError

    # User errors get one line each, never a traceback; anything else is a bug and
    # keeps its traceback.
    try:
        if cmd == "run":
            return cmd_run(rest)
        if cmd == "demos":
            return cmd_demos(rest)
        if cmd == "sweep":
            from .sweep import main_sweep

            return main_sweep(rest)
        if cmd == "enjoy":
            from .enjoy import main_enjoy

            return main_enjoy(rest)
    except stlc.CompileError as e:
        print(getattr(e, "rendered", str(e)), file=sys.stderr)
        return 1
    except ModuleNotFoundError as e:
        from .._extras import install_hint

        print(f"error: this needs the Python module `{e.name}`; {install_hint(e.name)}", file=sys.stderr)
        return 2
    except RuntimeError as e:  # demonstrations that cannot be made (generate_demos)
        print(f"error: {e}", file=sys.stderr)
        return 1
    except (
        UsageError,
        SweepError,
        RunDirError,
        OSError,
        ValueError,
        pickle.UnpicklingError,
        zipfile.BadZipFile,
        EOFError,
    ) as e:
        print(f"error: {_one_line(e)}", file=sys.stderr)
        return 2
    print(f"error: unknown command `{cmd}` (run, demos, sweep, enjoy)", file=sys.stderr)
    return 2


def _one_line(e: BaseException) -> str:
    if isinstance(e, OSError) and e.filename is not None and e.strerror:
        # PermissionError and friends: "[Errno 13] Permission denied: 'x'" -> "x: Permission denied"
        return f"{e.filename}: {e.strerror}"
    text = " ".join(str(e).split())
    return text or type(e).__name__


if __name__ == "__main__":
    sys.exit(main())
