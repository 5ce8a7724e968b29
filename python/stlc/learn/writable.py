"""Where a command will write, checked before it starts: a run or a demo set can take
minutes to hours, and finding only at the end that the output cannot be written loses
all of it. Each check raises `OutputError` with one line naming the path and the option.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

__all__ = ["OutputError", "check_dir", "check_file"]


class OutputError(OSError):
    """The output path cannot be written (an OSError, so callers that catch those see it)."""


def _existing_parent(path: Path) -> Path:
    p = path.absolute().parent
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _writable(d: Path) -> str | None:
    """None when a file can be made in the directory `d`, else why not. A probe rather
    than `os.access`, which answers for the real uid and can disagree with the write
    itself (ACLs, network mounts)."""
    try:
        with tempfile.TemporaryFile(dir=d, prefix=".stlc-probe-"):
            return None
    except OSError as e:
        return e.strerror or str(e)


def _creatable(path: Path, what: str) -> None:
    parent = _existing_parent(path)
    if not parent.is_dir():
        raise OutputError(f"{what} {path}: {parent} is a file, not a directory")
    why = _writable(parent)
    if why is not None:
        raise OutputError(f"{what} {path}: cannot create it in {parent} ({why})")


def check_dir(path: str | Path, what: str) -> None:
    """`path` is, or can be made, a writable directory."""
    path = Path(path)
    if path.exists():
        if not path.is_dir():
            raise OutputError(f"{what} {path} is a file, not a directory")
        why = _writable(path)
        if why is not None:
            raise OutputError(f"{what} {path} is not writable ({why})")
        return
    _creatable(path, what)


def check_file(path: str | Path, what: str) -> None:
    """`path` can be written as a file (replaced atomically: its directory must be writable)."""
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{what} {path} is a directory, not a file")
    if path.parent.exists():
        if not path.parent.is_dir():
            raise OutputError(f"{what} {path}: {path.parent} is a file, not a directory")
        why = _writable(path.parent)
        if why is not None:
            raise OutputError(f"{what} {path}: its directory {path.parent} is not writable ({why})")
        return
    _creatable(path, what)
