"""A Dynamixel servo chain behind a pseudo-terminal, served by a thread.

``os.openpty()`` gives a real ``/dev/pts/N`` that pyserial and ROBOTIS's SDK
open like a USB adapter. The emulator thread reads instructions from the
master side, lets the :class:`~.chain.ServoChain` execute them and writes the
status packets back. A pty moves bytes instantly and ignores the baud rate,
so the thread models the wire: an instruction occupies the line for its
length at the configured baud, each reply starts after its device's return
delay and takes its own wire time, and every reply is written when its last
byte would have arrived. The slave fd stays open for the emulator's life, so
clients may close and reopen the port. With a USB-serial adapter in the
config (:mod:`.adapter`), instructions reach the line at the adapter's next USB
frame and replies are written when the adapter would hand them to the host.
"""

from __future__ import annotations

import logging
import os
import select
import termios
import threading
import time
import tty

from ..timing import fine_timer_slack
from .backend import ServoJoints
from .chain import EmulatorConfig, ServoChain
from .device import EmulatedDevice
from .faults import FaultInjector

log = logging.getLogger(__name__)


class DynamixelEmulator:
    """Serve a servo chain on a pty until :meth:`stop`.

    Args:
        config: what to emulate.
        backend: physics of the servos and sensor nodes (default: first-order
            servos held in the air, :meth:`ServoJoints.held_in_the_air`).
        faults: fault plans (default: none; reachable as :attr:`faults`).
    """

    def __init__(self, config: EmulatorConfig, backend: ServoJoints | None = None,
                 faults: FaultInjector | None = None):
        self.config = config
        self.chain = ServoChain.from_config(config, backend, faults, now=time.perf_counter())
        self.backend = self.chain.backend
        self.faults = self.chain.faults
        #: Exceptions raised while serving a packet (a bug if not empty).
        self.failures: list[BaseException] = []
        #: Instruction packets served.
        self.packets = 0
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self._master, False)
        self.port = os.ttyname(self._slave)
        self._wake_r, self._wake_w = os.pipe()
        self._thread: threading.Thread | None = None
        self._stopping = False

    def __enter__(self) -> DynamixelEmulator:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def device(self, device_id: int) -> EmulatedDevice:
        """The emulated device with id ``device_id`` (for tests to inspect)."""
        return self.chain.by_id[device_id]

    def start(self) -> str:
        """Start serving; returns the port path (``/dev/pts/N``)."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._serve, name=f"dynamixel-emulator {self.port}", daemon=True)
            self._thread.start()
        return self.port

    def stop(self) -> None:
        """Stop the thread and close the pty; idempotent."""
        if self._stopping:
            return
        self._stopping = True
        os.write(self._wake_w, b"x")
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        for fd in (self._master, self._slave, self._wake_r, self._wake_w):
            os.close(fd)
        self.backend.close()

    def _receive(self) -> bytes | None:
        """The next chunk from the client; None when stopping."""
        ready, _, _ = select.select([self._master, self._wake_r], [], [])
        if self._wake_r in ready:
            return None
        try:
            return os.read(self._master, 4096)
        except BlockingIOError:
            return b""
        except OSError:  # no client has the port open right now
            time.sleep(0.001)
            return b""

    def _serve(self) -> None:
        fine_timer_slack()
        parser = self.chain.codec.parser(status=False)
        bus_free = first_byte = 0.0
        while True:
            data = self._receive()
            if data is None:
                return
            now = time.perf_counter()
            if not parser.pending:
                first_byte = now
            adapter = self.config.adapter
            for packet in parser.feed(data):
                on_line = adapter.to_line(first_byte) if adapter else first_byte
                end = max(on_line, bus_free) + self.chain.instruction_time(packet)
                try:
                    bus_free = self._answer(packet, end)
                except Exception as exc:  # keep serving; tests check `failures`
                    log.exception("emulator %s: failed on %s", self.port, packet.describe())
                    self.failures.append(exc)
                    bus_free = end
                first_byte = bus_free
                self.packets += 1
            if parser.pending:
                first_byte = now

    def _answer(self, packet, instruction_end: float) -> float:
        """Execute ``packet`` and send its replies on modeled time; returns when the bus is free."""
        spin = self.config.spin_us * 1e-6
        on_line = self.chain.reply_schedule(self.chain.handle(packet, time.perf_counter()), instruction_end)
        adapter = self.config.adapter
        if adapter is None:  # each reply written when its last byte is on the line, made as it goes
            bus_free = instruction_end
            for bus_free, frame in on_line:
                self._write_at(bus_free, frame, spin)
            return bus_free
        on_line = list(on_line)
        for at, chunk in adapter.to_host(on_line, self.chain.byte_time):
            self._write_at(at, chunk, spin)
        return on_line[-1][0] if on_line else instruction_end

    def _write_at(self, at: float, data: bytes, spin: float) -> None:
        """Write ``data`` to the client at ``at`` (``perf_counter``), or at once without modeled wire time."""
        if self.config.model_wire_time:
            wait_until(at, spin)
        self._send(data)

    def _send(self, frame: bytes) -> None:
        """Write a reply; if nobody has read the earlier ones (a full pty buffer), drop those first."""
        try:
            os.write(self._master, frame)
        except BlockingIOError:
            termios.tcflush(self._slave, termios.TCIFLUSH)
            os.write(self._master, frame)


def wait_until(deadline: float, spin: float) -> None:
    """Sleep until ``spin`` seconds before ``deadline`` (``perf_counter``), then busy-wait."""
    delay = deadline - time.perf_counter() - spin
    if delay > 0:
        time.sleep(delay)
    while time.perf_counter() < deadline:
        pass
