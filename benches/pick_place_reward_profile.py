"""The two reward profiles of docs/results.md ("Why the cube does not move"): the GP that
AL-STL's first Pick-and-Place cycle fits on the committed demonstrations (seed 0, so the
inference's generator is seeded 1 and the model 1, as `stlc run` does), once with
`reward.progress = time` and once with `= features`, with its profile and plot.

    .venv/bin/python benches/pick_place_reward_profile.py [OUT]

OUT defaults to docs/results/pick_place_reward/. About 2 minutes a fit on an idle core."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import stlc
from stlc.learn import reward_profile
from stlc.learn.episode import load_episodes
from stlc.learn.features import Featurizer
from stlc.learn.frontier import score, spec_graph
from stlc.learn.reward import infer_rewards, make_reward_model

ROOT = Path(__file__).resolve().parents[1]
# The task as it was when the numbers in the docs were measured: tasks/pick_place.task
# before it gained the gripper feature g (a GP over d alone).
TASK = ROOT / "docs/results/pick_place_progress/task.task"


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs/results/pick_place_reward"
    out.mkdir(parents=True, exist_ok=True)
    demos, _ = load_episodes(ROOT / "tasks/demos/pick_place.npz")
    for mode in ("time", "features"):
        task = stlc.load(TASK, overrides=[f"reward.progress={mode}"])
        w = np.asarray(spec_graph(task, score(task, demos))["spec_weights"])
        data = infer_rewards(task, demos, w, rng=np.random.default_rng(1), density=False)
        feat = Featurizer(task)
        model = make_reward_model(task, seed=1)
        model.fit(feat(data.X), data.y)
        prof = reward_profile.profile(model, feat, data, reward_profile.satisfied_rows(data), 1)
        (out / f"profile_{mode}.json").write_text(json.dumps(prof))
        reward_profile.plot(out / f"reward_{mode}.png", f"pick_place, progress = {mode}", prof)
        panel = prof["panels"][0]
        pairs = list(zip(panel["grid"], panel["reward"]))[::8]
        print(mode, " ".join(f"d={g:.3f}: {r:+.2f}" for g, r in pairs), flush=True)


if __name__ == "__main__":
    main()
