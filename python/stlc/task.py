"""Tasks: a checked `.task` file with its specs compiled, its settings as typed objects."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Union

import numpy as np
import numpy.typing as npt

from . import _checks, _stlc
from .results import Comparison, Explanation, Robustness

ArrayLike = Union[npt.ArrayLike, np.ndarray]
Trace = Mapping[str, ArrayLike]


@dataclass(frozen=True)
class ObsField:
    """One observation field of the environment schema."""

    name: str
    type: str
    source_key: str | None
    source_start: int | None
    source_len: int | None
    derived: bool


@dataclass(frozen=True)
class EnvSpec:
    kind: str
    id: str
    options: dict[str, Any]
    sample_period: float | None
    episode_steps: int
    goal_env: bool
    terminates_on_success: bool
    success: str
    action_kind: str
    action_size: int
    fields: tuple[ObsField, ...]

    def field(self, name: str) -> ObsField:
        for f in self.fields:
            if f.name == name:
                return f
        raise KeyError(f"environment `{self.id}` has no observation field `{name}`")


@dataclass(frozen=True)
class Signal:
    name: str
    type: str
    binding: str


@dataclass(frozen=True)
class Spec:
    name: str
    source: str
    formula: str
    scale: float
    scale_inferred: bool


@dataclass(frozen=True, eq=False)
class _Setting:
    """A setting with structure, as the compiler hands it over (a JSON object, never
    source text to parse back). It prints, and compares equal to, the way it is written in
    a task file, so `task.learn.frontier == "merge(mean)"` reads naturally."""

    def __eq__(self, other: object) -> bool:
        if isinstance(other, str):
            return str(self).replace(" ", "") == other.replace(" ", "")
        if type(other) is type(self):
            return self.__dict__ == other.__dict__
        return NotImplemented

    def __hash__(self) -> int:
        return hash(str(self))


@dataclass(frozen=True, eq=False)
class RewardModelSpec(_Setting):
    """`reward.model`: `kind` is "mlp" (with its `hidden` layer sizes) or "gp"."""

    kind: str
    hidden: tuple[int, ...] = ()

    def __str__(self) -> str:
        return f"mlp[{', '.join(map(str, self.hidden))}]" if self.kind == "mlp" else self.kind


@dataclass(frozen=True, eq=False)
class DemoSource(_Setting):
    """`demos.source`: `kind` is "expert", "scripted" or "file" (with its resolved `path`)."""

    kind: str
    path: str | None = None

    def __str__(self) -> str:
        return f'file("{self.path}")' if self.kind == "file" else self.kind


@dataclass(frozen=True, eq=False)
class FrontierUpdate(_Setting):
    """`learn.frontier`: `kind` is "replace", "naive_merge" or "merge" (with its `statistic`,
    "min", "max" or "mean")."""

    kind: str
    statistic: str | None = None

    def __str__(self) -> str:
        return f"merge({self.statistic})" if self.kind == "merge" else self.kind


@dataclass(frozen=True, eq=False)
class RewardSource(_Setting):
    """`reward.source`: `kind` is "learned" (AL-STL), "constant" (an uninformed reward, an
    ablation) or "env" (the environment's own `reward`, "dense" or "sparse": the RL
    baseline)."""

    kind: str
    reward: str | None = None

    def __str__(self) -> str:
        return f"env_{self.reward}" if self.kind == "env" else self.kind


def _setting(cls: type[Any], doc: Mapping[str, Any]) -> Any:
    fields = {k: (tuple(v) if isinstance(v, list) else v) for k, v in doc.items()}
    return cls(**fields)


@dataclass(frozen=True)
class DemosConfig:
    source: DemoSource
    count: int
    successful: int
    expert_steps: int
    seed: int
    # Where the demonstration set is stored (`demos.path`, the file of `source = file(...)`,
    # or `demos/<task name>.npz`): absolute when the task came from a file or a base_dir.
    path: str


@dataclass(frozen=True)
class RewardConfig:
    model: RewardModelSpec
    range: float
    inputs: tuple[str, ...]
    samples: int
    sigma: float
    epochs: int
    lr: float
    # How the learned state reward enters RL: "state", "offset" or "potential".
    form: str
    # What the reward model reads: "signals" or "inputs".
    features: str
    # What advances an inferred reward where fitness is flat: "time" or "features".
    progress: str = "time"
    # When a cycle fits a new reward model: "changed" (only when its data changed) or "every_cycle".
    refit: str = "changed"
    # The reward outside the feature values the model was fitted on: "off" or "box".
    support: str = "off"
    # The reward the policy is trained on (AL-STL's learned one unless a baseline says so).
    source: RewardSource = RewardSource("learned")


@dataclass(frozen=True)
class LearnConfig:
    algo: str
    her: bool
    timesteps: int
    cycles: int
    net: tuple[int, ...]
    lr: float
    gamma: float
    learning_starts: int
    batch: int
    tau: float
    replay_size: int
    n_steps: int
    ent_coef: float
    pga_lambda: float
    pga_bonus: float
    frontier: FrontierUpdate
    frontier_size: int
    candidate_size: int
    delta: float
    normalize: str
    tolerance: float
    convergence: float
    normalize_obs: bool
    normalize_reward: bool
    seed: int
    # "sb3" or "sbx": the library that runs SAC / TQC.
    backend: str
    threads: int
    # torch's device for the policy: "cpu", "cuda" or "auto".
    device: str
    # Training envs stepped together (worker processes when > 1, FrozenLake excepted).
    n_envs: int
    # "off", "prefill" or "symmetric": demonstrations in the replay buffer.
    demo_buffer: str
    # "last" or "best": the policy the final evaluation scores (alstl.py, `_final_policy`).
    final_policy: str
    curve_every: int
    curve_episodes: int
    eval_episodes: int
    eval_seeds: tuple[int, ...]
    bc_epochs: int = 200
    # Behaviour cloning of the actor (SBX's SAC / TQC): pre-fit gradient steps, the
    # weight of the term in the actor's loss, and whether that term is Q-filtered.
    bc_pretrain: int = 0
    bc_weight: float = 0.0
    bc_filter: bool = False
    bc_warmup: int = 0
    # "off" or "layer": LayerNorm in the hidden layers of SBX's SAC / TQC critics.
    critic_norm: str = "off"
    # Step the training env in a worker while the off-policy update runs (learn/overlap.py).
    overlap: bool = False


def _columns(
    signals: Trace, what: str = "signal", arg: str = "trace"
) -> tuple[list[str], list[np.ndarray], list[bool]]:
    from . import _columns as columns

    return columns(signals, what, arg)


def _times(times: ArrayLike | None) -> np.ndarray | None:
    """Timestamps as a contiguous float64 (N,) array; the checks that need the trace
    (length, finite, strictly increasing) are made in Rust, naming `times`."""
    if times is None:
        return None
    a = _checks.float_array("times", times)
    if a.ndim != 1:
        raise ValueError(f"times has shape {a.shape}; expected (N,), one time per sample")
    return a


class Monitor:
    """Online monitor over a task's specs (or a `Formula`'s, one spec named `formula`):
    `push` one sample, `push_many` a chunk.

    A spec's robustness at time t is final once sample t + H has arrived, H its delay
    (`delays`); past-time specs are exact at once. `verdicts()` returns the newly final
    values, `current()` the values for the trace so far, `finish()` closes the trace
    (a push after it is a `ValueError`: start a new monitor for a new trace).
    """

    def __init__(self, task: Any) -> None:
        # `task`: a Task or a Formula (both have `_t` and `signals`).
        self._m = task._t.monitor()
        self._inputs = task._t.input_names()
        self._specs = task._t.spec_names()
        # Declared types of the signals the specs read: a sample's width comes from the
        # declaration, not from the components the specs happen to use.
        declared = {s.name: s.type for s in task.signals}
        self._types = {
            name.partition("[")[0]: declared.get(name.partition("[")[0], "scalar") for name in self._inputs
        }
        self._all_bool = bool(self._inputs) and all(t == "bool" for t in self._types.values())
        # The fast path goes straight to Rust: `push_floats(x, y, ...)`, one float per
        # input in `inputs` order.
        self.push_floats: Callable[..., None] = self._m.push_floats

    @property
    def inputs(self) -> list[str]:
        """Input columns, in the order `push_values` expects (vector components as `v[i]`)."""
        return list(self._inputs)

    def _widths(self) -> dict[str, int]:
        """Each signal's width: 0 for scalars and booleans, k for a `veck`."""
        return {base: int(t[3:]) if t.startswith("vec") else 0 for base, t in self._types.items()}

    def _value(self, name: str, v: Any, width: int, chunk: bool) -> np.ndarray:
        ty = self._types[name]
        a, is_bool = _checks.array(f"signal `{name}`", v)
        if is_bool and ty != "bool":
            raise TypeError(f"signal `{name}` is declared `{ty}`, but a bool was given: pass numbers")
        a = a.astype(np.float64)
        want: tuple[int, ...] = () if width == 0 else (width,)
        if chunk:
            if a.ndim != len(want) + 1 or a.shape[1:] != want:
                shape = "(k,)" if width == 0 else f"(k, {width})"
                raise ValueError(
                    f"signal `{name}` has shape {a.shape}, but it is declared `{ty}`: expected {shape}"
                )
        elif a.shape != want and not (width == 0 and a.shape == (1,)):
            expected = want or "a number"
            raise ValueError(
                f"signal `{name}` has shape {a.shape}, but it is declared `{ty}`: expected {expected}"
            )
        if ty == "bool" and not is_bool:
            bad = ~np.isnan(a) & (a != 0.0) & (a != 1.0)
            if bad.any():
                raise ValueError(
                    f"signal `{name}` is declared `bool`: expected True/False or 0/1, got {a[bad][0]}"
                )
        return a

    def push(self, sample: Mapping[str, Any]) -> None:
        """One sample: signal name -> value (a float, or a length-k array for a vector)."""
        if not isinstance(sample, Mapping):
            raise TypeError(f"sample must be a dict of signal name -> value, got {type(sample).__name__}")
        widths = self._widths()
        values = {}
        for base, width in widths.items():
            if base not in sample:
                raise ValueError(f"signal `{base}` is missing from the sample")
            values[base] = self._value(base, sample[base], width, chunk=False).reshape(-1)
        # A buffer per call: a shared one would mix two threads' samples.
        buf = np.empty(len(self._inputs))
        for i, name in enumerate(self._inputs):
            base, _, comp = name.partition("[")
            buf[i] = values[base][int(comp[:-1]) if comp else 0]
        self._m.push(buf)

    def push_values(self, values: ArrayLike) -> None:
        """One sample as numbers in `inputs` order."""
        # Called once per environment step: a float64 array of the right shape (what the
        # wrappers pass) goes straight through; anything else gets the full checks.
        if isinstance(values, np.ndarray) and type(values) is np.ndarray:
            if (
                values.dtype == np.float64
                and values.flags.c_contiguous
                and values.shape == (len(self._inputs),)
            ):
                self._m.push(values)
                return
        a = _checks.float_array("values", values, allow_bool=self._all_bool)
        if a.shape != (len(self._inputs),):
            raise ValueError(
                f"values has shape {a.shape}; expected ({len(self._inputs)},), one per input {self._inputs}"
            )
        self._m.push(a)

    def push_many(self, chunk: Mapping[str, ArrayLike]) -> None:
        """A chunk of samples: signal name -> (k,) or (k, width) array."""
        if not isinstance(chunk, Mapping):
            raise TypeError(f"chunk must be a dict of signal name -> array, got {type(chunk).__name__}")
        widths = self._widths()
        if not widths:
            raise ValueError("this task's specs read no signal")
        arrays = {}
        for base, width in widths.items():
            if base not in chunk:
                raise ValueError(f"signal `{base}` is missing from the chunk")
            arrays[base] = self._value(base, chunk[base], width, chunk=True)
        lengths = {b: len(a) for b, a in arrays.items()}
        if len(set(lengths.values())) > 1:
            raise ValueError(f"the signals of a chunk must have the same length, got {lengths}")
        rows = []
        for name in self._inputs:
            base, _, comp = name.partition("[")
            a = arrays[base]
            rows.append(a[:, int(comp[:-1])] if comp else a)
        self._m.push_many(np.ascontiguousarray(np.stack(rows)))

    def push_many_values(self, chunk: np.ndarray) -> None:
        """A chunk as an (inputs, k) float64 array (the fast path)."""
        a = _checks.float_array("chunk", chunk, allow_bool=self._all_bool)
        if a.ndim != 2 or a.shape[0] != len(self._inputs):
            raise ValueError(
                f"chunk has shape {a.shape}; expected ({len(self._inputs)}, k), one row per input"
            )
        self._m.push_many(a)

    def verdicts(self) -> dict[str, np.ndarray]:
        return dict(zip(self._specs, self._m.verdicts()))

    def current(self) -> dict[str, np.ndarray]:
        return dict(zip(self._specs, self._m.current()))

    def finish(self) -> None:
        """Closes the trace: every value is final; a later push is a `ValueError`."""
        self._m.finish()

    @property
    def finished(self) -> bool:
        """Whether `finish()` closed the trace."""
        return bool(self._m.is_finished())

    def delays(self) -> dict[str, int | None]:
        return dict(zip(self._specs, self._m.delays()))

    def robustness(self) -> Robustness:
        """ρ(φ, τ, 0) of every spec for the trace so far (windows clipped at its end, as
        offline; final once `finish()` was called or the delay has passed). A `ValueError`
        once the monitor has forgotten time 0 (long streams keep only what later values
        need): read `verdicts()` as they come then."""
        if self._m.offset() > 0:
            raise ValueError(
                f"the monitor no longer holds time 0 (it keeps the last samples only, from "
                f"{self._m.offset()} on); read its verdicts() as they come instead"
            )
        values = []
        for name, v in zip(self._specs, self._m.current()):
            if len(v) == 0:
                raise ValueError(f"no sample yet: push one before asking for the robustness of `{name}`")
            values.append(float(v[0]))
        return Robustness(self._specs, values)

    def __len__(self) -> int:
        return len(self._m)


