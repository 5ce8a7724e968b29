"""Behaviour cloning of the actor (`learn.bc_pretrain`, `learn.bc_weight`, `learn.bc_filter`,
actor_bc.py) on SBX's SAC and TQC, on the real environments and the committed demos."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from reward_models import Linear

ROOT = Path(__file__).resolve().parents[2]
TASKS = ROOT / "tasks"
STLC = Path(sys.executable).with_name("stlc")


def setup(task_name: str, overrides: list[str]) -> Any:
    import stlc
    from stlc.learn import actor_bc, training
    from stlc.learn.episode import load_episodes
    from stlc.learn.features import FeatureModel, Featurizer

    task = stlc.load(TASKS / f"{task_name}.task", overrides=overrides)
    settings = training.reward_settings(task)
    holder = training.RewardHolder(FeatureModel(Linear(-2.0), Featurizer(task), settings.offset))
    venv = training.build_vec_env(task, 0, holder)
    agent = training.build_agent(task, venv, 0, None)
    demos, _ = load_episodes(TASKS / f"demos/{task_name}.npz")
    bc = actor_bc.attach(task, agent, venv, demos, 0)
    return task, venv, agent, demos, bc


REACH = ["learn.backend=sbx", "learn.bc_pretrain=200", "learn.bc_weight=0.4", "learn.learning_starts=50"]


@pytest.mark.parametrize("algo", ["sac", "tqc"])
def test_the_class_and_the_pairs(algo: str) -> None:
    from stlc.learn import actor_bc
    from stlc.learn.frontier import score

    task, venv, agent, demos, bc = setup("panda_reach", [*REACH, f"learn.algo={algo}"])
    assert type(agent) is actor_bc.bc_class(algo)
    # The pairs are those of the demonstrations that satisfy every spec, actions in [-1, 1].
    sat = score(task, demos).satisfied
    assert len(bc) == sum(len(d.actions) for d, ok in zip(demos, sat) if ok)
    assert np.all(np.abs(bc.actions) <= 1.0)
    # As the actor sees them: normalised, keys in the observation space's order.
    flat = bc.flat(agent)
    norm = venv.normalize_obs(bc.obs)
    expected = np.concatenate([norm[k] for k in agent.observation_space.keys()], axis=1)
    np.testing.assert_allclose(flat, expected, rtol=1e-6)


def test_pretrain_fits_the_actor_and_seeds_the_normaliser() -> None:
    from stlc.learn import actor_bc

    task, venv, agent, demos, bc = setup("panda_reach", REACH)
    counts = {k: float(venv.obs_rms[k].count) for k in venv.norm_obs_keys}
    before, after = actor_bc.pretrain(agent, bc, 300, venv)
    assert after < before / 10, (before, after)
    for k in venv.norm_obs_keys:
        assert float(venv.obs_rms[k].count) == pytest.approx(counts[k] + len(bc))
    assert after == pytest.approx(actor_bc.action_error(agent, bc))


def _snapshot(agent: Any) -> Any:
    return (agent.policy.actor_state, agent.policy.qf_state, agent.ent_coef_state, agent.key)


def _restore(agent: Any, s: Any) -> None:
    agent.policy.actor_state, agent.policy.qf_state, agent.ent_coef_state, agent.key = s


def _actor_params(agent: Any) -> list[np.ndarray]:
    import jax

    return [np.asarray(x) for x in jax.tree_util.tree_leaves(agent.policy.actor_state.params)]


def test_a_zero_weight_term_is_sacs_own_update_and_a_weight_moves_it() -> None:
    """The term rides in `target_entropy`'s place through SBX's jitted update: with β = 0
    the actor update is SAC's own, bit for bit (same minibatch, same keys); with β > 0 it
    is not, and `target_entropy` is SBX's float again afterwards."""
    import sbx

    task, venv, agent, demos, bc = setup("panda_reach", [*REACH, "learn.algo=sac"])
    agent.learn(120)  # 70 updates: a critic that rates actions, and a filled buffer
    start = _snapshot(agent)
    te = agent.target_entropy

    def step(weight: float | None) -> list[np.ndarray]:
        _restore(agent, start)
        np.random.seed(5)  # the replay buffer's minibatch
        bc.rng = np.random.default_rng(3)
        if weight is None:
            agent.stlc_bc = None
        else:
            bc.weight = weight
            agent.stlc_bc = bc
            agent.target_entropy = bc.args(agent, te, agent.batch_size)
        try:
            sbx.SAC.train(agent, 1, agent.batch_size)  # SBX's own, with what we put in its place
        finally:
            agent.target_entropy = te
        return _actor_params(agent)

    plain, zero, weighted = step(None), step(0.0), step(5.0)
    for a, b in zip(plain, zero):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-7)
    assert max(float(np.abs(a - b).max()) for a, b in zip(plain, weighted)) > 1e-6
    # Through the subclass's own `train` as well; SBX's float comes back.
    bc.weight = 0.4
    agent.stlc_bc = bc
    agent.train(1, agent.batch_size)
    assert isinstance(agent.target_entropy, float | np.floating)


