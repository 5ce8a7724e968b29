"""The paper's evaluation protocol: `episodes` episodes for each of the `seeds` (20 × 5),
scored by the environment's own success criterion (robosuite `_check_success`, panda-gym
`is_success`, the FrozenLake goal tile) and by whether every spec holds."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..envs import make as make_env
from .episode import Episode, rollout
from .frontier import score

__all__ = ["EVAL_SEED_BASE", "env_seed", "evaluate"]

# Evaluation seed s runs in the env seeded EVAL_SEED_BASE + s. Training seeds its envs
# with seed + 1000·i and its candidate rollouts with seed·100003 + 1000·c + k, all far
# below 2³¹ for the seeds a sweep uses (< 21 000), so evaluation never replays a training
# episode's start or goal (before, evaluation seed 0 replayed the first goals of
# training seed 0). 2³¹ + s stays within the 32-bit seeds robosuite's NumPy takes.
EVAL_SEED_BASE = 2**31


def env_seed(s: int) -> int:
    """The environment seed of evaluation seed `s`."""
    return (EVAL_SEED_BASE + int(s)) % 2**32


def evaluate(
    task: Any,
    policy: Any,
    seeds: Sequence[int],
    episodes: int,
    envs: dict[int, Any] | None = None,
    explain: bool = True,
    on_episode: Any = None,
) -> dict[str, Any]:
    """Success and spec satisfaction of `policy` (obs -> action). For each seed s the env
    is built with `env_seed(s)` and the first reset is seeded with it; the later resets
    follow from it (reproducible per seed, disjoint from the training seeds). `envs`, when
    given, keeps one env per seed for the next call (a learning curve evaluates many
    times; robosuite takes seconds to build an env), and the caller closes them.
    `on_episode()`, when given, is called after each episode (a progress display)."""
    per_seed = []
    all_eps: list[Episode] = []
    for s in seeds:
        es = env_seed(s)
        env = envs.get(int(s)) if envs is not None else None
        if env is None:
            env = make_env(task, seed=es)
            if envs is not None:
                envs[int(s)] = env
        eps = []
        for j in range(episodes):
            eps.append(rollout(env, policy, seed=es if j == 0 else None, record_obs=False))
            if on_episode is not None:
                on_episode()
        if envs is None:
            env.close()
        sc = score(task, eps)
        per_seed.append(
            {
                "seed": int(s),
                "success_rate": float(sc.success.mean()),
                "spec_satisfaction": float(sc.satisfied.mean()),
                "mean_length": float(sc.lengths.mean() - 1),
            }
        )
        all_eps += eps
    sc = score(task, all_eps)
    from .explain import failure_records

    labels = [f"seed {s}, episode {j + 1}" for s in seeds for j in range(episodes)]
    return {
        # The first failed episodes, with the sub-formula and sample that decided each
        # violated spec (report.md turns them into sentences).
        "failures": failure_records(task, all_eps, labels, limit=5) if explain else [],
        "success_rate": float(sc.success.mean()),
        "spec_satisfaction": float(sc.satisfied.mean()),
        "episodes": len(all_eps),
        "per_seed": per_seed,
        "success_rate_std_over_seeds": float(np.std([p["success_rate"] for p in per_seed])),
        "mean_length": float(sc.lengths.mean() - 1),
        "spec_holds": {n: float(np.mean(sc.raw[:, i] >= 0)) for i, n in enumerate(task.spec_names)},
        "mean_robustness": {n: float(np.mean(sc.normalized[:, i])) for i, n in enumerate(task.spec_names)},
        "mean_pga": float(sc.pga.mean()),
    }
