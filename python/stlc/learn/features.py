"""What the reward model reads: the raw reward inputs, or the task's signals computed
from them.

The reward inputs x (`task.reward.inputs`, e.g. achieved and desired goal) are what the
environment gives; `LearnedReward` and HER hand them to the reward. A model fitted on raw
goal coordinates from five demonstrations has seen five goals and does not generalise to
a sixth (measured: on held-out Reach goals it ranks a state 1 cm from the goal above one
25 cm away about half the time). The specs' own signals (here d = ‖achieved − desired‖)
are the quantities the demonstrations were ranked by, and they are the same function of
the state for every goal. So, when the signals can be computed from the reward inputs,
the model reads the signals (`features = signals`, the default); `features = inputs`
keeps the raw inputs (the paper's literal setting).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..envs import field_shape

__all__ = ["Featurizer"]


class Featurizer:
    """Maps reward inputs (B, D_in) -> model features (B, D_feat)."""

    def __init__(self, task: Any, mode: str | None = None) -> None:
        self.task = task
        fields = {f.name: f for f in task.env.fields}
        self.inputs = list(task.reward.inputs)
        self.slices: dict[str, tuple[slice, tuple[int, ...]]] = {}
        start = 0
        for name in self.inputs:
            shape = field_shape(fields[name].type)
            size = int(np.prod(shape, dtype=np.int64))
            self.slices[name] = (slice(start, start + size), shape)
            start += size
        self.input_dim = start
        # The task's own mode is resolved by the compiler (`features = signals` only when
        # the inputs hold what the signals read; W0004 otherwise), so it is used as it is.
        # A mode passed here (tests, tools) gets the same check, as an error.
        self.mode = mode or str(task.reward.features)
        if self.mode not in ("signals", "inputs"):
            raise ValueError(f"reward features {self.mode!r}: expected 'signals' or 'inputs'")
        missing = [f for f in task.fields_read if f not in self.inputs]
        if self.mode == "signals" and missing:
            raise ValueError(
                f"the reward model cannot read the signals: reward.inputs has no {', '.join(missing)}"
            )
        self.signals = [s.name for s in task.signals]

    def column_names(self) -> list[str]:
        """One name per feature column, in order: `d`, `to_handle[0]`, … (the signals) or
        `achieved_goal[0]`, … (the raw inputs)."""
        if self.mode == "signals":
            shapes = [(s.name, field_shape(str(s.type))) for s in self.task.signals]
        else:
            shapes = [(n, self.slices[n][1]) for n in self.inputs]
        names: list[str] = []
        for name, shape in shapes:
            size = int(np.prod(shape, dtype=np.int64))
            names += [name] if shape == () else [f"{name}[{i}]" for i in range(size)]
        return names

    def __call__(self, x: Any) -> np.ndarray:
        X = np.asarray(x, dtype=np.float64)
        single = X.ndim == 1
        X = np.atleast_2d(X)
        if X.shape[1] != self.input_dim:
            raise ValueError(
                f"reward input has width {X.shape[1]}, expected {self.input_dim} ({self.inputs})"
            )
        if self.mode == "inputs":
            return X[0] if single else X
        cols = {n: X[:, s].reshape(len(X), *shape) for n, (s, shape) in self.slices.items()}
        sig = self.task.signals_from_obs({n: cols[n] for n in self.task.fields_read})
        out = np.concatenate(
            [np.asarray(sig[n], dtype=np.float64).reshape(len(X), -1) for n in self.signals], axis=1
        )
        return out[0] if single else out


class FeatureModel:
    """A reward model behind a featurizer: `predict(raw inputs)`.

    The built-in models predict through their Rust kernel (`model.kernel`): the task's
    signals and the forward pass in one call, for one environment step (a few µs; the
    numpy featurizer and model took 80–90 µs, about 8 % of a panda-gym step) and for a
    batch (HER's relabelled goals, relabelling the replay buffer) alike, so that a state
    gets the same reward whichever path asks. A model without a kernel (a user's own
    `RewardModel`) goes through the numpy featurizer."""

    def __init__(self, model: Any, featurizer: Featurizer, offset: float = 0.0) -> None:
        self.model = model
        self.featurizer = featurizer
        self.offset = float(offset)
        self.kernel = self._kernel()

    def _kernel(self) -> Any:
        make = getattr(self.model, "kernel", None)
        if make is None:
            return None
        f = self.featurizer
        task = f.task._t if f.mode == "signals" else None
        widths = [(n, s.stop - s.start) for n, (s, _) in f.slices.items()]
        try:
            return make(task, widths)
        except NotImplementedError:  # a RewardModel subclass with no Rust kernel
            return None

    def predict(self, x: Any) -> Any:
        if self.kernel is not None:
            X = np.asarray(x, dtype=np.float64)
            if X.ndim == 1:
                return self.kernel(X) - self.offset
            if X.ndim == 2:
                return self.kernel.predict(np.ascontiguousarray(X)) - self.offset
        return self.model.predict(self.featurizer(x)) - self.offset

    def save(self, path: Any) -> None:
        self.model.save(path)
