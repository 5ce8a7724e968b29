"""Environment adapters: build the environment a task declares, as a Gymnasium env.

>>> import stlc, stlc.envs
>>> task = stlc.load("tasks/door.task")
>>> env = stlc.envs.make(task, seed=0)       # robosuite Door, Panda, OSC_POSE, TimeLimit(500)
>>> obs, info = env.reset(seed=0)
>>> env.fields()["hinge_qpos"]               # the task's observation fields of the last step

`make` looks the task's environment kind (`task.env.kind`) up in a registry of adapters.
An adapter knows how to build the raw environment from its id and options and how to read
the schema's observation fields (`task.env.fields`) from one raw observation: a field's
source is an observation key, a slice of one, or derived by the adapter. The env `make`
returns is a `TaskEnv`: the policy sees the environment's own observations (robosuite's
flattened to float32); `TaskEnv.fields()` gives the fields the task's signals read.

A new environment kind is one adapter (a subclass of `Adapter`, registered with
`register`) plus one schema in `compiler/src/envs.rs`; see docs/envs.md.
"""

from __future__ import annotations

import abc
import importlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, ClassVar, Protocol, Union

import gymnasium as gym
import numpy as np

__all__ = [
    "Adapter",
    "AdapterFactory",
    "SuccessThreshold",
    "TaskEnv",
    "adapter",
    "field_shape",
    "find_task_env",
    "kinds",
    "make",
    "register",
]


class FieldLike(Protocol):
    """One observation field of a schema (`stlc.task.ObsField`)."""

    @property
    def name(self) -> str: ...
    @property
    def type(self) -> str: ...
    @property
    def source_key(self) -> str | None: ...
    @property
    def source_start(self) -> int | None: ...
    @property
    def source_len(self) -> int | None: ...
    @property
    def derived(self) -> bool: ...


class EnvSpecLike(Protocol):
    """A task's resolved environment (`stlc.task.EnvSpec`, `task.env`)."""

    @property
    def kind(self) -> str: ...
    @property
    def id(self) -> str: ...
    @property
    def options(self) -> Mapping[str, Any]: ...
    @property
    def sample_period(self) -> float | None: ...
    @property
    def episode_steps(self) -> int: ...
    @property
    def goal_env(self) -> bool: ...
    @property
    def action_kind(self) -> str: ...
    @property
    def action_size(self) -> int: ...
    @property
    def fields(self) -> Sequence[FieldLike]: ...


Getter = Callable[[Any], Any]


@dataclass(frozen=True)
class SuccessThreshold:
    """An environment's own success criterion when it is a threshold on a quantity of
    the observation fields: `quantity op threshold` (panda-gym: ‖achieved_goal −
    desired_goal‖ < distance_threshold). `of(fields)` computes the quantity at every
    sample of an episode's fields ((T,) or (T, k) arrays). For figures that show how far
    the specs' thresholds are from the environment's."""

    quantity: str
    op: str
    threshold: float
    # Where the number comes from (`distance_threshold`), for captions.
    source: str
    of: Callable[[Mapping[str, np.ndarray]], np.ndarray]


def field_shape(type_: str) -> tuple[int, ...]:
    """The numpy shape of one sample of a field type: `scalar`/`bool` -> (), `vecN` -> (N,)."""
    if type_ in ("scalar", "bool"):
        return ()
    if type_.startswith("vec") and type_[3:].isdigit():
        return (int(type_[3:]),)
    raise ValueError(f"unknown field type `{type_}`")


def field_dtype(type_: str) -> type[np.generic]:
    return np.bool_ if type_ == "bool" else np.float64


