"""The baselines AL-STL is compared with, as settings of an ordinary run.

- `reward.source = env_dense` / `env_sparse`: the same RL algorithm on the environment's
  own reward (panda-gym `reward_type`, robosuite `reward_shaping`; FrozenLake has only its
  sparse goal reward), no learned reward and no PGA bonus. This is the only place a run
  trains on the environment's reward.
- `reward.source = constant`: an uninformed reward (0 every step; the PGA end bonus and
  the environment's termination kept): what is left of AL-STL without the learned reward.
- `learn.algo = bc`: behaviour cloning on the same demonstrations (maximum likelihood of
  their actions under an SB3 policy of `learn.net`), no environment steps.
- `learn.algo = gail` / `airl`: GAIL / AIRL of the `imitation` library on the same
  demonstrations, PPO generator, `learn.timesteps` environment steps.

Every one is evaluated by evaluate.py, as AL-STL is, and its summary.json and report say
what it is (`method`, `reward_source`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .episode import Episode
from .methods import ADVERSARIAL_ENVS, _imitation, check, describe, n_steps
from .rundir import RunDir, RunResult

__all__ = ["run_imitation"]

Log = Callable[[str], None]


# -- BC, GAIL, AIRL --------------------------------------------------------------------


def _plain_venv(task: Any, seed: int) -> Any:
    """The task's environment with its own reward, for the policy's spaces (BC) or the
    generator's rollouts (GAIL/AIRL, whose reward the discriminator replaces)."""
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    from ..envs import make as make_env

    n = 1 if task.learn.algo == "bc" else ADVERSARIAL_ENVS

    def one(i: int) -> Callable[[], Any]:
        return lambda: Monitor(make_env(task, seed=seed + 1000 * i))

    venv = DummyVecEnv([one(i) for i in range(n)])
    venv.seed(seed)
    return venv


def _policy_model(task: Any, venv: Any, seed: int, tensorboard: str | None) -> Any:
    """A PPO model of `learn.net` (tanh): BC trains its policy, GAIL/AIRL use it as the
    generator."""
    import torch
    from stable_baselines3 import PPO

    lc = task.learn
    rollout = n_steps(task)
    return PPO(
        "MultiInputPolicy" if task.env.goal_env else "MlpPolicy",
        venv,
        learning_rate=lc.lr,
        gamma=lc.gamma,
        n_steps=rollout,
        batch_size=min(int(lc.batch), rollout * venv.num_envs),
        ent_coef=lc.ent_coef,
        seed=seed,
        verbose=0,
        device="cpu",
        tensorboard_log=tensorboard,
        policy_kwargs={"net_arch": list(lc.net), "activation_fn": torch.nn.Tanh},
    )


def _pairs(demos: Sequence[Episode]) -> tuple[Any, np.ndarray]:
    """The (observation, action) pairs of the demonstrations (observation t, action t)."""
    missing = [i for i, d in enumerate(demos) if d.observations is None]
    if missing:
        raise ValueError(
            f"demonstrations {missing} have no recorded observations: regenerate them with stlc demos"
        )
    acts = np.concatenate([np.asarray(d.actions) for d in demos])
    first = demos[0].observations
    if isinstance(first, dict):
        obs: Any = {k: np.concatenate([np.asarray(d.observations[k])[:-1] for d in demos]) for k in first}  # type: ignore[index]
    else:
        obs = np.concatenate([np.asarray(d.observations)[:-1] for d in demos])
    return obs, acts


def train_bc(model: Any, demos: Sequence[Episode], epochs: int, batch: int, seed: int) -> list[float]:
    """Behaviour cloning: `epochs` passes of minibatch maximum likelihood of the
    demonstrated actions under `model.policy` (a small entropy term keeps a continuous
    policy's spread from collapsing to 0 on a few hundred pairs). Returns the mean loss of
    each epoch."""
    import torch

    obs, acts = _pairs(demos)
    policy = model.policy
    policy.set_training_mode(True)
    obs_t, _ = policy.obs_to_tensor(obs)
    acts_t = torch.as_tensor(acts, device=policy.device)
    n = len(acts)
    rng = np.random.default_rng(seed)
    opt = policy.optimizer
    losses = []
    for _ in range(int(epochs)):
        order = rng.permutation(n)
        total = 0.0
        for lo in range(0, n, int(batch)):
            idx = torch.as_tensor(order[lo : lo + int(batch)], device=policy.device)
            o = {k: v[idx] for k, v in obs_t.items()} if isinstance(obs_t, dict) else obs_t[idx]
            _, logp, ent = policy.evaluate_actions(o, acts_t[idx])
            loss = -logp.mean() - 1e-3 * (ent.mean() if ent is not None else 0.0)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss) * len(idx)
        losses.append(total / n)
    policy.set_training_mode(False)
    return losses


def _trajectories(demos: Sequence[Episode]) -> list[Any]:
    from imitation.data.types import Trajectory

    out = []
    for d in demos:
        if d.observations is None:
            raise ValueError(
                "the demonstrations have no recorded observations: regenerate them with stlc demos"
            )
        out.append(
            Trajectory(obs=np.asarray(d.observations), acts=np.asarray(d.actions), infos=None, terminal=True)
        )
    return out


