"""`learn.overlap`: the training env steps in a worker process while the policy update
runs in this one.

SB3's off-policy loop does one thing at a time: act, step the env, store the transition,
update. On Door both halves are slow (robosuite's Python controller, the TQC update), so
one core waits for the other. Here SB3's loop stays as it is and two pieces change when
the update happens:

- `Overlapped` (a mixin over the algorithm class): while `learn` runs, `train` does not
  update at once; it hands the update to the gate;
- `UpdateGate` (a VecEnv wrapper right above the SubprocVecEnv): the next `step` sends
  the actions to the worker (`step_async`), runs the handed-over update while the worker
  steps, then waits for the worker (`step_wait`).

So update k runs during env step k + 1, on a buffer that holds transition k, and the
action of step k + 1 comes from the policy before update k: one update older, which an
off-policy learner does not mind (its buffer is full of older policies' actions). The
number of updates, their minibatches and everything stored are SB3's; `learn` runs the
last handed-over update before it returns, so a checkpoint, a relabelling or a rollout
between cycles sees every update of the cycle. Measured by benches/env_overlap.py and
docs/algorithm.md (throughput).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

Update = Callable[[], None]


class UpdateGate(VecEnvWrapper):  # type: ignore[misc]
    """Runs the update handed over by `Overlapped.train` while the worker steps.

    An update may ask the env something: HER asks `compute_reward` for its virtual goals.
    The worker cannot answer while it steps (its pipe carries the step's result first), so
    a method in `local` is answered here, in the run's process (HER's learned reward: the
    run's reward model is the workers' own, `training.set_reward_model`), and any other
    call waits for the step to finish first: correct, only without the overlap."""

    def __init__(self, venv: VecEnv, local: dict[str, Callable[..., Any]] | None = None) -> None:
        # Set before VecEnvWrapper's __init__, which already asks the env (`get_attr`).
        #: Set while `Overlapped.learn` runs: only then are updates handed over.
        self.armed = False
        self.local = dict(local or {})
        self._pending: Update | None = None
        self._in_flight = False
        self._result: Any = None
        super().__init__(venv)

    def hand_over(self, update: Update) -> None:
        # SB3's loop steps the env between two updates; should a caller not, the earlier
        # update still runs first, so none is lost or reordered.
        self.run_pending()
        self._pending = update

    def run_pending(self) -> None:
        update, self._pending = self._pending, None
        if update is not None:
            update()

    def drop_pending(self) -> None:
        self._pending = None

    def step_async(self, actions: Any) -> None:
        self.venv.step_async(actions)
        self._in_flight = True

    def step_wait(self) -> Any:
        self.run_pending()  # while the worker steps: the point of the wrapper
        self._finish_step()
        result, self._result = self._result, None
        return result

    def _finish_step(self) -> None:
        if self._in_flight:
            self._result = self.venv.step_wait()
            self._in_flight = False

    def reset(self) -> Any:
        self.run_pending()
        return self.venv.reset()

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any) -> list[Any]:
        if method_name in self.local:
            fn = self.local[method_name]
            return [fn(*args, **kwargs) for _ in self._get_indices(indices)]
        self._finish_step()
        return list(self.venv.env_method(method_name, *args, indices=indices, **kwargs))

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        self._finish_step()
        return list(self.venv.get_attr(attr_name, indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        self._finish_step()
        self.venv.set_attr(attr_name, value, indices)


def gate_of(venv: Any) -> UpdateGate | None:
    """The `UpdateGate` among `venv`'s wrappers, if any."""
    while venv is not None:
        if isinstance(venv, UpdateGate):
            return venv
        venv = getattr(venv, "venv", None)
    return None


class Overlapped:
    """Mixin over an SB3 / SBX off-policy algorithm: its updates during `learn` run while
    the env steps (see the module's doc). Without an `UpdateGate` in its env it is the
    algorithm unchanged."""

    env: Any

    def train(self, gradient_steps: int, batch_size: int) -> None:
        gate = gate_of(self.env)
        parent: Any = super()
        if gate is None or not gate.armed:
            parent.train(gradient_steps=gradient_steps, batch_size=batch_size)
            return
        gate.hand_over(lambda: parent.train(gradient_steps=gradient_steps, batch_size=batch_size))

    def learn(self, *args: Any, **kwargs: Any) -> Any:
        gate = gate_of(self.env)
        parent: Any = super()
        if gate is None:
            return parent.learn(*args, **kwargs)
        gate.armed = True
        try:
            out = parent.learn(*args, **kwargs)
        except BaseException:
            gate.drop_pending()  # an interrupted cycle is redone from its checkpoint
            raise
        finally:
            gate.armed = False
        gate.run_pending()
        return out


@functools.cache
def overlapped(cls: type[Any]) -> type[Any]:
    """`cls` with the `Overlapped` mixin (one class per base, so loading a saved agent
    builds the same class as the run that saved it)."""
    return type(f"Overlapped{cls.__name__}", (Overlapped, cls), {"__module__": __name__})
