"""Where the valley of the approach-feature Pick-and-Place reward comes from
(docs/results.md, "Sixth attempt"): the targets AL-STL infers in cycle 1 of
`docs/results/pick_place_grip/task.task` (reward features d = ‖cube − target‖ and
g = ‖gripper − cube‖, `progress = features`), binned by d among the rows with the gripper
on the cube (g < 0.03), with the demonstration each comes from; then the GP reward fitted
to them twice, with gpytorch's ConstantMean (what `GPReward` uses) and with a LinearMean,
and both profiles along d at g = 0.01 and g = 0.10.

    .venv/bin/python benches/pick_place_reward_valley.py

About 5 minutes on an idle core (two GP fits on 2 000 rows). Not a benchmark of speed."""

from __future__ import annotations

import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import stlc
import torch
from stlc.learn.episode import load_episodes
from stlc.learn.features import Featurizer
from stlc.learn.frontier import score, spec_graph
from stlc.learn.reward import DEFAULT_GP_POINTS, DEFAULT_GP_TOL, infer_rewards

ROOT = Path(__file__).resolve().parents[1]
RUN = ROOT / "docs/results/pick_place_grip"
GRID = np.linspace(0.0, 0.25, 11)


def targets() -> tuple[np.ndarray, np.ndarray]:
    task = stlc.load(RUN / "task.task")
    demos, _ = load_episodes(RUN / "demos/task.npz")
    sc = score(task, demos)
    weights = np.asarray(spec_graph(task, sc)["spec_weights"])
    data = infer_rewards(task, demos, weights, rng=np.random.default_rng(1), density=False)
    feat = Featurizer(task)
    assert feat.column_names() == ["d", "g"], feat.column_names()
    F, y = feat(data.X), data.y
    owner = np.zeros(len(y), dtype=int)
    for k, e in enumerate(data.episodes):
        owner[e.rows] = k
    near = F[:, 1] < 0.03
    print(f"{len(y)} rows; gripper on the cube (g < 0.03): {near.sum()}")
    print("d bin          rows  mean target  rows per demonstration")
    for lo, hi in zip(GRID[:-1], GRID[1:]):
        m = near & (F[:, 0] >= lo) & (F[:, 0] < hi)
        per = np.bincount(owner[m], minlength=len(demos))
        mean = f"{y[m].mean():+.2f}" if m.any() else "   –"
        print(f"[{lo:.3f}, {hi:.3f})  {m.sum():4d}  {mean:>11}  {per.tolist()}")
    for k, d in enumerate(demos):
        start = float(np.linalg.norm(d.fields["achieved_goal"][0] - d.fields["desired_goal"][0]))
        m = owner == k
        print(
            f"demonstration {k}: starts at d = {start:.3f}, satisfies every spec: {bool(sc.satisfied[k])},"
            f" targets {y[m].min():+.2f} … {y[m].max():+.2f}"
        )
    return F, y


def profile(F: np.ndarray, y: np.ndarray, linear: bool) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import gpytorch

    keep = np.sort(np.random.default_rng(1).choice(len(F), min(DEFAULT_GP_POINTS, len(F)), replace=False))
    F, y = F[keep], y[keep]
    mu, sd = F.mean(axis=0), F.std(axis=0)
    ys = float(y.std())
    Xt, yt = torch.from_numpy((F - mu) / sd), torch.from_numpy(y / ys)
    mean = gpytorch.means.LinearMean(Xt.shape[1]) if linear else gpytorch.means.ConstantMean()

    class Exact(gpytorch.models.ExactGP):  # type: ignore[misc,name-defined]
        def __init__(self, likelihood: Any) -> None:
            super().__init__(Xt, yt, likelihood)
            self.mean_module = mean
            self.covar_module = gpytorch.kernels.ScaleKernel(
                gpytorch.kernels.RBFKernel(ard_num_dims=Xt.shape[1])
            )

        def forward(self, x: Any) -> Any:
            return gpytorch.distributions.MultivariateNormal(self.mean_module(x), self.covar_module(x))

    torch.manual_seed(1)
    likelihood = gpytorch.likelihoods.GaussianLikelihood().double()
    model = Exact(likelihood).double()
    model.train()
    likelihood.train()
    opt = torch.optim.Adam(model.parameters(), lr=0.1)
    mll = gpytorch.mlls.ExactMarginalLogLikelihood(likelihood, model)
    losses: list[float] = []
    t0 = time.time()
    with gpytorch.settings.max_cholesky_size(len(Xt) + 1):
        for _ in range(200):  # GPReward's cap and stopping rule
            opt.zero_grad()
            loss = -mll(model(Xt), yt)
            loss.backward()
            opt.step()
            losses.append(loss.item())
            if len(losses) > 20 and min(losses[:-20]) - min(losses[-20:]) < DEFAULT_GP_TOL:
                break
        model.eval()
        likelihood.eval()
        name = "LinearMean" if linear else "ConstantMean"
        print(f"\n{name}: {len(losses)} Adam steps, loss {losses[-1]:.4f}, {time.time() - t0:.0f} s")
        print("d       " + " ".join(f"{d:6.3f}" for d in GRID))
        with torch.no_grad():
            for g in (0.01, 0.10):
                q = torch.from_numpy((np.stack([GRID, np.full_like(GRID, g)], axis=1) - mu) / sd)
                r = np.clip(ys * model(q).mean.numpy(), -3.0, 3.0)
                print(f"g={g:.2f}  " + " ".join(f"{v:+6.2f}" for v in r))


def main() -> None:
    torch.set_num_threads(1)
    F, y = targets()
    profile(F, y, linear=False)
    profile(F, y, linear=True)


if __name__ == "__main__":
    main()
