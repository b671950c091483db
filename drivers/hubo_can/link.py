"""The frame link under the driver's bus I/O: the :class:`FrameLink` seam and its python-can implementation.

:class:`~.bus_io.BusIO` sees the two buses only through a :class:`FrameLink`:
send a message on bus 0 or 1, receive the next message from either before a
deadline, and the clock those deadlines are on. :class:`CanLink` is the real
one (python-can buses with a notifier thread each); tests use the emulator's
in-memory bus pair (:class:`conductor_drivers.hubo_can.emulator.link.BoardsLink`),
which hands every frame to the emulated boards at once on a fake clock, so
timeouts, bring-up waits and every fault path run deterministically with no
thread or sleep.
"""

from __future__ import annotations

import queue
import time
from collections.abc import Sequence
from typing import Protocol

import can


class FrameLink(Protocol):
    """Bus 0 and bus 1 as the driver sees them, with the clock their deadlines are on."""

    def send(self, bus: int, message: can.Message) -> None:
        """Send ``message`` on ``bus``; ``can.CanError`` if the bus refuses it."""

    def receive(self, deadline: float) -> tuple[int, can.Message] | None:
        """The next (bus, message) received, waiting until :meth:`now` reaches ``deadline`` [s]; else None."""

    def now(self) -> float:
        """The link's clock [s] (monotonic)."""

    def sleep(self, seconds: float) -> None:
        """Let ``seconds`` pass on the link's clock."""

    def close(self) -> None:
        """Release the buses."""


class CanLink:
    """A :class:`FrameLink` over python-can bus objects, on ``time.perf_counter``.

    One ``can.Notifier`` thread per bus puts what arrives in one inbox.

    Args:
        buses: bus 0 and bus 1 (already open); :meth:`close` shuts them down.
    """

    def __init__(self, buses: Sequence[can.BusABC]):
        self.buses = list(buses)
        self._inbox: queue.Queue[tuple[int, can.Message]] = queue.Queue()
        self._notifiers = [can.Notifier(bus, [lambda msg, i=i: self._inbox.put((i, msg))], timeout=0.05)
                           for i, bus in enumerate(self.buses)]

    def send(self, bus: int, message: can.Message) -> None:
        """``bus.send``."""
        self.buses[bus].send(message)

    def receive(self, deadline: float) -> tuple[int, can.Message] | None:
        """The next message of either bus, or None once ``deadline`` (``perf_counter``) passed."""
        remaining = deadline - time.perf_counter()
        try:
            if remaining <= 0.0:
                return self._inbox.get_nowait()
            return self._inbox.get(timeout=remaining)
        except queue.Empty:
            return None

    def now(self) -> float:
        """``time.perf_counter()`` [s]."""
        return time.perf_counter()

    def sleep(self, seconds: float) -> None:
        """``time.sleep``."""
        time.sleep(seconds)

    def close(self) -> None:
        """Stop the notifier threads and shut the buses down."""
        for notifier in self._notifiers:
            notifier.stop(timeout=1.0)
        for bus in self.buses:
            bus.shutdown()
