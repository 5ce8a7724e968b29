"""Demonstrations: generate a task's demo set, write it, load and validate it.

AL-STL starts from m demonstrations of varying optimality (`demos { count, successful }`
in the task): exactly `successful` of `count` succeed by the environment's own criterion
(`info["is_success"]`) and the rest fail on purpose. `generate_demos` makes such a set
with a scripted controller or the paper's RL expert (stlc.learn.experts), retrying on
fresh seeds until the quota of successes and failures is met; `write_demos` stores it as
an .npz with a JSON sidecar (the layout: docs/demos.md); `load_demos` reads it back and
checks it against the task, so a stale or foreign file fails at once with the demo and the
field, not deep inside reward learning.

    python -m stlc.learn demos tasks/door.task            # writes tasks/demos/door.npz

Only numpy and the environments are imported here; torch and SB3 only when the RL expert
is trained.
"""

from __future__ import annotations

import argparse
import datetime
import math
import re
import shlex
import sys
import time
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, Callable, TextIO

import numpy as np

from .. import _checks
from .episode import Episode, load_episodes, rollout, save_episodes, signals_of
from .experts import Policy, RLExpert, expert_rl, family, plan, quiet_stdout, scripted_policy
from .writable import check_file

__all__ = [
    "default_demos_path",
    "demo_fields",
    "demos_mismatch",
    "demo_robustness",
    "generate_demos",
    "load_demos",
    "main_demos",
    "read_demos",
    "validate_demos",
    "write_demos",
]

SOURCES = ("scripted", "expert")


def _task_dir(task: Any) -> Path:
    """The directory of the task file (tasks built from a string: their base_dir or cwd)."""
    origin = getattr(task, "_origin", ())
    if origin and origin[0] == "load":
        return Path(origin[1]).parent
    if origin and origin[0] == "compile" and len(origin) > 3 and origin[3] is not None:
        return Path(origin[3])
    return Path.cwd()


def default_demos_path(task: Any) -> Path:
    """Where a task's demo set lives: `task.demos.path` when the task has one, otherwise
    `<task dir>/demos/<task file name>.npz` (tasks/demos/door.npz for tasks/door.task;
    the task's name for a task compiled from a string), as the compiler resolves it."""
    path = getattr(task.demos, "path", None)
    if path:
        return Path(path)
    origin = getattr(task, "_origin", ())
    stem = Path(origin[1]).stem if origin and origin[0] == "load" else task.name
    return _task_dir(task) / "demos" / f"{stem}.npz"


def _file_source(source: Any) -> Path | None:
    """The file a demonstration source names: a task's `demos.source` (a
    `stlc.task.DemoSource` of kind "file", its path resolved by the compiler), or the
    spelling `file("x.npz")` a caller passes as `source=`; None for the other sources."""
    kind = getattr(source, "kind", None)
    if kind is not None:
        return Path(source.path) if kind == "file" and source.path else None
    m = re.fullmatch(r'file\("(.*)"\)', str(source).strip())
    return Path(m.group(1)) if m else None


def demo_fields(task: Any) -> list[str]:
    """The observation fields a demo set must hold for `task`: those its signals read and
    the reward model's inputs, in the schema's order."""
    needed = set(task.fields_read) | set(task.reward.inputs)
    return [f.name for f in task.env.fields if f.name in needed]


def demo_robustness(task: Any, episode: Episode) -> tuple[dict[str, float], dict[str, float]]:
    """ρ(φ, τ, 0) of every spec over the episode, raw and normalised into [−Δ, Δ]."""
    signals = signals_of(task, episode)
    raw = np.asarray(task.robustness(signals), dtype=np.float64)
    norm = np.asarray(task.normalize(raw), dtype=np.float64)
    names = task.spec_names
    return (
        {n: float(v) for n, v in zip(names, raw)},
        {n: float(v) for n, v in zip(names, norm)},
    )


# ---------------------------------------------------------------------------------------
# Generating


def _reporter(progress: bool | Callable[[str], None]) -> Callable[[str], None]:
    if callable(progress):
        return progress
    if progress:
        return lambda line: print(line, file=sys.stderr, flush=True)
    return lambda line: None


