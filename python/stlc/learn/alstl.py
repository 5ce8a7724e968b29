"""Algorithm 1 of AL-STL (paper §4.2), checkpointed per cycle.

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

import math
import re
import shutil
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import _checks
from .checkpoint import committed_state, load_latest
from .episode import Episode, rollout, save_episodes
from .features import Featurizer
from .frontier import Scores, save_scored, score, spec_graph, update
from .progress import RunProgress, mode_for
from .rundir import DamagedFile, RunDir, RunDirError, RunResult

__all__ = ["RunResult", "run"]

Log = Callable[[str], None]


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


def _pool_key(pool: Sequence[Episode], weights: np.ndarray) -> str:
    """A digest of what a cycle's reward model is fitted on: the pool's episodes, in
    order, and the spec weights. Equal digests mean equal data up to the random Gaussian
    samples, so `reward.refit = changed` keeps the model fitted on them."""
    import hashlib

    h = hashlib.sha1()
    for ep in pool:
        h.update(_fingerprint(ep))
    h.update(np.ascontiguousarray(weights, dtype=np.float64).tobytes())
    return h.hexdigest()[:16]


def _keeps_reward(task: Any, held: Any, metrics: Sequence[Mapping[str, Any]], key: str) -> bool:
    """Whether this cycle keeps the held reward model instead of fitting a new one: with
    `reward.refit = changed`, when the last cycle's model was fitted on the same pool and
    weights. A run resumed from a checkpoint made before the digest was kept refits."""
    return (
        task.reward.refit == "changed"
        and held is not None
        and bool(metrics)
        and metrics[-1].get("reward_pool") == key
    )


def _fmt(stats: dict[str, float]) -> str:
    return f"{stats['min']:+.2f}/{stats['mean']:+.2f}/{stats['max']:+.2f}"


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
    tape: Any,
    off_policy: bool,
    profile: dict[str, Any] | None = None,
) -> Callable[[Path], None]:
    """What one finished cycle leaves in its directory. The replay buffer and its tape go
    there too, so that one rename commits them with the policy they belong to."""
    c = int(record["cycle"])

    def fill(d: Path) -> None:
        if model_r is not None:  # None: a run with no learned reward fits none
            model_r.save(d / "reward_model.npz")
        agent.save(str(d / "policy.zip"))
        venv.save(str(d / "vecnormalize.pkl"))
        if off_policy:
            agent.save_replay_buffer(str(d / "replay.pkl"))
            tape.save(d / "tape.npz")
        save_scored(d / "frontier.npz", task, frontier[0], frontier[1], {"cycle": c, "role": "frontier"})
        save_scored(d / "candidate.npz", task, candidate[0], candidate[1], {"cycle": c, "role": "candidate"})
        save_episodes(d / "frontier_next.npz", new_frontier, {"cycle": c, "role": "frontier after update"})
        rd.write_json(d / "graph.json", graph)
        if profile is not None:  # the reward along each feature (reward_profile.py)
            rd.write_json(d / "reward_profile.json", profile)
        rd.write_json(d / "cycle.json", record)

    return fill


def run(
    task: Any,
    out: str | Path,
    demos: Sequence[Episode],
    *,
    seed: int | None = None,
    resume: bool = False,
    progress: bool | RunProgress = False,
    log: Log = print,
    task_source: str | None = None,
    config: dict[str, Any] | None = None,
    demos_path: str | Path | None = None,
    resume_overrides: Sequence[str] = (),
    warn: Log | None = None,
) -> RunResult:
    """Run AL-STL on `task` from `demos`, writing the run directory `out`.

    `resume=True` continues a run in `out` from its last finished cycle whose files read
    back intact (checkpoint.py); its own saved task, config and demos are to be passed.
    `task.learn.cycles` and `timesteps` may exceed the saved ones, to extend the run
    (`resume_overrides`, the `--set` values that did it, are recorded in config.json). A
    finished run is not run again: its summary is returned as it is. A directory with no
    finished cycle starts over. `warn` gets the warnings (default: stderr). `progress`: a
    progress.RunProgress, or True for the live display on stderr (lines when it is no
    terminal), False for none."""
    if seed is not None:
        # NumPy's and SB3's seeding take [0, 2**32 - 1]; a larger seed failed only after
        # the run directory was set up, and then could not be resumed.
        seed = _checks.integer("seed", seed, 0)
        if seed > 2**32 - 1:
            raise ValueError(f"seed must be at most {2**32 - 1}, got {seed}")
    if not isinstance(progress, RunProgress):
        progress = RunProgress(mode_for(False) if progress else "off")
    try:
        return _run(
            task,
            out,
            demos,
            seed=seed,
            resume=resume,
            progress=progress,
            log=progress.wrap(log),
            task_source=task_source,
            config=config,
            demos_path=demos_path,
            resume_overrides=resume_overrides,
            warn=progress.wrap(warn if warn is not None else _stderr),
        )
    finally:
        RunDir(out).unlock()
        progress.close()


def _stderr(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def _run(
    task: Any,
    out: str | Path,
    demos: Sequence[Episode],
    *,
    seed: int | None,
    resume: bool,
    progress: RunProgress,
    log: Log,
    task_source: str | None,
    config: dict[str, Any] | None,
    demos_path: str | Path | None,
    resume_overrides: Sequence[str],
    warn: Log,
) -> RunResult:
    from . import baselines, evaluate, methods, report, reward_profile, training
    from . import curve as learning_curve
    from .buffers import prefill
    from .reward import infer_rewards, make_reward_model

    say_warning = warn
    rd = RunDir(out)
    lc = task.learn
    # The environment-reward baseline and the constant-reward ablation train on no
    # learned reward (the env's own, or 0 from a constant holder), so a reward model
    # fitted for them would reach nothing and only cost them the wall time AL-STL's fit
    # costs (minutes a cycle with Pick-and-Place's GP), which their curves against wall
    # seconds would then show.
    learns_reward = methods.learns_reward(task)
    # One thread by default: the reward model predicts one state per env step, and BLAS
    # threads only add wake-up latency to such small products (measured 4–5× slower
    # under load); docs/algorithm.md has the numbers for the policy update.
    training.use_threads(int(lc.threads))
    training.device_for(task)  # a GPU torch cannot see: said before anything is written
    seed = int(lc.seed if seed is None else seed)
    if lc.algo in methods.IMITATION:  # BC, GAIL, AIRL: no AL-STL cycles (baselines.py)
        return baselines.run_imitation(
            task,
            rd,
            demos,
            seed=seed,
            resume=resume,
            log=log,
            config=config,
            task_source=task_source,
            demos_path=demos_path,
            progress=progress,
        )
    state = None
    if resume:
        rd.lock()
        state = committed_state(rd, say_warning)
        if state is not None:
            done = _finished(rd, task, state, log, say_warning)
            if done is not None:
                return done
    else:
        rd.check_new()

    # The env is built before anything is written: a missing package or a bad option
    # leaves no half-made run directory behind.
    holder = training.RewardHolder.for_task(task)
    venv = training.build_vec_env(task, seed, holder)
    settings = training.reward_settings(task)
    feat = Featurizer(task)
    off_policy = training.is_off_policy(lc.algo)
    ck = load_latest(rd, task, venv.venv, off_policy, state, say_warning) if state is not None else None
    if resume and ck is None:
        why = "no finished cycle" if state is None else "no finished cycle reads back intact"
        log(f"{rd.root}: {why}: starting over from its saved task and demonstrations")
        rd.restart()
    if not resume:
        doc = {**(config or {}), "seed": seed}
        if task_source is not None and _file_source(task):
            task_source, doc = _own_demos(task_source, doc)
        rd.setup(
            task_source,
            doc,
            lambda p: save_scored(
                p, task, list(demos), score(task, demos), {"source": str(demos_path or "")}
            ),  # noqa: E501
        )
        rd.lock()

    # The Monitor CSVs, once the directory is set up (or restarted); a resumed run's go on.
    training.log_monitors(venv, rd.root, append=ck is not None)
    metrics: list[dict[str, Any]] = []
    frontier: list[Episode]
    held: Any = None  # the reward model in use: the last one fitted, or the checkpoint's
    t_start = time.time()
    wall_before = 0.0
    converged = False
    done_cycles, planned = 0, 0
    if ck is not None:
        venv, agent, tape, frontier = ck.venv, ck.agent, ck.tape, ck.frontier
        if ck.reward_model is not None:
            training.set_reward_model(venv, holder, ck.reward_model, feat, settings.offset)
        metrics, wall_before, converged, done_cycles = ck.metrics, ck.wall_s, ck.converged, ck.cycle
        held = ck.reward_model
        planned = ck.planned_steps if ck.planned_steps is not None else _planned_before(rd, lc, done_cycles)
    else:
        frontier = list(demos)
        agent = training.build_agent(task, venv, seed, str(rd.tensorboard))
        # The buffer's own size: SB3 gives each of n envs replay_size / n rows.
        tape = training.RewardTape(int(agent.replay_buffer.buffer_size) if off_policy else 1, venv.num_envs)
        if off_policy and lc.demo_buffer == "prefill":
            n = prefill(agent.replay_buffer, tape, training.episode_transitions(task, agent, venv, demos))
            log(f"replay buffer prefilled with {n} demonstration transitions")
    bc: Any = None  # the demonstrated pairs the actor is cloned from (actor_bc.py)
    if training.uses_actor_bc(task):
        from . import actor_bc  # JAX: only for runs that use it

        bc = actor_bc.attach(task, agent, venv, demos, seed)
        if ck is None and int(lc.bc_pretrain) > 0:
            before, after = actor_bc.pretrain(agent, bc, int(lc.bc_pretrain), venv)
            log(
                f"actor pre-fitted to {len(bc)} demonstrated actions in {lc.bc_pretrain} steps: "
                f"mean squared error {before:.3f} -> {after:.3f}"
            )
    curve = learning_curve.Curve.resume(rd.root / "curve.csv", task.spec_names, int(agent.num_timesteps))
    if int(lc.curve_every) > 0:
        curve.save()  # a resumed run's curve, cut back to its checkpoint
    curve_envs: dict[int, Any] = {}
    if resume:
        if converged and int(lc.cycles) > done_cycles:
            raise RunDirError(
                f"{rd.root}: the run converged after cycle {done_cycles} (learn.convergence), so "
                f"learn.cycles = {lc.cycles} has nothing to extend; start a new run instead"
            )
        schedule = remaining_schedule(int(lc.cycles), int(lc.timesteps), done_cycles, planned)
        _record_resume(rd, task, done_cycles, resume_overrides)
        if ck is not None:
            log(f"resuming {rd.root} after cycle {done_cycles} ({agent.num_timesteps} steps done)")
    else:
        schedule = split_timesteps(lc.timesteps, lc.cycles)

    from ..envs import make as make_env

    eval_env = make_env(task, seed=seed + 7919)
    first = lc.cycles + 1 if converged else done_cycles + 1
    eval_total = len(lc.eval_seeds) * int(lc.eval_episodes)
    now = int(agent.num_timesteps)
    progress.plan(now + sum(schedule), now, int(lc.cycles), eval_total)
    from ..callbacks import STLCallback

    # TensorBoard: each finished episode's specs, PGA, success and environment return
    # (STLCallback), and the learned reward's mean under its own name.
    logged: list[Any] = [STLCallback()]
    if task.reward.source.kind != "env":  # the constant ablation's: 0 plus the bonus
        logged.append(training.learned_reward_callback())
    for c in range(first, lc.cycles + 1):
        t0 = time.time()
        progress.start_cycle(c)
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
        model_r: Any = None
        profile: dict[str, Any] | None = None
        fit: dict[str, Any] = {}
        points = relabelled = 0
        fit_s = 0.0
        refitted = False
        key = _pool_key(pool, weights)
        if learns_reward:
            data = infer_rewards(task, pool, weights, rng=np.random.default_rng(seed + c), density=False)
            points = len(data.y)
            if _keeps_reward(task, held, metrics, key):
                # The same episodes and weights as the held model was fitted on: a refit
                # would only redraw the Gaussian samples and the initial weights, and
                # relabel the buffer with a reward that moved by that noise alone
                # (`reward.refit = changed`; docs/algorithm.md).
                model_r = held
                fit = {"loss": metrics[-1]["reward_loss"]}
            else:
                model_r = make_reward_model(task, seed=seed + c)
                t_fit = time.time()
                fit = model_r.fit(feat(data.X), data.y)
                fit_s = time.time() - t_fit
                training.set_reward_model(venv, holder, model_r, feat, settings.offset)
                relabelled = training.relabel(agent, tape, holder, settings.shaping_gamma)
                held, refitted = model_r, True
            profile = reward_profile.profile(model_r, feat, data, reward_profile.satisfied_rows(data), c)
        if off_policy and lc.demo_buffer == "symmetric":
            side = training.episode_transitions(task, agent, venv, pool)
            agent.replay_buffer.set_side(side, side.rewards(holder, settings.shaping_gamma))
        callbacks: list[Any] = [training.tape_callback(tape, settings.beta)] if off_policy else []
        callbacks += [*logged, progress.callback()]
        if int(lc.curve_every) > 0:
            callbacks.append(
                learning_curve.curve_callback(
                    task,
                    curve,
                    lambda: training.policy_fn(agent, venv, deterministic=True),
                    lambda: wall_before + time.time() - t_start,
                    curve_envs,
                    log,
                    progress,
                )
            )
        steps = schedule[c - done_cycles - 1]
        progress.phase("training")
        agent.learn(
            steps,
            reset_num_timesteps=False,
            progress_bar=False,  # progress.py shows the whole run instead
            callback=callbacks,
            tb_log_name="alstl",
        )
        planned += steps
        act = training.policy_fn(agent, venv, deterministic=False)
        progress.phase("candidate rollouts", int(lc.candidate_size))
        candidate = []
        for j in range(lc.candidate_size):
            candidate.append(rollout(eval_env, act, seed=seed * 100_003 + c * 1000 + j))
            progress.episode_done()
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
            "reward_points": int(points),
            # The refit's own cost: a GP's grows as M³ with its rows.
            "reward_fit_s": round(fit_s, 2),
            # Whether this cycle fitted its reward model, and a digest of what it is fitted
            # on (pool and weights), which the next cycle compares (and a resumed run reads).
            "reward_refit": refitted,
            "reward_pool": key,
            "relabelled": relabelled,
            "reward_features": feat.mode,
            "reward_form": settings.form,
        }
        if bc is not None:
            # How far the actor is from the demonstrations, and on how many demonstrated
            # states the critic prefers the demonstrated action (what the Q-filter passes).
            from .actor_bc import diagnose

            row.update(diagnose(agent, bc))
        metrics.append(row)
        for k, v in row.items():
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                agent.logger.record(f"alstl/{k}", v)
        agent.logger.dump(agent.num_timesteps)

        progress.phase("checkpoint")
        fill = _cycle_writer(
            task,
            rd,
            model_r,
            agent,
            venv,
            graph,
            # planned_steps: the steps the schedule gave cycles 1..c, which a resume that
            # changes learn.timesteps or learn.cycles spreads the rest of the run from.
            {**row, "update": upd, "planned_steps": planned},
            (frontier, f_scores),
            (candidate, c_scores),
            new_frontier,
            tape,
            off_policy,
            profile,
        )
        rd.commit_cycle(c, fill, {"cycle": c, "metrics": metrics, "wall_s": wall, "converged": converged})
        rd.write_metrics(metrics)
        report.write(
            rd,
            task,
            metrics,
            {
                **_header(task, seed, off_policy),
                "timesteps": int(agent.num_timesteps),
                "cycles": c,
                "wall_s": round(wall, 1),
                "curve": curve.rows,
                "planned_timesteps": progress.total_steps,
                "planned_cycles": int(lc.cycles),
            },
            final=False,
        )
        w = " ".join(f"{n}={x:.2f}" for n, x in zip(task.spec_names, weights))
        log(
            f"cycle {c}/{lc.cycles}  steps {agent.num_timesteps}  PGA frontier {_fmt(f_scores.stats())}"
            f"  candidate {_fmt(c_scores.stats())}  weights {w}"
            f"  success {100 * c_scores.success.mean():.0f}%  wall {wall:.1f}s"
            + ("" if not learns_reward or refitted else "  reward kept (same frontier and weights)")
        )
        frontier = new_frontier
        if converged:
            log(f"converged after cycle {c}: |stat(C) − stat(F)| < {lc.convergence}")
            break

    last = max((int(r["cycle"]) for r in metrics), default=0)
    result = RunResult(out=rd.root, cycles_done=last, metrics=metrics)
    log(f"evaluating: {len(lc.eval_seeds)} seeds × {lc.eval_episodes} episodes")
    for env in curve_envs.values():
        env.close()
    wall_trained = wall_before + time.time() - t_start
    progress.phase("final evaluation", eval_total, announce=True)
    best = chosen_cycle(task, metrics)
    chosen = last if best is None else best
    own = chosen == last  # the policy in memory is the one to score and keep
    if own:
        act = training.policy_fn(agent, venv, deterministic=True)
    else:
        from . import saved_policy

        act = saved_policy.load(rd.root, cycle=chosen, task=task).act
        log(f"final policy: cycle {chosen}'s (learn.final_policy = best), not cycle {last}'s")
    ev = evaluate.evaluate(task, act, lc.eval_seeds, lc.eval_episodes, on_episode=progress.episode_done)
    wall = wall_before + time.time() - t_start
    summary = {
        **_header(task, seed, off_policy),
        "success_rate": ev["success_rate"],
        "spec_satisfaction": ev["spec_satisfaction"],
        "episodes": ev["episodes"],
        "timesteps": int(agent.num_timesteps),
        "cycles": last,
        "converged": converged,
        "demos": len(demos),
        "wall_s": round(wall, 1),
        "train_wall_s": round(wall_trained, 1),
        "final_policy": {"rule": str(lc.final_policy), "cycle": chosen},
        "evaluation": ev,
        "curve": curve.rows,
    }
    final = rd.root / "final"
    final.mkdir(exist_ok=True)
    if own:
        agent.save(str(final / "policy.zip"))
        venv.save(str(final / "vecnormalize.pkl"))
        if holder.model is not None:
            holder.model.save(final / "reward_model.npz")
    else:  # final/ holds the policy that was evaluated, with its normaliser and reward
        for name in ("policy.zip", "vecnormalize.pkl", "reward_model.npz"):
            if (rd.cycle(chosen) / name).is_file():
                shutil.copyfile(rd.cycle(chosen) / name, final / name)
    report.write(rd, task, metrics, summary)
    # Last: a summary.json for the last cycle says the run is finished (see `_finished`).
    rd.write_json(rd.root / "summary.json", summary)
    result.summary = summary
    progress.finish(f"done: {agent.num_timesteps} steps, {last} cycles, {ev['episodes']} evaluation episodes")
    log(
        f"success {100 * ev['success_rate']:.1f}%  specs hold {100 * ev['spec_satisfaction']:.1f}%"
        f"  ({ev['episodes']} episodes)  report: {rd.root / 'report.md'}"
    )
    return result


def chosen_cycle(task: Any, metrics: Sequence[Mapping[str, Any]]) -> int | None:
    """The cycle whose policy `learn.final_policy = best` evaluates: the one whose
    candidate rollouts (the stochastic policy on training seeds, already rolled out for
    the frontier update) satisfied all specs most often, ties broken by their mean PGA
    score, then by the later cycle. None for `last`, or before any cycle. Nothing here
    reads the evaluation seeds or the environment's reward."""
    if str(task.learn.final_policy) != "best" or not metrics:
        return None

    def key(row: Mapping[str, Any]) -> tuple[float, float, int]:
        pga = float(row.get("candidate_pga_mean", float("-inf")))
        return (
            float(row.get("candidate_satisfied", 0.0)),
            -math.inf if math.isnan(pga) else pga,
            int(row["cycle"]),
        )

    return int(max(metrics, key=key)["cycle"])


