"""`stlc enjoy RUN`: replay a run's trained policy (rl-zoo's `enjoy`) with the spec
verdicts of every episode, and optionally a video.

    stlc enjoy RUN [--episodes N] [--video FILE.gif|FILE.mp4] [--cycle K] [--seed S]

The policy is the final one, the one of cycle K, or, for a run that is not finished,
its last finished cycle's (saved_policy.py); it acts deterministically, as in the
evaluation. The episodes are the evaluation's: evaluation seed S (default the first of
`learn.eval_seeds`) builds the env with `evaluate.env_seed(S)` and seeds its first
reset, the later resets follow from it, so episode j here is "seed S, episode j" of the
evaluation (report.md names its failed episodes so), and never a training episode.

One line per episode: its length, the environment's success, each spec's verdict and
robustness ρ; under it, for each violated spec, the sentence of its explanation (the
predicate and the time that decide it). Then a summary line. With `--video`, the
episodes are rendered off-screen (video.py).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .episode import Episode, rollout, signals_of

__all__ = ["DEFAULT_EPISODES", "Replay", "main_enjoy", "replay"]

DEFAULT_EPISODES = 5


@dataclass
class Replay:
    """One replayed episode and what the specs say of it."""

    index: int
    seed: int
    episode: Episode
    robustness: dict[str, float]
    # The sentence of each violated spec's explanation.
    why: list[str]

    @property
    def steps(self) -> int:
        return self.episode.length - 1

    @property
    def all_hold(self) -> bool:
        return all(v >= 0 for v in self.robustness.values())


def replay(task: Any, act: Any, seed: int, episodes: int, env: Any) -> list[Replay]:
    """`episodes` episodes of `act` in `env` (built with `env_seed(seed)`), as the
    evaluation runs them for evaluation seed `seed`."""
    from .evaluate import env_seed

    out = []
    for j in range(episodes):
        ep = rollout(env, act, seed=env_seed(seed) if j == 0 else None, record_obs=False)
        signals = signals_of(task, ep)
        rob = task.robustness(signals)
        why = [e.sentence() for e in task.explain(signals).values() if not e.holds]
        out.append(Replay(j + 1, seed, ep, {n: float(rob[n]) for n in task.spec_names}, why))
    return out


def _rho(v: float) -> str:
    return f"{v:+.4g}" if np.isfinite(v) else ("+inf" if v > 0 else "-inf")


def episode_line(r: Replay, total: int) -> str:
    specs = ", ".join(
        f"{n} {'holds' if v >= 0 else 'violated'} (ρ = {_rho(v)})" for n, v in r.robustness.items()
    )
    return (
        f"episode {r.index}/{total} (seed {r.seed}, episode {r.index}): {r.steps} steps, "
        f"success {'yes' if r.episode.success else 'no'}; {specs}"
    )


def summary_line(rs: Sequence[Replay], names: Sequence[str]) -> str:
    n = len(rs)

    def frac(k: int) -> str:
        return f"{k}/{n} ({100 * k / n:.1f} %)"

    ok = sum(r.episode.success for r in rs)
    hold = sum(r.all_hold for r in rs)
    per = ", ".join(f"{s} {sum(r.robustness[s] >= 0 for r in rs)}/{n}" for s in names)
    length = float(np.mean([r.steps for r in rs]))
    return (
        f"summary: {n} episode{'s' if n != 1 else ''}, success {frac(ok)}, all specs hold {frac(hold)}; "
        f"holds: {per}; mean length {length:.1f} steps"
    )


def main_enjoy(argv: Sequence[str]) -> int:
    from ..envs import make as make_env
    from . import saved_policy, video
    from .cli import parser
    from .evaluate import env_seed

    args = parser("enjoy").parse_args(list(argv))
    # The video path first: a replay of long episodes should not end in "cannot write".
    fmt = video.check_path(args.video) if args.video is not None else None
    saved = saved_policy.load(args.run, args.cycle)
    task = saved.task
    seeds = list(task.learn.eval_seeds)
    seed = int(args.seed) if args.seed is not None else int(seeds[0]) if seeds else 0
    n = int(args.episodes) if args.episodes is not None else DEFAULT_EPISODES
    if saved.note:
        print(f"note: {saved.note}", file=sys.stderr)
    print(
        f"{task.name}: {saved.source} ({saved.directory}), {n} episode{'s' if n != 1 else ''} "
        f"of evaluation seed {seed}"
    )
    env: Any = make_env(task, seed=env_seed(seed), render=fmt is not None)
    recorder = video.FrameRecorder(env) if fmt is not None else None
    try:
        rs = replay(task, saved.act, seed, n, recorder if recorder is not None else env)
        for r in rs:
            print(episode_line(r, n))
            for s in r.why:
                print(f"  why: {s}")
        print(summary_line(rs, task.spec_names))
        if recorder is not None and args.video is not None:
            h, w = recorder.frames[0].shape[:2]
            video.write(args.video, recorder.frames, video.fps_of(env))
            print(f"video: {Path(args.video)} ({len(recorder.frames)} frames, {w}x{h})")
    finally:
        env.close()
    return 0
