"""Behaviour cloning of the actor of SBX's SAC and TQC (`learn.bc_pretrain`,
`learn.bc_weight`, `learn.bc_filter`, `learn.bc_warmup`).

AL-STL's demonstrations otherwise reach the policy only through the learned reward (and,
with `learn.demo_buffer`, as transitions for the critic). Two ways to use them for the
actor as well, each off by default (the paper's algorithm):

- **Pre-fit** (`bc_pretrain` gradient steps, before the first env step of a fresh run):
  the actor's deterministic action tanh(μ(s)) is fitted to the demonstrated action by
  least squares, on the actor's own optimiser. The observation normaliser is first
  seeded with the demonstrated states, so the actor is fitted to inputs on the scale it
  will see once training moves the statistics.
- **A term in the actor's loss** (`bc_weight` = β): at every actor update,
  `α·log π − Q + β·s·mean(m·‖tanh μ(s_d) − a_d‖²)` over a minibatch of demonstrated
  pairs (s_d, a_d), as TD3+BC (Fujimoto & Gu 2021) adds to its actor loss. `s` is the
  critic's mean |Q| on those states (at least 1, no gradient), so β keeps its meaning
  while the learned reward, and with it Q's scale, changes at every refit. `m` is the
  Q-filter (Nair et al. 2018, `bc_filter`, off by default): the term counts only on the
  states where the critic rates the demonstrated action above the actor's, so the actor
  is not held to demonstrations it has outgrown. Measured on Door, it passes almost
  nothing: an actor trained to maximise the critic is rated above the demonstrations on
  all but 0–0.5 % of their states after 20 000 steps, so the filter turns the term off.
- **A warm-up** (`bc_warmup` actor updates at the start of a fresh run): the actor's loss
  is the squared error alone, unfiltered, while the critic learns the value of what the
  cloned actor does and the entropy coefficient falls from SAC's 1.0. Without it the
  first updates follow a critic that knows nothing yet and undo the pre-fit (Door, seed
  0: 60 % success after the pre-fit, 0 % 10 000 steps later; Nair et al. 2020 and
  Uchendu et al. 2023 report the same collapse).

The data are the demonstrations that satisfy every spec (all of them when none does),
as the replay buffer stores them (buffers.py): raw observations, actions scaled into
[-1, 1]. They are normalised with the current VecNormalize statistics at every use.

How the term gets into SBX's jitted update without copying it: `_train` (one `jit` over
all gradient steps, `cls` static) only forwards its `target_entropy` argument to
`cls.update_actor_and_temperature`. The subclasses below pass a `BCArgs` pytree in that
place (the demonstration batch and the scalars, all traced, so nothing recompiles between
calls), and their `update_actor_and_temperature` reads it. `self.target_entropy` is
restored after every call, so what is saved and loaded is SBX's own float. `train`'s
dict observations are flattened in `observation_space.keys()` order, as SBX does.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import sbx

__all__ = ["BCSAC", "BCTQC", "DemoBC", "attach", "bc_class", "diagnose", "pretrain"]

# Where the pre-fit puts the actor's pre-tanh log standard deviation: the least-squares
# fit says nothing about it, and the fresh actor's (≈ 0, σ ≈ 1) would bury the fitted
# action in noise on the first rollouts; SAC's target entropy −|A| pulls σ to this
# order of magnitude anyway. A weak pull (weight 0.1), not a constraint.
_LOG_STD0 = -2.0
_LOG_STD_WEIGHT = 0.1


class BCArgs(NamedTuple):
    """What one `train` call's actor updates need, in `target_entropy`'s place."""

    target_entropy: Any
    obs: Any  # (B, D) normalised, flattened demonstrated states
    actions: Any  # (B, A) demonstrated actions in [-1, 1]
    weight: Any  # β, 0-d float32
    q_filter: Any  # 1.0: Q-filtered; 0.0: every pair counts
    rl: Any  # 1.0: SAC's own loss plus the term; 0.0: the term alone (the warm-up)


@dataclass
class DemoBC:
    """The demonstrated (state, action) pairs and the settings of the term."""

    obs: Any  # raw observations, (N, ...) or a dict of such arrays
    actions: np.ndarray  # (N, A), in [-1, 1]
    weight: float
    q_filter: bool
    warmup: int  # the first this many actor updates learn from the demonstrations alone
    rng: np.random.Generator

    def __len__(self) -> int:
        return len(self.actions)

    def flat(self, agent: Any, idx: np.ndarray | None = None) -> np.ndarray:
        """The states at `idx` (all by default) as the actor sees them: normalised with
        the agent's VecNormalize statistics of now, dict keys concatenated."""
        obs = self.obs
        if idx is not None:
            obs = {k: v[idx] for k, v in obs.items()} if isinstance(obs, dict) else obs[idx]
        venv = agent.get_vec_normalize_env()
        if venv is not None:
            obs = venv.normalize_obs(obs)
        if isinstance(obs, dict):
            n = len(next(iter(obs.values())))
            keys = agent.observation_space.keys()
            obs = np.concatenate([np.asarray(obs[k]).reshape(n, -1) for k in keys], axis=1)
        a = np.asarray(obs, dtype=np.float32)
        return a.reshape(len(a), -1)

    def warming_up(self, agent: Any) -> bool:
        return int(agent._n_updates) < self.warmup

    def active(self, agent: Any) -> bool:
        return len(self) > 0 and (self.weight > 0 or self.warming_up(agent))

    def args(self, agent: Any, target_entropy: Any, size: int) -> BCArgs:
        idx = self.rng.integers(0, len(self), size=size)
        warm = self.warming_up(agent)
        # In the warm-up the loss is the squared error alone: no filter (the critic is
        # still learning), and its scale only sets the step size Adam normalises away.
        return BCArgs(
            np.asarray(target_entropy, dtype=np.float32),
            self.flat(agent, idx),
            np.asarray(self.actions[idx], dtype=np.float32),
            np.asarray(1.0 if warm else self.weight, dtype=np.float32),
            np.asarray(1.0 if self.q_filter and not warm else 0.0, dtype=np.float32),
            np.asarray(0.0 if warm else 1.0, dtype=np.float32),
        )


