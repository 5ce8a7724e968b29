"""`stlc sweep TASK`: seeds × variants, each trial an ordinary run directory, on Ray.

    stlc sweep TASK [--seeds 0-4] [--variant NAME:key=value,...]... [--set key=value]...
                    [--out DIR] [--resume] [--address ADDR] [--cpus-per-trial N] [--max-cpus N]

Layout of DIR: task.task (the task as given), plan.json (seeds, variants, --set),
trials/<variant>/seed<N>/ (run directories) with their logs beside them, sweep.json
(one record per trial, per variant n / mean / 95 % t-interval of success; stats.py) and
sweep.md (the table and success against env steps per variant, mean and band).

Every variant is checked (its settings as `--set` checks them, and whether its baseline
can run on the task) before Ray starts. The demonstrations every trial reads are made
here first, once, so that trials running side by side never write the same file.

Ray: a local Ray started in-process (nothing to set up) unless `--address` names a
cluster (`ray start --head` prints the address; start workers with `ray start
--address ...`; every node needs this stlc installed, and the sweep directory must be on
a file system all of them share). Each trial declares `--cpus-per-trial` CPUs.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .trials import Trial, finished, plan_trials, run_trial

__all__ = ["main_sweep", "plan_trials"]

PLAN_FORMAT = "stlc-sweep/1"


class SweepError(Exception):
    """One line to print; the sweep did not start or could not go on."""


def _parse(argv: Sequence[str]) -> Any:
    from .cli import parser

    return parser("sweep").parse_args(list(argv))


def _variants(texts: Sequence[str]) -> list[tuple[str, list[str]]]:
    from .._stlc import _sweep_variant

    if not texts:
        return [("task", [])]
    out: list[tuple[str, list[str]]] = []
    for t in texts:
        name, overrides = _sweep_variant(t)
        if any(name == n for n, _ in out):
            raise SweepError(f"--variant {name}: the name is given twice")
        out.append((name, list(overrides)))
    return out


def _seeds(text: str | None) -> list[int]:
    from .._stlc import _sweep_seeds

    return [int(s) for s in _sweep_seeds(text or "0-4")]


def check_variants(
    task_file: Path, sets: Sequence[str], variants: Sequence[tuple[str, list[str]]]
) -> list[Any]:
    """Each variant's task (CompileError as `--set` gives it; ValueError when its baseline
    cannot run on the task), before anything starts."""
    from . import methods
    from .run_inputs import load_task

    tasks = []
    for name, overrides in variants:
        task = load_task(task_file, [*sets, *overrides])
        try:
            methods.check(task)
        except ValueError as e:
            raise SweepError(f"--variant {name}: {e}") from None
        tasks.append(task)
    return tasks


def _plan_doc(
    task_source: str, seeds: Sequence[int], sets: Sequence[str], variants: Sequence[tuple[str, list[str]]]
) -> dict[str, Any]:
    return {
        "format": PLAN_FORMAT,
        "seeds": list(seeds),
        "set": list(sets),
        "variants": [{"name": n, "overrides": o} for n, o in variants],
        "task_source": task_source,
    }


def _load_plan(
    out: Path, args: Any, task_source: str
) -> tuple[list[int], list[str], list[tuple[str, list[str]]]]:
    """The plan a resumed sweep goes on with; what the command line gives must agree."""
    path = out / "plan.json"
    try:
        plan = json.loads(path.read_text())
    except FileNotFoundError:
        raise SweepError(
            f"--resume: {out} holds no sweep (no plan.json); start it without --resume"
        ) from None
    except (OSError, ValueError) as e:
        raise SweepError(f"{path}: unreadable ({e}); start the sweep again in a new --out") from None
    if plan.get("format") != PLAN_FORMAT:
        raise SweepError(f"{path}: not a sweep plan ({plan.get('format')!r})")
    seeds = [int(s) for s in plan["seeds"]]
    sets = [str(s) for s in plan["set"]]
    variants = [(str(v["name"]), [str(o) for o in v["overrides"]]) for v in plan["variants"]]
    if plan.get("task_source") != task_source:
        raise SweepError(
            f"--resume {out}: the task file differs from the one the sweep started with ({out / 'task.task'})"
        )
    if args.seeds is not None and _seeds(args.seeds) != seeds:
        raise SweepError(
            f"--resume {out}: --seeds {args.seeds} is not the sweep's {seeds}; leave it out to resume"
        )
    if args.variant and _variants(args.variant) != variants:
        raise SweepError(
            f"--resume {out}: the --variant list differs from the sweep's; leave it out to resume"
        )
    if args.set and list(args.set) != sets:
        raise SweepError(f"--resume {out}: --set differs from the sweep's {sets}; leave it out to resume")
    return seeds, sets, variants


def _probe(address: str) -> None:
    """A `host:port` (or `ray://host:port`) nobody listens on is a SweepError at once:
    `ray.init` retries its connection for minutes before it gives up."""
    import socket

    hostport = address.split("://", 1)[-1]
    host, sep, port = hostport.rpartition(":")
    if not sep or not port.isdigit():
        return  # `auto` and other forms Ray resolves itself
    try:
        socket.create_connection((host or "127.0.0.1", int(port)), timeout=5).close()
    except OSError as e:
        raise SweepError(f"could not start the Ray cluster at {address}: {e.strerror or e}") from None


def _start_ray(address: str | None, max_cpus: int | None) -> Any:
    """ray.init, with a one-line SweepError when it cannot start or connect."""
    import logging

    try:
        import ray
    except ModuleNotFoundError:
        raise SweepError(
            "stlc sweep needs Ray (`pip install ray==2.61.0`; python/requirements.txt pins it)"
        ) from None
    kw: dict[str, Any] = {
        "include_dashboard": False,
        "log_to_driver": False,
        "logging_level": logging.WARNING,
    }
    # Ray keeps its sockets, logs and spilled objects under /tmp/ray (or $RAY_TMPDIR), never
    # in the sweep or work tree.
    if address:
        _probe(address)
    # A local Ray gives its raylet a fixed 30 s to register with the GCS; on a machine
    # whose cores are busy (a long run beside the sweep) that can pass, and Ray gives up
    # with "timed out during startup". The start is safe to repeat after a shutdown.
    tries = 1 if address else _LOCAL_TRIES
    for attempt in range(1, tries + 1):
        try:
            if address:
                ray.init(address=address, **kw)
            else:
                ray.init(num_cpus=max_cpus or os.cpu_count() or 1, **kw)
            return ray
        except Exception as e:  # Ray raises ConnectionError, RuntimeError, ValueError, ...
            text = " ".join(str(e).split()) or type(e).__name__
            if attempt < tries and "timed out during startup" in text:
                with contextlib.suppress(Exception):
                    ray.shutdown()
                again = f"(try {attempt} of {tries}); starting it again"
                print(f"sweep: a local Ray timed out starting {again}", file=sys.stderr)
                continue
            where = f"the Ray cluster at {address}" if address else "a local Ray"
            raise SweepError(f"could not start {where}: {text[:300]}") from None
    raise AssertionError("unreachable: the last try returns or raises")


# How many times a local Ray is started before the sweep gives up (see _start_ray).
_LOCAL_TRIES = 3


def _progress(done: int, running: int, waiting: int, failed: int, t0: float, finished_now: int) -> str:
    elapsed = time.time() - t0
    eta = ""
    if finished_now and (running or waiting):
        # Trials finish at the rate they have so far, `running` at a time.
        left = elapsed / finished_now * (running + waiting)
        eta = f", ETA {_dur(left)}"
    bad = f", {failed} failed" if failed else ""
    return f"sweep: {done} done, {running} running, {waiting} waiting{bad} ({_dur(elapsed)} elapsed{eta})"


def _dur(s: float) -> str:
    s = int(s)
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


def main_sweep(argv: Sequence[str]) -> int:
    from . import sweep_report
    from .run_inputs import _demos_for
    from .writable import check_dir

    args = _parse(argv)
    task_file = Path(args.task)
    task_source = task_file.read_text()
    name = Path(task_file).stem
    out = Path(args.out) if args.out else Path("sweeps") / f"{name}-{time.strftime('%Y%m%d-%H%M%S')}"
    check_dir(out, "--out" if args.out else "the sweep directory")
    if args.resume:
        if not out.is_dir():
            raise SweepError(f"--resume: {out} does not exist")
        seeds, sets, variants = _load_plan(out, args, task_source)
    else:
        seeds, sets, variants = _seeds(args.seeds), list(args.set), _variants(args.variant)
        if out.exists() and any(out.iterdir()):
            raise SweepError(f"{out} exists and is not empty (pass --resume to continue its sweep)")
    tasks = check_variants(task_file, sets, variants)
    cpus = int(args.cpus_per_trial or 1)
    out.mkdir(parents=True, exist_ok=True)
    if not args.resume:
        (out / "task.task").write_text(task_source)
        (out / "plan.json").write_text(
            json.dumps(_plan_doc(task_source, seeds, sets, variants), indent=2) + "\n"
        )
    trials = plan_trials(out, seeds, sets, variants)
    todo = [t for t in trials if not finished(t.run_dir)]
    print(
        f"sweep {out}: {len(variants)} variant(s) × {len(seeds)} seed(s) = {len(trials)} trials, "
        f"{len(trials) - len(todo)} finished, {len(todo)} to run ({cpus} CPU each)",
        file=sys.stderr,
        flush=True,
    )
    # Demonstrations: made here, once per distinct demos block, before trials read them.
    made: set[str] = set()
    for (vname, _), task in zip(variants, tasks):
        key = json.dumps(task.to_dict().get("demos"), sort_keys=True)
        if key not in made and any(t.variant == vname for t in todo):
            made.add(key)
            _demos_for(task, lambda m: print(m, file=sys.stderr, flush=True))
    results: dict[str, dict[str, Any]] = {}
    if todo:
        try:
            results = _execute(todo, str(out / "task.task"), cpus, args.address, args.max_cpus)
        except KeyboardInterrupt:
            # Ctrl-C or SIGTERM: Ray is shut down by now (its trials with it); what is
            # finished is on disk, and a resume reruns only the rest.
            left = sum(not finished(t.run_dir) for t in trials)
            print(
                f"interrupted: {len(trials) - left} of {len(trials)} trials finished; "
                f"stlc sweep {args.task} --out {out} --resume runs the other {left}",
                file=sys.stderr,
            )
            return 130
    doc = sweep_report.write(out, name, trials, results)
    failed = [r for r in doc["trials"] if r["status"] != "finished"]
    print(f"sweep.json and sweep.md written to {out}", file=sys.stderr)
    if failed:
        for r in failed:
            print(
                f"  {r['variant']} seed {r['seed']}: {r['status']} (see {r.get('log') or r['run_dir']})",
                file=sys.stderr,
            )
        return 1
    return 0


def _execute(
    todo: list[Trial], task_file: str, cpus: int, address: str | None, max_cpus: int | None
) -> dict[str, dict[str, Any]]:
    ray = _start_ray(address, max_cpus)

    def stop(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, stop)
    try:
        remote = ray.remote(run_trial).options(num_cpus=cpus, max_retries=0)
        pending = {remote.remote(t, task_file, cpus): t for t in todo}
        total_cpus = float(ray.cluster_resources().get("CPU", 1.0))
        slots = max(1, int(total_cpus // cpus))
        results: dict[str, dict[str, Any]] = {}
        t0 = time.time()
        done_before = 0
        failed = 0
        last = ""
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=10.0)
            for ref in ready:
                trial = pending.pop(ref)
                try:
                    res = ray.get(ref)
                except Exception as e:  # the worker died: the trial is unfinished
                    res = {"key": trial.key, "rc": -1, "error": " ".join(str(e).split())[:300]}
                results[trial.key] = res
                if res.get("rc") != 0 or not finished(trial.run_dir):
                    failed += 1
                done_before += 1
            running = min(len(pending), slots)
            line = _progress(done_before - failed, running, len(pending) - running, failed, t0, done_before)
            if line != last:
                print(line, file=sys.stderr, flush=True)
                last = line
        return results
    finally:
        ray.shutdown()
