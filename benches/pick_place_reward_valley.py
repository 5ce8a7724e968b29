"""Where the valley of the approach-feature Pick-and-Place reward came from
(docs/results.md, "Sixth attempt"; docs/algorithm.md, "A violating episode whose
fitness never fell gives the fit no rows"): the targets AL-STL infers in cycle 1 of
`docs/results/pick_place_grip/task.task` (reward features d = ‖cube − target‖ and
g = ‖gripper − cube‖, `progress = features`), as the run of that section had them, with
the failed demonstration's rows (all 0) among them: binned by d among the rows with the
gripper on the cube (g < 0.03), with the demonstration each comes from. Then the GP
reward fitted to them with gpytorch's ConstantMean (what `GPReward` uses) and with a
LinearMean, and last to the rows `infer_rewards` gives now, without those zeros; each
profile along d at g = 0.01 and g = 0.10.

    .venv/bin/python benches/pick_place_reward_valley.py

About 5 minutes on an idle core (three GP fits on 2 000 rows). Not a benchmark of speed."""

from __future__ import annotations

import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import stlc
import torch
from stlc.learn.episode import load_episodes, reward_inputs
from stlc.learn.features import Featurizer
from stlc.learn.frontier import score, spec_graph
from stlc.learn.reward import DEFAULT_GP_POINTS, DEFAULT_GP_TOL, infer_rewards

ROOT = Path(__file__).resolve().parents[1]
RUN = ROOT / "docs/results/pick_place_grip"
GRID = np.linspace(0.0, 0.25, 11)


def targets() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The features and targets with the silent episodes' zero rows put back (states and
    `reward.samples` Gaussian samples each, as `infer_rewards` made them before), and a
    mask of those rows."""
    task = stlc.load(RUN / "task.task")
    demos, _ = load_episodes(RUN / "demos/task.npz")
    sc = score(task, demos)
    weights = np.asarray(spec_graph(task, sc)["spec_weights"])
    data = infer_rewards(task, demos, weights, rng=np.random.default_rng(1), density=False)
    feat = Featurizer(task)
    assert feat.column_names() == ["d", "g"], feat.column_names()
    Xs, ys, owners, silent = (
        [data.X],
        [data.y],
        [np.zeros(len(data.y), dtype=int)],
        [np.zeros(len(data.y), bool)],
    )
    for k, e in enumerate(data.episodes):
        owners[0][e.rows] = k
    gen = np.random.default_rng(2)
    k_samples, sigma = int(task.reward.samples), float(task.reward.sigma)
    for k, (e, ep) in enumerate(zip(data.episodes, demos)):
        if e.rows.stop > e.rows.start:
            continue
        x = reward_inputs(task, ep.fields)
        noise = gen.normal(0.0, sigma, size=(len(x), k_samples, x.shape[1]))
        rows = np.concatenate([x, (x[:, None, :] + noise).reshape(-1, x.shape[1])])
        Xs.append(rows)
        ys.append(np.zeros(len(rows)))
        owners.append(np.full(len(rows), k))
        silent.append(np.ones(len(rows), bool))
    F, y, owner = feat(np.concatenate(Xs)), np.concatenate(ys), np.concatenate(owners)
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
    return F, y, np.concatenate(silent)


def profile(F: np.ndarray, y: np.ndarray, linear: bool, title: str = "") -> None:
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
        name = ("LinearMean" if linear else "ConstantMean") + title
        print(f"\n{name}: {len(losses)} Adam steps, loss {losses[-1]:.4f}, {time.time() - t0:.0f} s")
        print("d       " + " ".join(f"{d:6.3f}" for d in GRID))
        with torch.no_grad():
            for g in (0.01, 0.10):
                q = torch.from_numpy((np.stack([GRID, np.full_like(GRID, g)], axis=1) - mu) / sd)
                r = np.clip(ys * model(q).mean.numpy(), -3.0, 3.0)
                print(f"g={g:.2f}  " + " ".join(f"{v:+6.2f}" for v in r))


def main() -> None:
    torch.set_num_threads(1)
    F, y, silent = targets()
    profile(F, y, linear=False)
    profile(F, y, linear=True)
    profile(F[~silent], y[~silent], linear=False, title=f" without the {silent.sum()} zero rows (as now)")


if __name__ == "__main__":
    main()