@pytest.mark.parametrize(
    ("algo", "settings"),
    [
        ("tqc", ["learn.bc_filter=false", "learn.bc_weight=50"]),
        # The warm-up: the term alone, whatever the weight (here none).
        ("tqc", ["learn.bc_warmup=1000", "learn.bc_weight=0"]),
    ],
)
def test_the_term_pulls_the_actor_to_the_demonstrations(algo: str, settings: list[str]) -> None:
    from stlc.learn import actor_bc

    task, venv, agent, demos, bc = setup("panda_reach", [*REACH, f"learn.algo={algo}", *settings])
    before = actor_bc.action_error(agent, bc)
    agent.learn(350)  # 300 updates
    assert actor_bc.action_error(agent, bc) < before / 3
    assert bc.warming_up(agent) == (task.learn.bc_warmup > 300)


def test_the_q_filter_keeps_only_the_pairs_the_critic_prefers() -> None:
    import jax.numpy as jnp
    from stlc.learn import actor_bc

    task, venv, agent, demos, bc = setup("panda_reach", REACH)
    st = agent.policy.actor_state
    args = bc.args(agent, -4.0, 64)
    demo_a = jnp.asarray(args.actions)
    pi = st.apply_fn(st.params, args.obs).mode()
    err = float(((pi - demo_a) ** 2).mean())

    def term(q: Any, q_filter: float) -> float:
        a = args._replace(weight=np.float32(1.0), q_filter=np.float32(q_filter))
        return float(actor_bc._bc_term(st, st.params, a, q))

    def likes_the_demos(obs: Any, a: Any) -> Any:  # Q = −‖a − a_d‖², |Q| < 1: scale 1
        return -((a - demo_a) ** 2).sum(-1) / 100

    def likes_the_actor(obs: Any, a: Any) -> Any:
        return ((a - demo_a) ** 2).sum(-1) / 100

    assert term(likes_the_demos, 1.0) == pytest.approx(err, rel=1e-4)
    assert term(likes_the_actor, 1.0) == 0.0
    assert term(likes_the_actor, 0.0) == pytest.approx(err, rel=1e-4)


def test_the_pairs_are_not_saved_with_the_policy(tmp_path: Path) -> None:
    from stlc.learn import training

    task, venv, agent, demos, bc = setup("panda_reach", REACH)
    agent.learn(60)
    agent.save(tmp_path / "policy.zip")
    loaded = training.agent_class(task).load(tmp_path / "policy.zip", env=venv)
    assert loaded.stlc_bc is None
    assert isinstance(loaded.target_entropy, float | np.floating)


def test_door_opens_after_the_pre_fit_and_not_before() -> None:
    """A CI-sized test of learning on Door: the fresh actor never opens the door; fitted
    to the three demonstrations that satisfy every spec (2000 gradient steps, about
    20 s), it reaches the handle on every seed and opens the door on most."""
    from stlc.envs import make
    from stlc.learn import actor_bc, training
    from stlc.learn.episode import rollout
    from stlc.learn.frontier import score

    task, venv, agent, demos, bc = setup("door", ["learn.bc_pretrain=2000"])
    env = make(task, seed=4242)
    seeds = [11, 12, 13]

    def episodes() -> Any:
        act = training.policy_fn(agent, venv, deterministic=True)
        return score(task, [rollout(env, act, seed=s) for s in seeds])

    reach, opened = task.spec_names.index("reach"), task.spec_names.index("open")
    first = episodes()
    assert not (first.raw[:, opened] >= 0).any() and not first.success.any()
    actor_bc.pretrain(agent, bc, int(task.learn.bc_pretrain), venv)
    fitted = episodes()
    assert (fitted.raw[:, reach] >= 0).all()
    assert fitted.success.sum() >= 2