def _bc_term(actor_state: Any, params: Any, bc: BCArgs, q: Any) -> Any:
    """β·s·mean(m·‖tanh μ(s_d) − a_d‖²); `q(obs, actions)` is the critic's value, (B,)."""
    pi_d = actor_state.apply_fn(params, bc.obs).mode()
    err = ((pi_d - bc.actions) ** 2).mean(axis=-1)
    q_demo = q(bc.obs, bc.actions)
    q_pi = q(bc.obs, jax.lax.stop_gradient(pi_d))
    mask = jnp.where(bc.q_filter > 0, (q_demo > q_pi).astype(jnp.float32), 1.0)
    scale = jnp.where(bc.rl > 0, jax.lax.stop_gradient(jnp.maximum(jnp.abs(q_pi).mean(), 1.0)), 1.0)
    return bc.weight * scale * (mask * err).mean()


def _actor_step(
    actor_state: Any, ent_coef_state: Any, observations: Any, bc: BCArgs, q: Any, noise_key: Any
) -> Any:
    """One actor update on SAC's loss (its keys, its Q through `q(obs, actions)`, (B,))
    scaled by `bc.rl`, plus the term; traced inside the classes' jitted updates."""

    def actor_loss(params: Any) -> Any:
        dist = actor_state.apply_fn(params, observations)
        actions = dist.sample(seed=noise_key)
        log_prob = dist.log_prob(actions).reshape(-1, 1)
        q_pi = q(observations, actions).reshape(-1, 1)
        alpha = ent_coef_state.apply_fn({"params": ent_coef_state.params})
        rl = (alpha * log_prob - q_pi).mean()
        return bc.rl * rl + _bc_term(actor_state, params, bc, q), -log_prob.mean()

    (loss, entropy), grads = jax.value_and_grad(actor_loss, has_aux=True)(actor_state.params)
    return actor_state.apply_gradients(grads=grads), loss, entropy


class _WithDemos:
    """What SAC and TQC share: the pairs (`stlc_bc`, never saved) and a `train` that puts
    them in `target_entropy`'s place for SBX's own `train`, and the float back after."""

    stlc_bc: DemoBC | None = None

    def train(self, gradient_steps: int, batch_size: int) -> None:
        bc = self.stlc_bc
        if bc is None or not bc.active(self):
            super().train(gradient_steps, batch_size)  # type: ignore[misc]
            return
        target_entropy = self.target_entropy  # type: ignore[has-type]
        self.target_entropy = bc.args(self, target_entropy, batch_size)
        try:
            super().train(gradient_steps, batch_size)  # type: ignore[misc]
        finally:
            self.target_entropy = target_entropy

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "stlc_bc"]  # type: ignore[misc]


