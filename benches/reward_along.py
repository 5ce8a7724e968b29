"""The learned reward along a cycle's own policy, next to the demonstrations'.

    .venv/bin/python benches/reward_along.py RUN_DIR --cycle N [--cycle M ...] [--seed 17]

A policy that scores well on the learned reward and fails the task has found where the
reward model is wrong. This replays the policy of each given cycle of a run directory
(deterministic, one episode with evaluation seed `--seed`, as `stlc enjoy` does) and
prints, under that cycle's own reward model: where the episode ends (the reward model's
features at its last state), the reward at its start, its end and its mean and maximum,
and the same for every demonstration of the run. Where the model was fitted with
`reward.support = box`, it also prints how far each end state lies outside the box, in
training spreads. The rewards are the model's own R; the agent's is R less the offset of
`reward.form = offset` where the task says so (Door's form is `state`: R itself).
docs/algorithm.md, "Where the reward model has no data", has a Door
run read this way (seed 2, cycles 7 and 8).

Not a benchmark of speed; it is in benches/ with the other measuring scripts.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from stlc.envs import make as make_env
from stlc.learn import saved_policy
from stlc.learn.episode import Episode, load_episodes, reward_inputs, rollout
from stlc.learn.evaluate import env_seed
from stlc.learn.features import Featurizer
from stlc.learn.reward import RewardModel


def _outside(model: RewardModel, f: np.ndarray) -> str:
    if model.box is None:
        return ""
    lo, hi, spread = model.box
    d = float(np.sqrt(np.sum(((f - np.clip(f, lo, hi)) / spread) ** 2)))
    return f"  outside the box by {d:.1f} spreads"


def _line(label: str, task: object, model: RewardModel, feat: Featurizer, ep: Episode) -> str:
    F = feat(reward_inputs(task, ep.fields))
    r = np.asarray(model.predict(F), dtype=np.float64)
    end = np.array2string(F[-1], precision=3, suppress_small=True)
    return (
        f"  {label:<28} success {str(ep.success):<5}  reward start {r[0]:+.3f} end {r[-1]:+.3f} "
        f"mean {r.mean():+.3f} max {r.max():+.3f}  end features {end}{_outside(model, F[-1])}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--cycle", type=int, action="append", required=True)
    ap.add_argument("--seed", type=int, default=17, help="evaluation seed of the replayed episode")
    args = ap.parse_args()
    demos, _ = load_episodes(args.run / "demos.npz")
    for c in args.cycle:
        policy = saved_policy.load(args.run, cycle=c)
        task = policy.task
        feat = Featurizer(task)
        model = RewardModel.load(args.run / "cycles" / f"cycle_{c:03d}" / "reward_model.npz")
        env = make_env(task, seed=env_seed(args.seed))
        try:
            ep = rollout(env, policy.act, seed=env_seed(args.seed))
        finally:
            env.close()
        print(f"cycle {c} (features: {', '.join(feat.column_names())}; support {model.support})")
        print(_line(f"policy, evaluation seed {args.seed}", task, model, feat, ep))
        for i, d in enumerate(demos):
            print(_line(f"demonstration {i}", task, model, feat, d))


if __name__ == "__main__":
    main()
