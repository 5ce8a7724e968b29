"""Algorithm 1 of AL-STL (ALSTL-SPEC §6), checkpointed per cycle.

    F ← demos
    for c in 1..C:
        w, R ← PeGLearn(F), infer_rewards(F, w)      # refit from scratch on F
        relabel the replay buffer with R
        train the policy for T/C steps on R (+ β·PGA at the end of each episode)
        Cand ← k stochastic rollouts of the policy
        F, done ← Update(F, Cand)

`run(task, out, ...)` drives it, writes the run directory (rundir.py) and, at the end,
the evaluation (evaluate.py) and the report (report.py).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .episode import Episode, load_episodes, rollout, save_episodes
from .features import FeatureModel, Featurizer
from .frontier import Scores, score, spec_graph, update
from .rundir import RunDir

__all__ = ["RunResult", "run"]

Log = Callable[[str], None]


@dataclass
class RunResult:
    out: Path
    cycles_done: int
    metrics: list[dict[str, Any]] = field(default_factory=list)
    summary: dict[str, Any] = field(default_factory=dict)


def split_timesteps(total: int, cycles: int) -> list[int]:
    """T/C steps per cycle, the remainder spread over the first cycles."""
    base, extra = divmod(int(total), int(cycles))
    return [base + (1 if c < extra else 0) for c in range(int(cycles))]


def _fingerprint(ep: Episode) -> bytes:
    """Identifies an episode by content (a resumed run reloads the frontier from disk)."""
    import hashlib

    h = hashlib.sha1()
    for name in sorted(ep.fields):
        h.update(name.encode())
        h.update(np.ascontiguousarray(ep.fields[name], dtype=np.float64).tobytes())
    return h.digest()


def _fmt(stats: dict[str, float]) -> str:
    return f"{stats['min']:+.2f}/{stats['mean']:+.2f}/{stats['max']:+.2f}"


def _save_set(path: Path, task: Any, episodes: Sequence[Episode], s: Scores, extra: dict[str, Any]) -> None:
    for ep, raw, norm, p in zip(episodes, s.raw, s.normalized, s.pga):
        ep.meta = {
            **ep.meta,
            "robustness": dict(zip(task.spec_names, raw.tolist())),
            "normalized": dict(zip(task.spec_names, norm.tolist())),
            "pga": float(p),
        }
    save_episodes(path, episodes, {"task": task.name, **extra})


def _cycle_writer(
    task: Any,
    rd: RunDir,
    model_r: Any,
    agent: Any,
    venv: Any,
    graph: dict[str, Any],
    record: dict[str, Any],
    frontier: tuple[list[Episode], Scores],
    candidate: tuple[list[Episode], Scores],
    new_frontier: list[Episode],
) -> Callable[[Path], None]:
    """What one finished cycle leaves in its directory."""
    c = int(record["cycle"])

    def fill(d: Path) -> None:
        model_r.save(d / "reward_model.npz")
        agent.save(str(d / "policy.zip"))
        venv.save(str(d / "vecnormalize.pkl"))
        _save_set(d / "frontier.npz", task, frontier[0], frontier[1], {"cycle": c, "role": "frontier"})
        _save_set(d / "candidate.npz", task, candidate[0], candidate[1], {"cycle": c, "role": "candidate"})
        save_episodes(d / "frontier_next.npz", new_frontier, {"cycle": c, "role": "frontier after update"})
        rd.write_json(d / "graph.json", graph)
        rd.write_json(d / "cycle.json", record)

    return fill


def run(
    task: Any,
    out: str | Path,
    demos: Sequence[Episode],
    *,
    seed: int | None = None,
    resume: bool = False,
    progress: bool = False,
    log: Log = print,
    task_source: str | None = None,
    config: dict[str, Any] | None = None,
    demos_path: str | Path | None = None,
) -> RunResult:
    """Run AL-STL on `task` from `demos`, writing the run directory `out`.

    `resume=True` continues a run in `out` from its last finished cycle (its own saved
    task, config and demos are used; the arguments must describe the same run)."""
    import torch

    from . import evaluate, report, training
    from .reward import infer_rewards, load_reward_model, make_reward_model

    torch.set_num_threads(1)
    # The reward model predicts one state per env step: BLAS threads only add wake-up
    # latency to such small products (measured 4–5× slower under load).
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    rd = RunDir(out)
    lc = task.learn
    seed = int(lc.seed if seed is None else seed)
    state = rd.state() if resume else None
    if resume and state is None:
        raise FileNotFoundError(f"{rd.root}: no finished cycle to resume from (no state.json)")
    if not resume:
        if rd.root.exists() and any(rd.root.iterdir()):
            raise FileExistsError(f"{rd.root} exists and is not empty (pass --resume to continue it)")
        rd.root.mkdir(parents=True, exist_ok=True)
        if task_source is not None:
            (rd.root / "task.task").write_text(task_source)
        rd.write_json(rd.root / "config.json", {**(config or {}), "seed": seed})
        score_demos = score(task, demos)
        _save_set(rd.root / "demos.npz", task, list(demos), score_demos, {"source": str(demos_path or "")})

    schedule = split_timesteps(lc.timesteps, lc.cycles)
    holder = training.RewardHolder()
    venv = training.build_vec_env(task, seed, holder)
    settings = training.reward_settings(task)
    feat = Featurizer(task)
    off_policy = training.is_off_policy(lc.algo)
    start = 1
    metrics: list[dict[str, Any]] = []
    frontier: list[Episode]
    t_start = time.time()
    wall_before = 0.0
    if state is not None:
        c = int(state["cycle"])
        rd.discard_after(c)
        cdir = rd.cycle(c)
        frontier, _ = load_episodes(cdir / "frontier_next.npz")
        from stable_baselines3.common.vec_env import VecNormalize

        venv = VecNormalize.load(str(cdir / "vecnormalize.pkl"), venv.venv)
        agent = training.agent_class(task).load(str(cdir / "policy.zip"), env=venv, device="cpu")
        holder.model = FeatureModel(load_reward_model(cdir / "reward_model.npz"), feat, settings.offset)
        if off_policy:
            agent.load_replay_buffer(str(rd.checkpoint / "replay.pkl"))
            tape = training.RewardTape.load(rd.checkpoint / "tape.npz")
        else:
            tape = training.RewardTape(1, venv.num_envs)
        metrics = list(state.get("metrics", []))
        wall_before = float(state.get("wall_s", 0.0))
        start = c + 1
        log(f"resuming {rd.root} after cycle {c} ({agent.num_timesteps} steps done)")
        if state.get("converged"):
            start = lc.cycles + 1
    else:
        frontier = list(demos)
        agent = training.build_agent(task, venv, seed, str(rd.tensorboard))
        tape = training.RewardTape(lc.replay_size if off_policy else 1, venv.num_envs)

    from ..envs import make as make_env

    eval_env = make_env(task, seed=seed + 7919)
    converged = bool(state.get("converged")) if state else False
    for c in range(start, lc.cycles + 1):
        t0 = time.time()
        f_scores = score(task, frontier)
        graph = spec_graph(task, f_scores)
        weights = np.asarray(graph["spec_weights"])
        # The reward is fitted on the frontier plus the demonstrations (those not in it):
        # after a `replace`, the frontier can be five near-identical rollouts of one
        # policy, and a model fitted on them alone says nothing about the states they
        # avoid (FrozenLake 8x8 then walks into a hole two cycles later); the demos keep
        # the violating example in the data. Ranking is over the whole pool.
        seen = {_fingerprint(f) for f in frontier}
        pool = [*frontier, *(d for d in demos if _fingerprint(d) not in seen)]
        data = infer_rewards(task, pool, weights, rng=np.random.default_rng(seed + c), density=False)
        model_r = make_reward_model(task, seed=seed + c)
        fit = model_r.fit(feat(data.X), data.y)
        holder.model = FeatureModel(model_r, feat, settings.offset)
        relabelled = training.relabel(agent, tape, holder, settings.shaping_gamma)
        callbacks = [training.tape_callback(tape, settings.beta)] if off_policy else []
        agent.learn(
            schedule[c - 1],
            reset_num_timesteps=False,
            progress_bar=progress,
            callback=callbacks,
            tb_log_name="alstl",
        )
        act = training.policy_fn(agent, venv, deterministic=False)
        candidate = [
            rollout(eval_env, act, seed=seed * 100_003 + c * 1000 + k) for k in range(lc.candidate_size)
        ]
        c_scores = score(task, candidate)
        new_frontier, upd = update(task, frontier, f_scores, candidate, c_scores)
        converged = bool(upd["converged"])
        wall = wall_before + time.time() - t_start
        row: dict[str, Any] = {
            "cycle": c,
            "timesteps": int(agent.num_timesteps),
            "wall_s": round(wall, 2),
            "cycle_s": round(time.time() - t0, 2),
            **{f"frontier_pga_{k}": v for k, v in f_scores.stats().items()},
            **{f"candidate_pga_{k}": v for k, v in c_scores.stats().items()},
            **{f"weight_{n}": float(w) for n, w in zip(task.spec_names, weights)},
            "candidate_success": float(c_scores.success.mean()),
            "candidate_satisfied": float(c_scores.satisfied.mean()),
            "candidate_length": float(c_scores.lengths.mean() - 1),
            "frontier_updated": bool(upd["updated"]),
            "converged": converged,
            "reward_loss": float(fit.get("loss", float("nan"))),
            "reward_points": int(len(data.y)),
            "relabelled": relabelled,
            "reward_features": feat.mode,
            "reward_form": settings.form,
        }
        metrics.append(row)
        for k, v in row.items():
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                agent.logger.record(f"alstl/{k}", v)
        agent.logger.dump(agent.num_timesteps)

        if off_policy:
            rd.checkpoint.mkdir(parents=True, exist_ok=True)
            agent.save_replay_buffer(str(rd.checkpoint / "replay_tmp.pkl"))
            (rd.checkpoint / "replay_tmp.pkl").replace(rd.checkpoint / "replay.pkl")
            tape.save(rd.checkpoint / "tape.npz")

        fill = _cycle_writer(
            task,
            rd,
            model_r,
            agent,
            venv,
            graph,
            {**row, "update": upd},
            (frontier, f_scores),
            (candidate, c_scores),
            new_frontier,
        )
        rd.commit_cycle(c, fill, {"cycle": c, "metrics": metrics, "wall_s": wall, "converged": converged})
        rd.write_metrics(metrics)
        w = " ".join(f"{n}={x:.2f}" for n, x in zip(task.spec_names, weights))
        log(
            f"cycle {c}/{lc.cycles}  steps {agent.num_timesteps}  PGA frontier {_fmt(f_scores.stats())}"
            f"  candidate {_fmt(c_scores.stats())}  weights {w}"
            f"  success {100 * c_scores.success.mean():.0f}%  wall {wall:.1f}s"
        )
        frontier = new_frontier
        if converged:
            log(f"converged after cycle {c}: |stat(C) − stat(F)| < {lc.convergence}")
            break

    last = max((int(r["cycle"]) for r in metrics), default=0)
    result = RunResult(out=rd.root, cycles_done=last, metrics=metrics)
    log(f"evaluating: {len(lc.eval_seeds)} seeds × {lc.eval_episodes} episodes")
    ev = evaluate.evaluate(
        task, training.policy_fn(agent, venv, deterministic=True), lc.eval_seeds, lc.eval_episodes
    )
    wall = wall_before + time.time() - t_start
    summary = {
        "task": task.name,
        "env": task.env.id,
        "algo": lc.algo,
        "her": bool(lc.her),
        "success_rate": ev["success_rate"],
        "spec_satisfaction": ev["spec_satisfaction"],
        "episodes": ev["episodes"],
        "timesteps": int(agent.num_timesteps),
        "cycles": last,
        "converged": converged,
        "demos": len(demos) if not resume else None,
        "wall_s": round(wall, 1),
        "seed": seed,
        "evaluation": ev,
    }
    rd.write_json(rd.root / "summary.json", summary)
    final = rd.root / "final"
    final.mkdir(exist_ok=True)
    agent.save(str(final / "policy.zip"))
    venv.save(str(final / "vecnormalize.pkl"))
    if holder.model is not None:
        holder.model.save(final / "reward_model.npz")
    report.write(rd, task, metrics, summary)
    result.summary = summary
    log(
        f"success {100 * ev['success_rate']:.1f}%  specs hold {100 * ev['spec_satisfaction']:.1f}%"
        f"  ({ev['episodes']} episodes)  report: {rd.root / 'report.md'}"
    )
    return result


def config_doc(task: Any, overrides: Sequence[str]) -> dict[str, Any]:
    import platform

    from .. import __version__

    return {
        "task": task.to_dict(),
        "overrides": list(overrides),
        "stlc": __version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
