"""The campaign's progress bar on stderr: trials done, running success counts, elapsed time and ETA.

On a terminal the line is redrawn in place (every second and at each finished
trial); when stderr is a file or a pipe, one line is written per finished trial.
``--quiet`` turns it off. The ETA is this session's mean time per finished trial
times the trials left: trials skipped on resume do not count as fast ones.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

#: Bar width [characters].
WIDTH = 24
#: Least time between two redraws of the live line [s].
REDRAW = 1.0


def clock(seconds: float) -> str:
    """``3725`` → ``"1:02:05"``."""
    seconds = int(round(seconds))
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


class Progress:
    """Counts and draws.

    Args:
        total: trials in the campaign.
        counts: trials already finished before this session (resume), by category
            (``ok``, ``fail``, ``error``: :func:`conductor.campaign.results.category`).
        stream: where to draw; None draws nothing.
    """

    def __init__(self, total: int, counts: dict[str, int] | None = None, stream: TextIO | None = sys.stderr):
        self.total = total
        self.counts = {"ok": 0, "fail": 0, "error": 0, **(counts or {})}
        self.skipped = self.done
        self.stream = stream
        self.started = self.drawn = time.monotonic()
        self.live = bool(stream is not None and getattr(stream, "isatty", lambda: False)())

    @property
    def done(self) -> int:
        """Trials finished, skipped ones included."""
        return sum(self.counts.values())

    def add(self, category: str) -> None:
        """Count one finished trial of ``category`` (``ok``, ``fail`` or ``error``)."""
        self.counts[category] += 1
        self._draw(final=not self.live)

    def tick(self) -> None:
        """Redraw the live line at most every :data:`REDRAW` seconds (elapsed time and ETA move)."""
        if self.live and time.monotonic() - self.drawn >= REDRAW:
            self._draw(final=False)

    def close(self) -> None:
        """End the live line."""
        if self.live:
            self._draw(final=True)

    def line(self) -> str:
        """The progress text, e.g. ``"campaign 12/40 [####....] 30%  ok 9  fail 2  error 1  0:00:41  ETA 0:01:35"``."""
        share = self.done / self.total if self.total else 1.0
        filled = int(WIDTH * share)
        elapsed = time.monotonic() - self.started
        ran = self.done - self.skipped
        left = self.total - self.done
        eta = clock(elapsed / ran * left) if ran else "?"
        return (f"campaign {self.done}/{self.total} [{'#' * filled}{'.' * (WIDTH - filled)}] {100 * share:3.0f}%  "
                f"ok {self.counts['ok']}  fail {self.counts['fail']}  error {self.counts['error']}  "
                f"{clock(elapsed)}  ETA {eta}")

    def _draw(self, final: bool) -> None:
        if self.stream is None:
            return
        self.stream.write(("\r" if self.live else "") + self.line() + ("\n" if final else ""))
        self.stream.flush()
        self.drawn = time.monotonic()
