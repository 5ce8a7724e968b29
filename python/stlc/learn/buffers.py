"""Replay buffers of the off-policy learners, and the demonstrations in them
(`learn.demo_buffer`).

`off` is the paper's Algorithm 1: the buffer holds only the policy's own transitions.
The other two modes give the demonstrations to the learner as transitions, each with the
learned reward of its next state (and the PGA end bonus on its last step), recomputed on
every refit exactly like the policy's own transitions:

- `prefill`: the demonstrations are stored once, before the first env step, among the
  other transitions (their reward inputs go to the `RewardTape`, so `relabel` covers
  them). HER relabels their goals like any other episode's.
- `symmetric` (RLPD, Ball et al. 2023): the demonstrations and the current frontier are
  kept apart from the buffer, and half of every minibatch is drawn from them, half from
  the policy's own transitions. The side set is rebuilt after every refit, so it follows
  the frontier and the reward model.

Transitions are built from `Episode`s (their observations, actions and reward-model
inputs). A demonstration ends with `terminated` when it is shorter than the env's time
limit (FrozenLake's holes and goal, panda-gym's success) and with a time-limit truncation
otherwise, which the learner bootstraps through (as SB3 does with `TimeLimit.truncated`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from stable_baselines3 import HerReplayBuffer
from stable_baselines3.common.buffers import DictReplayBuffer, ReplayBuffer

from .episode import Episode, reward_inputs

__all__ = [
    "DemoTransitions",
    "ShapedHerReplayBuffer",
    "buffer_class",
    "prefill",
    "transitions",
]


class ShapedHerReplayBuffer(HerReplayBuffer):  # type: ignore[misc]
    """HER whose virtual rewards need more than the two goals: the shaped reward needs the
    previous step's reward inputs, and a reward that reads other observations (the
    gripper's position, say) needs those of the step itself. `compute_reward` sees them
    only through the stored info, so the stored infos are cut down to them (and the
    truncation flag SB3 reads), which keeps HER's per-sample copy of them cheap. (The
    name is the one checkpoints were saved under.)"""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs["copy_info_dict"] = True
        super().__init__(*args, **kwargs)

    def add(self, obs: Any, next_obs: Any, action: Any, reward: Any, done: Any, infos: Any) -> None:
        light = [
            {
                "reward_input": i.get("reward_input"),
                "reward_input_prev": i.get("reward_input_prev"),
                "TimeLimit.truncated": i.get("TimeLimit.truncated", False),
            }
            for i in infos
        ]
        super().add(obs, next_obs, action, reward, done, light)


@dataclass
class DemoTransitions:
    """N transitions of a set of episodes, in episode order.

    `obs`, `next_obs`: what the policy saw, (N, ...) or a dict of such arrays; `actions`:
    as the buffer stores them (scaled into [-1, 1] for Box spaces); `x`, `x_prev`: the
    reward model's inputs of the next and the current state, (N, D); `bonus`: β·PGA bonus,
    non-zero only on an episode's last step; `terminal`: the episode ended there by
    termination; `last`: the episode ended there (terminated or truncated)."""

    obs: Any
    next_obs: Any
    actions: np.ndarray
    x: np.ndarray
    x_prev: np.ndarray
    bonus: np.ndarray
    terminal: np.ndarray
    last: np.ndarray

    def __len__(self) -> int:
        return len(self.actions)

    def rewards(self, reward: Callable[[np.ndarray], Any], shaping_gamma: float | None) -> np.ndarray:
        """The learned reward of every transition, as the training env pays it."""
        if len(self) == 0:
            return np.zeros(0)
        r = np.asarray(reward(self.x), dtype=np.float64).reshape(-1)
        if shaping_gamma is not None:
            r = shaping_gamma * r - np.asarray(reward(self.x_prev), dtype=np.float64).reshape(-1)
        return r + self.bonus


def transitions(
    task: Any,
    episodes: Sequence[Episode],
    *,
    scale_action: Callable[[np.ndarray], np.ndarray],
    bonus: Sequence[float],
    max_steps: int | None,
) -> DemoTransitions:
    """The transitions of `episodes` (each with its recorded observations). `bonus[i]` is
    the β-weighted end bonus of episode i; `max_steps` the env's time limit."""
    obs_parts: list[Any] = []
    next_parts: list[Any] = []
    acts, xs, xps, bon, term, last = [], [], [], [], [], []
    for ep, b in zip(episodes, bonus):
        if ep.observations is None:
            raise ValueError("an episode without recorded observations cannot go into the replay buffer")
        n = len(ep.actions)
        if n == 0:
            continue
        o = ep.observations
        if isinstance(o, Mapping):
            obs_parts.append({k: np.asarray(v)[:n] for k, v in o.items()})
            next_parts.append({k: np.asarray(v)[1 : n + 1] for k, v in o.items()})
        else:
            obs_parts.append(np.asarray(o)[:n])
            next_parts.append(np.asarray(o)[1 : n + 1])
        acts.append(scale_action(np.asarray(ep.actions).reshape(n, -1)))
        x = reward_inputs(task, ep.fields)
        xs.append(x[1 : n + 1])
        xps.append(x[:n])
        bb = np.zeros(n)
        bb[-1] = float(b)
        bon.append(bb)
        ended = np.zeros(n, dtype=bool)
        ended[-1] = True
        last.append(ended)
        term.append(ended & (max_steps is None or n < max_steps))
    if not acts:
        raise ValueError("no transitions: every episode is empty")

    def cat(parts: list[Any]) -> Any:
        if isinstance(parts[0], Mapping):
            return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
        return np.concatenate(parts)

    return DemoTransitions(
        obs=cat(obs_parts),
        next_obs=cat(next_parts),
        actions=np.concatenate(acts).astype(np.float32),
        x=np.concatenate(xs),
        x_prev=np.concatenate(xps),
        bonus=np.concatenate(bon),
        terminal=np.concatenate(term),
        last=np.concatenate(last),
    )


