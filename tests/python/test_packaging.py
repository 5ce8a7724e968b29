"""The Python package as pip installs it: the extras are the pins of python/requirements.txt,
and a wheel built by `pip wheel ./python` gives a working `stlc` command, `import stlc` and
the Gymnasium ids, in a fresh virtualenv.

The wheel test builds with cargo into `$CARGO_TARGET_DIR` (or `target/`): after `make build
develop` both crates are up to date and it takes about 15 s; from a cold target it compiles
for minutes. It installs with `--no-deps` and borrows the dependencies from this
interpreter's site-packages (a full install of `[learn]` downloads gigabytes).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import sysconfig
from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[2]
PYTHON_DIR = ROOT / "python"


def pins() -> tuple[dict[str, str], dict[str, str]]:
    """requirements.txt: (pins installed with dependencies, `# no-deps:` pins), by
    normalised name -> "Name==version"."""
    normal: dict[str, str] = {}
    nodeps: dict[str, str] = {}
    for line in (PYTHON_DIR / "requirements.txt").read_text().splitlines():
        line = line.strip()
        m = re.fullmatch(r"#\s*no-deps:\s*(\S+==\S+)", line)
        if m:
            nodeps[norm(m.group(1))] = m.group(1)
        elif line and not line.startswith("#"):
            normal[norm(line)] = line
    return normal, nodeps


def norm(req: str) -> str:
    return re.sub(r"[-_.]+", "-", req.split("==")[0]).lower()


def test_requirements_are_the_pins_of_requirements_txt() -> None:
    project = tomllib.loads((PYTHON_DIR / "pyproject.toml").read_text())["project"]
    normal, nodeps = pins()
    assert project["requires-python"] == ">=3.11"
    extras: dict[str, list[str]] = project["optional-dependencies"]
    assert {"envs", "learn", "dev", "sbx", "sweep"} <= set(extras)
    groups = {"dependencies": project["dependencies"], **extras}
    seen: set[str] = set()
    for group, reqs in groups.items():
        for req in reqs:
            assert req == normal.get(norm(req)), f"{group}: `{req}` is not the pin {normal.get(norm(req))}"
            seen.add(norm(req))
    # Every pin is in some extra, but the `--no-deps` ones (their metadata conflicts with
    # the pinned stack: robosuite's with numpy 2, imitation's with gymnasium and SB3).
    assert seen == set(normal), sorted(set(normal) ^ seen)
    assert set(nodeps) == {"robosuite", "imitation"}
    # The extras nest: what runs a task (`learn`) has the environments.
    for outer, inner in (("learn", "envs"), ("sbx", "learn"), ("sweep", "learn")):
        assert set(extras[inner]) <= set(extras[outer]), (outer, inner)


def run(cmd: list[str], **kw: object) -> subprocess.CompletedProcess[str]:
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600, **kw)  # type: ignore[call-overload]
    assert out.returncode == 0, f"{cmd}: {out.stdout}\n{out.stderr}"
    return out  # type: ignore[no-any-return]


def test_wheel_in_a_fresh_venv_gives_the_command_and_the_module(tmp_path: Path) -> None:
    bin_dir = Path(sys.executable).parent
    env = {**os.environ, "PATH": f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}"}
    env.pop("STLC_PYTHON", None)
    wheels = tmp_path / "wheels"
    run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-build-isolation",
            "--no-deps",
            "-q",
            "-w",
            str(wheels),
            str(PYTHON_DIR),
        ],
        env=env,
    )
    (wheel,) = wheels.glob("stlc-*.whl")
    venv = tmp_path / "venv"
    run([sys.executable, "-m", "venv", "--without-pip", str(venv)])
    py = venv / "bin" / "python"
    run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(py),
            "install",
            "-q",
            "--no-deps",
            "--no-index",
            str(wheel),
        ]
    )
    # The dependencies come from this interpreter's site-packages, after the venv's own.
    site = run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).stdout.strip()
    (Path(site) / "borrowed.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    clean = {k: v for k, v in env.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    clean["PATH"] = f"{venv / 'bin'}{os.pathsep}/usr/bin{os.pathsep}/bin"

    stlc = venv / "bin" / "stlc"
    assert run([str(stlc), "--version"], env=clean).stdout.strip() == "stlc 0.1.0"
    run([str(stlc), "check", str(ROOT / "tasks" / "door.task")], env=clean)
    probe = (
        "import json, importlib.metadata as md, gymnasium as gym, stlc\n"
        "env = gym.make('stlc/frozenlake4x4')\n"
        "m = md.metadata('stlc')\n"
        "print(json.dumps({'file': stlc.__file__, 'id': env.spec.id, 'task': env.spec.kwargs['task'],\n"
        "  'python': m['Requires-Python'], 'extras': m.get_all('Provides-Extra'),\n"
        "  'rho': stlc.robustness('eventually (d <= 0.2)', {'d': [1.0, 0.1]})}))"
    )
    got = json.loads(run([str(py), "-c", probe], env=clean, cwd=tmp_path).stdout)
    assert got["file"].startswith(site)
    assert got["id"] == "stlc/frozenlake4x4"
    assert got["task"] == str(Path(site) / "stlc" / "tasks" / "frozenlake4x4.task")
    assert got["python"] == ">=3.11"
    assert {"envs", "learn", "dev"} <= set(got["extras"])
    assert abs(got["rho"] - 0.1) < 1e-12
    # `stlc demos` hands over to the venv's python3, next to the command.
    out = tmp_path / "lake_demos.npz"
    task = Path(site) / "stlc" / "tasks" / "frozenlake4x4.task"
    run(
        [str(stlc), "demos", str(task), "--count", "2", "--successful", "1", "--out", str(out), "--quiet"],
        env=clean,
    )
    assert out.is_file() and out.with_suffix(".json").is_file()


def missing_module_message(blocked: list[str], tmp_path: Path) -> tuple[int, str]:
    """`python -m stlc.learn run` on FrozenLake with `blocked` not importable (a None in
    sys.modules is Python's way of saying a module is not there)."""
    code = (
        "import sys\n"
        f"for m in {blocked!r}: sys.modules[m] = None\n"
        "from stlc.learn.__main__ import main\n"
        f"task, out = {str(ROOT / 'tasks' / 'frozenlake4x4.task')!r}, {str(tmp_path / 'out')!r}\n"
        "sys.exit(main(['run', task, '--out', out]))"
    )
    env = {**os.environ, "PYTHONPATH": str(PYTHON_DIR)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    return out.returncode, out.stderr


def test_a_missing_module_names_the_pip_extra(tmp_path: Path) -> None:
    rc, err = missing_module_message(["torch", "stable_baselines3"], tmp_path)
    assert rc == 2, err
    assert "pip install 'stlc[learn]'" in err and "Traceback" not in err
    rc, err = missing_module_message(["gymnasium"], tmp_path)
    assert rc == 2, err
    assert "`gymnasium`" in err and "pip install 'stlc[envs]'" in err and "Traceback" not in err