def _nondeterministic(env: Any) -> bool:
    spec = getattr(env.unwrapped, "spec", None)
    return bool(getattr(spec, "nondeterministic", False))


def generate_demos(
    task: Any,
    *,
    source: str | None = None,
    count: int | None = None,
    successful: int | None = None,
    seed: int | None = None,
    expert_steps: int | None = None,
    progress: bool | Callable[[str], None] = False,
    max_tries: int | None = None,
    on_demo: Callable[[int], None] | None = None,
) -> tuple[list[Episode], dict[str, Any]]:
    """Demonstrations for `task`: exactly `successful` of `count` succeed.

    Defaults come from the task's `demos` block. `source`: "scripted" (the controllers of
    stlc.learn.experts) or "expert" (an RL agent trained `expert_steps` steps on the dense
    reward); a task whose source is `file("x.npz")` gets that file, loaded and validated.
    Demo k of the plan (`experts.plan`: successes of decreasing optimality, then the
    failures) is rolled out on fresh seeds `seed, seed + 1, ...` until one ends as
    planned; after `max_tries` rollouts (default 10 * count + 10) it raises RuntimeError
    saying what could not be made.

    Each episode's `meta`: seed, expert, optimality (the knob; {} = optimal), target
    (planned success), robustness and robustness_normalized (spec -> value). Returns
    the episodes (successes first) and the provenance that `write_demos` stores.

    `progress`: True prints a line per demo (`demo_line`), per retry and for the RL
    expert's training to stderr; a callable gets those lines instead. `on_demo(n)` is
    called each time the n-th demonstration is made (a run's progress display)."""
    say = _reporter(progress)
    cfg = task.demos
    given = cfg.source if source is None else source
    src = str(given)
    # int() would turn 2.5 into 2, "3" into 3 and True into 1: the kinds are checked.
    count = int(cfg.count) if count is None else _checks.integer("count", count)
    # A smaller count than the task's keeps as many successes as still fit.
    if successful is None:
        successful = int(min(cfg.successful, count))
    else:
        successful = _checks.integer("successful", successful)
    seed = int(cfg.seed) if seed is None else _checks.integer("seed", seed, 0)
    if expert_steps is None:
        expert_steps = int(cfg.expert_steps)
    else:
        expert_steps = _checks.integer("expert_steps", expert_steps, 1)
    if count < 1 or not 0 <= successful <= count:
        raise ValueError(f"need 0 <= successful <= count and count >= 1, got {successful} of {count}")
    recorded = _file_source(given)
    if recorded is not None:
        named, prov = read_demos(recorded, task)
        differs = demos_mismatch(task, named, prov, recorded=True)
        if differs:
            raise ValueError(
                f"{recorded}: the demonstrations the task names do not match its demos block: "
                f"{'; '.join(differs)}"
            )
        return named, prov
    if src not in SOURCES:
        raise ValueError(f'demo source must be one of {", ".join(SOURCES)} or file("..."), not `{src}`')
    tries = int(10 * count + 10 if max_tries is None else max_tries)

    from ..envs import make

    start = time.perf_counter()
    rl: RLExpert | None = None
    if src == "expert":
        say(f"training the RL expert ({task.learn.algo}, {expert_steps} steps, dense reward)")
        rl = expert_rl(task, expert_steps, seed)
        say(f"trained in {rl.train_seconds:.1f} s")
        fam, expert_name = "rl", f"rl:{rl.algo}"
    else:
        fam = family(task)
        expert_name = f"scripted:{fam}"

    with quiet_stdout():
        env = make(task, seed=seed)
    fresh = _nondeterministic(env)
    keep = demo_fields(task)
    wanted = plan(fam, successful, count - successful)
    episodes: list[Episode] = []
    attempt = 0
    log: list[str] = []
    try:
        for index, (target, opt) in enumerate(wanted):
            while True:
                if attempt >= tries:
                    made = sum(e.success for e in episodes)
                    raise RuntimeError(
                        f"{task.name}: gave up after {tries} rollouts with {len(episodes)} of {count} "
                        f"demonstrations ({made} successful of {successful} wanted); demo {index} "
                        f"should {'succeed' if target else 'fail'} with {expert_name} "
                        f"{opt.to_dict() or 'optimal'}{'; ' + '; '.join(log[-3:]) if log else ''}"
                    )
                ep_seed = seed + attempt
                attempt += 1
                if fresh and attempt > 1:
                    # A fresh env per demo, so that one command regenerates the same set.
                    env.close()
                    with quiet_stdout():
                        env = make(task, seed=ep_seed)
                rng = np.random.default_rng([seed, ep_seed])
                policy: Policy = (
                    rl.policy(opt, rng) if rl is not None else scripted_policy(task, env, opt, rng)
                )
                ep = rollout(env, policy, seed=ep_seed)
                # Keep the fields the task reads; the observations hold the rest.
                ep.fields = {n: ep.fields[n] for n in keep}
                if ep.success == target:
                    break
                log.append(f"seed {ep_seed} {'succeeded' if ep.success else 'failed'} unexpectedly")
                say(f"  (seed {ep_seed} {'succeeded' if ep.success else 'failed'}, not as planned: retrying)")
            raw, norm = demo_robustness(task, ep)
            ep.meta = {
                "seed": ep_seed,
                "expert": expert_name,
                "optimality": opt.to_dict(),
                "target": target,
                "robustness": raw,
                "robustness_normalized": norm,
            }
            episodes.append(ep)
            say(demo_line(len(episodes) - 1, ep))
            if on_demo is not None:
                on_demo(len(episodes))
    finally:
        env.close()
    seconds = time.perf_counter() - start
    provenance = _provenance(task, src, expert_name, rl, seed, expert_steps, count, successful)
    provenance.update(fields=keep, rollouts=attempt, seconds=round(seconds, 1))
    return episodes, provenance


