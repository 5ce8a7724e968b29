"""One progress display over a whole `stlc run`: demonstrations, every cycle's reward
refit, training and candidate rollouts, the learning-curve evaluations and the final
evaluation, with the run's env steps, elapsed time and an ETA for the whole run.

Two forms, one formatter:

- `live` (stderr is a terminal): one status line redrawn in place (at most 5 times a
  second), cleared while the run's own log lines are printed (`wrap`);
- `lines` (no terminal, e.g. nohup or Slurm, or `--no-progress`): plain lines, one at the
  start of the demonstrations, of every cycle and of the final evaluation, one at every
  5 % of the run's steps (20 whatever the run's length), and one after 60 s without a
  line, so that a 2-hour run says something every minute (whatever phase it is in) and a
  2-minute one does not flood its log.

The ETA is the steps left at the rate of this process so far (wall seconds per step, the
refits, candidate rollouts and curve evaluations of the cycles done included), plus the
final evaluation's episodes at the measured seconds per episode (candidate rollouts,
curve and final evaluation episodes). No ETA is shown before the first steps are taken.
"""

from __future__ import annotations

import shutil
import sys
import time
from collections.abc import Callable
from typing import Any, Literal, TextIO

__all__ = ["Mode", "RunProgress", "format_seconds", "mode_for"]

Mode = Literal["live", "lines", "off"]

# `lines`: a line at every this fraction of the run's steps, and after this many seconds
# without one.
STEP_FRACTION = 0.05
HEARTBEAT_S = 60.0
# `live`: the status line is redrawn at most this often.
REDRAW_S = 0.2
PREFIX = "[stlc run]"


def mode_for(no_progress: bool, stream: TextIO | None = None) -> Mode:
    """`live` on a terminal, `lines` otherwise or with `--no-progress`."""
    s = sys.stderr if stream is None else stream
    isatty = getattr(s, "isatty", None)
    return "lines" if no_progress or not (callable(isatty) and isatty()) else "live"


def format_seconds(s: float) -> str:
    """42s, 3m05s, 2h07m."""
    s = max(0, int(round(s)))
    if s < 60:
        return f"{s}s"
    if s < 3600:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s // 3600}h{s % 3600 // 60:02d}m"


