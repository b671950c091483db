"""Wire time and reply timeouts of a half-duplex serial bus.

A byte costs 10 bit times (start, 8 data, stop). A reply cannot start before
the instruction has been sent and the servo's return delay has passed, and a
chain of replies (SYNC_READ, BULK_READ) is sent back to back. A timeout is the
expected wire time scaled by a safety factor plus a fixed allowance for the
USB adapter and the operating system (the FTDI latency timer, scheduling).
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass

BITS_PER_BYTE = 10
_PR_SET_TIMERSLACK = 29  # prctl option (linux/prctl.h)


@dataclass(frozen=True)
class BusTiming:
    """Timing model of one bus.

    Attributes:
        baud: line rate [bit/s].
        return_delay: servo return delay time [s] (register value × 2 µs).
        latency: fixed allowance per transaction [s] (adapter, OS).
        scale: factor applied to the expected wire time (≥ 1).
    """

    baud: float
    return_delay: float = 0.0
    latency: float = 0.002
    scale: float = 1.5

    def __post_init__(self) -> None:
        if self.baud <= 0:
            raise ValueError(f"bus timing: baud must be positive, got {self.baud}")
        if self.scale < 1.0:
            raise ValueError(f"bus timing: scale must be >= 1, got {self.scale}")
        if self.latency < 0 or self.return_delay < 0:
            raise ValueError("bus timing: latency and return_delay must be >= 0")

    def wire_time(self, nbytes: int) -> float:
        """Seconds ``nbytes`` occupy the line."""
        return nbytes * BITS_PER_BYTE / self.baud

    def expected(self, sent: int, received: int, replies: int) -> float:
        """Wire time of a transaction: the instruction, the replies and their return delays [s]."""
        return self.wire_time(sent + received) + replies * self.return_delay

    def timeout(self, sent: int, received: int, replies: int) -> float:
        """Longest wait for the last reply byte, counted from sending the instruction [s]."""
        return self.latency + self.scale * self.expected(sent, received, replies)


def fine_timer_slack() -> None:
    """Ask Linux for 1 ns timer slack on the calling thread (default 50 µs), so sub-ms sleeps end on time.

    Without it every short sleep of the bus or the emulator ends up to 50 µs
    late; other systems keep their default.
    """
    try:
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_TIMERSLACK, 1, 0, 0, 0)
    except (OSError, AttributeError):
        pass
