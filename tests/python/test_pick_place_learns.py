"""A CI-sized test of learning on Pick-and-Place: the first half of the task, bringing the
gripper to the cube, learned by `stlc run` from the learned reward alone.

The whole task (the cube on its target) needs ~10⁵ steps before a policy places the cube
more often than chance (docs/results.md), and every shorter probe of it moved within
noise, so this test takes the step that comes first: `near` = F(‖gripper − cube‖ ≤ 0.05) on
PandaPickAndPlace-v3, five scripted demonstrations, AL-STL's GP reward over g with
`progress = features`, SBX TQC without HER (no spec reads the target, so HER's relabelled
goals would change nothing), 10 000 steps.

The fresh actor and the run's final policy play the same 30 episodes (the same env seeds,
so the same cube positions). The fresh actor never brings the gripper within 5 cm of the
cube; the trained one does, and ends closer than the fresh one in most episodes. Measured
on training seeds 0–4 (this test runs 0, the default): the final policy was the closer
one in 27, 30, 26, 28 and 29 of the 30 episodes, its mean closest approach 0.08–0.17 m
nearer than the fresh actor's, and `near` held in 12, 20, 4, 9 and 16 of them (the fresh
actor's: 0 on every seed). The learned reward is nearly flat inside g ≈ 0.06 (where the
demonstrations hold the cube), so reaching exactly 5 cm stays partly a matter of luck
at this budget; approaching the cube does not. About 3 minutes on 2 cores.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from test_learning import stlc_run

NEAR_TASK = """\
task pp_near {
  env panda_gym "PandaPickAndPlace-v3" { reward_type = "sparse" }
  signal g: scalar = norm(obs.ee_pos - obs.achieved_goal)
  spec near = eventually (g <= 0.05)
  spec quick = always (first_time(g <= 0.05) <= 25)
  demos { source = scripted, count = 5 }
  reward {
    model = gp, range = 1.0, form = offset, progress = features,
    inputs = [obs.achieved_goal, obs.desired_goal, obs.ee_pos]
  }
  learn {
    algo = tqc, backend = sbx, her = false, demo_buffer = symmetric,
    timesteps = 10000, cycles = 4, net = [64, 64], lr = 1e-3,
    gamma = 0.95, learning_starts = 500, batch = 256, tau = 0.05,
    pga_lambda = 0.9, frontier = merge(mean), frontier_size = 5, candidate_size = 5, delta = 1.0,
    eval_seeds = [107], eval_episodes = 2, curve_every = 0
  }
}
"""

# Env seeds of the paired episodes: apart from the training seed and the evaluation seed.
PAIRED = list(range(11, 41))


def train(tmp_path: Path, seed: int) -> Path:
    task = tmp_path / "near.task"
    task.write_text(NEAR_TASK)
    out = tmp_path / "run"
    stlc_run(str(task), "--seed", str(seed), out=out)
    return out


def closest_approach(run: Path, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """min_t g over each paired episode: the fresh actor's (built and seeded as the run
    builds its own), then the run's final policy's."""
    from reward_models import Linear
    from stlc.envs import make
    from stlc.learn import saved_policy, training
    from stlc.learn.episode import rollout
    from stlc.learn.features import FeatureModel, Featurizer
    from stlc.learn.frontier import score

    saved = saved_policy.load(run)
    task = saved.task
    settings = training.reward_settings(task)
    # The fresh actor never sees a reward: any model will do for building its env.
    holder = training.RewardHolder(FeatureModel(Linear(-2.0), Featurizer(task), settings.offset))
    venv = training.build_vec_env(task, seed, holder)
    fresh = training.policy_fn(training.build_agent(task, venv, seed, None), venv, deterministic=True)
    env = make(task, seed=4242)
    near = task.spec_names.index("near")

    def approach(act: Any) -> np.ndarray:
        rho = score(task, [rollout(env, act, seed=s) for s in PAIRED]).raw[:, near]
        return np.asarray(0.05 - rho)  # ρ(near) = 0.05 − min_t g

    try:
        return approach(fresh), approach(saved.act)
    finally:
        env.close()
        venv.close()


def test_the_gripper_learns_to_reach_the_cube(tmp_path: Path) -> None:
    run = train(tmp_path, 0)
    fresh, final = closest_approach(run, 0)
    n = len(PAIRED)
    # The first policy fails `near`...
    assert np.sum(fresh <= 0.05) <= n // 10, fresh
    # ...the trained one achieves it, and approaches the cube on most of the same episodes.
    assert np.sum(final <= 0.05) >= 2, final
    assert np.sum(final < fresh) >= 0.7 * n, (fresh, final)
    assert np.mean(fresh) - np.mean(final) >= 0.04, (fresh, final)