def _header(task: Any, seed: int, off_policy: bool) -> dict[str, Any]:
    """What summary.json and report.md say about the run's set-up."""
    from . import methods, training

    lc = task.learn
    return {
        "task": task.name,
        "env": task.env.id,
        "algo": lc.algo,
        "her": bool(lc.her),
        **methods.describe(task),
        "seed": seed,
        "backend": lc.backend if off_policy else "sb3",
        "demo_buffer": lc.demo_buffer if off_policy else "off",
        "bc_pretrain": int(lc.bc_pretrain) if off_policy else 0,
        "bc_weight": float(lc.bc_weight) if off_policy else 0.0,
        "bc_filter": bool(lc.bc_filter),
        "bc_warmup": int(lc.bc_warmup) if off_policy else 0,
        "critic_norm": str(lc.critic_norm) if off_policy else "off",
        "overlap": training.overlaps(task),
    }


def remaining_schedule(cycles: int, timesteps: int, done: int, planned: int) -> list[int]:
    """The steps of cycles done+1..cycles of a resumed run, `planned` of `timesteps` having
    gone to the first `done`: what is left, spread as `split_timesteps` spreads a whole run
    (so an unchanged run resumes on the schedule it started with). Raises RunDirError,
    naming the setting, when `--set learn.cycles` / `learn.timesteps` leave nothing
    sensible: fewer cycles than done, fewer steps than taken, steps but no cycle to take
    them, or cycles but no steps."""
    left_cycles, left_steps = cycles - done, timesteps - planned
    per = planned // done if done else max(1, timesteps // max(1, cycles))
    if left_cycles < 0:
        raise RunDirError(f"learn.cycles = {cycles}, but the run has already finished {done} cycles")
    if left_steps < 0:
        raise RunDirError(f"learn.timesteps = {timesteps}, but the run has already taken {planned} steps")
    if left_cycles == 0 and left_steps > 0:
        raise RunDirError(
            f"learn.timesteps = {timesteps} leaves {left_steps} steps but no cycle to take them "
            f"(all {cycles} are done): raise learn.cycles too, e.g. "
            f"--set learn.cycles={done + max(1, -(-left_steps // per))}"
        )
    if left_cycles > 0 and left_steps == 0:
        raise RunDirError(
            f"learn.cycles = {cycles} leaves {left_cycles} cycles with no steps ({planned} of "
            f"learn.timesteps = {timesteps} are taken): raise learn.timesteps too, e.g. "
            f"--set learn.timesteps={planned + per * left_cycles} keeps {per} per cycle"
        )
    return split_timesteps(left_steps, left_cycles) if left_cycles > 0 else []