def _provenance(
    task: Any,
    source: str,
    expert_name: str,
    rl: RLExpert | None,
    seed: int,
    expert_steps: int,
    count: int,
    successful: int,
) -> dict[str, Any]:
    import stlc

    expert: dict[str, Any] = {"source": source, "name": expert_name}
    if rl is not None:
        expert.update(
            algo=rl.algo,
            steps=rl.steps,
            reward="dense",
            train_seconds=round(rl.train_seconds, 1),
        )
    origin = getattr(task, "_origin", ())
    overrides = origin[-1] if origin and origin[0] in ("load", "compile") and len(origin) > 2 else None
    return {
        "task": task.name,
        "task_file": str(origin[1]) if origin and origin[0] == "load" else None,
        "overrides": list(overrides) if overrides else [],
        "env": {"kind": task.env.kind, "id": task.env.id, "options": dict(task.env.options)},
        "expert": expert,
        "seed": seed,
        "expert_steps": expert_steps if rl is not None else None,
        "count": count,
        "successful": successful,
        "specs": list(task.spec_names),
        "stlc_version": stlc.__version__,
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }


# ---------------------------------------------------------------------------------------
# Files


def _compact(ep: Episode) -> Episode:
    """The episode as stored: observations as float32 (what the policy saw; the fields,
    from which robustness is computed, keep float64)."""

    def small(a: np.ndarray) -> np.ndarray:
        a = np.asarray(a)
        return a.astype(np.float32) if a.dtype.kind == "f" else a

    obs = ep.observations
    if isinstance(obs, Mapping):
        obs = {k: small(v) for k, v in obs.items()}
    elif obs is not None:
        obs = small(obs)
    return Episode(
        fields=ep.fields, actions=small(ep.actions), rewards=ep.rewards, success=ep.success,
        observations=obs, meta=ep.meta,
    )  # fmt: skip


def write_demos(path: str | Path, episodes: Sequence[Episode], provenance: Mapping[str, Any]) -> None:
    """Write a demo set: `path` (.npz) and its JSON sidecar (`path` with .json), both
    atomically. Per-demo success, seed, expert, optimality and robustness go to the
    sidecar's `episodes` (from each episode's `meta`)."""
    save_episodes(path, [_compact(ep) for ep in episodes], provenance)


