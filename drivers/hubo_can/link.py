"""The frame link under the driver's bus I/O: the :class:`FrameLink` seam and its python-can implementation.

:class:`~.bus_io.BusIO` sees the two buses only through a :class:`FrameLink`:
send a message on bus 0 or 1, receive the next message from either before a
deadline, and the clock those deadlines are on. :class:`CanLink` is the real
one (python-can buses with a receive thread each); tests use the emulator's
in-memory bus pair (:class:`conductor_drivers.hubo_can.emulator.link.BoardsLink`),
which hands every frame to the emulated boards at once on a fake clock, so
timeouts, bring-up waits and every fault path run deterministically with no
thread or sleep.

A transport that fails (the remote hub's process died: ``ConnectionResetError``
in the receive thread, ``BrokenPipeError`` on send) raises
:class:`~.transport.TransportLost` naming the bus, from :meth:`FrameLink.send`
and, once the thread saw it, from :meth:`FrameLink.receive`. :meth:`FrameLink.close`
never raises: it returns what went wrong while releasing the buses.
python-can's ``Notifier`` is not used: its threads re-raise a receive error
as an unhandled thread exception (or, when a listener handles it, spin on the
dead bus), so the driver would only see silence.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Sequence
from typing import Protocol

import can

from conductor_drivers.hubo_can.transport import TransportLost, shut_down

#: How long a receive thread blocks in ``bus.recv`` before it looks whether to stop [s].
RECV_POLL = 0.05


class FrameLink(Protocol):
    """Bus 0 and bus 1 as the driver sees them, with the clock their deadlines are on."""

    def send(self, bus: int, message: can.Message) -> None:
        """Send ``message`` on ``bus``; :class:`~.transport.TransportLost` if the bus or its transport refuses it."""

    def receive(self, deadline: float) -> tuple[int, can.Message] | None:
        """The next (bus, message) received, waiting until :meth:`now` reaches ``deadline`` [s]; else None.

        Raises :class:`~.transport.TransportLost` once a bus's receiving side has failed.
        """

    def now(self) -> float:
        """The link's clock [s] (monotonic)."""

    def sleep(self, seconds: float) -> None:
        """Let ``seconds`` pass on the link's clock."""

    def close(self) -> list[str]:
        """Release the buses; never raises. Returns what went wrong (empty when nothing did)."""


class CanLink:
    """A :class:`FrameLink` over python-can bus objects, on ``time.perf_counter``.

    One receive thread per bus puts what arrives in one inbox; a thread whose
    ``recv`` raises records why, wakes the receiver and ends.

    Args:
        buses: bus 0 and bus 1 (already open); :meth:`close` shuts them down.
    """

    def __init__(self, buses: Sequence[can.BusABC]):
        self.buses = list(buses)
        #: Why each bus's transport failed (None while it works).
        self.lost: list[str | None] = [None] * len(self.buses)
        self._inbox: queue.SimpleQueue[tuple[int, can.Message | None]] = queue.SimpleQueue()
        self._stop = threading.Event()
        self._threads = [threading.Thread(target=self._receive_thread, args=(i, bus), daemon=True,
                                          name=f"hubo-can receive bus {i}") for i, bus in enumerate(self.buses)]
        for thread in self._threads:
            thread.start()

    def send(self, bus: int, message: can.Message) -> None:
        """``bus.send``; a refused send (``CanError``, a dead socket's ``OSError``) raises :class:`TransportLost`."""
        if self.lost[bus] is not None:
            raise TransportLost(bus, self.lost[bus])
        try:
            self.buses[bus].send(message)
        except (can.CanError, OSError) as exc:
            raise TransportLost(bus, f"send: {type(exc).__name__}: {exc}") from exc

    def receive(self, deadline: float) -> tuple[int, can.Message] | None:
        """The next message of either bus, or None once ``deadline`` (``perf_counter``) passed."""
        remaining = deadline - time.perf_counter()
        try:
            if remaining <= 0.0:
                item = self._inbox.get_nowait()
            else:
                item = self._inbox.get(timeout=remaining)
        except queue.Empty:
            return None
        if item[1] is None:
            raise TransportLost(item[0], self.lost[item[0]])
        return item

    def now(self) -> float:
        """``time.perf_counter()`` [s]."""
        return time.perf_counter()

    def sleep(self, seconds: float) -> None:
        """``time.sleep``."""
        time.sleep(seconds)

    def close(self) -> list[str]:
        """Stop the receive threads and shut the buses down; returns the failures (never raises)."""
        self._stop.set()
        for thread in self._threads:
            thread.join(timeout=1.0)
        problems = [f"bus {i}: {lost}" for i, lost in enumerate(self.lost) if lost is not None]
        for i, bus in enumerate(self.buses):
            failed = shut_down(bus)
            if failed is not None:
                problems.append(f"bus {i}: shutdown: {failed}")
        return problems

    def _receive_thread(self, index: int, bus: can.BusABC) -> None:
        while not self._stop.is_set():
            try:
                message = bus.recv(RECV_POLL)
            except Exception as exc:  # python-can interfaces raise their own errors; OSError on a dead socket
                if self._stop.is_set():
                    return
                self.lost[index] = f"receive: {type(exc).__name__}: {exc}"
                self._inbox.put((index, None))
                return
            if message is not None:
                self._inbox.put((index, message))
