"""An in-memory byte link straight into a :class:`~.chain.ServoChain`, on a fake clock.

:class:`ChainLink` is a :class:`~conductor_drivers.dynamixel.link.ByteLink` (by
shape; it imports nothing of the driver): bytes written are parsed into
instructions and handed to the chain at once, and each status frame becomes
readable when its last byte would have arrived on the modeled wire (the
timing of :meth:`~.chain.ServoChain.reply_schedule`, as the pty server keeps it).
A read that finds nothing advances the :class:`~conductor_drivers.emulation.clock.FakeClock`
to the next arrival or the deadline, so transactions, retries, drains and
timeouts run deterministically, instantly and without a pty, thread or sleep.
A backend that stalls (advances the clock while it computes) delays the
replies of that instruction, as a stalled emulator thread would. With a
:class:`~.adapter.UsbSerialAdapter` between them, the host's writes reach the
line and the replies reach the host when the adapter would pass them on
(USB frames, latency timer): the rates a real robot's adapter allows.
"""

from __future__ import annotations

from collections import deque

from conductor_drivers.emulation.clock import FakeClock, OnFakeClock

from .adapter import UsbSerialAdapter
from .chain import ServoChain


class ChainLink(OnFakeClock):
    """A byte link to ``chain`` on ``clock`` (see the module docstring).

    Args:
        chain: the emulated devices.
        clock: shared fake time (the chain's backend may use it too).
        adapter: the USB-serial adapter between host and bus, or None (bytes pass at once).

    Attributes:
        packets: instruction packets handed to the chain.
    """

    def __init__(self, chain: ServoChain, clock: FakeClock | None = None, adapter: UsbSerialAdapter | None = None):
        self.chain = chain
        self.clock = clock or FakeClock()
        self.adapter = adapter
        self.packets = 0
        self._parser = chain.codec.parser(status=False)
        self._inbox: deque[tuple[float, bytes]] = deque()  # (time the last byte arrives [s], bytes)
        self._line_free = 0.0  # when the chain's last reply leaves the line [s]

    def write(self, data: bytes) -> None:
        """Hand the instructions in ``data`` to the chain; schedule their replies."""
        now = self.clock.now()
        start = max(self.adapter.to_line(now) if self.adapter else now, self._line_free)
        for packet in self._parser.feed(data):
            end = start + self.chain.instruction_time(packet)
            replies = list(self.chain.handle(packet, end))
            ready = max(end, self.clock.now())  # a backend that stalled delays the replies
            arrivals = list(self.chain.reply_schedule(replies, ready))
            self._inbox.extend(self.adapter.to_host(arrivals, self.chain.byte_time) if self.adapter else arrivals)
            self._line_free = start = arrivals[-1][0] if arrivals else end
            self.packets += 1

    def read(self, size: int, deadline: float) -> bytes:
        """Up to ``size`` bytes arrived by now; if none, wait (advance the clock) for the next or ``deadline``."""
        inbox = self._inbox
        if not inbox or inbox[0][0] > self.clock.now():
            if not inbox or inbox[0][0] > deadline:
                self.clock.advance_to(deadline)
                return b""
            self.clock.advance_to(inbox[0][0])
        out = bytearray()
        now = self.clock.now()
        while inbox and inbox[0][0] <= now and len(out) < size:
            t, chunk = inbox.popleft()
            take = size - len(out)
            out += chunk[:take]
            if len(chunk) > take:
                inbox.appendleft((t, chunk[take:]))
        return bytes(out)

    def discard_input(self) -> None:
        """Drop the bytes that have arrived; those still on the wire arrive later, as on a tty."""
        now = self.clock.now()
        while self._inbox and self._inbox[0][0] <= now:
            self._inbox.popleft()