class Adapter(abc.ABC):
    """How to build one kind of environment and read a task's observation fields from it.

    Subclasses set `kind` and `defaults` (the option defaults of the schema in
    compiler/src/envs.rs; `task.env.options` holds only the options the task sets), and
    implement `build`. Fields whose source is a key or a slice are read by `getter`
    from the mapping `raw_observation` returns; derived fields need `derived_getter`.
    """

    kind: ClassVar[str] = ""
    defaults: ClassVar[Mapping[str, Any]] = {}

    def __init__(self, spec: EnvSpecLike) -> None:
        if self.kind and spec.kind != self.kind:
            raise ValueError(f"{type(self).__name__} builds `{self.kind}` environments, not `{spec.kind}`")
        self.spec = spec
        self.options: dict[str, Any] = {**self.defaults, **dict(spec.options)}

    @abc.abstractmethod
    def build(self, seed: int | None = None, render: bool = False) -> gym.Env[Any, Any]:
        """The environment the policy sees, episode time limit included.

        Every step's `info` has `is_success` (the environment's own criterion); the end of
        an episode by time limit is `truncated`, never `terminated`."""

    def raw_observation(self, env: gym.Env[Any, Any], obs: Any) -> Any:
        """What the fields are read from, after `reset` or `step` returned `obs`."""
        return obs

    def success_threshold(self, env: gym.Env[Any, Any]) -> SuccessThreshold | None:
        """The environment's success criterion as a threshold (see `SuccessThreshold`),
        read from the built `env`, when it is one; None when it is not (a goal tile, a
        robosuite `_check_success`, whose constants robosuite does not expose)."""
        return None

    def derived_getter(self, name: str) -> Getter:
        """A function of the raw observation computing the derived field `name`."""
        raise KeyError(f"{type(self).__name__} has no derived field `{name}`")

    def field(self, name: str) -> FieldLike:
        for f in self.spec.fields:
            if f.name == name:
                return f
        raise KeyError(f"environment `{self.spec.id}` has no observation field `{name}`")

    def getter(self, name: str) -> Getter:
        """A function of the raw observation returning field `name`, shaped like its type."""
        f = self.field(name)
        shape = field_shape(f.type)
        if f.derived:
            return self.derived_getter(name)
        key = f.source_key
        if key is None:
            raise ValueError(f"field `{name}` has no source")
        if f.source_start is not None:
            start = f.source_start
            stop = start + (f.source_len if f.source_len is not None else 1)
            if shape == ():
                return lambda raw: raw[key][start]
            return lambda raw: raw[key][start:stop]
        if shape == ():
            # robosuite unwraps one-element sensors to scalars; accept (1,) as well.
            return lambda raw: np.reshape(raw[key], ())
        return lambda raw: raw[key]

    def fields(self, raw: Any, names: Iterable[str] | None = None) -> dict[str, np.ndarray]:
        """The fields `names` (all the schema's by default) of one raw observation."""
        out: dict[str, np.ndarray] = {}
        for name in names if names is not None else (f.name for f in self.spec.fields):
            f = self.field(name)
            value = np.asarray(self.getter(name)(raw), dtype=field_dtype(f.type))
            shape = field_shape(f.type)
            if value.shape != shape:
                raise ValueError(
                    f"`{self.spec.id}` field `{name}` ({f.type}) has shape {value.shape}, expected {shape}"
                )
            out[name] = value
        return out


AdapterFactory = Callable[[EnvSpecLike], Adapter]

_REGISTRY: dict[str, AdapterFactory] = {}


def register(kind: str, factory: AdapterFactory | str, *, replace: bool = False) -> None:
    """Register the adapter for an environment kind (`env KIND "Id" {...}` in a task).

    `factory` maps a task's `env` to an `Adapter`: usually the Adapter subclass itself,
    or "module:Class", imported on first use (so `import stlc.envs` stays light)."""
    if kind in _REGISTRY and not replace:
        raise ValueError(f"environment kind `{kind}` is already registered (pass replace=True)")
    if isinstance(factory, str):
        _REGISTRY[kind] = _lazy(factory)
    elif callable(factory):
        _REGISTRY[kind] = factory
    else:
        raise TypeError(f"factory must be callable or 'module:Class', got {type(factory).__name__}")


def _lazy(path: str) -> AdapterFactory:
    module, _, name = path.partition(":")

    def factory(spec: EnvSpecLike) -> Adapter:
        cls: AdapterFactory = getattr(importlib.import_module(module), name)
        return cls(spec)

    return factory


def kinds() -> list[str]:
    """The registered environment kinds."""
    return sorted(_REGISTRY)


TaskOrSpec = Union[str, Path, Any]


def _spec_and_task(task: TaskOrSpec) -> tuple[EnvSpecLike, Any]:
    if isinstance(task, (str, Path)):
        import stlc

        task = stlc.load(task)
    t: Any = task
    if hasattr(t, "env") and hasattr(t.env, "fields"):
        return t.env, t
    if hasattr(t, "kind") and hasattr(t, "fields"):
        return t, None
    raise TypeError(f"expected a stlc.Task, a task's env or a path, got {type(task).__name__}")


