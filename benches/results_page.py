"""Rebuilds the sweep tables and plots of docs/results.md from sweeps/results/*/sweep.json.

    python benches/results_page.py sweeps/results

Each sweep NAME's sweep.md is rebuilt from its run directories (stlc.learn.sweep_report),
its table and plot are copied to docs/results/sweeps/NAME/, and the table replaces the
text between `<!-- sweep NAME -->` and `<!-- /sweep NAME -->` in docs/results.md (a sweep
not run leaves its placeholder as it is)."""

from __future__ import annotations

import re
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "results.md"


def table(md: str) -> str:
    """The table (and the plot line) of a sweep.md."""
    keep = [
        ln
        for ln in md.splitlines()
        if ln.startswith("|") or ln.startswith("![") or ln.startswith("Not finished")
    ]
    # A blank line ends the table before the plot (else markdown reads it as a row).
    return "\n".join(f"\n{ln}" if ln.startswith("![") else ln for ln in keep)


def main(sweeps: Path) -> int:
    from stlc.learn.sweep_report import rebuild

    text = DOC.read_text()
    for d in sorted(p for p in sweeps.iterdir() if (p / "plan.json").is_file()):
        rebuild(d)
        dest = ROOT / "docs" / "results" / "sweeps" / d.name
        dest.mkdir(parents=True, exist_ok=True)
        for f in ("sweep.json", "sweep.md", "sweep_success.png"):
            if (d / f).is_file():
                shutil.copy(d / f, dest / f)
        body = table((d / "sweep.md").read_text()).replace(
            "](sweep_success.png)", f"](results/sweeps/{d.name}/sweep_success.png)"
        )
        pat = re.compile(
            rf"(<!-- sweep {re.escape(d.name)} -->\n).*?(\n<!-- /sweep {re.escape(d.name)} -->)", re.S
        )
        text, n = pat.subn(lambda m: m.group(1) + body + m.group(2), text)
        print(f"{d.name}: {'table replaced' if n else 'no placeholder in docs/results.md'}")
    DOC.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1] if len(sys.argv) > 1 else "sweeps/results")))