class BCSAC(_WithDemos, sbx.SAC):  # type: ignore[misc]
    """SBX's SAC with the demonstrations' term in its actor loss (`stlc_bc`)."""

    def critic_value(self, obs: Any, actions: Any) -> np.ndarray:
        """The critics' smallest value of (obs, actions), as the actor loss reads it."""
        qf = self.policy.qf_state
        values = qf.apply_fn(qf.params, obs, actions, rngs={"dropout": self.key})
        return np.asarray(jnp.min(values, axis=0)).reshape(-1)

    @classmethod
    def update_actor_and_temperature(
        cls,
        actor_state: Any,
        qf_state: Any,
        ent_coef_state: Any,
        observations: Any,
        target_entropy: Any,
        key: Any,
    ) -> Any:
        if not isinstance(target_entropy, BCArgs):  # decided once, when `_train` is traced
            return super().update_actor_and_temperature(
                actor_state, qf_state, ent_coef_state, observations, target_entropy, key
            )
        bc = target_entropy
        actor_state, qf_state, loss, key, entropy = cls.update_actor_bc(
            actor_state, qf_state, ent_coef_state, observations, bc, key
        )
        ent_coef_state, ent_loss = cls.update_temperature(bc.target_entropy, ent_coef_state, entropy)
        return actor_state, qf_state, ent_coef_state, loss, ent_loss, key

    @staticmethod
    @jax.jit
    def update_actor_bc(
        actor_state: Any, qf_state: Any, ent_coef_state: Any, observations: Any, bc: BCArgs, key: Any
    ) -> Any:
        # The same keys and loss as sbx.SAC.update_actor, plus the term.
        key, dropout_key, noise_key = jax.random.split(key, 3)

        def q(obs: Any, a: Any) -> Any:
            values = qf_state.apply_fn(qf_state.params, obs, a, rngs={"dropout": dropout_key})
            return jnp.min(values, axis=0).reshape(-1)  # the smallest of the critics

        actor_state, loss, entropy = _actor_step(actor_state, ent_coef_state, observations, bc, q, noise_key)
        return actor_state, qf_state, loss, key, entropy


class BCTQC(_WithDemos, sbx.TQC):  # type: ignore[misc]
    """SBX's TQC with the demonstrations' term in its actor loss (`stlc_bc`)."""

    def critic_value(self, obs: Any, actions: Any) -> np.ndarray:
        """The mean of both critics' quantiles at (obs, actions), as the actor loss reads it."""
        p = self.policy
        q1 = p.qf1_state.apply_fn(p.qf1_state.params, obs, actions, rngs={"dropout": self.key})
        q2 = p.qf1_state.apply_fn(p.qf2_state.params, obs, actions, rngs={"dropout": self.key})
        return np.asarray((q1.mean(axis=-1) + q2.mean(axis=-1)) / 2).reshape(-1)

    @classmethod
    def update_actor_and_temperature(
        cls,
        actor_state: Any,
        qf1_state: Any,
        qf2_state: Any,
        ent_coef_state: Any,
        observations: Any,
        target_entropy: Any,
        key: Any,
    ) -> Any:
        if not isinstance(target_entropy, BCArgs):  # decided once, when `_train` is traced
            return super().update_actor_and_temperature(
                actor_state, qf1_state, qf2_state, ent_coef_state, observations, target_entropy, key
            )
        bc = target_entropy
        actor_state, qfs, loss, key, entropy = cls.update_actor_bc(
            actor_state, qf1_state, qf2_state, ent_coef_state, observations, bc, key
        )
        ent_coef_state, ent_loss = cls.update_temperature(bc.target_entropy, ent_coef_state, entropy)
        return actor_state, qfs, ent_coef_state, loss, ent_loss, key

    @staticmethod
    @jax.jit
    def update_actor_bc(
        actor_state: Any,
        qf1_state: Any,
        qf2_state: Any,
        ent_coef_state: Any,
        observations: Any,
        bc: BCArgs,
        key: Any,
    ) -> Any:
        # The same keys and loss as sbx.TQC.update_actor (Q: the mean over both critics'
        # quantiles), plus the term.
        key, dropout_key_1, dropout_key_2, noise_key = jax.random.split(key, 4)

        def q(obs: Any, a: Any) -> Any:
            q1 = qf1_state.apply_fn(qf1_state.params, obs, a, rngs={"dropout": dropout_key_1})
            q2 = qf1_state.apply_fn(qf2_state.params, obs, a, rngs={"dropout": dropout_key_2})
            return (q1.mean(axis=-1) + q2.mean(axis=-1)) / 2

        actor_state, loss, entropy = _actor_step(actor_state, ent_coef_state, observations, bc, q, noise_key)
        return actor_state, (qf1_state, qf2_state), loss, key, entropy


def bc_class(algo: str) -> type[Any]:
    """The SBX class of `algo` ("sac" or "tqc") that can take the term."""
    return {"sac": BCSAC, "tqc": BCTQC}[algo]