class RunProgress:
    """The display of one run. The run tells it what it is doing (`demos`, `plan`, `phase`,
    `steps`, `episode_done`) and prints its own log through `wrap(log)`."""

    def __init__(
        self,
        mode: Mode = "lines",
        stream: TextIO | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.mode: Mode = mode
        self.stream = sys.stderr if stream is None else stream
        self.clock = clock
        self.t0 = clock()
        self._last_line = self.t0
        self._last_draw = 0.0
        self._shown = False  # a live status line is on the screen
        # The run's plan.
        self.total_steps = 0
        self.cycles = 0
        self.eval_episodes = 0
        # Where it is.
        self.cycle = 0
        self.phase_name = "starting"
        self.steps_now = 0
        self.count: tuple[int, int] | None = None  # (done, of) in a counted phase
        self.phase_note = ""
        # The rate: steps and seconds since the training of this process began.
        self._train_t0: float | None = None
        self._steps0 = 0
        self._next_fraction = STEP_FRACTION
        self._episode_s: list[float] = []
        self._episode_t0: float | None = None

    # -- what the run says
    def demos(self, count: int, expert: bool = False) -> None:
        """Demonstrations are being generated (`count` of them; by an RL expert that is
        trained first when `expert`)."""
        self.phase("demonstrations", count, announce=True)
        if expert:
            self.phase_note = "the RL expert trains first"

    def plan(self, total_steps: int, done_steps: int, cycles: int, eval_episodes: int) -> None:
        """The run's size, when training is about to start (`done_steps` of a resumed run)."""
        self.total_steps = max(1, int(total_steps))
        self.cycles = int(cycles)
        self.eval_episodes = int(eval_episodes)
        self.steps_now = self._steps0 = int(done_steps)
        self._train_t0 = self.clock()
        frac = self.steps_now / self.total_steps
        self._next_fraction = (int(frac / STEP_FRACTION + 1e-9) + 1) * STEP_FRACTION

    def start_cycle(self, c: int) -> None:
        self.cycle = int(c)
        self.phase("reward refit", announce=True)

    def phase(self, name: str, count: int | None = None, *, announce: bool = False) -> None:
        """A new phase; `count`: how many episodes (or demonstrations) it will take.
        `announce`: a plain line says so at once (the start of a cycle, of the final
        evaluation); the other phases show in the next periodic line."""
        self.phase_name = name
        self.phase_note = ""
        self.count = None if count is None else (0, int(count))
        self._episode_t0 = self.clock()
        if announce:
            self._line()
        else:
            self._draw(force=True)

    def steps(self, n: int) -> None:
        """The run has taken `n` env steps in all (the agent's `num_timesteps`)."""
        self.steps_now = int(n)
        due = self.total_steps and self.steps_now / self.total_steps >= self._next_fraction - 1e-9
        if self.mode == "lines" and due:
            while self.steps_now / self.total_steps >= self._next_fraction - 1e-9:
                self._next_fraction += STEP_FRACTION
            self._line()
            return
        self._tick()

    def episode_done(self) -> None:
        """One episode (or demonstration) of the current counted phase has ended."""
        now = self.clock()
        if self._episode_t0 is not None and self.phase_name != "demonstrations":
            self._episode_s.append(now - self._episode_t0)
        self._episode_t0 = now
        if self.count is not None:
            self.count = (self.count[0] + 1, self.count[1])
        self._tick()

    def close(self) -> None:
        """Take the live status line off the screen (the run stopped or failed)."""
        self._clear()

    def finish(self, message: str) -> None:
        self._clear()
        if self.mode != "off":
            self._emit(f"{PREFIX} {message}, {format_seconds(self.clock() - self.t0)} in all")

    def callback(self) -> Any:
        """An SB3 callback that reports the agent's step count."""
        from stable_baselines3.common.callbacks import BaseCallback

        progress = self

        class Steps(BaseCallback):  # type: ignore[misc]
            def _on_step(self) -> bool:
                progress.steps(int(self.model.num_timesteps))
                return True

        return Steps()

    def wrap(self, log: Callable[[str], None]) -> Callable[[str], None]:
        """`log`, printing around the live status line instead of through it."""

        def say(message: str) -> None:
            self._clear()
            log(message)
            for s in (sys.stdout, sys.stderr):
                s.flush()
            self._draw(force=True)

        return say

    # -- the ETA
    def seconds_per_episode(self) -> float | None:
        return sum(self._episode_s) / len(self._episode_s) if self._episode_s else None

    def eta(self) -> float | None:
        """Seconds left in the whole run, or None when there is nothing to go by yet."""
        now = self.clock()
        per_ep = self.seconds_per_episode()
        if self.phase_name == "final evaluation" and self.count is not None:
            left = self.count[1] - self.count[0]
            return left * per_ep if per_ep is not None else None
        if self._train_t0 is None or self.steps_now <= self._steps0:
            return None
        rate = (now - self._train_t0) / (self.steps_now - self._steps0)
        eval_s = self.eval_episodes * per_ep if per_ep is not None else 0.0
        return max(0, self.total_steps - self.steps_now) * rate + eval_s

    # -- drawing
    def status(self) -> str:
        """The status text (without the prefix)."""
        where = self.phase_name
        if self.cycles and self.phase_name not in ("demonstrations", "final evaluation"):
            where = f"cycle {self.cycle}/{self.cycles} {where}" if self.cycle else where
        parts = [where]
        if self.count is not None:
            unit = "" if self.phase_name == "demonstrations" else " episodes"
            parts.append(f"{self.count[0]}/{self.count[1]}{unit}")
        if self.phase_note:
            parts.append(self.phase_note)
        if self.total_steps:
            pct = 100 * self.steps_now / self.total_steps
            parts.append(f"{self.steps_now}/{self.total_steps} steps ({pct:.0f}%)")
        parts.append(f"elapsed {format_seconds(self.clock() - self.t0)}")
        eta = self.eta()
        if eta is not None:
            parts.append(f"ETA {format_seconds(eta)}")
        return ", ".join(parts)

    def _tick(self) -> None:
        if self.mode == "lines":
            if self.clock() - self._last_line >= HEARTBEAT_S:
                self._line()
        else:
            self._draw()

    def _line(self) -> None:
        if self.mode == "lines":
            self._last_line = self.clock()
            self._emit(f"{PREFIX} {self.status()}")
        else:
            self._draw(force=True)

    def _emit(self, text: str) -> None:
        try:
            self.stream.write(text + "\n")
            self.stream.flush()
        except (OSError, ValueError):  # a closed or broken stream must not stop the run
            self.mode = "off"

    def _draw(self, force: bool = False) -> None:
        if self.mode != "live":
            return
        now = self.clock()
        if not force and now - self._last_draw < REDRAW_S:
            return
        self._last_draw = now
        width = max(20, shutil.get_terminal_size((100, 20)).columns - 1)
        text = f"{PREFIX} {self._bar()} {self.status()}"[:width]
        try:
            self.stream.write("\r\x1b[K" + text)
            self.stream.flush()
            self._shown = True
        except (OSError, ValueError):
            self.mode = "off"

    def _bar(self, width: int = 20) -> str:
        counted = self.phase_name in ("demonstrations", "final evaluation") or not self.total_steps
        if counted and self.count is not None:
            done, of = self.count
            frac = done / of if of else 1.0
        else:
            frac = self.steps_now / self.total_steps if self.total_steps else 0.0
        n = int(round(width * min(1.0, max(0.0, frac))))
        return "[" + "#" * n + "." * (width - n) + "]"

    def _clear(self) -> None:
        if self._shown:
            try:
                self.stream.write("\r\x1b[K")
                self.stream.flush()
            except (OSError, ValueError):
                self.mode = "off"
            self._shown = False
