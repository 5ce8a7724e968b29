"""Reward inference from ranked demonstrations, and the reward models fitted to it.

`infer_rewards` turns a set of episodes into a regression data set (paper §3.2; docs/algorithm.md): the
episodes are ranked by their cumulative fitness r_τ = ρ̃(τ)ᵀw, every sample of a satisfying
episode gets a share of a monotone ramp 0 → κ·r_τ that follows the episode's partial
cumulative fitness, every sample of a violating one a negative value that grows with its
rank, and Gaussian samples around each state spread those rewards over the state's
neighbourhood. A `RewardModel` (`MLPReward` or `GPReward`, `make_reward_model` picks the
task's) is then fitted to it and scores states during RL.

Only numpy is needed to infer rewards and to load a saved model and predict with it;
torch and gpytorch are imported when a model is fitted.
"""

from __future__ import annotations

import json
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Union

import numpy as np

from .. import peglearn
from .episode import Episode, reward_inputs, signals_of, write_atomic

if TYPE_CHECKING:
    from ..task import Task

__all__ = [
    "DEFAULT_GP_POINTS",
    "DEFAULT_GP_TOL",
    "EpisodeTargets",
    "GPReward",
    "MLPReward",
    "RewardData",
    "RewardModel",
    "infer_rewards",
    "load_reward_model",
    "make_reward_model",
]

FORMAT = "stlc-reward-model/1"
# A file with a support box: code that predates the box refuses it (format /1 only)
# instead of predicting without it.
FORMAT_BOX = "stlc-reward-model/2"
# `reward.support`, and the arrays a `box` model's file keeps its box in.
SUPPORTS = ("off", "box")
_BOX_ARRAYS = ("support_lo", "support_hi", "support_spread")
DEFAULT_GP_POINTS = 2000
DEFAULT_GP_TOL = 1e-4
GP_PATIENCE = 20  # steps over which the loss must fall by `tol`


def _stalled(losses: Sequence[float], tol: float) -> bool:
    """Whether the best loss of the last `GP_PATIENCE` steps is less than `tol` below the
    best one before them. Best against best, not last against last: Adam overshoots and
    climbs back, and a window that ends on an overshoot is not a converged fit."""
    if len(losses) <= GP_PATIENCE:
        return False
    return min(losses[:-GP_PATIENCE]) - min(losses[-GP_PATIENCE:]) < tol


# Fitness values closer than this are ties (identical demonstrations must get the same
# reward whatever their order in the list).
_TIE = 1e-12


# ---------------------------------------------------------------------------------------
# Reward inference


@dataclass
class EpisodeTargets:
    """What `infer_rewards` made of one episode (diagnostics; `RewardData.episodes[i]` is
    the i-th episode of the input list).

    `rank`: 0 is best; episodes with equal fitness share the best of their ranks.
    `r_tau`: cumulative fitness ρ̃(τ)ᵀw. `satisfied`: every spec has ρ̃ ≥ 0.
    `robustness`: ρ̃(τ), one value per spec. `fitness`: the partial cumulative fitness
    p_t = w·ρ̃(Φ, τ[0..=t]), shape (T,). `factor`: κ = (m − rank)/m for a satisfying
    episode, (rank + 1)/m for a violating one. `raw_target`: y_t before the final scaling
    to ±Δ_R; `target`: after it (the values of the episode's own states in `RewardData.y`).
    `rows`: the episode's rows of X and y.
    """

    rank: int
    r_tau: float
    satisfied: bool
    robustness: np.ndarray
    fitness: np.ndarray
    factor: float
    raw_target: np.ndarray
    target: np.ndarray
    rows: slice


@dataclass
class RewardData:
    """The regression data set: inputs X (M, D) and targets y (M,), float64.

    Each episode of T samples owns a contiguous block of T·(k + 1) rows
    (`episodes[i].rows`): its T states first, then the k Gaussian samples of state 0, of
    state 1, ... (row T + t·k + j is sample j of state t). With `progress = features` a
    violating episode whose fitness never fell owns none (an empty slice), unless every
    episode is such a one. `from_state` marks the rows
    that are states (not samples). `scale` is the final factor Δ_R / max|y_raw| (1 when
    every target is 0). `weights` are the spec weights w used.
    """

    X: np.ndarray
    y: np.ndarray
    from_state: np.ndarray
    weights: np.ndarray
    scale: float
    episodes: list[EpisodeTargets]

    @property
    def ranks(self) -> np.ndarray:
        return np.array([e.rank for e in self.episodes], dtype=np.int64)

    @property
    def r_tau(self) -> np.ndarray:
        return np.array([e.r_tau for e in self.episodes])

    @property
    def satisfied(self) -> np.ndarray:
        return np.array([e.satisfied for e in self.episodes], dtype=bool)


RngLike = Union[np.random.Generator, int, None]