class Task:
    """A checked task. Build one with `stlc.load(path)` or `stlc.compile(source)`."""

    def __init__(self, inner: Any, origin: tuple[Any, ...] = ()) -> None:
        self._t = inner
        # How to rebuild it (pickling, e.g. for SB3's SubprocVecEnv).
        self._origin = origin
        d = json.loads(inner.describe())
        self._doc = d
        self.name: str = d["name"]
        e = d["env"]
        self.env = EnvSpec(
            kind=e["kind"],
            id=e["id"],
            options=dict(e["options"]),
            sample_period=e["sample_period"],
            episode_steps=e["episode_steps"],
            goal_env=e["goal_env"],
            terminates_on_success=e["terminates_on_success"],
            success=e["success"],
            action_kind=e["action"]["type"],
            action_size=e["action"]["size"],
            fields=tuple(
                ObsField(
                    name=f["name"],
                    type=f["type"],
                    source_key=f["source"].get("key") if isinstance(f["source"], dict) else None,
                    source_start=f["source"].get("start") if isinstance(f["source"], dict) else None,
                    source_len=f["source"].get("len") if isinstance(f["source"], dict) else None,
                    derived=f["source"] == "derived",
                )
                for f in e["fields"]
            ),
        )
        self.signals = tuple(Signal(s["name"], s["type"], s["binding"]) for s in d["signals"])
        self.specs = tuple(
            Spec(s["name"], s["source"], s["formula"], s["scale"], s["scale_inferred"]) for s in d["specs"]
        )
        dm = d["demos"]
        self.demos = DemosConfig(
            _setting(DemoSource, dm["source"]),
            dm["count"],
            dm["successful"],
            dm["expert_steps"],
            dm["seed"],
            dm["path"],
        )
        r = d["reward"]
        self.reward = RewardConfig(
            _setting(RewardModelSpec, r["model"]),
            r["range"],
            tuple(r["inputs"]),
            r["samples"],
            r["sigma"],
            r["epochs"],
            r["lr"],
            r["form"],
            r["features"],
            progress=r["progress"],
            refit=r["refit"],
            support=r["support"],
            source=_setting(RewardSource, r["source"]),
        )
        lr = dict(d["learn"])
        lr["net"] = tuple(lr["net"])
        lr["eval_seeds"] = tuple(lr["eval_seeds"])
        lr["frontier"] = _setting(FrontierUpdate, lr["frontier"])
        self.learn = LearnConfig(**lr)

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        if not self._origin:
            raise TypeError("this Task cannot be pickled: build it with stlc.load or stlc.compile")
        return (_rebuild, self._origin)

    def __repr__(self) -> str:
        specs = ", ".join(s.name for s in self.specs)
        return f"<stlc.Task {self.name}: {self.env.kind} {self.env.id!r}, specs {specs}>"

    @property
    def spec_names(self) -> list[str]:
        return [s.name for s in self.specs]

    def to_dict(self) -> dict[str, Any]:
        """The resolved task (what `stlc show --format json` prints)."""
        return json.loads(json.dumps(self._doc))

    def ir(self) -> str:
        """The optimised program of the specs (`stlc check --emit ir`)."""
        return str(self._t.ir())

    def robustness(
        self, trace: Trace, normalized: bool = False, times: ArrayLike | None = None
    ) -> Robustness:
        """ρ(φ, τ, 0) of every spec: spec name -> float in `spec_names` order (`np.asarray`
        of it is the array of values); normalised into [−Δ, Δ] with `normalized=True`.
        `trace` maps each signal the specs read to its samples; `times` (optional) gives
        their timestamps in seconds for irregular sampling (see `Formula`; a window of k
        samples is k times the environment's sample period, or k seconds without one)."""
        norm = _checks.flag("normalized", normalized)
        raw = self._t.robustness(*_columns(trace), _times(times))
        return Robustness(self.spec_names, self._t.normalize(raw) if norm else raw)

    def explain(self, trace: Trace, times: ArrayLike | None = None) -> dict[str, Explanation]:
        """For each spec, the predicate and the sample that decide its robustness (see
        `Explanation`): spec name -> Explanation, in `spec_names` order."""
        docs = json.loads(self._t.explain(*_columns(trace), _times(times)))
        return {d["spec"]: Explanation.from_json(d) for d in docs}

    def comparisons(self, trace: Trace) -> dict[str, list[Comparison]]:
        """Every comparison of every spec with both of its sides over the trace (see
        `Comparison`): spec name -> its comparisons, in `spec_names` order. What a trace
        is measured against: `d <= 0.2` gives d(t) and the threshold 0.2."""
        docs = json.loads(self._t.comparisons(*_columns(trace)))
        return {d["spec"]: [Comparison.from_json(c, d["spec"]) for c in d["comparisons"]] for d in docs}

    def normalize(self, raw: ArrayLike) -> np.ndarray:
        """Each spec's normalised robustness, from raw values (one per spec)."""
        a = _checks.float_array("raw", np.asarray(raw) if isinstance(raw, Robustness) else raw)
        if a.ndim != 1:
            raise ValueError(f"raw has shape {a.shape}; expected ({len(self.specs)},), one value per spec")
        return self._t.normalize(a)

    def robustness_signal(self, trace: Trace, spec: str, times: ArrayLike | None = None) -> np.ndarray:
        """The whole robustness signal of one spec (`times` as for `robustness`)."""
        _checks.string("spec", spec)
        return self._t.robustness_signal(*_columns(trace), spec, _times(times))

    def prefix_robustness(self, trace: Trace) -> np.ndarray:
        """p_t = ρ(φ, τ[0..=t], 0): shape (specs, T)."""
        return self._t.prefix_robustness(*_columns(trace))

    def signals_from_obs(self, fields: Mapping[str, ArrayLike]) -> dict[str, np.ndarray]:
        """The task's signals over T samples from observation fields ((T,) or (T, k) arrays)."""
        names, arrays, kinds = _columns(fields, "observation field", "fields")
        return dict(self._t.signals_from_obs(names, arrays, kinds))

    @property
    def fields_read(self) -> list[str]:
        """The observation fields the signal bindings read."""
        return list(self._t.fields_read())

    def monitor(self) -> Monitor:
        return Monitor(self)