def _row(a: Any, i: int) -> Any:
    if isinstance(a, Mapping):
        return {k: np.asarray(v[i : i + 1]) for k, v in a.items()}
    return np.asarray(a[i : i + 1])


def prefill(buffer: Any, tape: Any, t: DemoTransitions) -> int:
    """Store `t` in `buffer` (one env) and their reward inputs in `tape` at the same
    positions; the rewards are set by the next `relabel`. Returns how many were stored.
    `buffer.stlc_prefilled` counts them, so a checkpoint check knows the buffer holds
    more than the env steps taken."""
    if int(buffer.n_envs) != 1:
        raise ValueError(f"learn.demo_buffer = prefill needs one training env, not {buffer.n_envs}")
    for i in range(len(t)):
        pos = int(buffer.pos)
        if tape.x is None:
            tape.x = np.zeros((tape.size, tape.n_envs, t.x.shape[1]))
            tape.x_prev = np.zeros_like(tape.x)
        tape.x[pos, 0] = t.x[i]
        tape.x_prev[pos, 0] = t.x_prev[i]
        tape.bonus[pos, 0] = t.bonus[i]
        info = {
            "TimeLimit.truncated": bool(t.last[i] and not t.terminal[i]),
            "reward_input": t.x[i],
            "reward_input_prev": t.x_prev[i],
        }
        buffer.add(
            _row(t.obs, i),
            _row(t.next_obs, i),
            t.actions[i : i + 1],
            np.zeros(1, dtype=np.float32),
            np.array([bool(t.last[i])]),
            [info],
        )
    buffer.stlc_prefilled = int(getattr(buffer, "stlc_prefilled", 0)) + len(t)
    return len(t)


class Symmetric:
    """Half of each sampled batch from a side set of transitions (`set_side`), half from
    the buffer itself. Mixed in front of an SB3 buffer class."""

    side: DemoTransitions | None = None
    side_rewards: np.ndarray | None = None

    def set_side(self, t: DemoTransitions | None, rewards: np.ndarray | None) -> None:
        self.side, self.side_rewards = t, rewards

    def sample(self, batch_size: int, env: Any = None) -> Any:
        side, rewards = self.side, self.side_rewards
        k = batch_size // 2
        if side is None or rewards is None or len(side) == 0 or k == 0:
            return super().sample(batch_size, env=env)  # type: ignore[misc]
        own = super().sample(batch_size - k, env=env)  # type: ignore[misc]
        idx = np.random.randint(0, len(side), size=k)
        base: Any = self

        def obs(a: Any) -> Any:
            if isinstance(a, Mapping):
                return base._normalize_obs({key: v[idx] for key, v in a.items()}, env)
            return base._normalize_obs(a[idx], env)

        r = base._normalize_reward(rewards[idx].reshape(-1, 1).astype(np.float32), env)
        done = side.terminal[idx].reshape(-1, 1).astype(np.float32)
        extra = {
            "observations": obs(side.obs),
            "actions": side.actions[idx],
            "next_observations": obs(side.next_obs),
            "dones": done,
            "rewards": r,
        }
        return _concat(own, extra, base, env)


def _concat(own: Any, extra: dict[str, Any], base: Any, env: Any) -> Any:
    """`own` (SB3 samples, torch tensors) followed by `extra` (numpy), shuffled so that
    every minibatch an algorithm slices out of one large sample (SBX does) is mixed."""
    import torch

    n = len(own.actions) + len(extra["actions"])
    perm = torch.from_numpy(np.random.permutation(n))

    def join(a: Any, b: Any) -> Any:
        if isinstance(a, Mapping):
            return {key: join(a[key], b[key]) for key in a}
        t = base.to_torch(np.asarray(b, dtype=np.float32)).to(a.dtype)
        return torch.cat([a, t.reshape(-1, *a.shape[1:])])[perm]

    names = ("observations", "actions", "next_observations", "dones", "rewards")
    fields = {f: join(getattr(own, f), extra[f]) for f in names}
    if getattr(own, "discounts", None) is not None:
        # Only n-step buffers carry per-sample discounts; none of stlc's do.
        raise ValueError("learn.demo_buffer = symmetric does not support n-step returns")
    return type(own)(**fields, discounts=None)


class SymmetricReplayBuffer(Symmetric, ReplayBuffer):  # type: ignore[misc]
    pass


class SymmetricDictReplayBuffer(Symmetric, DictReplayBuffer):  # type: ignore[misc]
    pass


class SymmetricHerReplayBuffer(Symmetric, HerReplayBuffer):  # type: ignore[misc]
    pass


class SymmetricShapedHerReplayBuffer(Symmetric, ShapedHerReplayBuffer):  # type: ignore[misc]
    pass


def buffer_class(her: bool, shaped: bool, dict_obs: bool, symmetric: bool) -> type[Any] | None:
    """The replay buffer class for these settings; None: the algorithm's default."""
    if her:
        if symmetric:
            return SymmetricShapedHerReplayBuffer if shaped else SymmetricHerReplayBuffer
        return ShapedHerReplayBuffer if shaped else HerReplayBuffer
    if symmetric:
        return SymmetricDictReplayBuffer if dict_obs else SymmetricReplayBuffer
    return None