def _planned_before(rd: RunDir, lc: Any, done: int) -> int:
    """The steps cycles 1..done were given, for a run directory whose cycle.json predates
    `planned_steps`: the schedule of the settings it was started with."""
    try:
        learn = rd.config().get("task", {}).get("learn", {})
    except DamagedFile:
        learn = {}
    total = int(learn.get("timesteps", lc.timesteps))
    cycles = int(learn.get("cycles", lc.cycles))
    return sum(split_timesteps(total, cycles)[:done])


def _finished(rd: RunDir, task: Any, state: dict[str, Any], log: Log, warn: Log) -> RunResult | None:
    """The result of a run that is already finished (its summary.json is that of its last
    cycle and the settings are those it ran with); None when there is more to do."""
    c = int(state["cycle"])
    converged = bool(state.get("converged"))
    try:
        learn = rd.config().get("task", {}).get("learn", {})
    except DamagedFile:
        learn = {}
    now = {k: getattr(task.learn, k) for k in ("cycles", "timesteps")}
    same = all(learn.get(k, v) == v for k, v in now.items())
    if not (same and (converged or c == int(task.learn.cycles))):
        return None
    path = rd.root / "summary.json"
    if not path.is_file():
        return None  # stopped while evaluating: evaluate again
    try:
        summary = rd.read_json(path)
    except DamagedFile as e:
        warn(f"warning: {e}; evaluating the final policy again to rebuild it")
        return None
    if not isinstance(summary, dict) or summary.get("cycles") != c:
        return None
    log(
        f"{rd.root}: the run is finished ({c} cycles{', converged' if converged else ''}, "
        f"{summary.get('timesteps')} steps; success {100 * float(summary.get('success_rate', 0)):.1f}%, "
        f"see summary.json): nothing to resume. To train longer, raise learn.cycles and "
        f"learn.timesteps: stlc run --resume {rd.root} --set learn.cycles=N --set learn.timesteps=M"
    )
    return RunResult(out=rd.root, cycles_done=c, metrics=list(state.get("metrics", [])), summary=summary)


