"""A study's progress bar: cases done, the rate of this run and the time left.

On a terminal it redraws one line (``\\r``); otherwise (a log, CI) it prints a line at most every
``interval`` seconds and at the end. The rate counts only the cases this run computed, so a
resumed study does not report the finished ones as instant.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

WIDTH = 30


def _clock(seconds: float) -> str:
    """``1h02m03s`` / ``2m03s`` / ``3s``."""
    if seconds != seconds or seconds == float("inf"):
        return "?"
    s = round(seconds)
    h, m = s // 3600, s % 3600 // 60
    return f"{h}h{m:02d}m{s % 60:02d}s" if h else f"{m}m{s % 60:02d}s" if m else f"{s}s"


class ProgressBar:
    """Call with (done, total) after each case.

    Args:
        total: the study's cases; already_done: those finished before this run.
        stream: where to draw (stderr by default); interval: seconds between lines off a
            terminal.
    """

    def __init__(
        self,
        total: int,
        already_done: int = 0,
        *,
        stream: TextIO | None = None,
        interval: float = 5.0,
    ) -> None:
        self.total = total
        self.start_done = already_done
        self.stream = stream or sys.stderr
        self.interval = interval
        self.started = time.monotonic()
        self._last = -float("inf")
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._open = False  # a terminal line drawn and not ended

    def line(self, done: int) -> str:
        """The bar's text at ``done`` cases."""
        elapsed = time.monotonic() - self.started
        computed = done - self.start_done
        rate = computed / elapsed if elapsed > 0 and computed > 0 else 0.0
        left = (self.total - done) / rate if rate > 0 else float("nan")
        filled = int(WIDTH * done / self.total) if self.total else WIDTH
        bar = "#" * filled + "-" * (WIDTH - filled)
        return (
            f"[{bar}] {done}/{self.total} cases  {rate:.2f} cases/s  "
            f"{_clock(elapsed)} elapsed, {_clock(left)} left"
        )

    def __call__(self, done: int, total: int) -> None:
        now = time.monotonic()
        end = done >= total
        if self._tty:
            self.stream.write("\r" + self.line(done) + ("\n" if end else ""))
            self._open = not end
        elif end or now - self._last >= self.interval:
            self.stream.write(self.line(done) + "\n")
            self._last = now
        self.stream.flush()

    def end(self) -> None:
        """End a terminal's line drawn short of the total (a study that stopped early), so
        what follows starts on a line of its own."""
        if self._open:
            self.stream.write("\n")
            self.stream.flush()
            self._open = False