def demos_mismatch(
    task: Any, episodes: Sequence[Episode], prov: Mapping[str, Any], *, recorded: bool
) -> list[str]:
    """How a demo set differs from what the task's `demos` block asks for, one phrase per
    difference (empty: it is the set the task means).

    Every set is checked for its size and its successes. A generated set (`recorded` is
    False: source scripted or expert) must also come from this task, by the same expert
    and first seed (and RL training steps), as its sidecar records; a file the task names
    (`source = file(...)`) may come from another task on the same environment, and its
    sidecar must be there (it is written with every set)."""
    cfg = task.demos
    count = int(cfg.count)
    successful = int(min(cfg.successful, count))
    wins = sum(bool(ep.success) for ep in episodes)
    out: list[str] = []
    if not prov:
        out.append("it has no sidecar (.json) saying which task and expert made it")
    if len(episodes) != count:
        out.append(f"it holds {len(episodes)} demonstrations, demos.count is {count}")
    if wins != successful:
        out.append(f"{wins} of them succeed, demos.successful is {successful}")
    if recorded or not prov:
        return out
    if prov.get("task") != task.name:
        out.append(f"it was made for task `{prov.get('task')}`, not `{task.name}`")
    recorder = prov.get("expert")
    expert: Mapping[str, Any] = recorder if isinstance(recorder, Mapping) else {}
    source = str(cfg.source)
    if expert.get("source") != source:
        out.append(f"it was made by the {expert.get('source')} expert, demos.source is {source}")
    if prov.get("seed") != int(cfg.seed):
        out.append(f"its first seed is {prov.get('seed')}, demos.seed is {int(cfg.seed)}")
    if source == "expert" and prov.get("expert_steps") != int(cfg.expert_steps):
        out.append(
            f"its RL expert trained {prov.get('expert_steps')} steps, demos.expert_steps is "
            f"{int(cfg.expert_steps)}"
        )
    return out


def _shape_text(shape: tuple[int, ...]) -> str:
    return "(T,)" if shape == () else f"(T, {shape[0]})"


def validate_demos(task: Any, episodes: Sequence[Episode], where: str = "demos") -> None:
    """Check episodes against `task`: every field of `demo_fields(task)` present with the
    schema's shape, (T,) or (T, k); the same T across fields (and observations), T - 1
    actions and rewards; finite values. Raises ValueError naming the demo and the field."""
    from ..envs import field_shape

    if not episodes:
        raise ValueError(f"{where}: no demonstrations")
    names = demo_fields(task)
    for i, ep in enumerate(episodes):
        length: int | None = None
        for name in names:
            if name not in ep.fields:
                raise ValueError(f"{where}: demo {i} has no field `{name}`, which task `{task.name}` reads")
            a = np.asarray(ep.fields[name])
            shape = field_shape(task.env.field(name).type)
            if a.ndim != 1 + len(shape) or tuple(a.shape[1:]) != shape:
                raise ValueError(
                    f"{where}: demo {i} field `{name}` has shape {a.shape}, "
                    f"expected {_shape_text(shape)} ({task.env.field(name).type})"
                )
            if a.dtype.kind not in "biuf":
                raise ValueError(f"{where}: demo {i} field `{name}` is not numeric ({a.dtype})")
            if length is None:
                length = len(a)
            elif len(a) != length:
                raise ValueError(
                    f"{where}: demo {i} field `{name}` has {len(a)} samples, the others {length}"
                )
            if not np.all(np.isfinite(a)):
                bad = int(np.flatnonzero((~np.isfinite(a.reshape(len(a), -1))).any(axis=1))[0])
                raise ValueError(f"{where}: demo {i} field `{name}` is not finite (sample {bad})")
        assert length is not None
        if length < 1:
            raise ValueError(f"{where}: demo {i} has no samples")
        for what, arr in (("actions", ep.actions), ("rewards", ep.rewards)):
            if len(arr) != length - 1:
                raise ValueError(f"{where}: demo {i} has {len(arr)} {what} for {length} samples (want T - 1)")
        obs = ep.observations
        observed: Iterable[tuple[str, Any]] = (
            obs.items() if isinstance(obs, Mapping) else [] if obs is None else [("obs", obs)]
        )
        for key, o in observed:
            if len(o) != length:
                raise ValueError(f"{where}: demo {i} observation `{key}` has {len(o)} samples, not {length}")
        ep.fields = {k: np.asarray(v, dtype=np.float64) for k, v in ep.fields.items()}