def adapter(task: TaskOrSpec) -> Adapter:
    """The adapter for a task (or a task's `env`, or a task file)."""
    spec, _ = _spec_and_task(task)
    try:
        factory = _REGISTRY[spec.kind]
    except KeyError:
        raise KeyError(
            f"no adapter for environment kind `{spec.kind}` (registered: {', '.join(kinds())})"
        ) from None
    return factory(spec)


def make(task: TaskOrSpec, seed: int | None = None, render: bool = False) -> TaskEnv:
    """Build the environment a task declares, as a Gymnasium env (a `TaskEnv`).

    `task` is a `stlc.Task`, a path to a task file, or a task's `env`. `seed` seeds the
    environment at construction (pass `seed=` to `reset` too, as usual); `render=True`
    builds it with `render_mode="rgb_array"` (off-screen, no display needed)."""
    spec, t = _spec_and_task(task)
    try:
        a = adapter(spec)
        return TaskEnv(a.build(seed=seed, render=render), a, t)
    except ModuleNotFoundError as e:
        from .._extras import install_hint

        raise ModuleNotFoundError(
            f"`{spec.kind}` environments need the Python module `{e.name}`; {install_hint(e.name)}",
            name=e.name,
        ) from e


class Shared:
    """A constructor argument Gymnasium's env spec keeps by reference when it deep-copies
    the spec (a `stlc.Task` is immutable, and cannot be copied or pickled)."""

    __slots__ = ("value",)

    def __init__(self, value: Any) -> None:
        self.value = value

    def __deepcopy__(self, memo: dict[int, Any]) -> Shared:
        return self


def unshare(value: Any) -> Any:
    return value.value if isinstance(value, Shared) else value


class TaskEnv(gym.Wrapper[Any, Any, Any, Any], gym.utils.RecordConstructorArgs):
    """The outermost layer of `make`: observations, actions and rewards are the
    environment's own; `fields()` reads the task's observation fields of the last
    `reset`/`step`. For goal environments, `compute_reward` is the environment's."""

    def __init__(self, env: gym.Env[Any, Any], adapter: Adapter, task: Any = None) -> None:
        adapter, task = unshare(adapter), unshare(task)
        gym.utils.RecordConstructorArgs.__init__(
            self, adapter=Shared(adapter), task=Shared(task), _disable_deepcopy=True
        )
        gym.Wrapper.__init__(self, env)
        self.adapter = adapter
        self.env_spec = adapter.spec
        self.task = task
        self.raw: Any = None

    @property
    def sample_period(self) -> float | None:
        return self.env_spec.sample_period

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        self.raw = self.adapter.raw_observation(self.env, obs)
        return obs, info

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.raw = self.adapter.raw_observation(self.env, obs)
        return obs, reward, terminated, truncated, info

    def fields(self, names: Iterable[str] | None = None) -> dict[str, np.ndarray]:
        """The observation fields (all the schema's, or `names`) of the last reset/step."""
        if self.raw is None:
            raise RuntimeError("call reset() first")
        return self.adapter.fields(self.raw, names)

    def getter(self, name: str) -> Callable[[], Any]:
        """A zero-argument function reading field `name` of the last reset/step (fast path)."""
        g = self.adapter.getter(name)
        return lambda: g(self.raw)

    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any) -> Any:
        if not self.env_spec.goal_env:
            raise AttributeError(f"`{self.env_spec.id}` is not a goal environment")
        return self.env.unwrapped.compute_reward(achieved_goal, desired_goal, info)  # type: ignore[attr-defined]


def find_task_env(env: gym.Env[Any, Any]) -> TaskEnv:
    """The `TaskEnv` inside a stack of wrappers."""
    e: Any = env
    while e is not None:
        if isinstance(e, TaskEnv):
            return e
        e = getattr(e, "env", None)
    raise ValueError("this env was not built by stlc.envs.make (no TaskEnv in its wrappers)")


register("robosuite", "stlc.envs.robosuite_env:RobosuiteAdapter")
register("panda_gym", "stlc.envs.panda_gym_env:PandaGymAdapter")
register("gymnasium", "stlc.envs.gymnasium_env:FrozenLakeAdapter")