def infer_rewards(
    task: Task,
    episodes: Sequence[Episode],
    weights: Sequence[float] | np.ndarray | None = None,
    *,
    rng: RngLike = None,
    density: bool = True,
    violations: str = "descent",
    progress: str | None = None,
) -> RewardData:
    """The reward data set of paper §3.2 (docs/algorithm.md) for `episodes` (the frontier F).

    1. ρ̃(τ) = `task.robustness(·, normalized=True)`; w = `weights`, or the PeGLearn weights
       of these episodes (`stlc.peglearn` with `task.learn.tolerance`) when None;
       r_τ = ρ̃(τ)ᵀw; rank 0 is the highest r_τ (ties share a rank; m = |F|).
    2. Partial cumulative fitness p_t = w·ρ̃(Φ, τ[0..=t]) from the prefix robustness,
       normalised like the whole-trace values (a spec not yet satisfied, raw −∞, counts −Δ).
    3. Satisfying episode (every ρ̃_i ≥ 0): p̂ = cummax(p), y_t = κ·r_τ·(p̂_t − p̂_0)/(p̂_L − p̂_0)
       with κ = (m − rank)/m: a ramp from 0 at reset to κ·r_τ at the end, rising only where
       the episode made progress on the specs; t/L when p̂ is flat (and κ·r_τ for a
       one-sample episode). Violating episode, `violations="descent"` (the default):
       the mirror image, p̌ = cummin(p), y_t = −((rank + 1)/m)·|r_τ|·(p̌_0 − p̌_t)/(p̌_0 − p̌_L),
       a ramp from 0 down to −((rank + 1)/m)·|r_τ| that falls where the episode lost
       ground (t/L when p̌ is flat). `violations="spec"`: the literal
       y_t = −((rank + 1)/m)·|p_t|, negative throughout. Why the default differs: p_t is
       negative at the start of *every* episode (a spec not yet satisfied counts −Δ), so
       the literal form gives the start state — shared by good and bad demonstrations —
       a strongly negative target, and the states near it with it; with termination
       on failure (FrozenLake's holes) an agent then prefers ending the episode in a hole
       to walking through them. The descent form leaves the start at 0, like the
       satisfying ramps, and puts the penalty where the violation happens.
    4. Each state x_t (the reward-model inputs, `task.reward.inputs`) also yields
       k = `task.reward.samples` points x' ~ N(x_t, σ²I), σ = `task.reward.sigma`, with
       target y_t·exp(−‖x' − x_t‖²/(2σ²)) (`density=True`) or y_t. σ is in the units of
       the inputs themselves (metres for positions, tiles for FrozenLake distances): the
       inputs are not standardised before sampling. With D inputs ‖x' − x_t‖² ≈ Dσ², so
       density weighting shrinks a sample's target by about exp(−D/2) on average: the
       samples widen the reward's support around the demonstrated states while the
       states themselves keep the largest values.
    5. y ← Δ_R·y/max|y|, Δ_R = `task.reward.range`.

    `progress` (default `task.reward.progress`): what advances a target where the
    fitness is flat. `"time"`: as above, t/L. `"features"`: only what the reward model
    can see (`Featurizer(task)`): the satisfying ramp's second half is the distance moved
    in the model's features so far over the whole distance, each feature in units of its
    spread over all the episodes' states (t/L when they never move), and so is the
    fitness half where the fitness is flat (an episode that satisfies its specs from the
    first sample), and a violating
    episode whose fitness never fell gets 0 at every state: there is no sample where its
    violation happens. Such an episode then contributes no rows to the data (unless every
    episode is one): zeros at the states it shares with the good episodes would only pull
    their reward down there. Why: Pick-and-Place's features are d = ‖cube − target‖ alone,
    which stays at its starting value until the gripper carries the cube. With `"time"`
    the same d gets targets from 0 to +0.6 along a good demonstration and −3 along the
    failed one (which sat at d ≈ 0.1), and the fitted GP rewarded the starting distances
    over every distance on the way to the target (docs/algorithm.md).

    `rng`: a Generator, a seed, or None for `task.learn.seed` (the default is
    reproducible). Raises ValueError for an empty episode list, an episode without a
    field the signals or the reward inputs need, non-finite inputs, or bad weights.
    """
    if len(episodes) == 0:
        raise ValueError("infer_rewards needs at least one episode, got none")
    gen = (
        rng
        if isinstance(rng, np.random.Generator)
        else np.random.default_rng(task.learn.seed if rng is None else rng)
    )
    n_specs = len(task.spec_names)
    rho, prefix, inputs = [], [], []
    for i, ep in enumerate(episodes):
        try:
            signals = signals_of(task, ep)
            x = reward_inputs(task, ep.fields)
        except ValueError as e:
            raise ValueError(f"episode {i}: {e}") from None
        if len(x) != ep.length or len(x) == 0:
            raise ValueError(f"episode {i}: its reward inputs have {len(x)} rows for {ep.length} samples")
        if not np.all(np.isfinite(x)):
            bad = int(np.argwhere(~np.isfinite(x))[0, 0])
            raise ValueError(f"episode {i}: the reward inputs are not finite at sample {bad}")
        raw_prefix = np.asarray(task.prefix_robustness(signals), dtype=np.float64)
        # normalize maps ±inf to ±Δ; it takes one value per spec, hence column by column.
        norm_prefix = np.stack([task.normalize(raw_prefix[:, t]) for t in range(raw_prefix.shape[1])], axis=1)
        rho.append(np.asarray(task.robustness(signals, normalized=True), dtype=np.float64))
        prefix.append(norm_prefix)
        inputs.append(x)
    R = np.stack(rho)  # (m, specs)
    if not np.all(np.isfinite(R)):
        raise ValueError("normalised robustness is not finite; check the task's `learn.normalize`")

    if weights is None:
        w = np.asarray(peglearn(R.tolist(), float(task.learn.tolerance))["spec_weights"], dtype=np.float64)
    else:
        w = np.asarray(weights, dtype=np.float64).reshape(-1)
        if w.shape != (n_specs,):
            raise ValueError(f"weights: expected {n_specs} values (one per spec), got {w.size}")
        if not np.all(np.isfinite(w)) or np.any(w < 0):
            raise ValueError("weights must be finite and non-negative")

    m = len(episodes)
    r_tau = R @ w
    ranks = [int(np.sum(r_tau > r + _TIE)) for r in r_tau]

    mode = str(task.reward.progress if progress is None else progress)
    if mode not in ("time", "features"):
        raise ValueError(f"progress must be 'time' or 'features', got {mode!r}")
    clocks = _feature_clocks(task, inputs) if mode == "features" else None

    k, sigma = int(task.reward.samples), float(task.reward.sigma)
    # Per episode: its rows (states, then samples), which of them are states, its targets.
    built: list[tuple[list[np.ndarray], list[np.ndarray], np.ndarray, EpisodeTargets]] = []
    silent: list[bool] = []
    for i in range(m):
        p = w @ prefix[i]  # (T,)
        T = len(p)
        satisfied = bool(np.all(R[i] >= 0.0))
        if satisfied:
            factor = (m - ranks[i]) / m
            y = _progress(p, None if clocks is None else clocks[i]) * (factor * float(r_tau[i]))
        elif violations == "descent":
            factor = (ranks[i] + 1) / m
            # progress = features: no sample lost ground, so none takes the violation.
            flat = None if clocks is None else np.zeros(len(p))
            y = -_ramp(-p, flat) * (factor * abs(float(r_tau[i])))
        elif violations == "spec":
            factor = (ranks[i] + 1) / m
            y = -factor * np.abs(p)
        else:
            raise ValueError(f"violations must be 'descent' or 'spec', got {violations!r}")
        x = inputs[i]
        xs, ys = [x], [y]
        if k > 0:
            noise = gen.normal(0.0, sigma, size=(T, k, x.shape[1]))
            xs.append((x[:, None, :] + noise).reshape(T * k, -1))
            yk = np.repeat(y[:, None], k, axis=1)
            if density:
                yk = yk * np.exp(-np.sum(noise**2, axis=2) / (2 * sigma**2))
            ys.append(yk.reshape(T * k))
        target = EpisodeTargets(
            rank=ranks[i],
            r_tau=float(r_tau[i]),
            satisfied=satisfied,
            robustness=R[i],
            fitness=p,
            factor=factor,
            raw_target=y,
            target=y,
            rows=slice(0, 0),
        )
        built.append((xs, ys, np.arange(T * (k + 1)) < T, target))
        # progress = features: a violating episode whose fitness never fell has a target
        # of 0 at every state, which says nothing about where it failed, yet would pull
        # the reward of every state it shares with the good episodes to 0 (Pick-and-Place:
        # the failed demonstration holds the cube at d ≈ 0.1, on the good ones' way to
        # the target). So it gets no rows; it still counts in the ranking.
        silent.append(clocks is not None and not satisfied and not np.any(y))

    drop = not all(silent)  # with nothing else to fit, the zeros are kept
    blocks_x, blocks_y, blocks_state, targets = [], [], [], []
    row = 0
    for (xs, ys, state, target), quiet in zip(built, silent):
        if not (quiet and drop):
            n = len(state)
            blocks_x.extend(xs)
            blocks_y.extend(ys)
            blocks_state.append(state)
            target.rows = slice(row, row + n)
            row += n
        else:
            target.rows = slice(row, row)
        targets.append(target)

    X = np.concatenate(blocks_x)
    Y = np.concatenate(blocks_y)
    peak = float(np.max(np.abs(Y)))
    scale = float(task.reward.range) / peak if peak > 0 else 1.0
    Y = Y * scale
    for t in targets:
        t.target = t.raw_target * scale
    return RewardData(
        X=X, y=Y, from_state=np.concatenate(blocks_state), weights=w, scale=scale, episodes=targets
    )


