"""The PEP 517 backend of the stlc Python package: maturin's, plus the `stlc` command.

maturin builds the extension (`stlc._stlc`, which links the compiler library only). It
cannot put a second Rust artefact in the same wheel, so after it has written the wheel
this backend builds the CLI (`cargo build --release --locked -p stlc-cli`, into
`$CARGO_TARGET_DIR` or the workspace's `target/`) and adds it to the wheel as the script
`stlc-<version>.data/scripts/stlc`, which pip installs next to the interpreter (`.venv/bin`,
where `stlc run` looks for its Python), and the paper's task files as `stlc/tasks/*.task`
(the named Gymnasium ids, `gym.make("stlc/door")`). The wheel's RECORD gets their hashes.
"""

from __future__ import annotations

import base64
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import maturin
from maturin import *  # noqa: F403  (every hook maturin has, e.g. prepare_metadata_for_build_wheel)

PYTHON_DIR = Path(__file__).resolve().parent.parent
ROOT = PYTHON_DIR.parent
EXE = "stlc.exe" if sys.platform == "win32" else "stlc"


def _cli() -> Path:
    """The release `stlc` binary, built (or found up to date) by cargo."""
    cargo = os.environ.get("CARGO", "cargo")
    cmd = [
        cargo,
        "build",
        "--release",
        "--locked",
        "-p",
        "stlc-cli",
        "--manifest-path",
        str(ROOT / "Cargo.toml"),
    ]
    print("Running `{}`".format(" ".join(cmd)), file=sys.stderr)
    # cargo's progress goes to stderr: stdout is maturin's channel back to the frontend.
    subprocess.run(cmd, check=True, stdout=sys.stderr)
    target = Path(os.environ.get("CARGO_TARGET_DIR") or ROOT / "target")
    exe = target / "release" / EXE
    if not exe.is_file():
        raise RuntimeError(f"cargo built stlc-cli but {exe} is missing")
    return exe


def _record_line(name: str, data: bytes) -> str:
    digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
    return f"{name},sha256={digest},{len(data)}"


def add_files(wheel: Path, files: Mapping[str, tuple[Path, int]]) -> None:
    """Adds `files` (name in the wheel -> (source, mode)) to `wheel` and to its RECORD."""
    with zipfile.ZipFile(wheel) as zin:
        names = zin.namelist()
        record = next(n for n in names if n.endswith(".dist-info/RECORD"))
        fd, tmp = tempfile.mkstemp(suffix=".whl", dir=wheel.parent)
        os.close(fd)
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
            for item in zin.infolist():
                if item.filename != record and item.filename not in files:
                    zout.writestr(item, zin.read(item.filename))
            lines = [
                line
                for line in zin.read(record).decode().splitlines()
                if line and line.split(",")[0] not in files
            ]
            for name, (source, mode) in files.items():
                data = source.read_bytes()
                info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
                info.external_attr = (0o100000 | mode) << 16
                info.compress_type = zipfile.ZIP_DEFLATED
                zout.writestr(info, data)
                lines.append(_record_line(name, data))
            lines.append(f"{record},,")
            zout.writestr(zin.getinfo(record), "\n".join(dict.fromkeys(lines)) + "\n")
    shutil.move(tmp, wheel)


def _with_cli(wheel_directory: str, filename: str) -> str:
    wheel = Path(wheel_directory) / filename
    dist, version = filename.split("-")[:2]
    files = {f"{dist}-{version}.data/scripts/{EXE}": (_cli(), 0o755)}
    for task in sorted((ROOT / "tasks").glob("*.task")):
        files[f"stlc/tasks/{task.name}"] = (task, 0o644)
    add_files(wheel, files)
    return filename


def build_wheel(
    wheel_directory: str,
    config_settings: Mapping[str, Any] | None = None,
    metadata_directory: str | None = None,
) -> str:
    return _with_cli(
        wheel_directory, maturin.build_wheel(wheel_directory, config_settings, metadata_directory)
    )


def build_editable(
    wheel_directory: str,
    config_settings: Mapping[str, Any] | None = None,
    metadata_directory: str | None = None,
) -> str:
    return _with_cli(
        wheel_directory, maturin.build_editable(wheel_directory, config_settings, metadata_directory)
    )