def _record_resume(rd: RunDir, task: Any, after: int, overrides: Sequence[str]) -> None:
    """config.json says what a run ran with: a resume's overrides are added to it."""
    cfg = rd.config()
    learn = cfg.get("task", {}).get("learn") if isinstance(cfg.get("task"), dict) else None
    if isinstance(learn, dict):
        learn["cycles"], learn["timesteps"] = int(task.learn.cycles), int(task.learn.timesteps)
    cfg["overrides"] = [*cfg.get("overrides", []), *overrides]
    at = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    cfg["resumed"] = [*cfg.get("resumed", []), {"after_cycle": after, "overrides": list(overrides), "at": at}]
    rd.write_json(rd.root / "config.json", cfg)


# A `file("...")` source as written in task text (the run's copy of the task is rewritten
# to point at its own demos.npz).
_FILE_SOURCE = re.compile(r'file\(\s*"(?:[^"\\]|\\.)*"\s*\)')


def _file_source(task: Any) -> bool:
    return bool(task.demos.source.kind == "file")


def _own_demos(task_source: str, config: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """A task whose demonstrations are `file("...")` names a path relative to its own file;
    the run directory's copy of the task points at the run's own copy of them instead
    (DIR/demos.npz), so that `--resume DIR` finds them wherever the run was started."""
    source = _FILE_SOURCE.sub('file("demos.npz")', task_source)
    overrides = [
        'demos.source=file("demos.npz")' if o.split("=", 1)[0].strip() == "demos.source" else o
        for o in config.get("overrides", [])
    ]
    return source, {**config, "overrides": overrides}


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
