"""LayerNorm in the critic (`learn.critic_norm = layer`) on SBX's SAC and TQC: the critics
the agent is built with, what a saved agent reads back, and the update that trains them."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from reward_models import Linear

ROOT = Path(__file__).resolve().parents[2]
TASKS = ROOT / "tasks"


def agent_for(overrides: list[str]) -> tuple[Any, Any, Any]:
    import stlc
    from stlc.learn import training
    from stlc.learn.features import FeatureModel, Featurizer

    task = stlc.load(TASKS / "panda_reach.task", overrides=overrides)
    settings = training.reward_settings(task)
    holder = training.RewardHolder(FeatureModel(Linear(-2.0), Featurizer(task), settings.offset))
    venv = training.build_vec_env(task, 0, holder)
    return task, venv, training.build_agent(task, venv, 0, None)


def norm_layers(params: Any) -> list[str]:
    """The paths of the LayerNorm modules in a flax parameter tree."""
    found: list[str] = []

    def walk(tree: Any, path: str) -> None:
        if isinstance(tree, dict) or hasattr(tree, "items"):
            for k, v in tree.items():
                if "LayerNorm" in str(k):
                    found.append(f"{path}/{k}")
                walk(v, f"{path}/{k}")

    walk(params, "")
    return found


def critic_state(agent: Any) -> Any:
    """SAC's vectorised critics, or the first of TQC's two."""
    p = agent.policy
    return p.qf_state if hasattr(p, "qf_state") else p.qf1_state


def critic_params(agent: Any) -> Any:
    return critic_state(agent).params


SMALL = ["learn.backend=sbx", "learn.net=[32,32]", "learn.learning_starts=50", "learn.batch=32"]


@pytest.mark.parametrize("algo", ["sac", "tqc"])
def test_the_critic_has_a_layernorm_per_hidden_layer_only_when_asked(algo: str) -> None:
    _, _, plain = agent_for([*SMALL, f"learn.algo={algo}"])
    assert norm_layers(critic_params(plain)) == []
    _, _, normed = agent_for([*SMALL, f"learn.algo={algo}", "learn.critic_norm=layer"])
    # One per hidden layer (net = [32, 32]): SAC's critics are vmapped, so one module
    # per layer serves them all; TQC's first critic is checked, its second is built alike.
    layers = [p.rsplit("/", 1)[1] for p in norm_layers(critic_params(normed))]
    assert layers == ["LayerNorm_0", "LayerNorm_1"], layers
    # The actor is left as it is.
    assert norm_layers(normed.policy.actor_state.params) == []


def test_a_saved_agent_reads_back_with_its_layernorm(tmp_path: Path) -> None:
    import sbx

    _, venv, agent = agent_for([*SMALL, "learn.algo=tqc", "learn.critic_norm=layer"])
    agent.learn(120)  # 70 updates through the normalised critics
    obs = venv.reset()
    actions = np.stack([agent.action_space.sample() for _ in range(len(next(iter(obs.values()))))])
    before = np.asarray(critic_state(agent).apply_fn(critic_params(agent), _flat(agent, obs), actions))
    agent.save(tmp_path / "agent.zip")
    back = sbx.TQC.load(tmp_path / "agent.zip", env=venv)
    assert norm_layers(critic_params(back)) == norm_layers(critic_params(agent))
    after = np.asarray(critic_state(back).apply_fn(critic_params(back), _flat(back, obs), actions))
    np.testing.assert_allclose(before, after, rtol=1e-6)
    assert np.all(np.isfinite(before))


def _flat(agent: Any, obs: dict[str, np.ndarray]) -> np.ndarray:
    """The critic's input: the dict observation in the order SBX flattens it."""
    keys = agent.observation_space.keys()
    return np.concatenate([np.asarray(obs[k], dtype=np.float32) for k in keys], axis=1)
