"""Gymnasium wrappers for any SB3 algorithm: record a trajectory's STL signals and feed the
online monitor (`SignalRecorder`), and replace the reward with a learned one plus an
end-of-episode bonus (`LearnedReward`).

Both are plain `gymnasium.Wrapper`s around an env built by `stlc.envs.make`:

>>> env = LearnedReward(SignalRecorder(stlc.envs.make(task), task), reward_fn, bonus_fn)

A trajectory's samples are the observation of `reset` (sample 0) and that of every step
after it: an episode of n steps has n + 1 samples.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Callable, Union

import gymnasium as gym
import numpy as np

from . import _checks, pga
from .envs import Shared, TaskEnv, field_dtype, field_shape, find_task_env, unshare

__all__ = ["LearnedReward", "SignalRecorder", "Trajectory"]


def _field_names(names: Iterable[str]) -> list[str]:
    return [n[4:] if n.startswith("obs.") else n for n in names]


class _Buffers:
    """Preallocated per-field arrays for one episode, grown by doubling."""

    def __init__(self, task_env: TaskEnv, names: Sequence[str], capacity: int) -> None:
        adapter = task_env.adapter
        self.names = list(names)
        self.specs = [(field_shape(adapter.field(n).type), field_dtype(adapter.field(n).type)) for n in names]
        self.getters = [adapter.getter(n) for n in names]
        self.capacity = max(int(capacity), 1)
        self.n = 0
        self.arrays: list[np.ndarray] = []
        self.clear()

    def clear(self) -> None:
        self.n = 0
        self.arrays = [np.empty((self.capacity, *shape), dtype) for shape, dtype in self.specs]

    def append(self, raw: Any) -> None:
        t = self.n
        if t == self.capacity:
            self.capacity *= 2
            self.arrays = [np.concatenate([a, np.empty_like(a)]) for a in self.arrays]
        for a, g in zip(self.arrays, self.getters):
            a[t] = g(raw)
        self.n = t + 1

    def view(self, start: int = 0, stop: int | None = None) -> dict[str, np.ndarray]:
        stop = self.n if stop is None else stop
        return {n: a[start:stop] for n, a in zip(self.names, self.arrays)}


class SignalRecorder(gym.Wrapper[Any, Any, Any, Any], gym.utils.RecordConstructorArgs):
    """Records the episode's observation fields, feeds the task's online monitor at every
    step, and at the end of the episode (terminated or truncated) puts in `info`:

    - `stl/<spec>`: each spec's robustness ρ(φ, τ, 0), a float (from the monitor after
      `finish()`); −inf when the spec is violated without a finite margin (a
      `first_time(...)` of an event that never happened); `stl/<spec>/normalized`: the
      same normalised (`task.normalize`, in [−1, 1]); `stl_pga`: the episode's PGA of the
      normalised values with the task's `learn.pga_lambda`. Flat floats, so
      `Monitor(env, info_keywords=recorder.info_keywords)` writes them to its CSV;
    - `stl_robustness`, `stl_normalized`: the same as dicts (spec name -> float);
    - `stl_signals`: the task's signals over the episode (name -> (T,) or (T, k) array);
    - `stl_fields`: the recorded observation fields (name -> array), `stl_length`: T.

    `fields`: which fields to record: None (the default) records the fields the signals
    read plus the reward model's inputs (`task.reward.inputs`); "all" every field of the
    schema; or a list of names. `online=False` skips the per-step monitor and computes the
    robustness offline at the end (`task.robustness`). `chunk` feeds the monitor every
    `chunk` samples instead of every sample.
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        task: Any = None,
        *,
        fields: Sequence[str] | str | None = None,
        online: bool = True,
        chunk: int = 1,
    ) -> None:
        task = unshare(task)
        online = _checks.flag("online", online)
        chunk = _checks.integer("chunk", chunk, minimum=1)
        if isinstance(fields, str) and fields != "all":
            raise ValueError(f"fields must be None, 'all' or a list of field names, got {fields!r}")
        gym.utils.RecordConstructorArgs.__init__(
            self, task=Shared(task), fields=fields, online=online, chunk=chunk, _disable_deepcopy=True
        )
        gym.Wrapper.__init__(self, env)
        self.task_env = find_task_env(env)
        self.task = task if task is not None else self.task_env.task
        if self.task is None:
            raise ValueError("SignalRecorder needs the task (pass task=, or build the env from a stlc.Task)")
        self.read = list(self.task.fields_read)
        specs = list(self.task.spec_names)
        self.pga_lambda = float(self.task.learn.pga_lambda)
        #: The float keys of the last step's info, for `Monitor(info_keywords=...)`.
        self.info_keywords: tuple[str, ...] = (
            *(f"stl/{s}" for s in specs),
            *(f"stl/{s}/normalized" for s in specs),
            "stl_pga",
        )
        schema = [f.name for f in self.task_env.env_spec.fields]
        if fields is None:
            inputs = _field_names(getattr(getattr(self.task, "reward", None), "inputs", ()) or ())
            names = list(dict.fromkeys([*self.read, *(n for n in inputs if n in schema)]))
        elif fields == "all":
            names = schema
        else:
            names = list(dict.fromkeys([*self.read, *_field_names(fields)]))
        self.online = online
        self.chunk = chunk
        self.buffers = _Buffers(self.task_env, names, self.task_env.env_spec.episode_steps + 1)
        self.monitor: Any = None
        self._fed = 0
        self._live = False
        # How to fill the monitor's input columns: a signal bound to a bare field
        # (`signal s = obs.f`) is read from the field's buffer; the others go through
        # `task.signals_from_obs`.
        direct = {}
        for sig in self.task.signals:
            m = re.fullmatch(r"obs\.([A-Za-z_][A-Za-z0-9_]*)", sig.binding.strip())
            if m and m.group(1) in self.buffers.names:
                direct[sig.name] = self.buffers.names.index(m.group(1))
        probe = self.task.monitor()
        self._columns: list[tuple[str, int | None]] = []
        for col in probe.inputs:
            base, _, comp = col.partition("[")
            self._columns.append((base, int(comp[:-1]) if comp else None))
        self._direct = direct
        self._computed = any(base not in direct for base, _ in self._columns)
        self._values = np.zeros(len(self._columns))

    def _feed(self) -> None:
        start, stop = self._fed, self.buffers.n
        if start >= stop:
            return
        arrays = self.buffers.arrays
        sig: Mapping[str, np.ndarray] = {}
        if self._computed:
            fields = self.buffers.view(start, stop)
            sig = self.task.signals_from_obs({n: fields[n] for n in self.read})
        if stop - start == 1:
            v = self._values
            for i, (base, comp) in enumerate(self._columns):
                j = self._direct.get(base)
                a = arrays[j][start] if j is not None else sig[base][0]
                v[i] = a if comp is None else a[comp]
            self.monitor.push_values(v)
        else:
            chunk = np.empty((len(self._columns), stop - start))
            for i, (base, comp) in enumerate(self._columns):
                j = self._direct.get(base)
                a = arrays[j][start:stop] if j is not None else sig[base]
                chunk[i] = a if comp is None else a[:, comp]
            self.monitor.push_many_values(chunk)
        self._fed = stop

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        self.buffers.clear()
        self.buffers.append(self.task_env.raw)
        self._fed = 0
        self.monitor = self.task.monitor() if self.online else None
        if self.online and self.chunk == 1:
            self._feed()
        self._live = True
        return obs, info

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        if not self._live:
            return obs, reward, terminated, truncated, info
        self.buffers.append(self.task_env.raw)
        if self.online and self.buffers.n - self._fed >= self.chunk:
            self._feed()
        if terminated or truncated:
            self._end(info)
        return obs, reward, terminated, truncated, info

    def current(self) -> dict[str, np.ndarray]:
        """The monitor's robustness values for the episode so far (spec -> array)."""
        if self.monitor is None:
            raise RuntimeError("no online monitor (reset first, or online=False)")
        self._feed()
        return dict(self.monitor.current())

    def _end(self, info: dict[str, Any]) -> None:
        self._live = False
        fields = self.buffers.view()
        signals = self.task.signals_from_obs({n: fields[n] for n in self.read})
        names = list(self.task.spec_names)
        if self.online:
            self._feed()
            self.monitor.finish()
            verdicts = self.monitor.verdicts()
            raw = np.array([float(verdicts[s][0]) for s in names])
        else:
            raw = np.asarray(self.task.robustness(signals), dtype=np.float64)
        normalized = np.asarray(self.task.normalize(raw), dtype=np.float64).tolist()
        for s, r, v in zip(names, raw.tolist(), normalized):
            info[f"stl/{s}"] = float(r)
            info[f"stl/{s}/normalized"] = float(v)
        info["stl_pga"] = pga(normalized, self.pga_lambda)
        info["stl_signals"] = signals
        info["stl_robustness"] = dict(zip(names, raw.tolist()))
        info["stl_normalized"] = dict(zip(names, normalized))
        info["stl_fields"] = fields
        info["stl_length"] = self.buffers.n
        # The arrays now belong to info; the next episode records into new ones.
        self.buffers.clear()


