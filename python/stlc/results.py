"""What evaluation returns: each spec's robustness by name (`Robustness`), and why it has
that value (`Explanation`, from the Rust explainer: the critical predicate and sample)."""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Comparison", "Explanation", "PathStep", "Robustness", "Side"]


class Robustness(Mapping[str, float]):
    """Each spec's robustness ρ(φ, τ, 0): spec name -> float, in the task's spec order.

    The one shape every evaluation result has: `Task.robustness`, `Monitor.robustness`
    and the wrappers' `info["stl_robustness"]` (a plain dict of the same items).
    `np.asarray(r)` gives the values as an array in spec order, so code written for the
    array `Task.robustness` used to return keeps working.
    """

    __slots__ = ("_names", "_values")

    def __init__(self, names: Sequence[str], values: Sequence[float] | np.ndarray) -> None:
        self._names = tuple(names)
        self._values = tuple(float(v) for v in values)
        if len(self._names) != len(self._values):
            raise ValueError(f"{len(self._names)} spec names but {len(self._values)} values")

    def __getitem__(self, spec: str) -> float:
        try:
            return self._values[self._names.index(spec)]
        except ValueError:
            known = ", ".join(self._names)
            raise KeyError(f"no spec {spec!r}; the specs are {known}") from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        return np.array(self._values, dtype=np.float64 if dtype is None else dtype)

    @property
    def holds(self) -> dict[str, bool]:
        """Whether each spec holds (ρ ≥ 0)."""
        return {n: v >= 0.0 for n, v in zip(self._names, self._values)}

    def __repr__(self) -> str:
        items = ", ".join(f"{n}={v!r}" for n, v in zip(self._names, self._values))
        return f"Robustness({items})"


def _num(v: Any) -> float:
    """A number from the explainer's JSON, where ±∞ are the strings "inf" / "-inf"."""
    return float(v)


@dataclass(frozen=True)
class Side:
    """One side of the critical comparison: its text and its value at the critical sample."""

    text: str
    value: float


@dataclass(frozen=True)
class PathStep:
    """A sub-formula on the way from the spec down to its critical predicate, and the
    sample where its value is the one the formula above it takes."""

    formula: str
    op: str
    sample: int
    time: float | None
    value: float


@dataclass(frozen=True)
class Explanation:
    """Why a spec has its robustness: the predicate and the sample that decide it.

    Min/max robustness is always one operand's value, so following the operand that
    gives it from the spec down ends at one predicate at one sample (`predicate`,
    `sample`, `time`) whose value is the spec's robustness (negated when `negated`).
    For a comparison, `lhs op rhs` with each side's value there: "hinge was 0.21,
    needs >= 0.3". `cause` is "empty_window" when the deciding operator's window holds
    no sample of the trace (its value is then ±∞). `path` lists the sub-formulas from the
    spec down. Sub-formulas print as the compiler optimised them (windows in samples,
    `<` as `<=`, negations pushed inside)."""

    spec: str
    robustness: float
    holds: bool
    cause: str
    predicate: str
    sample: int
    time: float | None
    value: float
    negated: bool
    lhs: Side | None
    op: str | None
    rhs: Side | None
    path: tuple[PathStep, ...]

    @staticmethod
    def from_json(d: Mapping[str, Any]) -> Explanation:
        def side(s: Mapping[str, Any] | None) -> Side | None:
            return None if s is None else Side(s["text"], _num(s["value"]))

        return Explanation(
            spec=d["spec"],
            robustness=_num(d["robustness"]),
            holds=bool(d["holds"]),
            cause=d["cause"],
            predicate=d["predicate"],
            sample=int(d["sample"]),
            time=None if d["time"] is None else _num(d["time"]),
            value=_num(d["value"]),
            negated=bool(d["negated"]),
            lhs=side(d["lhs"]),
            op=d["op"],
            rhs=side(d["rhs"]),
            path=tuple(
                PathStep(
                    p["formula"],
                    p["op"],
                    int(p["sample"]),
                    None if p["time"] is None else _num(p["time"]),
                    _num(p["value"]),
                )
                for p in d["path"]
            ),
        )

    def to_dict(self) -> dict[str, Any]:
        """The JSON document `from_json` reads (the one `stlc eval --explain --format
        json` prints): strict JSON, ±∞ written as the strings "inf" and "-inf"."""
        from dataclasses import asdict

        def clean(v: Any) -> Any:
            if isinstance(v, float) and not np.isfinite(v):
                return "inf" if v > 0 else "-inf"
            if isinstance(v, dict):
                return {k: clean(x) for k, x in v.items()}
            if isinstance(v, (list, tuple)):
                return [clean(x) for x in v]
            return v

        out: dict[str, Any] = clean(asdict(self))
        return out

    def sentence(self) -> str:
        """One line for a person: "`open` violated: hinge reached 0.21 at t = 9.3 s,
        needs >= 0.3"."""
        verdict = "holds" if self.holds else "violated"
        when = f"t = {self.time:.4g} s" if self.time is not None else f"sample {self.sample}"
        if self.cause == "empty_window":
            return (
                f"`{self.spec}` {verdict} by default: `{self.predicate}` has no sample of the trace in its "
                f"window at {when}, so its value is {self.value:g}"
            )
        neg = " (inside a negation)" if self.negated else ""
        if self.lhs is None or self.rhs is None or self.op is None:
            state = "true" if self.value > 0 else "false"
            return f"`{self.spec}` {verdict}: `{self.predicate}` was {state} at {when}{neg}"
        # How the deciding value was picked over time: the best one of a window
        # (eventually, once) or the worst one (always, historically).
        window = next((p.op for p in reversed(self.path[:-1]) if p.op not in ("and", "or", "not")), None)
        up = self.op == ">="
        if window in ("eventually", "once", "until", "since"):
            verb = "reached" if up else "came down to"
        elif window in ("always", "historically"):
            verb = "dropped to" if up else "rose to"
        else:
            verb = "was"
        sym = "≥" if up else "≤"
        rhs = f"{self.rhs.value:.4g}"
        if self.rhs.text != rhs and not _is_number(self.rhs.text):
            rhs = f"{self.rhs.text} = {rhs}"
        value = f"{self.lhs.value:.4g}"
        return f"`{self.spec}` {verdict}: {self.lhs.text} {verb} {value} at {when}, needs {sym} {rhs}{neg}"

    def __str__(self) -> str:
        return self.sentence()


@dataclass(frozen=True)
class Comparison:
    """One comparison of a spec with both of its sides over a trace (`Task.comparisons`):
    `lhs op rhs` as the explainer prints it (constant on the right, `<` as `<=`), and
    each side's value at every sample. `negated`: it stands under an odd number of
    negations, so the spec asks for the opposite."""

    spec: str
    predicate: str
    lhs: str
    op: str
    rhs: str
    negated: bool
    lhs_values: np.ndarray
    rhs_values: np.ndarray

    @staticmethod
    def from_json(d: Mapping[str, Any], spec: str = "") -> Comparison:
        return Comparison(
            spec=str(d.get("spec", spec)),
            predicate=d["predicate"],
            lhs=d["lhs"],
            op=d["op"],
            rhs=d["rhs"],
            negated=bool(d["negated"]),
            lhs_values=np.array([_num(v) for v in d["lhs_values"]], dtype=np.float64),
            rhs_values=np.array([_num(v) for v in d["rhs_values"]], dtype=np.float64),
        )

    @property
    def threshold(self) -> float | None:
        """The right side when it is the same at every sample (a constant), else None."""
        r = self.rhs_values
        if len(r) == 0 or not np.all(r == r[0]):
            return None
        return float(r[0])


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