OverrideValue = Union[str, bool, int, float, Sequence[Union[int, float]]]
Overrides = Union[Mapping[str, OverrideValue], Sequence[str]]


def _value_text(key: str, value: Any) -> str:
    """An override value as task-language text: strings as they are (`"merge(min)"`,
    `'"dense"'`), booleans as `true`/`false`, numbers as literals, lists as `[a, b]`."""
    if isinstance(value, str):
        return value
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_value_text(key, v) for v in value) + "]"
    raise TypeError(
        f"override `{key}`: the value must be task-language text (a str), a bool, an int or a float, "
        f"got {type(value).__name__}"
    )


def _override_list(overrides: Overrides | None) -> tuple[str, ...]:
    """`block.key=value` strings from a mapping (`{"learn.timesteps": 10000}`) or a sequence
    (`["learn.timesteps=10000"]`)."""
    if overrides is None:
        return ()
    if isinstance(overrides, Mapping):
        out = []
        for k, v in overrides.items():
            if not isinstance(k, str):
                raise TypeError(f"override keys must be strings such as 'learn.timesteps', got {k!r}")
            out.append(_checks.string("overrides", f"{k}={_value_text(k, v)}"))
        return tuple(out)
    if isinstance(overrides, (str, bytes)):
        raise TypeError("overrides must be a mapping or a sequence of 'block.key=value' strings, not a str")
    if not isinstance(overrides, Sequence):
        kind = type(overrides).__name__
        raise TypeError(f"overrides must be a mapping or a sequence of 'block.key=value' strings, got {kind}")
    for o in overrides:
        if not isinstance(o, str):
            raise TypeError(f"each override must be a 'block.key=value' string, got {o!r}")
        _checks.string("overrides", o)
    return tuple(overrides)