def load_demos(path: str | Path, task: Any) -> list[Episode]:
    """Read a demo set written by `write_demos` (or `save_episodes`) and validate it
    against `task` (`validate_demos`). A file recorded on another environment (the
    sidecar's env id) is rejected too; another task on the same environment is fine as
    long as the fields it needs are there."""
    return read_demos(path, task)[0]


def read_demos(path: str | Path, task: Any) -> tuple[list[Episode], dict[str, Any]]:
    """`load_demos`, with the provenance (the JSON sidecar) as well."""
    episodes, prov = load_episodes(path)
    validate_demos(task, episodes, where=str(path))
    env = prov.get("env")
    if isinstance(env, Mapping) and env.get("id") not in (None, task.env.id):
        raise ValueError(
            f"{path}: recorded on `{env.get('id')}` (task `{prov.get('task')}`), "
            f"but task `{task.name}` runs `{task.env.id}`"
        )
    return episodes, prov


# ---------------------------------------------------------------------------------------
# The command


def demo_line(index: int, ep: Episode) -> str:
    """One line per demo: index, seed, length, success, each spec's robustness (raw, and
    normalised in brackets)."""
    raw = ep.meta.get("robustness", {})
    norm = ep.meta.get("robustness_normalized", {})
    rob = "  ".join(f"{n}={_num(v)} ({_num(norm.get(n, math.nan))})" for n, v in raw.items())
    seed = ep.meta.get("seed", "-")
    return f"demo {index}  seed {seed}  T={ep.length}  {'success' if ep.success else 'failure'}  {rob}"


def _num(v: Any) -> str:
    return f"{float(v):+.3f}"


def _parser() -> argparse.ArgumentParser:
    from .cli import parser

    return parser("demos", prog="python -m stlc.learn demos")


def main_demos(argv: list[str], out: TextIO | None = None) -> int:
    """`python -m stlc.learn demos TASK [--count N] [--successful N] [--out FILE]
    [--source scripted|expert] [--seed N] [--expert-steps N] [--set BLOCK.KEY=VALUE]...`:
    generate, print one line per demo, write FILE and FILE.json. Returns the exit status (2 for bad arguments,
    1 for a task or generation error)."""
    import stlc

    stream = sys.stdout if out is None else out

    def say(line: str) -> None:
        if not args.quiet or line.startswith("demo "):
            print(line, file=stream, flush=True)

    try:
        args = _parser().parse_args(argv)
    except SystemExit as e:
        return int(e.code) if isinstance(e.code, int) else 2
    try:
        task = stlc.load(args.task, overrides=args.set or None)
        path = args.out if args.out is not None else default_demos_path(task)
        # Before generating (Door takes a minute, the RL expert hours), not after.
        check_file(path, "--out" if args.out is not None else "demos.path")
        source = args.source
        if source is None and _file_source(task.demos.source) is not None:
            source = "expert"  # regenerating a task that points at a file: its RL expert
        episodes, prov = generate_demos(
            task,
            source=source,
            count=args.count,
            successful=args.successful,
            seed=args.seed,
            expert_steps=args.expert_steps,
            progress=say,
            max_tries=args.max_tries,
        )
        prov["command"] = "python -m stlc.learn demos " + shlex.join(argv)
        write_demos(path, episodes, prov)
    except (ValueError, RuntimeError, OSError, KeyError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    wins = sum(ep.success for ep in episodes)
    mean_t = float(np.mean([ep.length for ep in episodes]))
    print(
        f"{len(episodes)} demos ({wins} successful, mean T {mean_t:.1f}) by {prov['expert']['name']} "
        f"in {prov['seconds']} s -> {path} (+ .json)",
        file=stream,
    )
    return 0