def attach(task: Any, agent: Any, venv: Any, demos: Sequence[Any], seed: int) -> DemoBC:
    """Give `agent` the pairs of the demonstrations that satisfy every spec (all when
    none does); returns them."""
    from . import training
    from .frontier import score

    sat = np.asarray(score(task, demos).satisfied, dtype=bool)
    chosen = [d for d, ok in zip(demos, sat) if ok] if sat.any() else list(demos)
    t = training.episode_transitions(task, agent, venv, chosen)
    bc = DemoBC(
        t.obs,
        np.asarray(t.actions, dtype=np.float32).reshape(len(t), -1),
        float(task.learn.bc_weight),
        bool(task.learn.bc_filter),
        int(task.learn.bc_warmup),
        np.random.default_rng(seed + 104_729),
    )
    agent.stlc_bc = bc
    return bc


def seed_normalizer(venv: Any, obs: Any) -> None:
    """Count the demonstrated states into the VecNormalize statistics (a fresh run's:
    mean 0, variance 1 until the first steps), so a pre-fitted actor's inputs keep their
    scale once training starts."""
    if not getattr(venv, "norm_obs", False):
        return
    if isinstance(obs, dict):
        for k in venv.norm_obs_keys:
            venv.obs_rms[k].update(np.asarray(obs[k]))
    else:
        venv.obs_rms.update(np.asarray(obs))


@partial(jax.jit, static_argnames=("steps", "batch"))
def _fit(actor_state: Any, obs: Any, actions: Any, key: Any, steps: int, batch: int) -> Any:
    def one(_: int, carry: Any) -> Any:
        state, key = carry
        key, k = jax.random.split(key)
        idx = jax.random.randint(k, (batch,), 0, obs.shape[0])

        def loss(params: Any) -> Any:
            dist = state.apply_fn(params, obs[idx])
            err = ((dist.mode() - actions[idx]) ** 2).mean()
            log_std = jnp.log(dist.distribution.stddev())
            return err + _LOG_STD_WEIGHT * ((log_std - _LOG_STD0) ** 2).mean()

        return state.apply_gradients(grads=jax.grad(loss)(state.params)), key

    return jax.lax.fori_loop(0, steps, one, (actor_state, key))[0]


def _actor_actions(agent: Any, bc: DemoBC) -> tuple[Any, np.ndarray]:
    """The demonstrated states as the actor sees them, and its deterministic actions there."""
    st = agent.policy.actor_state
    obs = jnp.asarray(bc.flat(agent))
    return obs, np.asarray(st.apply_fn(st.params, obs).mode())


def action_error(agent: Any, bc: DemoBC) -> float:
    """Mean squared distance between the actor's deterministic action and the
    demonstrated one, over all pairs (what the pre-fit minimises)."""
    if len(bc) == 0:
        return float("nan")
    return float(np.mean((_actor_actions(agent, bc)[1] - bc.actions) ** 2))


def diagnose(agent: Any, bc: DemoBC) -> dict[str, float]:
    """`bc_action_error`: the mean squared distance between the actor's deterministic
    action and the demonstrated one; `bc_filter_pass`: the share of demonstrated states
    where the critic rates the demonstrated action above the actor's (those the Q-filter
    lets the term count on)."""
    if len(bc) == 0:
        return {"bc_action_error": float("nan"), "bc_filter_pass": float("nan")}
    obs, pi = _actor_actions(agent, bc)
    q_demo = agent.critic_value(obs, jnp.asarray(bc.actions))
    q_pi = agent.critic_value(obs, jnp.asarray(pi))
    return {
        "bc_action_error": float(np.mean((pi - bc.actions) ** 2)),
        "bc_filter_pass": float(np.mean(q_demo > q_pi)),
    }


def pretrain(agent: Any, bc: DemoBC, steps: int, venv: Any) -> tuple[float, float]:
    """Seed the normaliser with the demonstrated states and fit the actor to the pairs
    for `steps` gradient steps; returns the action error before and after."""
    seed_normalizer(venv, bc.obs)
    before = action_error(agent, bc)
    if steps > 0 and len(bc) > 0:
        key = jax.random.PRNGKey(int(bc.rng.integers(0, 2**31 - 1)))
        agent.policy.actor_state = _fit(
            agent.policy.actor_state,
            jnp.asarray(bc.flat(agent)),
            jnp.asarray(bc.actions),
            key,
            steps=int(steps),
            batch=int(min(len(bc), agent.batch_size)),
        )
    return before, action_error(agent, bc)