def load(path: str | Path, overrides: Overrides | None = None) -> Task:
    """Reads and checks a `.task` file. Raises `FileNotFoundError` with the path, and
    `CompileError` (a `ValueError`) carrying the diagnostics when it does not check.

    `overrides` replace settings of the `demos`, `reward` and `learn` blocks and the env
    options, checked exactly as if written in the file (the CLI's `--set`): a mapping
    `{"learn.timesteps": 10000, "learn.frontier": "merge(min)"}` or a sequence
    `["learn.timesteps=10000"]`. String values are task-language text, so a string
    setting keeps its quotes: `{"env.reward_type": '"dense"'}`."""
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or a Path, got {type(path).__name__}")
    try:
        os.fsencode(path)
    except UnicodeEncodeError as e:
        # Undecodable bytes of a real file name arrive as surrogate escapes and encode
        # back; a lone surrogate such as "\ud800" names no file.
        raise ValueError(f"path is not a valid file name: {e.reason} at index {e.start}") from None
    items = _override_list(overrides)
    inner = _stlc._load(Path(path), list(items) if items else None)
    return Task(inner, ("load", str(path), items))


def compile(
    source: str,
    name: str = "<string>",
    base_dir: str | Path | None = None,
    overrides: Overrides | None = None,
) -> Task:
    """Checks a task given as text. `base_dir` resolves relative paths (demo files);
    `overrides` as for `load`."""
    _checks.string("source", source)
    _checks.string("name", name)
    if base_dir is not None and not isinstance(base_dir, (str, os.PathLike)):
        raise TypeError(f"base_dir must be a str, a Path or None, got {type(base_dir).__name__}")
    base = None if base_dir is None else str(base_dir)
    items = _override_list(overrides)
    inner = _stlc._compile(source, name, None if base is None else Path(base), list(items) if items else None)
    return Task(inner, ("compile", source, name, base, items))


def _rebuild(how: str, *args: Any) -> Task:
    if how == "load":
        return load(args[0], args[1] if len(args) > 1 else None)
    return compile(*args)
