"""A fake clock for the in-memory links: time moves only when the code under test waits.

The in-memory links of both emulators (:mod:`conductor_drivers.dynamixel.emulator.link`,
:mod:`conductor_drivers.hubo_can.emulator.link`) run on one of these, so a
driver's deadlines, retries and timeouts play out deterministically and
instantly: a read that would block until a deadline advances the clock to it.
"""

from __future__ import annotations


class FakeClock:
    """Monotonic simulated time [s], advanced by :meth:`sleep` and :meth:`advance_to`.

    Args:
        start: initial time [s].
    """

    def __init__(self, start: float = 0.0):
        self._now = float(start)

    def now(self) -> float:
        """Current time [s]."""
        return self._now

    def sleep(self, seconds: float) -> None:
        """Let ``seconds`` pass (negative: nothing)."""
        if seconds > 0.0:
            self._now += seconds

    def advance_to(self, t: float) -> None:
        """Move to time ``t`` if it is later than now."""
        if t > self._now:
            self._now = float(t)


class OnFakeClock:
    """What an in-memory link does with its :class:`FakeClock`: the link's ``now``, ``sleep`` and ``close``.

    Attributes:
        clock: the fake time the link runs on.
        closed: True once :meth:`close` was called.
    """

    clock: FakeClock
    closed: bool = False

    def now(self) -> float:
        """The fake clock [s]."""
        return self.clock.now()

    def sleep(self, seconds: float) -> None:
        """Advance the fake clock."""
        self.clock.sleep(seconds)

    def close(self) -> None:
        """Nothing to release; marks the link closed."""
        self.closed = True
