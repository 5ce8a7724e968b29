"""Writing a figure: every PNG of a run goes through `save_png`, so that a report being
read (it is rewritten after every cycle) never shows half a drawing."""

from __future__ import annotations

from typing import Any

__all__ = ["save_png"]


def save_png(fig: Any, path: Any) -> None:
    """`fig` as a PNG at `path`, atomically (a report being read is never half drawn)."""
    import matplotlib.pyplot as plt

    from .episode import write_atomic

    write_atomic(path, lambda f: fig.savefig(f, format="png", dpi=110))
    plt.close(fig)
