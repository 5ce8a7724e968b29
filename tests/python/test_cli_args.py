"""The flags of `stlc run` / `stlc demos` are declared once (stlc_compiler::cli_args): the
Python parsers are built from the same table as the CLI's, so both sides agree."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest
from stlc.learn.cli import parser

ROOT = Path(__file__).resolve().parents[2]
STLC = ROOT / ".venv" / "bin" / "stlc"


def _flags(help_text: str) -> set[str]:
    """The options clap lists, one per line: `      --out <DIR>  The run directory...`."""
    return set(re.findall(r"^\s+(--[a-z][a-z-]+)", help_text, flags=re.M)) - {"--help"}


@pytest.mark.parametrize("command", ["run", "demos", "sweep", "enjoy"])
def test_python_and_cli_declare_the_same_flags(command: str) -> None:
    ours = {s for a in parser(command)._actions for s in a.option_strings if s.startswith("--")} - {"--help"}
    cli = subprocess.run([str(STLC), command, "--help"], capture_output=True, text=True, check=True)
    assert ours == _flags(cli.stdout)


def test_values_are_typed_and_bounded_as_in_the_cli() -> None:
    a = parser("run").parse_args(
        ["t.task", "--set", "learn.seed=1", "--set", "learn.lr=0.1", "--no-progress"]
    )
    assert a.set == ["learn.seed=1", "learn.lr=0.1"] and a.no_progress and a.task == Path("t.task")
    assert parser("run").parse_args(["--resume", "runs/x"]).task is None
    d = parser("demos").parse_args(["t.task", "--count", "7", "--expert-steps", "10", "--source", "expert"])
    assert (d.count, d.expert_steps, d.source) == (7, 10, "expert")
    for bad in (["t.task", "--count", "0"], ["t.task", "--source", "oracle"], ["t.task", "--seed", "x"]):
        with pytest.raises(SystemExit):
            parser("demos").parse_args(bad)
