"""The RL side of AL-STL: the training environment, the SB3 / sb3-contrib agent a task
names, and relabelling the replay buffer when the reward model changes.

The training env of one worker is

    Monitor(LearnedReward(SignalRecorder(stlc.envs.make(task)), R, PGA bonus))

inside a `DummyVecEnv` and a `VecNormalize` (observations and rewards, as the paper's
§4.3 says). Every worker shares one `RewardHolder`, so swapping the reward model between
cycles is one assignment (the envs live in this process).

Relabelling: SB3 stores the reward of every real transition in its replay buffer (HER
calls `compute_reward` only for virtual goals), so after a refit those stored rewards
belong to the old model. `RewardTape` records, beside the buffer and at the same index,
the reward model's inputs of each transition and its PGA bonus; `relabel` recomputes
the stored rewards with the new model from them. PGA depends only on the trajectory, so
the bonus is kept as it was.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from ..envs import make as make_task_env
from ..wrappers import LearnedReward, SignalRecorder, Trajectory
from .buffers import ShapedHerReplayBuffer, buffer_class

__all__ = [
    # Run directories written before buffers.py pickled their HER buffer under this name.
    "ShapedHerReplayBuffer",
    "RewardHolder",
    "RewardTape",
    "build_agent",
    "uses_actor_bc",
    "build_vec_env",
    "is_off_policy",
    "policy_fn",
    "relabel",
]

OFF_POLICY = ("sac", "tqc")


def is_off_policy(algo: str) -> bool:
    return algo in OFF_POLICY


class RewardHolder:
    """The current reward model, shared by every env of a run. Until the first fit (and
    for a model-free baseline) it returns 0. `constant=True` (`reward.source = constant`
    or `env(...)`): it stays 0 whatever model is assigned, so the cycles run as usual and
    the policy never sees the learned reward (relabelling included)."""

    def __init__(self, model: Any = None, constant: bool = False) -> None:
        self.constant = constant
        self._model: Any = None
        self.model = model

    @classmethod
    def for_task(cls, task: Any) -> RewardHolder:
        from .methods import learns_reward

        return cls(constant=not learns_reward(task))

    @property
    def model(self) -> Any:
        return self._model

    @model.setter
    def model(self, model: Any) -> None:
        self._model = None if self.constant else model

    def __call__(self, x: Any) -> Any:
        if self.model is None:
            a = np.asarray(x)
            return 0.0 if a.ndim <= 1 else np.zeros(a.shape[0])
        return self.model.predict(x)


@dataclass
class EnvSettings:
    """How the rewards of the training env are formed.

    `offset` is subtracted from the model's R ∈ [−Δ_R, Δ_R]: `offset` form, R − Δ_R ≤ 0
    (every step costs, so an episode that ends on success is worth ending); `potential`
    form, Φ = R + Δ_R ≥ 0 (see `reward_settings`). `pga_floor` is the PGA the end bonus
    counts from (see `pga_bonus`)."""

    form: str
    shaping_gamma: float | None
    offset: float
    pga_lambda: float
    beta: float
    pga_floor: float


def reward_settings(task: Any) -> EnvSettings:
    """The potential of `form = potential` is Φ = R + Δ_R, never negative. The shaped return
    telescopes to γᵀΦ(s_T) − Φ(s_0) when the episode ends in s_T, and to −Φ(s_0) for an
    episode that never ends, so where the episode may end matters through the sign of
    Φ there: with Φ < 0 in holes (R itself), ending in one is worse than wandering
    forever, and an agent that has not yet found the goal learns to stand still
    (measured on FrozenLake 8x8: 0 % with Φ = R, 100 % after 10k steps with Φ = R + Δ_R)."""
    form = str(getattr(task.reward, "form", "state"))
    rng = float(task.reward.range)
    return EnvSettings(
        form=form,
        shaping_gamma=float(task.learn.gamma) if form == "potential" else None,
        offset={"offset": rng, "potential": -rng}.get(form, 0.0),
        pga_lambda=float(task.learn.pga_lambda),
        beta=float(task.learn.pga_bonus),
        pga_floor=-float(task.learn.delta) * len(task.spec_names),
    )


def pga_bonus(lam: float, floor: float) -> Any:
    """The end-of-episode bonus: the PGA of the episode's normalised robustness
    (SignalRecorder puts it in info), counted from `floor` and never below 0.

    `floor` is −nΔ, the PGA of an episode that violates all n specs as far as they can be
    violated, so the bonus runs from 0 (nothing satisfied) up to 2nΔ. The raw PGA is
    negative for a failed episode; paid at the end, that makes an early end (a hole, a
    fall) cost more, discounted, than failing slowly until the time limit, and the agent
    learns to postpone the end instead of to reach the goal (measured on FrozenLake 8x8:
    0 % success with the raw PGA, 100 % with it counted from −nΔ). A shift by a
    constant changes nothing for episodes of fixed length (Door)."""
    from .. import pga

    def bonus(traj: Trajectory) -> float:
        values = traj.info.get("stl_normalized")
        if values is None:
            return 0.0
        return max(0.0, float(pga([float(v) for v in values.values()], lam)) - floor)

    return bonus


GOALS = ("achieved_goal", "desired_goal")


def her_needs_inputs(task: Any) -> bool:
    """Whether HER's relabelled rewards need the stored reward inputs: when the reward
    reads more than the two goals (an `ee_pos`, say, which a new goal does not change)."""
    return tuple(task.reward.inputs) != GOALS


def goal_reward(holder: RewardHolder, task: Any, shaping_gamma: float | None) -> Any:
    """`compute_reward(achieved_goal, desired_goal, infos)` for HER: the learned reward of
    the reward-input row x with its achieved and desired goals replaced by the given ones.
    When x is exactly [achieved_goal, desired_goal] that is the whole row; otherwise the
    rest of x (what a relabelled goal does not change) comes from the stored info
    (`reward_input`). With shaping, the previous step's row comes from the info too
    (`reward_input_prev`), with only its desired goal replaced."""
    from .features import Featurizer

    # Where each input sits in a reward-input row: the featurizer's own layout.
    at = {name: where for name, (where, _) in Featurizer(task).slices.items()}
    missing = [g for g in GOALS if g not in at]
    if missing:
        raise ValueError(
            f"HER relabels goals, so the reward model must read achieved_goal and desired_goal, but task "
            f"`{task.name}` sets reward.inputs = {list(task.reward.inputs)} (no {' or '.join(missing)})"
        )
    ag_at, dg_at = at["achieved_goal"], at["desired_goal"]
    plain = not her_needs_inputs(task)

    def rows(infos: Any, key: str, n: int) -> np.ndarray:
        info_list = [infos] if isinstance(infos, Mapping) else list(np.asarray(infos, dtype=object).ravel())
        if len(info_list) != n or any(i.get(key) is None for i in info_list):
            raise ValueError(f"HER's stored infos carry no `{key}`: the buffer was made for another reward")
        return np.stack([np.asarray(i[key], dtype=np.float64) for i in info_list])

    def compute(achieved: Any, desired: Any, infos: Any) -> Any:
        ag = np.asarray(achieved, dtype=np.float64)
        dg = np.asarray(desired, dtype=np.float64)
        single = ag.ndim == 1
        ag2, dg2 = np.atleast_2d(ag), np.atleast_2d(dg)
        if plain:
            x = np.concatenate([ag2, dg2], axis=1)
        else:
            x = rows(infos, "reward_input", len(ag2))
            x[:, ag_at], x[:, dg_at] = ag2, dg2
        r = np.asarray(holder(x), dtype=np.float64).reshape(-1)
        if shaping_gamma is not None:
            prev = rows(infos, "reward_input_prev", len(ag2))
            prev[:, dg_at] = dg2
            r_prev = np.asarray(holder(prev), dtype=np.float64).reshape(-1)
            r = shaping_gamma * r - r_prev
        return r[0] if single else r.astype(np.float32)

    return compute


class EnvReturn(gym.Wrapper[Any, Any, Any, Any]):
    """Puts the episode's sum of the environment's own reward in the last step's info
    (`env_return`), for the Monitor CSV and TensorBoard. It sits right on the task's env,
    inside `LearnedReward`, so what it sums is the environment's reward whatever the
    policy is trained on; nothing reads it but the logs."""

    def __init__(self, env: Any) -> None:
        super().__init__(env)
        self._sum = 0.0

    def reset(self, **kwargs: Any) -> Any:
        self._sum = 0.0
        return self.env.reset(**kwargs)

    def step(self, action: Any) -> Any:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._sum += float(reward)
        if terminated or truncated:
            info["env_return"] = self._sum
        return obs, reward, terminated, truncated, info


MONITOR_DIR = "monitor"


def monitor_class() -> Any:
    from stable_baselines3.common.monitor import Monitor, ResultsWriter

    class RunMonitor(Monitor):  # type: ignore[misc]
        """SB3's Monitor, whose CSV is opened once the run directory is known (`log_to`,
        reachable through `VecEnv.env_method` in a worker process too)."""

        #: Set by `make_train_env`: the reward this env's `LearnedReward` reads, and the
        #: task, for `load_reward` in a worker process.
        reward_holder: Any = None
        reward_task: Any = None

        def load_reward(self, blob: bytes, offset: float) -> None:
            """The reward model refitted in the run's process (a saved model's bytes),
            for an env in a worker process, whose `RewardHolder` is its own copy."""
            import tempfile

            from .features import FeatureModel, Featurizer
            from .reward import load_reward_model

            with tempfile.TemporaryDirectory() as d:
                path = Path(d) / "reward_model.npz"
                path.write_bytes(blob)
                model = load_reward_model(path)
            self.reward_holder.model = FeatureModel(model, Featurizer(self.reward_task), offset)

        def log_to(self, filename: str, append: bool) -> None:
            if self.results_writer is not None:
                self.results_writer.close()
            path = Path(filename + ".monitor.csv")
            self.results_writer = ResultsWriter(
                filename,
                header={"t_start": self.t_start, "env_id": str(getattr(self.env.spec, "id", None))},
                extra_keys=self.reset_keywords + self.info_keywords,
                # A resumed run goes on in the file it began (rows of a cycle a kill lost
                # included: `t` says when each episode ended).
                override_existing=not (append and path.is_file()),
            )

    return RunMonitor


def monitor_keywords(task: Any) -> tuple[str, ...]:
    """The Monitor CSV's columns beyond SB3's `r` (the return of the reward the policy is
    trained on: the learned one, or the environment's for `reward.source = env_*`), `l`
    and `t`: the environment's success and own return, and each spec's robustness."""
    specs = list(task.spec_names)
    return (
        "is_success",
        "env_return",
        *(f"stl/{s}" for s in specs),
        *(f"stl/{s}/normalized" for s in specs),
        "stl_pga",
    )


def make_train_env(task: Any, seed: int, holder: RewardHolder, settings: EnvSettings) -> Any:
    from .methods import env_reward_env

    monitor = monitor_class()
    if task.reward.source.kind == "env":
        # The RL baseline: the environment's own reward and termination, nothing added
        # (the recorder only puts the specs' values in info, for the logs).
        base = SignalRecorder(EnvReturn(env_reward_env(task, seed)), task, online=False)
        return monitor(base, info_keywords=monitor_keywords(task))  # no reward model to share
    env: Any = EnvReturn(make_task_env(task, seed=seed))
    env = SignalRecorder(env, task, online=False)
    env = LearnedReward(
        env,
        holder,
        pga_bonus(settings.pga_lambda, settings.pga_floor),
        settings.beta,
        goal_reward_fn=goal_reward(holder, task, settings.shaping_gamma) if task.learn.her else None,
        inputs=list(task.reward.inputs),
        shaping_gamma=settings.shaping_gamma,
    )
    m = monitor(env, info_keywords=monitor_keywords(task))
    m.reward_holder, m.reward_task = holder, task
    return m


def log_monitors(venv: Any, root: Path, append: bool) -> None:
    """Open each training env's Monitor CSV, `root/monitor/train_<i>.monitor.csv`."""
    for i in range(int(venv.num_envs)):
        venv.env_method("log_to", str(root / MONITOR_DIR / f"train_{i}"), append, indices=[i])


def n_envs_for(task: Any) -> int:
    """`learn.n_envs`. Its default (the checker's): on-policy methods learn from short
    rollouts of 8 envs (SB3's usual setting), off-policy ones take one env (the paper's
    setting)."""
    n = getattr(task.learn, "n_envs", None)
    return int(n) if n is not None else (1 if is_off_policy(task.learn.algo) else 8)


def overlaps(task: Any) -> bool:
    """`learn.overlap`: the env steps in a worker while the update runs (overlap.py).
    The checker allows it for off-policy algorithms only."""
    return bool(getattr(task.learn, "overlap", False)) and is_off_policy(task.learn.algo)


def in_workers(task: Any) -> bool:
    """Whether the training envs step in worker processes (SubprocVecEnv): for more than
    one env, except FrozenLake's (gymnasium toy text), whose step costs microseconds,
    less than a round trip to a worker; and always for `learn.overlap`, which needs the
    env in another process to step it during the update."""
    return (n_envs_for(task) > 1 and task.env.kind != "gymnasium") or overlaps(task)


def _worker_env(task: Any, seed: int, holder: RewardHolder, settings: EnvSettings) -> Any:
    # A worker process gets the run's thread setting (torch would take every core).
    use_threads(int(task.learn.threads))
    return make_train_env(task, seed, holder, settings)


def build_vec_env(task: Any, seed: int, holder: RewardHolder) -> Any:
    """The vectorised, normalised training env."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

    settings = reward_settings(task)
    n = n_envs_for(task)
    make = _worker_env if in_workers(task) else make_train_env

    def env_fn(i: int) -> Callable[[], Any]:
        return lambda: make(task, seed + 1000 * i, holder, settings)

    fns = [env_fn(i) for i in range(n)]
    venv: Any = SubprocVecEnv(fns) if in_workers(task) else DummyVecEnv(fns)
    venv.seed(seed)
    if overlaps(task):
        from .overlap import UpdateGate

        # HER's virtual rewards during an update, from the run's own copy of the reward
        # model; the environment-reward baseline's come from its env, after the step.
        learned_her = bool(task.learn.her) and task.reward.source.kind != "env"
        local = {"compute_reward": goal_reward(holder, task, settings.shaping_gamma)} if learned_her else {}
        venv = UpdateGate(venv, local)
    discrete_obs = task.env.kind == "gymnasium"
    return VecNormalize(
        venv,
        norm_obs=bool(task.learn.normalize_obs) and not discrete_obs,
        norm_reward=bool(task.learn.normalize_reward),
        gamma=float(task.learn.gamma),
    )


def set_reward_model(venv: Any, holder: RewardHolder, model: Any, feat: Any, offset: float) -> None:
    """Make `model` (a fitted RewardModel) the training envs' reward: the run's holder,
    and the holders of envs in worker processes (their own copies) through `load_reward`."""
    import tempfile

    from stable_baselines3.common.vec_env import SubprocVecEnv

    from .features import FeatureModel

    holder.model = FeatureModel(model, feat, offset)
    if holder.constant or not isinstance(getattr(venv, "unwrapped", venv), SubprocVecEnv):
        return
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "reward_model.npz"
        model.save(path)
        blob = path.read_bytes()
    venv.env_method("load_reward", blob, float(offset))


def device_for(task: Any) -> str:
    """torch's device for the policy (`learn.device`); ValueError naming the setting when
    it asks for a GPU that torch does not see."""
    want = str(getattr(task.learn, "device", "cpu"))
    if want == "cpu" or getattr(task.learn, "backend", "sb3") == "sbx":
        return "cpu"
    import torch

    if torch.cuda.is_available():
        return "cuda"
    if want == "cuda":
        raise ValueError(
            "learn.device = cuda, but torch sees no CUDA device (torch.cuda.is_available() is false): "
            "use learn.device = cpu or auto"
        )
    return "cpu"


def use_threads(n: int) -> None:
    """`learn.threads` for torch, BLAS and XLA. XLA reads its flags when JAX first
    starts, so this runs before SBX is imported (the run does it first thing)."""
    import os
    import sys

    import torch
    from threadpoolctl import threadpool_limits

    torch.set_num_threads(n)
    threadpool_limits(n)
    # XLA:CPU has no flag for its thread count (its pool follows the cores this process
    # may use, `taskset` included); one thread is Eigen's single-threaded kernels. Only
    # `--` flags here: XLA reads an XLA_FLAGS that does not start with `--` as a file
    # name and aborts the process when there is no such file (an earlier version wrote
    # `intra_op_parallelism_threads=N`, which did that for `learn.threads` > 1).
    if "jax" not in sys.modules and n == 1:
        flags = os.environ.get("XLA_FLAGS", "").strip()
        # A value not starting with `--` is the user's flag file: left as it is.
        if (not flags or flags.startswith("--")) and "xla_cpu_multi_thread_eigen" not in flags:
            os.environ["XLA_FLAGS"] = f"{flags} --xla_cpu_multi_thread_eigen=false".strip()


def jax_inline() -> None:
    """Run XLA's computations on the calling thread instead of dispatching them to a
    thread of XLA's own that Python then waits on. SBX's update is a chain of small jitted
    steps whose results Python reads back at once (its loss logging), so the async
    dispatch buys nothing and costs a thread switch per step: measured 10–15 % less wall
    and CPU time per TQC update (net [256, 256], batch 256, one thread), and the same
    parameters bit for bit (tests/python/test_overlap.py). Effective before JAX's CPU
    backend starts, which the run's first SBX agent does."""
    import jax

    jax.config.update("jax_cpu_enable_async_dispatch", False)


def uses_actor_bc(task: Any) -> bool:
    """Whether the task clones its demonstrations into the actor (actor_bc.py)."""
    lc = task.learn
    return is_off_policy(lc.algo) and (
        int(getattr(lc, "bc_pretrain", 0)) > 0
        or float(getattr(lc, "bc_weight", 0.0)) > 0
        or int(getattr(lc, "bc_warmup", 0)) > 0
    )


def agent_class(task: Any) -> Any:
    """The SB3 / sb3-contrib / SBX class of the task's `learn.algo` and `learn.backend`,
    with its updates overlapped with the env's steps for `learn.overlap`."""
    cls = _algorithm_class(task)
    if overlaps(task):
        from .overlap import overlapped

        return overlapped(cls)
    return cls


def _algorithm_class(task: Any) -> Any:
    algo = task.learn.algo
    if is_off_policy(algo) and getattr(task.learn, "backend", "sb3") == "sbx":
        jax_inline()
        if uses_actor_bc(task):
            from .actor_bc import bc_class

            return bc_class(algo)
        import sbx

        return {"tqc": sbx.TQC, "sac": sbx.SAC}[algo]
    if algo == "tqc":
        from sb3_contrib import TQC

        return TQC
    import stable_baselines3 as sb3

    return {"sac": sb3.SAC, "a2c": sb3.A2C, "ppo": sb3.PPO}[algo]


def build_agent(task: Any, venv: Any, seed: int, tensorboard: str | None) -> Any:
    """The SB3 / sb3-contrib model the task's `learn` block names."""
    import torch

    lc = task.learn
    algo = lc.algo
    policy = "MultiInputPolicy" if task.env.goal_env else "MlpPolicy"
    common: dict[str, Any] = {
        "learning_rate": lc.lr,
        "gamma": lc.gamma,
        "seed": seed,
        "verbose": 0,
        "tensorboard_log": tensorboard,
        "device": device_for(task),
    }
    net = list(lc.net)
    if is_off_policy(algo):
        kwargs: dict[str, Any] = {
            **common,
            "buffer_size": lc.replay_size,
            "learning_starts": lc.learning_starts,
            "batch_size": lc.batch,
            "tau": lc.tau,
            "policy_kwargs": {"net_arch": net},
        }
        if getattr(lc, "critic_norm", "off") == "layer":
            # SBX's critics take LayerNorm after each hidden layer (the compiler only
            # accepts it with `backend = sbx`); a resumed model keeps it from its file.
            kwargs["policy_kwargs"]["layer_norm"] = True
        if lc.her and not task.env.goal_env:
            raise ValueError(f"learn.her = true needs a goal environment; `{task.env.id}` is not one")
        # HER's relabelled rewards read stored infos when shaped or when the reward reads
        # more than the goals (ShapedHerReplayBuffer keeps them).
        shaped = reward_settings(task).shaping_gamma is not None or (lc.her and her_needs_inputs(task))
        symmetric = getattr(lc, "demo_buffer", "off") == "symmetric"
        cls = buffer_class(bool(lc.her), shaped, bool(task.env.goal_env), symmetric)
        if cls is not None:
            kwargs["replay_buffer_class"] = cls
        if lc.her:
            kwargs["replay_buffer_kwargs"] = {"n_sampled_goal": 4, "goal_selection_strategy": "future"}
        return agent_class(task)(policy, venv, **kwargs)
    if lc.her:
        raise ValueError(f"learn.her = true needs an off-policy algorithm (sac, tqc), not {algo}")
    kwargs = {
        **common,
        "n_steps": lc.n_steps,
        "ent_coef": lc.ent_coef,
        "policy_kwargs": {"net_arch": net, "activation_fn": torch.nn.Tanh},
    }
    if algo == "ppo":
        kwargs["batch_size"] = min(lc.batch, lc.n_steps * venv.num_envs)
    return agent_class(task)(policy, venv, **kwargs)


def time_limit(venv: Any) -> int | None:
    """The episode time limit of the first training env (its TimeLimit wrapper)."""
    from gymnasium.wrappers import TimeLimit

    base = getattr(venv, "venv", venv)
    if not hasattr(base, "envs"):  # worker processes: ask the first env
        try:
            return int(base.get_attr("_max_episode_steps", indices=[0])[0])
        except AttributeError:
            return None
    env: Any = base.envs[0]
    while env is not None:
        if isinstance(env, TimeLimit):
            return int(env._max_episode_steps)
        env = getattr(env, "env", None)
    return None


def episode_transitions(task: Any, agent: Any, venv: Any, episodes: Any) -> Any:
    """The transitions of `episodes` as the replay buffer stores them (buffers.py), with
    the end bonus the training env would have paid each of them."""
    from gymnasium import spaces

    from .buffers import transitions
    from .frontier import score

    settings = reward_settings(task)
    sc = score(task, episodes)
    bonus = [settings.beta * max(0.0, float(p) - settings.pga_floor) for p in sc.pga]
    box = isinstance(agent.action_space, spaces.Box)

    def scale(a: np.ndarray) -> np.ndarray:
        return np.clip(agent.policy.scale_action(a), -1.0, 1.0) if box else a

    return transitions(task, episodes, scale_action=scale, bonus=bonus, max_steps=time_limit(venv))


class RewardTape:
    """The reward inputs and PGA bonus of every transition in the replay buffer, at the
    buffer's own indices (the buffer is a ring; so is the tape)."""

    def __init__(self, size: int, n_envs: int) -> None:
        self.size = size
        self.n_envs = n_envs
        self.x: np.ndarray | None = None
        self.x_prev: np.ndarray | None = None
        self.bonus = np.zeros((size, n_envs))

    def record(self, pos: int, infos: list[dict[str, Any]], beta: float) -> None:
        for i, info in enumerate(infos):
            x = info.get("reward_input")
            if x is None:
                continue
            if self.x is None or self.x_prev is None:
                self.x = np.zeros((self.size, self.n_envs, len(x)))
                self.x_prev = np.zeros_like(self.x)
            self.x[pos, i] = x
            self.x_prev[pos, i] = info["reward_input_prev"]
            self.bonus[pos, i] = beta * float(info.get("stl_bonus", 0.0))

    def save(self, path: Path) -> None:
        from .episode import write_atomic

        arrays = {"bonus": self.bonus}
        if self.x is not None and self.x_prev is not None:
            arrays["x"] = self.x
            arrays["x_prev"] = self.x_prev
        write_atomic(path, lambda f: np.savez(f, **arrays))  # type: ignore[arg-type]

    @classmethod
    def load(cls, path: Path) -> RewardTape:
        with np.load(path) as d:
            bonus = d["bonus"]
            tape = cls(bonus.shape[0], bonus.shape[1])
            tape.bonus = bonus
            if "x" in d.files:
                tape.x, tape.x_prev = d["x"], d["x_prev"]
        return tape


def tape_callback(tape: RewardTape, beta: float) -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class Tape(BaseCallback):  # type: ignore[misc]
        # `_on_step` runs after env.step and before the transition is stored, so the
        # buffer's `pos` is where this transition is about to go.
        def _on_step(self) -> bool:
            buf = getattr(self.model, "replay_buffer", None)
            if buf is not None:
                tape.record(int(buf.pos), self.locals["infos"], beta)
            return True

    return Tape()


def learned_reward_callback() -> Any:
    """Logs `rollout/learned_reward_mean` beside SB3's `rollout/ep_rew_mean`: the same
    number (the mean Monitor return of the last 100 episodes), named for what it is in
    an AL-STL run, the return of the learned reward (plus the PGA end bonus) the policy is
    trained on. The environment's own return is `episode/env_return` (STLCallback)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class LearnedRewardMean(BaseCallback):  # type: ignore[misc]
        def _on_step(self) -> bool:
            return True

        def _on_rollout_end(self) -> None:
            buf = getattr(self.model, "ep_info_buffer", None)
            if buf:
                self.logger.record("rollout/learned_reward_mean", float(np.mean([e["r"] for e in buf])))

    return LearnedRewardMean()


def relabel(model: Any, tape: RewardTape, holder: RewardHolder, shaping_gamma: float | None) -> int:
    """Recompute the stored rewards of the replay buffer with the current reward model.
    Returns how many transitions were relabelled."""
    buf = getattr(model, "replay_buffer", None)
    if buf is None or tape.x is None or tape.x_prev is None:
        return 0
    n = buf.buffer_size if buf.full else buf.pos
    if n == 0:
        return 0
    x = tape.x[:n].reshape(n * tape.n_envs, -1)
    r = np.asarray(holder(x), dtype=np.float64).reshape(n, tape.n_envs)
    if shaping_gamma is not None:
        xp = tape.x_prev[:n].reshape(n * tape.n_envs, -1)
        r = shaping_gamma * r - np.asarray(holder(xp), dtype=np.float64).reshape(n, tape.n_envs)
    buf.rewards[:n] = (r + tape.bonus[:n]).astype(buf.rewards.dtype)
    return int(n * tape.n_envs)


def policy_fn(model: Any, venv: Any, deterministic: bool) -> Any:
    """obs -> action of the trained policy for a single (unvectorised) env, with the
    training run's observation normalisation."""

    def act(obs: Any) -> Any:
        o: Any
        if isinstance(obs, Mapping):
            o = {k: np.asarray(v)[None] for k, v in obs.items()}
        else:
            o = np.asarray(obs)[None]
        if getattr(venv, "norm_obs", False):
            o = venv.normalize_obs(o)
        action, _ = model.predict(o, deterministic=deterministic)
        a = action[0]
        return int(a) if np.ndim(a) == 0 and np.issubdtype(np.asarray(a).dtype, np.integer) else a

    return act