@dataclass
class Trajectory:
    """One episode as `LearnedReward`'s bonus sees it.

    `observations` has T = steps + 1 entries (reset included; for dict observations, a dict
    of stacked arrays), `actions` and `env_rewards` one per step; `info` is the last step's
    info (with `stl_signals`, `stl_robustness`, ... when a `SignalRecorder` is inside)."""

    observations: Any
    actions: np.ndarray
    env_rewards: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)
    terminated: bool = False
    truncated: bool = False


RewardFn = Callable[[Any], Any]
BonusFn = Callable[[Trajectory], float]
GoalRewardFn = Callable[[Any, Any, Any], Any]
Inputs = Union[str, Sequence[str]]


def _stack(items: list[Any]) -> Any:
    if items and isinstance(items[0], Mapping):
        return {k: np.stack([np.asarray(o[k]) for o in items]) for k in items[0]}
    return np.stack([np.asarray(o) for o in items])


class LearnedReward(gym.Wrapper[Any, Any, Any, Any], gym.utils.RecordConstructorArgs):
    """Replaces the reward with `reward_fn(x)` and adds `beta * bonus_fn(trajectory)` at the
    end of an episode (terminated or truncated).

    `inputs="obs"` (default): x is the observation the step returned (what the policy
    sees). A list of field names (e.g. `task.reward.inputs`): x is those fields of the new
    observation, concatenated into one float64 vector (needs a `TaskEnv` inside). Write
    `reward_fn` for one x; to be vectorisable it should map a batch (B, ...) to (B,).
    `reward_fn=None` keeps the environment's reward (only the bonus is added).

    For goal environments (HER), `compute_reward(achieved_goal, desired_goal, info)` calls
    `goal_reward_fn` (no bonus) so relabelled transitions get the learned reward.

    `shaping_gamma=γ` turns the learned state reward R into the potential-based form
    r = γ·R(x') − R(x) (Ng et al. 1999), x the previous step's input: the return then
    telescopes, so a policy cannot farm a positive state reward by lingering near the goal
    instead of finishing (see docs/algorithm.md). With inputs given, every step's info has
    `reward_input` (x') and `reward_input_prev` (x), so a replay buffer can be relabelled
    when the reward model changes.

    `info["env_reward"]` keeps the environment's reward; the last step of an episode has
    `info["stl_bonus"]` (the unscaled bonus). `set_reward(...)` swaps the callables between
    learning cycles (SB3: `vec_env.env_method("set_reward", fn)`).
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        reward_fn: RewardFn | None,
        bonus_fn: BonusFn | None = None,
        beta: float = 1.0,
        *,
        goal_reward_fn: GoalRewardFn | None = None,
        inputs: Inputs = "obs",
        shaping_gamma: float | None = None,
    ) -> None:
        gym.utils.RecordConstructorArgs.__init__(
            self,
            reward_fn=Shared(reward_fn),
            bonus_fn=Shared(bonus_fn),
            beta=beta,
            goal_reward_fn=Shared(goal_reward_fn),
            inputs=inputs,
            shaping_gamma=shaping_gamma,
            _disable_deepcopy=True,
        )
        gym.Wrapper.__init__(self, env)
        self.reward_fn = unshare(reward_fn)
        self.bonus_fn = unshare(bonus_fn)
        self.beta = _checks.finite("beta", beta)
        self.goal_reward_fn = unshare(goal_reward_fn)
        # γ of potential-based shaping is a discount: in [0, 1], or the shaped reward diverges.
        self.shaping_gamma = (
            None if shaping_gamma is None else _checks.finite("shaping_gamma", shaping_gamma, 0.0, 1.0)
        )
        self._prev: Any = None
        self._prev_r = 0.0
        self._getters: list[tuple[slice, Callable[[], Any]]] = []
        self._x: np.ndarray | None = None
        if isinstance(inputs, str):
            if inputs != "obs":
                raise ValueError(f"inputs must be 'obs' or a list of field names, got {inputs!r}")
        else:
            task_env = find_task_env(env)
            start = 0
            for name in _field_names(inputs):
                size = int(np.prod(field_shape(task_env.adapter.field(name).type), dtype=np.int64))
                self._getters.append((slice(start, start + size), task_env.getter(name)))
                start += size
            self._x = np.empty(start)
        self._obs: list[Any] = []
        self._actions: list[Any] = []
        self._rewards: list[float] = []

    def set_reward(
        self,
        reward_fn: RewardFn | None = None,
        bonus_fn: BonusFn | None = None,
        beta: float | None = None,
        goal_reward_fn: GoalRewardFn | None = None,
    ) -> None:
        """Replace the callables given (those left None stay as they are)."""
        if reward_fn is not None:
            self.reward_fn = reward_fn
            if self._prev is not None:
                self._prev_r = float(reward_fn(self._prev))
        if bonus_fn is not None:
            self.bonus_fn = bonus_fn
        if beta is not None:
            self.beta = _checks.finite("beta", beta)
        if goal_reward_fn is not None:
            self.goal_reward_fn = goal_reward_fn

    def _input(self, obs: Any) -> Any:
        x = self._x
        if x is None:
            return obs
        for s, g in self._getters:
            x[s] = g()
        return x.copy()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        self._prev = self._input(obs)
        self._prev_r = 0.0 if self.reward_fn is None else float(self.reward_fn(self._prev))
        if self.bonus_fn is not None:
            self._obs = [obs]
            self._actions = []
            self._rewards = []
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, env_reward, terminated, truncated, info = self.env.step(action)
        info["env_reward"] = env_reward
        if self.reward_fn is None:
            reward = float(env_reward)
        else:
            x = self._input(obs)
            r = float(self.reward_fn(x))
            reward = r if self.shaping_gamma is None else self.shaping_gamma * r - self._prev_r
            self._prev_r = r
            if self._x is not None:
                info["reward_input"] = x
                info["reward_input_prev"] = self._prev
            self._prev = x
        if self.bonus_fn is not None:
            self._obs.append(obs)
            self._actions.append(np.array(action))
            self._rewards.append(float(env_reward))
            if terminated or truncated:
                bonus = float(
                    self.bonus_fn(
                        Trajectory(
                            observations=_stack(self._obs),
                            actions=np.stack(self._actions),
                            env_rewards=np.asarray(self._rewards),
                            info=info,
                            terminated=bool(terminated),
                            truncated=bool(truncated),
                        )
                    )
                )
                info["stl_bonus"] = bonus
                reward += self.beta * bonus
                self._obs, self._actions, self._rewards = [], [], []
        return obs, reward, terminated, truncated, info

    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any) -> Any:
        """The learned goal-conditioned reward, for HER's relabelling (vectorised)."""
        if self.goal_reward_fn is None:
            raise ValueError(
                "LearnedReward has no goal_reward_fn: pass one so HER relabels with the learned reward"
            )
        return self.goal_reward_fn(achieved_goal, desired_goal, info)