def train_adversarial(task: Any, model: Any, venv: Any, demos: Sequence[Episode], steps: int) -> None:
    """GAIL or AIRL (`task.learn.algo`) with the imitation library's defaults for small
    problems: a reward net on (s, a) (AIRL: its shaped form), running-norm inputs."""
    _imitation()
    from imitation.algorithms.adversarial.airl import AIRL
    from imitation.algorithms.adversarial.gail import GAIL
    from imitation.rewards.reward_nets import BasicRewardNet, BasicShapedRewardNet
    from imitation.util.networks import RunningNorm

    trajs = _trajectories(demos)
    n_pairs = sum(len(t.acts) for t in trajs)
    cls, net = (GAIL, BasicRewardNet) if task.learn.algo == "gail" else (AIRL, BasicShapedRewardNet)
    reward_net = net(venv.observation_space, venv.action_space, normalize_input_layer=RunningNorm)
    trainer = cls(
        demonstrations=trajs,
        demo_batch_size=min(64, n_pairs),
        gen_replay_buffer_capacity=model.n_steps * venv.num_envs,
        n_disc_updates_per_round=4,
        venv=venv,
        gen_algo=model,
        reward_net=reward_net,
        allow_variable_horizon=True,  # episodes end on success and in holes
    )
    trainer.train(int(steps))


def run_imitation(
    task: Any,
    rd: RunDir,
    demos: Sequence[Episode],
    *,
    seed: int,
    resume: bool,
    log: Log,
    config: dict[str, Any] | None,
    task_source: str | None,
    demos_path: str | Path | None,
    progress: Any = None,
) -> Any:
    """A BC / GAIL / AIRL run in an ordinary run directory (task.task, config.json,
    demos.npz, final/policy.zip, summary.json, report.md). Training is not checkpointed: a
    run stopped before its summary.json is trained again from the start on `--resume`."""
    from . import evaluate, report, training
    from .frontier import save_scored, score

    check(task)
    if resume:
        rd.lock()
        summary_path = rd.root / "summary.json"
        if summary_path.is_file():
            try:
                summary = rd.read_json(summary_path)
            except Exception:
                summary = None
            if isinstance(summary, dict) and "success_rate" in summary:
                log(f"{rd.root}: the run is finished (see summary.json): nothing to resume")
                return RunResult(out=rd.root, cycles_done=int(summary.get("cycles", 1)), summary=summary)
        rd.restart()
    else:
        rd.check_new()
    venv = _plain_venv(task, seed)
    if not resume:
        rd.setup(
            task_source,
            {**(config or {}), "seed": seed},
            lambda p: save_scored(
                p, task, list(demos), score(task, demos), {"source": str(demos_path or "")}
            ),  # noqa: E501
        )
        rd.lock()
    t0 = time.time()
    model = _policy_model(task, venv, seed, str(rd.tensorboard))
    lc = task.learn
    metrics: list[dict[str, Any]] = []
    if lc.algo == "bc":
        losses = train_bc(model, demos, lc.bc_epochs, lc.batch, seed)
        metrics.append({"cycle": 1, "timesteps": 0, "bc_epochs": int(lc.bc_epochs), "bc_loss": losses[-1]})
        log(
            f"behaviour cloning: {lc.bc_epochs} epochs on {sum(len(d.actions) for d in demos)} pairs, "
            f"loss {losses[-1]:.4f}"
        )
    else:
        train_adversarial(task, model, venv, demos, int(lc.timesteps))
        metrics.append({"cycle": 1, "timesteps": int(model.num_timesteps)})
        log(f"{lc.algo.upper()}: {model.num_timesteps} steps")
    log(f"evaluating: {len(lc.eval_seeds)} seeds × {lc.eval_episodes} episodes")
    if progress is not None:
        progress.phase("final evaluation", len(lc.eval_seeds) * int(lc.eval_episodes), announce=True)
    ev = evaluate.evaluate(
        task,
        training.policy_fn(model, venv, deterministic=True),
        lc.eval_seeds,
        lc.eval_episodes,
        on_episode=None if progress is None else progress.episode_done,
    )
    summary = {
        "task": task.name,
        "env": task.env.id,
        "algo": lc.algo,
        "her": False,
        **describe(task),
        "success_rate": ev["success_rate"],
        "spec_satisfaction": ev["spec_satisfaction"],
        "episodes": ev["episodes"],
        "timesteps": int(model.num_timesteps),
        "cycles": 1,
        "converged": False,
        "demos": len(demos),
        "wall_s": round(time.time() - t0, 1),
        "seed": seed,
        "evaluation": ev,
    }
    final = rd.root / "final"
    final.mkdir(exist_ok=True)
    model.save(str(final / "policy.zip"))
    rd.write_metrics(metrics)
    report.write(rd, task, [], summary)
    rd.write_json(rd.root / "summary.json", summary)
    log(
        f"success {100 * ev['success_rate']:.1f}%  specs hold {100 * ev['spec_satisfaction']:.1f}%"
        f"  ({ev['episodes']} episodes)"
    )
    return RunResult(out=rd.root, cycles_done=1, metrics=metrics, summary=summary)
