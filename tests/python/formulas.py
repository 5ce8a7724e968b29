"""Random STL formulas in the syntax both stlc and RTAMT accept."""

from __future__ import annotations

import random

SIGNALS = ("x", "y")


def interval(rng: random.Random) -> str:
    r = rng.random()
    if r < 0.35:
        return ""
    a = rng.randint(0, 3)
    return f"[{a},{a + rng.randint(0, 6)}]"


def term(rng: random.Random) -> str:
    r = rng.random()
    s = rng.choice(SIGNALS)
    if r < 0.5:
        return s
    if r < 0.65:
        return f"abs({s})"
    if r < 0.8:
        return f"({s} + {rng.choice(SIGNALS)})"
    if r < 0.9:
        return f"({s} - {rng.randint(-3, 3)})"
    return f"({s} * {rng.randint(1, 3)})"


def atom(rng: random.Random) -> str:
    op = rng.choice(["<", "<=", ">", ">="])
    rhs = rng.choice([str(rng.randint(-4, 4) / 2), rng.choice(SIGNALS)])
    return f"({term(rng)} {op} {rhs})"


def formula(rng: random.Random, depth: int) -> str:
    if depth == 0 or rng.random() < 0.2:
        return atom(rng)
    d = depth - 1
    k = rng.randrange(12)
    if k == 0:
        return f"not({formula(rng, d)})"
    if k == 1:
        return f"({formula(rng, d)} and {formula(rng, d)})"
    if k == 2:
        return f"({formula(rng, d)} or {formula(rng, d)})"
    if k == 3:
        return f"({formula(rng, d)} -> {formula(rng, d)})"
    if k in (4, 5, 6, 7):
        op = ["always", "eventually", "historically", "once"][k - 4]
        return f"{op}{interval(rng)}({formula(rng, d)})"
    if k == 8:
        return f"next({formula(rng, d)})"
    if k == 9:
        return f"prev({formula(rng, d)})"
    if k == 10:
        return f"(({formula(rng, d)}) until{interval(rng)} ({formula(rng, d)}))"
    return f"(({formula(rng, d)}) since{interval(rng)} ({formula(rng, d)}))"
