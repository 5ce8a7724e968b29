"""`stlc eval` on .npz traces (as np.savez and np.savez_compressed write them) agrees with
the Python API."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import stlc

STLC = Path(sys.executable).parent / "stlc"
ROOT = Path(__file__).resolve().parents[2]


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(STLC), *args], capture_output=True, text=True, cwd=ROOT)


@pytest.mark.parametrize("save", [np.savez, np.savez_compressed])
def test_npz_formula(tmp_path: Path, save) -> None:
    rng = np.random.default_rng(3)
    x = rng.normal(size=50)
    v = rng.normal(size=(50, 3))
    b = rng.random(50) > 0.5
    path = tmp_path / "trace.npz"
    save(path, x=x, v=v, b=b.astype(np.bool_))
    formula = "always[0,5]((x > -1 && norm(v) < 3) || b) until[0,10] (v[2] > 0)"
    out = run("eval", "--formula", formula, "--trace", str(path), "--all", "--format", "json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    expected = stlc.robustness_signal(formula, {"x": x, "v": v, "b": b})

    def num(s: float | str) -> float:
        return float(s.replace("inf", "Infinity")) if isinstance(s, str) else float(s)

    got = np.array([num(s) for s in doc["signal"]])
    np.testing.assert_array_equal(got, expected)


def test_npz_task_with_vector_signal(tmp_path: Path) -> None:
    n = 40
    to_handle = np.linspace(1.0, 0.0, n)[:, None] * np.array([[0.3, 0.1, 0.2]])
    hinge = np.linspace(0.0, 0.5, n)
    handle = np.linspace(0.0, 1.0, n)
    path = tmp_path / "door.npz"
    np.savez(path, hinge=hinge, to_handle=to_handle, handle=handle)
    out = run("eval", "tasks/door.task", "--trace", str(path), "--format", "json")
    assert out.returncode == 0, out.stderr
    specs = {s["spec"]: s for s in json.loads(out.stdout)["specs"]}
    assert specs["open"]["robustness"] == pytest.approx(0.5 - 0.3)
    assert specs["reach"]["robustness"] == pytest.approx(0.2)
    assert specs["turn"]["robustness"] == pytest.approx(1.0 - 0.8)
    # A vector signal of the wrong width is missing a component.
    np.savez(path, hinge=hinge, to_handle=to_handle[:, :2], handle=handle)
    out = run("eval", "tasks/door.task", "--trace", str(path))
    assert out.returncode == 1
    assert "has shape (40, 2), but `to_handle` is a vec3: shape (N, 3)" in out.stderr
