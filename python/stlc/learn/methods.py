"""Which method a run is and which reward it trains on: the settings `reward.source` and
`learn.algo` read as facts (`learns_reward`, `method_name`, `describe`), the check that a
baseline can run on a task, and the environment that gives its own reward for the
`env_dense` / `env_sparse` baselines. Training modules ask here; the baselines
themselves (BC, GAIL, AIRL) run in baselines.py.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "ADVERSARIAL_ENVS",
    "IMITATION",
    "check",
    "describe",
    "env_reward_env",
    "learns_reward",
    "method_name",
    "n_steps",
]

IMITATION = ("bc", "gail", "airl")
# The generator of GAIL / AIRL collects from this many envs at once.
ADVERSARIAL_ENVS = 8

# How each environment kind is told which of its rewards to give: (option, value per
# `env_dense`/`env_sparse` argument). Missing: the kind has one reward only (named here).
_ENV_REWARD: dict[str, tuple[str, dict[str, Any]]] = {
    "panda_gym": ("reward_type", {"dense": "dense", "sparse": "sparse"}),
    "robosuite": ("reward_shaping", {"dense": True, "sparse": False}),
}
_ONLY: dict[str, str] = {"gymnasium": "sparse"}


def learns_reward(task: Any) -> bool:
    return bool(task.reward.source.kind == "learned")


def method_name(task: Any) -> str:
    """What the run is, in words, for summaries, reports and sweep tables."""
    algo = str(task.learn.algo).upper()
    her = " + HER" if task.learn.her else ""
    if task.learn.algo == "bc":
        return "behaviour cloning (baseline)"
    if task.learn.algo in ("gail", "airl"):
        return f"{algo} of `imitation`, PPO generator (baseline)"
    src = task.reward.source
    if src.kind == "env":
        return f"{algo}{her} on the environment's {src.reward} reward (baseline)"
    if src.kind == "constant":
        return f"AL-STL with a constant reward, {algo}{her} (ablation)"
    return f"AL-STL, {algo}{her}"


def describe(task: Any) -> dict[str, Any]:
    """The keys a summary.json carries to say which method made it."""
    return {
        "method": method_name(task),
        "reward_source": str(task.reward.source),
        "baseline": not learns_reward(task) or task.learn.algo in IMITATION,
    }


def check(task: Any) -> None:
    """ValueError naming the setting when a baseline cannot run on this task (called
    before a sweep starts, and when the env is built)."""
    src = task.reward.source
    kind = task.env.kind
    if src.kind == "env" and kind not in _ENV_REWARD:
        only = _ONLY.get(kind)
        if only is None or src.reward != only:
            has = f"only a {only} reward" if only else "no reward of its own stlc knows"
            raise ValueError(
                f"reward.source = {src}: `{task.env.id}` has {has}"
                + (f"; use reward.source = env_{only}" if only else "")
            )
    if task.learn.algo in IMITATION and task.learn.her:
        raise ValueError(
            f"learn.algo = {task.learn.algo} with learn.her = true: HER needs an off-policy RL algorithm"
        )
    if task.learn.algo in ("gail", "airl"):
        _imitation()
        per_round = n_steps(task) * ADVERSARIAL_ENVS
        if task.learn.timesteps < per_round:
            raise ValueError(
                f"learn.algo = {task.learn.algo} with learn.timesteps = {task.learn.timesteps}: one round of "
                f"the generator takes {per_round} steps ({ADVERSARIAL_ENVS} envs × learn.n_steps "
                f"{n_steps(task)}); raise learn.timesteps"
            )
        if task.env.goal_env:
            raise ValueError(
                f"learn.algo = {task.learn.algo}: `{task.env.id}` has dict (goal) observations, which the "
                "imitation library's reward networks do not read; use learn.algo = bc, "
                "or reward.source = env_dense / env_sparse"
            )


def env_reward_env(task: Any, seed: int) -> Any:
    """The task's environment giving its own `reward.source` reward (a TaskEnv)."""
    from ..envs import TaskEnv, adapter

    check(task)
    a = adapter(task)
    opt = _ENV_REWARD.get(task.env.kind)
    if opt is not None:
        key, values = opt
        a.options[key] = values[str(task.reward.source.reward)]
    return TaskEnv(a.build(seed=seed), a, task)


def _imitation() -> Any:
    try:
        import imitation
    except ModuleNotFoundError:
        raise ValueError(
            "learn.algo = gail / airl needs the `imitation` library: "
            "pip install --no-deps imitation==1.0.1 (`make` installs it; see docs/results.md, Baselines)"
        ) from None
    return imitation


def n_steps(task: Any) -> int:
    # A2C's default rollout of 5 steps is far too short for a PPO generator's round.
    return int(task.learn.n_steps) if task.learn.n_steps > 5 else 256