def _feature_clocks(task: Task, inputs: Sequence[np.ndarray]) -> list[np.ndarray]:
    """Per episode, 0 → 1: the distance moved in the reward model's features up to each
    sample over the episode's whole distance (t/L when the features never move). Each
    feature counts in units of its standard deviation over every episode's states, so
    that a feature in metres and one in radians weigh alike."""
    from .features import Featurizer

    feat = Featurizer(task)
    F = [np.asarray(feat(x), dtype=np.float64).reshape(len(x), -1) for x in inputs]
    for i, f in enumerate(F):
        if not np.all(np.isfinite(f)):
            bad = int(np.argwhere(~np.isfinite(f))[0, 0])
            raise ValueError(f"episode {i}: the reward model's features are not finite at sample {bad}")
    spread = np.concatenate(F).std(axis=0)
    spread[~(spread > 0)] = 1.0
    out = []
    for f in F:
        T = len(f)
        step = np.linalg.norm(np.diff(f / spread, axis=0), axis=1) if T > 1 else np.zeros(0)
        s = np.concatenate([[0.0], np.cumsum(step)])
        out.append(s / s[-1] if T > 1 and s[-1] > 1e-12 else _time(T))
    return out


def _time(T: int) -> np.ndarray:
    return np.ones(1) if T == 1 else np.arange(T) / (T - 1)


def _progress(p: np.ndarray, clock: np.ndarray | None = None) -> np.ndarray:
    """The ramp of a satisfying episode: the mean of the fitness ramp and the time ramp t/L.

    Normalised prefix robustness saturates: `eventually (goal_dist < 0.5)` is −Δ·tanh(13.5/0.5)
    ≈ −Δ until the last steps of a 14-step FrozenLake path, so the fitness ramp alone is
    0 for most of a good demonstration and the reward it teaches is as sparse as the
    goal itself. A satisfying demonstration is progress at every step, so half of the
    ramp follows time; where the fitness does grow gradually (Reach's distance) the two
    halves agree and this is the fitness ramp. `clock` (progress = "features") replaces
    time by the distance moved in the model's features."""
    T = len(p)
    if T == 1:
        return np.ones(1)
    if clock is None:
        return 0.5 * (_ramp(p) + _time(T))
    return 0.5 * (_ramp(p, clock) + clock)


