"""Reward models for tests whose value is easy to predict."""

from __future__ import annotations

from typing import Any

import numpy as np


class Linear:
    """a·(first feature), with the `predict`/`save` of a fitted reward model."""

    def __init__(self, a: float) -> None:
        self.a = a

    def predict(self, x: Any) -> Any:
        return self.a * np.asarray(x)[..., 0]

    def save(self, path: Any) -> None:
        pass
