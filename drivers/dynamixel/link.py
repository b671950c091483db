"""The byte link under the bus: the :class:`ByteLink` seam and its pyserial implementation.

The transactions (:mod:`.transactions`) see the wire only through a
:class:`ByteLink`: write bytes, read what arrived before a deadline, drop stale
input, and the clock those deadlines are on. :class:`SerialLink` is the real
one (a USB adapter, an emulator's pty, a pyserial URL); unit tests use
the in-memory link of the emulator
(:class:`conductor_drivers.dynamixel.emulator.link.ChainLink`), which feeds the
emulated chain directly on a fake clock, so retries, resync and fault paths run
deterministically with no pty, thread or sleep.

Changing ``Serial.timeout`` reconfigures the tty (a ``tcsetattr`` call), so a
hot loop must not set it per transaction. On POSIX ports :class:`SerialLink`
waits with ``select`` on the file descriptor and reads what has arrived; pyserial
URL ports without a descriptor (``loop://``, ``socket://``) fall back to
``Serial.read`` with the timeout set only when it changes.
"""

from __future__ import annotations

import logging
import os
import select
import time
from typing import Protocol

import serial

log = logging.getLogger(__name__)


class ByteLink(Protocol):
    """A half-duplex byte stream to a servo chain, with the clock its deadlines are on."""

    def write(self, data: bytes) -> None:
        """Send ``data`` completely."""

    def read(self, size: int, deadline: float) -> bytes:
        """Up to ``size`` bytes, waiting until some arrive or :meth:`now` reaches ``deadline`` [s]."""

    def discard_input(self) -> None:
        """Drop bytes received but not read (stale or late replies)."""

    def now(self) -> float:
        """The link's clock [s] (monotonic)."""

    def sleep(self, seconds: float) -> None:
        """Let ``seconds`` pass on the link's clock."""

    def close(self) -> None:
        """Release the link."""


def open_serial(port: str, baud: float, low_latency: bool = True) -> serial.Serial:
    """Open a device path or pyserial URL at ``baud`` (8N1, no flow control).

    ``low_latency`` asks the kernel driver (FTDI) to flush received bytes at
    once instead of after its latency timer; ports that cannot (a pty) ignore it.
    """
    if "://" in port:
        ser = serial.serial_for_url(port, baudrate=int(baud), timeout=0)
    else:
        ser = serial.Serial(port, baudrate=int(baud), timeout=0, exclusive=True)
        if low_latency:
            try:
                ser.set_low_latency_mode(True)
            except (OSError, ValueError, AttributeError) as exc:
                log.debug("port %s: low-latency mode unavailable (%s)", port, exc)
    return ser


class SerialLink:
    """A :class:`ByteLink` over an open pyserial port, on ``time.perf_counter``.

    Args:
        ser: the open port; :meth:`close` closes it.
    """

    def __init__(self, ser: serial.Serial):
        self.serial = ser
        fd = getattr(ser, "fd", None)
        self._fd: int | None = fd if isinstance(fd, int) and fd >= 0 else None
        self._timeout: float | None = None

    def write(self, data: bytes) -> None:
        """Send ``data`` completely."""
        if self._fd is None:
            self.serial.write(data)
            return
        try:
            sent = os.write(self._fd, data)
        except BlockingIOError:
            sent = 0
        if sent == len(data):
            return
        view = memoryview(data)[sent:]
        while view:
            try:
                sent = os.write(self._fd, view)
            except BlockingIOError:
                select.select([], [self._fd], [], 0.01)
                continue
            view = view[sent:]

    def read(self, size: int, deadline: float) -> bytes:
        """Up to ``size`` bytes, waiting until some arrive or ``deadline`` (``perf_counter``) passes."""
        remaining = deadline - time.perf_counter()
        if self._fd is None:
            timeout = max(remaining, 0.0)
            if timeout != self._timeout:
                self.serial.timeout = timeout
                self._timeout = timeout
            return self.serial.read(size)
        if remaining > 0:
            ready, _, _ = select.select([self._fd], [], [], remaining)
            if not ready:
                return b""
        try:
            return os.read(self._fd, size)
        except BlockingIOError:
            return b""

    def discard_input(self) -> None:
        """Drop bytes received but not read (stale or late replies)."""
        self.serial.reset_input_buffer()

    def now(self) -> float:
        """``time.perf_counter()`` [s]."""
        return time.perf_counter()

    def sleep(self, seconds: float) -> None:
        """``time.sleep``."""
        time.sleep(seconds)

    def close(self) -> None:
        """Close the port."""
        self.serial.close()
