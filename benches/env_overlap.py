"""Does stepping the env in a worker process, overlapped with the gradient update, make
off-policy training faster? `learn.overlap`, measured raw and as `stlc run` runs it.

    .venv/bin/python benches/env_overlap.py [--task tasks/door.task] [--steps N]

One SBX TQC (net [256, 256], batch 256, one update per env step, one XLA thread) on the
task's env, three ways in the same run:
- `in-process`: what `stlc run` does today (DummyVecEnv): act, step, update, in turn;
- `worker`: the env in a SubprocVecEnv worker, still in turn (the cost of the pipe);
- `overlapped`: the env in the worker steps while the update runs (`step_async`, update,
  `step_wait`); the action then comes from the policy one update older, which an
  off-policy learner does not mind.
Then the same two ways through `stlc run`'s own training env and agent (the task's
settings: its learned-reward and STL layers, its replay buffer), `learn.overlap = false`
against `true`, which is what the setting buys (the reward model unfitted, so it pays 0).
Prints steps/s for each, the update alone in ms, and the ratios. Run it on an idle
machine: the overlap needs the second core. No thresholds.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from stlc.learn import training

# One thread for torch, BLAS and XLA, as `stlc run`'s default `threads = 1`; before JAX starts.
training.use_threads(1)

import sbx  # noqa: E402
import stlc  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv  # noqa: E402
from stlc.envs import make  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


class _Factory:
    """Picklable for the worker process."""

    def __init__(self, task_path: str) -> None:
        self.task_path = task_path

    def __call__(self) -> Any:
        return make(stlc.load(self.task_path), seed=3)


def _agent(venv: Any) -> Any:
    agent = sbx.TQC(
        "MlpPolicy",
        venv,
        learning_rate=1e-3,
        buffer_size=100_000,
        batch_size=256,
        learning_starts=256,
        train_freq=1,
        gradient_steps=1,
        policy_kwargs={"net_arch": [256, 256]},
        seed=0,
        verbose=0,
    )
    agent.learn(400)  # a filled buffer and a compiled update
    return agent


def _loop(agent: Any, venv: Any, steps: int, overlap: bool) -> float:
    obs = venv.reset()
    start = time.perf_counter()
    for _ in range(steps):
        act, _ = agent.predict(obs, deterministic=False)
        if overlap:
            venv.step_async(act)
            agent.train(1, agent.batch_size)
            nxt, reward, done, info = venv.step_wait()
        else:
            nxt, reward, done, info = venv.step(act)
            agent.train(1, agent.batch_size)
        agent.replay_buffer.add(obs, nxt, act, reward, done, info)
        obs = nxt
    return steps / (time.perf_counter() - start)


def _update_ms(agent: Any, n: int = 200) -> float:
    start = time.perf_counter()
    for _ in range(n):
        agent.train(1, agent.batch_size)
    return 1000 * (time.perf_counter() - start) / n


def _stlc_rate(task_path: str, overlap: bool, steps: int) -> float:
    """Steps/s of `learn` on the training env and agent `stlc run` builds for the task."""
    task = stlc.load(task_path, overrides=[f"learn.overlap={str(overlap).lower()}"])  # type: ignore[call-arg]
    holder = training.RewardHolder.for_task(task)
    venv = training.build_vec_env(task, 3, holder)
    agent = training.build_agent(task, venv, 0, None)
    agent.learn(400)  # a filled buffer and a compiled update
    start = time.perf_counter()
    agent.learn(steps, reset_num_timesteps=False)
    rate = steps / (time.perf_counter() - start)
    venv.close()
    return rate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", default=str(ROOT / "tasks/door.task"))
    ap.add_argument("--steps", type=int, default=400)
    args = ap.parse_args()
    factory = _Factory(args.task)

    venv = DummyVecEnv([factory])
    agent = _agent(venv)
    rates = {"in-process": _loop(agent, venv, args.steps, overlap=False)}
    update = _update_ms(agent)
    venv.close()

    venv = SubprocVecEnv([factory])  # forkserver, as `stlc run` with n_envs > 1
    agent = _agent(venv)
    rates["worker"] = _loop(agent, venv, args.steps, overlap=False)
    rates["overlapped"] = _loop(agent, venv, args.steps, overlap=True)
    venv.close()

    print(f"{Path(args.task).name}, {args.steps} steps each; the update alone {update:.1f} ms")
    for name, rate in rates.items():
        print(f"{name:>12}: {rate:6.1f} steps/s  ({rate / rates['in-process']:.2f}x in-process)")
    off, on = (_stlc_rate(args.task, overlap, args.steps) for overlap in (False, True))
    print(f"stlc's env and agent: learn.overlap = false {off:6.1f} steps/s, true {on:6.1f} ({on / off:.2f}x)")


if __name__ == "__main__":
    main()
