"""Why evaluation episodes failed, in words: for each violated spec of a failed episode,
the predicate and the time that decide its robustness (`Task.explain`), as a sentence
for `report.md` ("`open` violated: hinge reached 0.21 at t = 9.3 s, needs ≥ 0.3")."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from ..results import Explanation
from .episode import Episode, signals_of

__all__ = ["failure_records", "failure_section", "sentences"]


def failure_records(
    task: Any, episodes: Sequence[Episode], labels: Sequence[str] | None = None, limit: int = 5
) -> list[dict[str, Any]]:
    """JSON-able records of the first `limit` episodes in which some spec is violated:
    `{"episode": label, "explanations": [<Explanation.to_dict()> of each violated spec]}`.
    `labels` name the episodes (e.g. "seed 3, episode 7"); by default their index."""
    out: list[dict[str, Any]] = []
    for i, ep in enumerate(episodes):
        if len(out) >= limit:
            break
        found = task.explain(signals_of(task, ep))
        violated = [e.to_dict() for e in found.values() if not e.holds]
        if violated:
            out.append({"episode": labels[i] if labels is not None else str(i), "explanations": violated})
    return out


def sentences(record: Mapping[str, Any]) -> list[str]:
    """One sentence per violated spec of a record from `failure_records`."""
    return [Explanation.from_json(d).sentence() for d in record.get("explanations", [])]


def failure_section(records: Sequence[Mapping[str, Any]]) -> list[str]:
    """The report's "Why episodes failed" section (markdown lines); empty without records."""
    if not records:
        return []
    lines = ["## Why evaluation episodes failed", ""]
    for r in records:
        for s in sentences(r):
            lines.append(f"- episode {r.get('episode', '?')}: {s}")
    lines.append("")
    return lines