def _ramp(p: np.ndarray, flat: np.ndarray | None = None) -> np.ndarray:
    """(p̂_t − p̂_0)/(p̂_L − p̂_0) for p̂ = cummax(p): 0 → 1, monotone. When p̂ is flat:
    `flat` (progress = features: the feature clock, or 0 for a violator), else t/L."""
    T = len(p)
    if T == 1:  # the one sample is where the episode ends, whatever happened
        return np.ones(1)
    ph = np.maximum.accumulate(p)
    span = ph[-1] - ph[0]
    if span <= 1e-12 * max(1.0, abs(ph[-1])):
        return _time(T) if flat is None else np.asarray(flat, dtype=np.float64)
    return np.asarray((ph - ph[0]) / span)


# ---------------------------------------------------------------------------------------
# Reward models


class RewardModel(ABC):
    """A learned state reward R_θ(x), x the task's reward inputs (D values).

    `fit(X, y)` trains from scratch and returns facts about the fit (at least `loss`);
    `predict(x)` takes (D,) -> a 0-d array or (B, D) -> (B,), clamped to ±`range`.
    `save(path)` writes one `.npz` atomically; `RewardModel.load(path)` (or
    `load_reward_model`) reads any kind back, and predicting after a load needs neither
    torch nor GPyTorch.

    Prediction has one implementation, in Rust (`stlc_alstl::reward`, through the model's
    `kernel`): `predict` here, the per-step reward of training and the relabelling of
    whole replay buffers all run it. torch and GPyTorch only fit; their own forward passes
    (`torch_predict`, `gpytorch_predict`) are the independent references the tests hold
    the Rust one to.
    """

    _rust: Any = None  # the kernel on raw features, built on first use after a fit or load
    # `reward.support`: "off" (the model's own extrapolation) or "box" (see `Support`).
    support: str = "off"
    # With "box", after a fit: the (lo, hi, spread) of every feature over the training rows.
    box: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def _set_support(self, support: str) -> None:
        if support not in SUPPORTS:
            raise ValueError(f"support {support!r}: expected one of {', '.join(map(repr, SUPPORTS))}")
        self.support = support
        self.box = None

    def _fit_support(self, X: np.ndarray) -> None:
        """Records the box of the training features (all of them: a GP fits a subset)."""
        self.box = None
        if self.support == "box":
            _, spread = _standardizer(X)
            self.box = (X.min(axis=0), X.max(axis=0), spread)

    def _support_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        if self.box is None:
            return None
        return tuple(np.ascontiguousarray(a, dtype=np.float64) for a in self.box)  # type: ignore[return-value]

    def _bound(self, x: np.ndarray, predict: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
        """`predict` on rows of `x` under the support box, in numpy: the reference the
        Rust kernel's `Support` is tested against (`torch_predict`, `gpytorch_predict`)."""
        if self.box is None:
            return predict(x)
        lo, hi, spread = self.box
        inside = np.clip(x, lo, hi)
        dist = np.sqrt(np.sum(((x - inside) / spread) ** 2, axis=-1))
        return np.asarray(np.clip(predict(inside) - self.range * dist, -self.range, self.range))

    kind: ClassVar[str]
    range: float
    input_dim: int | None

    @abstractmethod
    def fit(self, X: np.ndarray, y: np.ndarray) -> dict[str, Any]: ...

    @abstractmethod
    def predict(self, X: np.ndarray) -> np.ndarray: ...

    @abstractmethod
    def _arrays(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """(JSON-able settings, arrays) of a fitted model, for `save`."""

    @classmethod
    @abstractmethod
    def _from_arrays(cls, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> RewardModel: ...

    def __call__(self, x: np.ndarray) -> float:
        """R_θ(x) as a float, for one input (what `stlc.wrappers.LearnedReward` calls)."""
        return float(self.predict(x))

    def save(self, path: str | Path) -> None:
        if self.input_dim is None:
            raise RuntimeError(f"{type(self).__name__}.save: the model is not fitted")
        meta, arrays = self._arrays()
        meta["support"] = self.support
        if self.box is not None:
            arrays = {**arrays, **dict(zip(_BOX_ARRAYS, self.box))}
        doc = json.dumps({"format": FORMAT if self.box is None else FORMAT_BOX, "kind": self.kind, **meta})
        write_atomic(path, lambda f: np.savez(f, meta=np.array(doc), **arrays))  # type: ignore[arg-type]

    @classmethod
    def load(cls, path: str | Path) -> RewardModel:
        """Reads a saved model. On the base class any kind; on a subclass only its own."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no reward model file {str(path)!r}")
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
        except Exception as e:
            raise ValueError(f"{path}: not a readable reward model file ({e})") from None
        try:
            meta = json.loads(str(arrays.pop("meta")))
        except (KeyError, json.JSONDecodeError):
            raise ValueError(f"{path}: not an stlc reward model (no `meta` record)") from None
        if meta.get("format") not in (FORMAT, FORMAT_BOX):
            raise ValueError(f"{path}: format {meta.get('format')!r}, expected {FORMAT!r} or {FORMAT_BOX!r}")
        kinds: dict[str, type[RewardModel]] = {"mlp": MLPReward, "gp": GPReward}
        kind = meta.get("kind")
        if kind not in kinds:
            raise ValueError(f"{path}: unknown reward model kind {kind!r}")
        target = kinds[kind]
        if cls is not RewardModel and target is not cls:
            raise ValueError(f"{path}: holds a {kind!r} model, not a {cls.__name__}")
        # Models saved before `reward.support` have none.
        support = meta.pop("support", "off")
        box = [arrays.pop(k) for k in _BOX_ARRAYS if k in arrays]
        model = target._from_arrays(meta, arrays)
        try:
            model._set_support(support)
        except ValueError as e:
            raise ValueError(f"{path}: {e}") from None
        if support == "box":
            if len(box) != len(_BOX_ARRAYS) or any(b.shape != (model.input_dim,) for b in box):
                raise ValueError(
                    f"{path}: a `support = box` model without its box for {model.input_dim} features"
                )
            lo, hi, spread = (np.asarray(b, dtype=np.float64) for b in box)
            # Checked here, where the file is named, not first by the kernel mid-run.
            if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(np.isfinite(spread))):
                raise ValueError(f"{path}: the support box has values that are not finite")
            if np.any(lo > hi):
                raise ValueError(f"{path}: the support box has a lower bound above its upper bound")
            if np.any(spread <= 0):
                raise ValueError(f"{path}: the support box has a spread that is not > 0")
            model.box = (lo, hi, spread)
        return model

    def _check_fit_data(self, X: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        X = np.asarray(X, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        if X.ndim != 2 or X.shape[0] == 0 or X.shape[1] == 0:
            raise ValueError(f"fit: X must be a non-empty (M, D) array, got shape {X.shape}")
        if y.shape != (X.shape[0],):
            raise ValueError(f"fit: y must have shape ({X.shape[0]},) like X's rows, got {y.shape}")
        if not (np.all(np.isfinite(X)) and np.all(np.isfinite(y))):
            raise ValueError("fit: X and y must be finite")
        return X, y

    def kernel(self, task: Any, inputs: Sequence[tuple[str, int]]) -> Any:
        """The prediction as a Rust `_RewardKernel` reading the reward inputs `inputs`
        ((field, width) side by side) through `task`'s signals, or directly when `task` is
        None (see `stlc.learn.features.FeatureModel`)."""
        raise NotImplementedError

    def _predict_rows(self, X: Any) -> np.ndarray:
        """`predict` for the built-in kinds: checked here, computed by the Rust kernel."""
        x = self._check_input(X)
        if self._rust is None:
            self._rust = self.kernel(None, [("x", int(self.input_dim or 0))])
        if x.ndim == 1:
            return np.asarray(self._rust(np.ascontiguousarray(x)), dtype=np.float64)
        return np.asarray(self._rust.predict(np.ascontiguousarray(x)), dtype=np.float64)

    def _check_input(self, X: Any) -> np.ndarray:
        if self.input_dim is None:
            raise RuntimeError(f"{type(self).__name__}.predict: the model is not fitted")
        x = np.asarray(X, dtype=np.float64)
        if x.ndim not in (1, 2) or x.shape[-1] != self.input_dim:
            raise ValueError(
                f"predict: expected {self.input_dim} reward inputs, shape ({self.input_dim},) or "
                f"(B, {self.input_dim}); got shape {x.shape}"
            )
        return x


def _standardizer(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-input mean and std (a constant input keeps std 1, so it maps to 0)."""
    mean = X.mean(axis=0)
    std = X.std(axis=0)
    return mean, np.where(std > 1e-12, std, 1.0)


class MLPReward(RewardModel):
    """An MLP (ReLU hidden layers, linear output) fitted by MSE with Adam.

    Inputs are standardised with the training set's mean and std (stored with the model);
    targets stay in [−range, range], and predictions are clamped to it. Training runs in
    float32 with torch; prediction is the Rust float32 forward pass of the trained
    weights, with the standardisation folded into the first layer, because it runs on
    every environment step where torch's per-call overhead would dominate.
    """

    kind = "mlp"

    def __init__(
        self,
        hidden: Sequence[int] = (200, 200),
        range: float = 1.0,
        *,
        epochs: int = 200,
        lr: float = 1e-3,
        batch_size: int = 256,
        seed: int = 0,
        support: str = "off",
    ) -> None:
        self._set_support(support)
        if not hidden or any(int(h) < 1 for h in hidden):
            raise ValueError(f"hidden sizes must be positive integers, got {list(hidden)}")
        if not range > 0:
            raise ValueError(f"range must be > 0, got {range}")
        self.hidden = tuple(int(h) for h in hidden)
        self.range = float(range)
        self.epochs, self.lr, self.batch_size, self.seed = int(epochs), float(lr), int(batch_size), int(seed)
        self.input_dim = None
        self.mean = np.zeros(0)
        self.std = np.ones(0)
        # Trained weights as (in, out) matrices and biases, standardisation not folded in.
        self.weights: list[np.ndarray] = []
        self.biases: list[np.ndarray] = []
        self._fast: list[tuple[np.ndarray, np.ndarray]] = []

    def fit(self, X: np.ndarray, y: np.ndarray) -> dict[str, Any]:
        """Trains from scratch for `epochs` passes over shuffled minibatches. Returns
        `loss` (the last epoch's mean training MSE), `initial_loss` (before training),
        `losses` (one per epoch), `points`."""
        import torch

        X, y = self._check_fit_data(X, y)
        self._fit_support(X)
        self.mean, self.std = _standardizer(X)
        Xt = torch.from_numpy((X - self.mean) / self.std).float()
        yt = torch.from_numpy(y).float()
        n = len(Xt)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(self.seed)
            layers: list[torch.nn.Module] = []
            width = X.shape[1]
            for h in self.hidden:
                layers += [torch.nn.Linear(width, h), torch.nn.ReLU()]
                width = h
            layers.append(torch.nn.Linear(width, 1))
            net = torch.nn.Sequential(*layers)
            gen = torch.Generator().manual_seed(self.seed)
        opt = torch.optim.Adam(net.parameters(), lr=self.lr)
        with torch.no_grad():
            initial = float(torch.mean((net(Xt).squeeze(1) - yt) ** 2))
        losses = []
        for _ in range(self.epochs):
            perm = torch.randperm(n, generator=gen)
            total = 0.0
            for s in range(0, n, self.batch_size):
                idx = perm[s : s + self.batch_size]
                opt.zero_grad()
                loss = torch.mean((net(Xt[idx]).squeeze(1) - yt[idx]) ** 2)
                loss.backward()
                opt.step()
                total += loss.item() * len(idx)
            losses.append(total / n)
        linears = [m for m in net if isinstance(m, torch.nn.Linear)]
        self.weights = [m.weight.detach().double().numpy().T.copy() for m in linears]
        self.biases = [m.bias.detach().double().numpy().copy() for m in linears]
        self.input_dim = X.shape[1]
        self._cache()
        return {
            "loss": losses[-1] if losses else initial,
            "initial_loss": initial,
            "losses": losses,
            "points": n,
        }

    def _cache(self) -> None:
        """The prediction weights: standardisation folded into layer 1,
        ((x − μ)/s)W + b = x(W/s) + (b − (μ/s)W)."""
        W0 = self.weights[0] / self.std[:, None]
        b0 = self.biases[0] - (self.mean / self.std) @ self.weights[0]
        pairs = [(W0, b0)] + list(zip(self.weights[1:], self.biases[1:]))
        # float32, as torch trained it: half the bytes to bring back into cache on every
        # environment step (the simulator's step evicts them; [200, 200] is 320 KB in float64).
        pairs = [
            (np.ascontiguousarray(W, dtype=np.float32), np.asarray(b, dtype=np.float32)) for W, b in pairs
        ]
        last_w, last_b = pairs[-1]
        self._fast = pairs[:-1] + [(np.ascontiguousarray(last_w[:, 0]), last_b)]
        self._rust = None

    def predict(self, X: np.ndarray) -> np.ndarray:
        return self._predict_rows(X)

    def kernel(self, task: Any, inputs: Sequence[tuple[str, int]]) -> Any:
        """The forward pass in Rust (`stlc._stlc._RewardKernel`; see `RewardModel.kernel`)."""
        from .._stlc import _RewardKernel

        if self.input_dim is None:
            raise RuntimeError("MLPReward.kernel: the model is not fitted")
        last_w, last_b = self._fast[-1]
        return _RewardKernel.mlp(
            task,
            list(inputs),
            list(self._fast[:-1]),
            last_w,
            float(last_b[0]),
            self.range,
            self._support_arrays(),
        )

    def torch_network(self) -> Any:
        """The trained network as a float32 `torch.nn.Sequential` on standardised inputs
        (what `fit` trained; `predict` must agree with it)."""
        import torch

        if self.input_dim is None:
            raise RuntimeError("MLPReward.torch_network: the model is not fitted")
        layers: list[torch.nn.Module] = []
        for i, (W, b) in enumerate(zip(self.weights, self.biases)):
            lin = torch.nn.Linear(W.shape[0], W.shape[1])
            with torch.no_grad():
                lin.weight.copy_(torch.from_numpy(W.T.astype(np.float32)))
                lin.bias.copy_(torch.from_numpy(b.astype(np.float32)))
            layers.append(lin)
            if i < len(self.weights) - 1:
                layers.append(torch.nn.ReLU())
        return torch.nn.Sequential(*layers)

    def torch_predict(self, X: np.ndarray) -> np.ndarray:
        """The prediction through `torch_network` (float32), clamped like `predict`."""
        import torch

        x = self._check_input(X)
        net = self.torch_network()

        def forward(rows: np.ndarray) -> np.ndarray:
            with torch.no_grad():
                z = torch.from_numpy(((rows - self.mean) / self.std).astype(np.float32))
                out = net(z)[:, 0].double().numpy()
            return np.asarray(np.clip(out, -self.range, self.range))

        out = self._bound(np.atleast_2d(x), forward)
        return out if x.ndim == 2 else np.asarray(out[0])

    def _arrays(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        meta = {
            "hidden": list(self.hidden),
            "range": self.range,
            "epochs": self.epochs,
            "lr": self.lr,
            "batch_size": self.batch_size,
            "seed": self.seed,
        }
        arrays = {"mean": self.mean, "std": self.std}
        for i, (W, b) in enumerate(zip(self.weights, self.biases)):
            arrays[f"W{i}"], arrays[f"b{i}"] = W, b
        return meta, arrays

    @classmethod
    def _from_arrays(cls, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> MLPReward:
        m = cls(
            meta["hidden"],
            meta["range"],
            epochs=meta["epochs"],
            lr=meta["lr"],
            batch_size=meta["batch_size"],
            seed=meta["seed"],
        )
        n = len(m.hidden) + 1
        m.mean, m.std = arrays["mean"], arrays["std"]
        m.weights = [arrays[f"W{i}"] for i in range(n)]
        m.biases = [arrays[f"b{i}"] for i in range(n)]
        m.input_dim = len(m.mean)
        m._cache()
        return m


class GPReward(RewardModel):
    """An exact GP: ConstantMean, ScaleKernel(RBFKernel) with one lengthscale per input
    (ARD), GaussianLikelihood; hyperparameters maximise the exact marginal log-likelihood
    (gpytorch, Adam, float64, Cholesky solves).

    Exact inference costs O(M³), so at most `max_points` rows (default 2000, a uniform
    random subset drawn with `seed`) are used. Inputs are standardised and targets divided
    by their std for training; the prediction is the posterior mean c + k(x, X)α,
    computed in Rust from the learned hyperparameters (α solved once after training, in
    numpy), clamped to ±range.

    At most `iterations` Adam steps at `lr`, fewer when the loss has stopped falling: the fit
    ends once twenty steps have lowered the best negative marginal log-likelihood per point
    by less than `tol` (0 runs them all). Each step factorises the M×M kernel matrix, so on
    2000 rows the 200 steps took 231 s on one core of this project's CPU machine, while the
    last 150 of them moved the loss by 2·10⁻⁴; the fit that stops (at step 68) has a
    posterior mean within 0.02 of theirs (Pick-and-Place, range ±3; docs/algorithm.md).
    The default `lr` 0.1 is the usual GP step size; `make_reward_model` does not pass the
    task's `reward.lr` (sized for the MLP, 1e-3 would leave the hyperparameters where they
    started).
    """

    kind = "gp"

    def __init__(
        self,
        range: float = 1.0,
        *,
        iterations: int = 200,
        lr: float = 0.1,
        max_points: int = DEFAULT_GP_POINTS,
        tol: float = DEFAULT_GP_TOL,
        seed: int = 0,
        support: str = "off",
    ) -> None:
        self._set_support(support)
        if not range > 0:
            raise ValueError(f"range must be > 0, got {range}")
        if max_points < 1:
            raise ValueError(f"max_points must be >= 1, got {max_points}")
        if not tol >= 0:
            raise ValueError(f"tol must be >= 0, got {tol}")
        self.tol = float(tol)
        self.range = float(range)
        self.iterations, self.lr, self.max_points, self.seed = (
            int(iterations),
            float(lr),
            int(max_points),
            int(seed),
        )
        self.input_dim = None
        self.mean = np.zeros(0)
        self.std = np.ones(0)
        self.y_scale = 1.0
        self.lengthscale = np.ones(0)
        self.outputscale = 1.0
        self.noise = 1.0
        self.constant = 0.0
        self.Z = np.zeros((0, 0))  # training inputs, standardised and divided by the lengthscales
        self.alpha = np.zeros(0)
        self._z2 = np.zeros(0)
        self._gpytorch: Any = None  # (model, likelihood) after `fit` (not saved)

    def fit(self, X: np.ndarray, y: np.ndarray) -> dict[str, Any]:
        """Returns `loss` (the final negative marginal log-likelihood per point),
        `initial_loss`, `losses` (before each step, then the final one), `steps` (the Adam
        steps taken, at most `iterations`), `points` (used), `total_points`, and the learned `lengthscale`,
        `outputscale`, `noise`."""
        import warnings

        import torch

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)  # gpytorch's use of torch.jit
            import gpytorch

        X, y = self._check_fit_data(X, y)
        self._fit_support(X)
        total = len(X)
        if total > self.max_points:
            keep = np.sort(np.random.default_rng(self.seed).choice(total, self.max_points, replace=False))
            X, y = X[keep], y[keep]
        self.mean, self.std = _standardizer(X)
        ys = float(np.std(y))
        self.y_scale = ys if ys > 1e-12 else 1.0
        Xt = torch.from_numpy((X - self.mean) / self.std)
        yt = torch.from_numpy(y / self.y_scale)

        class Exact(gpytorch.models.ExactGP):  # type: ignore[misc,name-defined]
            def __init__(self, likelihood: Any) -> None:
                super().__init__(Xt, yt, likelihood)
                self.mean_module = gpytorch.means.ConstantMean()
                self.covar_module = gpytorch.kernels.ScaleKernel(
                    gpytorch.kernels.RBFKernel(ard_num_dims=Xt.shape[1])
                )

            def forward(self, x: Any) -> Any:
                return gpytorch.distributions.MultivariateNormal(self.mean_module(x), self.covar_module(x))

        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(self.seed)
            likelihood = gpytorch.likelihoods.GaussianLikelihood().double()
            model = Exact(likelihood).double()
            model.train()
            likelihood.train()
            opt = torch.optim.Adam(model.parameters(), lr=self.lr)
            mll = gpytorch.mlls.ExactMarginalLogLikelihood(likelihood, model)
            losses = []
            with gpytorch.settings.max_cholesky_size(len(X) + 1):
                for _ in range(self.iterations):
                    opt.zero_grad()
                    loss = -mll(model(Xt), yt)
                    loss.backward()
                    opt.step()
                    losses.append(loss.item())
                    if self.tol > 0 and _stalled(losses, self.tol):
                        break
                with torch.no_grad():
                    losses.append(float(-mll(model(Xt), yt)))
        self.lengthscale = model.covar_module.base_kernel.lengthscale.detach().numpy().reshape(-1).copy()
        self.outputscale = float(model.covar_module.outputscale.detach())
        self.noise = float(likelihood.noise.detach())
        self.constant = float(model.mean_module.constant.detach())
        self.input_dim = X.shape[1]
        self._solve((X - self.mean) / self.std, y / self.y_scale)
        self._gpytorch = (model, likelihood)
        return {
            "loss": losses[-1],
            "initial_loss": losses[0],
            "losses": losses,
            "steps": len(losses) - 1,
            "points": len(X),
            "total_points": total,
            "lengthscale": self.lengthscale.tolist(),
            "outputscale": self.outputscale,
            "noise": self.noise,
        }

    def _solve(self, Xn: np.ndarray, yn: np.ndarray) -> None:
        """α = (K + noise·I)⁻¹(y − c) by Cholesky, with jitter if K is numerically singular."""
        self._rust = None
        self.Z = Xn / self.lengthscale
        self._z2 = np.sum(self.Z**2, axis=1)
        K = self._kernel(self.Z)
        K[np.diag_indices_from(K)] += self.noise
        r = yn - self.constant
        jitter = 0.0
        for _ in range(6):
            try:
                L = np.linalg.cholesky(K + jitter * np.eye(len(K)))
                break
            except np.linalg.LinAlgError:
                jitter = max(jitter * 10, 1e-8 * self.outputscale)
        else:
            raise RuntimeError("GPReward: the kernel matrix is not positive definite")
        self.alpha = np.linalg.solve(L.T, np.linalg.solve(L, r))

    def _kernel(self, Q: np.ndarray) -> np.ndarray:
        """outputscale·exp(−½‖q − z‖²) for rows q of Q (already divided by the lengthscales)."""
        d2 = np.sum(Q**2, axis=1)[:, None] + self._z2[None, :] - 2.0 * (Q @ self.Z.T)
        return np.asarray(self.outputscale * np.exp(-0.5 * np.maximum(d2, 0.0)))

    def predict(self, X: np.ndarray) -> np.ndarray:
        return self._predict_rows(X)

    def kernel(self, task: Any, inputs: Sequence[tuple[str, int]]) -> Any:
        """The posterior mean in Rust (`stlc._stlc._RewardKernel`; see `RewardModel.kernel`)."""
        from .._stlc import _RewardKernel

        if self.input_dim is None:
            raise RuntimeError("GPReward.kernel: the model is not fitted")
        return _RewardKernel.gp(
            task,
            list(inputs),
            np.ascontiguousarray(self.Z, dtype=np.float64),
            np.asarray(self.alpha, dtype=np.float64),
            np.asarray(self.mean, dtype=np.float64),
            np.asarray(self.std, dtype=np.float64),
            np.asarray(self.lengthscale, dtype=np.float64),
            self.outputscale,
            self.y_scale,
            self.constant,
            self.range,
            self._support_arrays(),
        )

    def gpytorch_predict(self, X: np.ndarray) -> np.ndarray:
        """The posterior mean from the fitted gpytorch model itself, clamped like `predict`
        (the reference for the Rust prediction; only after `fit` in this process)."""
        import gpytorch
        import torch

        if self._gpytorch is None:
            raise RuntimeError("GPReward.gpytorch_predict: needs the model `fit` built in this process")
        x = self._check_input(X)
        model, likelihood = self._gpytorch
        model.eval()
        likelihood.eval()

        def forward(rows: np.ndarray) -> np.ndarray:
            z = torch.from_numpy((rows - self.mean) / self.std)
            with torch.no_grad(), gpytorch.settings.max_cholesky_size(len(self.Z) + 1):
                mu = model(z).mean.numpy()
            return np.asarray(np.clip(self.y_scale * mu, -self.range, self.range))

        out = self._bound(np.atleast_2d(x), forward)
        return out if x.ndim == 2 else np.asarray(out[0])

    def _arrays(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        meta = {
            "range": self.range,
            "iterations": self.iterations,
            "lr": self.lr,
            "max_points": self.max_points,
            "tol": self.tol,
            "seed": self.seed,
            "y_scale": self.y_scale,
            "outputscale": self.outputscale,
            "noise": self.noise,
            "constant": self.constant,
        }
        arrays = {
            "mean": self.mean,
            "std": self.std,
            "lengthscale": self.lengthscale,
            "Z": self.Z,
            "alpha": self.alpha,
        }
        return meta, arrays

    @classmethod
    def _from_arrays(cls, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> GPReward:
        m = cls(
            meta["range"],
            iterations=meta["iterations"],
            lr=meta["lr"],
            max_points=meta["max_points"],
            # Models saved before early stopping ran every step.
            tol=meta.get("tol", 0.0),
            seed=meta["seed"],
        )
        m.y_scale, m.outputscale = float(meta["y_scale"]), float(meta["outputscale"])
        m.noise, m.constant = float(meta["noise"]), float(meta["constant"])
        m.mean, m.std, m.lengthscale = arrays["mean"], arrays["std"], arrays["lengthscale"]
        m.Z, m.alpha = arrays["Z"], arrays["alpha"]
        m._z2 = np.sum(m.Z**2, axis=1)
        m.input_dim = len(m.mean)
        m._rust = None
        return m


def load_reward_model(path: str | Path) -> RewardModel:
    """A saved reward model of any kind (`RewardModel.load`)."""
    return RewardModel.load(path)


def make_reward_model(task: Task, seed: int = 0) -> RewardModel:
    """The reward model `task.reward.model` names (`mlp[h1, ...]` or `gp`), unfitted, with
    the task's range, epochs (the GP's Adam iterations) and lr (MLP only; see GPReward)."""
    spec = task.reward.model
    cfg = task.reward
    support = cfg.support
    if spec.kind == "gp":
        return GPReward(cfg.range, iterations=cfg.epochs, seed=seed, support=support)
    if spec.kind == "mlp":
        return MLPReward(
            list(spec.hidden), cfg.range, epochs=cfg.epochs, lr=cfg.lr, seed=seed, support=support
        )
    raise ValueError(f"unknown reward model {spec!r}: expected `mlp[h1, h2, ...]` or `gp`")
