"""`python -m stlc.learn run|demos ...`: what `stlc run` and `stlc demos` start.

stlc run TASK [--out DIR] [--set key=value]... [--seed N] [--resume DIR] [--no-progress]
stlc demos TASK [--count N] [--out FILE] [--source scripted|expert] [--seed N] ...
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any


def load_task(path: str | Path, sets: Sequence[str]) -> Any:
    import stlc

    if sets:
        return stlc.load(path, overrides=list(sets))  # type: ignore[call-arg]
    return stlc.load(path)


def _demos_for(task: Any, log: Any) -> tuple[list[Any], Path]:
    from . import demos as demos_mod

    path = Path(getattr(task.demos, "path", "") or "")
    if path.is_file():
        return demos_mod.load_demos(path, task), path
    if task.demos.source.startswith("file"):
        raise FileNotFoundError(f"the demonstration file {str(path)!r} the task names does not exist")
    log(f"{path} does not exist: generating {task.demos.count} demonstrations ({task.demos.source} expert)")
    episodes, provenance = demos_mod.generate_demos(task)
    demos_mod.write_demos(path, episodes, provenance)
    return episodes, path


def cmd_run(argv: Sequence[str]) -> int:
    p = argparse.ArgumentParser(prog="stlc run", description="Learn a reward and a policy with AL-STL.")
    p.add_argument("task", nargs="?", help="the .task file (not needed with --resume)")
    p.add_argument("--out", help="run directory (default runs/<task>-<date>)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--seed", type=int)
    p.add_argument("--resume", metavar="DIR", help="continue the run in DIR from its last finished cycle")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = p.parse_args(list(argv))

    from .alstl import config_doc, run

    if args.resume:
        rd = Path(args.resume)
        if not (rd / "task.task").is_file() or not (rd / "config.json").is_file():
            print(f"error: {rd} is not a run directory (no task.task / config.json)", file=sys.stderr)
            return 2
        import json

        cfg = json.loads((rd / "config.json").read_text())
        task = load_task(rd / "task.task", cfg.get("overrides", []))
        from .episode import load_episodes

        demos, _ = load_episodes(rd / "demos.npz")
        seed = cfg.get("seed") if args.seed is None else args.seed
        run(task, rd, demos, seed=seed, resume=True, progress=_progress(args))
        return 0
    if not args.task:
        p.error("a TASK is needed (or --resume DIR)")
    task = load_task(args.task, args.sets)
    out = Path(args.out) if args.out else Path("runs") / f"{task.name}-{time.strftime('%Y%m%d-%H%M%S')}"
    demos, demos_path = _demos_for(task, print)
    doc = config_doc(task, args.sets)
    run(
        task,
        out,
        demos,
        seed=args.seed,
        progress=_progress(args),
        task_source=Path(args.task).read_text(),
        config=doc,
        demos_path=demos_path,
    )
    return 0


def _progress(args: Any) -> bool:
    return not args.no_progress and sys.stderr.isatty()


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

    try:
        if cmd == "run":
            return cmd_run(rest)
        if cmd == "demos":
            return cmd_demos(rest)
    except stlc.CompileError as e:
        print(getattr(e, "rendered", str(e)), file=sys.stderr)
        return 1
    except (FileNotFoundError, FileExistsError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except ModuleNotFoundError as e:
        print(
            f"error: the environment needs the Python package `{e.name}` ({e}); "
            "`make quickstart` installs it",
            file=sys.stderr,
        )
        return 2
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"error: unknown command `{cmd}` (run, demos)", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
