"""A Dynamixel servo chain behind a pseudo-terminal, served by a thread.

``os.openpty()`` gives a real ``/dev/pts/N`` that pyserial and ROBOTIS's SDK
open like a USB adapter. The emulator thread reads instructions from the
master side, lets the :class:`~.chain.ServoChain` execute them and writes the
status packets back. A pty moves bytes instantly and ignores the baud rate,
so the thread models the wire: an instruction occupies the line for its
length at the configured baud, each reply starts after its device's return
delay and takes its own wire time, and every reply is written when its last
byte would have arrived. The slave fd stays open for the emulator's life, so
clients may close and reopen the port.
"""

from __future__ import annotations

import logging
import os
import select
import termios
import threading
import time
import tty
from dataclasses import dataclass, field

from .backends import FirstOrderBackend, ServoBackend
from .chain import ServoChain
from .emulated_device import EmulatedDevice, EmulatedSensorNode, EmulatedServo
from .faults import FaultInjector
from .models import servo_model
from .sensor_node import NODE_TABLES
from .timing import BITS_PER_BYTE, fine_timer_slack

log = logging.getLogger(__name__)

#: Servo model used when none is given, per protocol.
DEFAULT_MODEL = {1: "RX-28", 2: "XM430-W350"}


@dataclass
class EmulatorConfig:
    """What to emulate.

    Attributes:
        protocol: 1 or 2.
        ids: servo ids on the chain.
        model: servo model name (default RX-28 for protocol 1, XM430-W350 for 2).
        baud: line rate [bit/s]; every device is set to it.
        return_delay_us: initial Return Delay Time of every device [µs].
        sensor_nodes: sensor node id → kind (``"ft"`` or ``"imu"``).
        model_wire_time: False to answer as fast as possible (lockstep runs).
        spin_us: the last part of every modeled wait that is busy-waited rather
            than slept (a sleep wakes tens of µs late) [µs].
    """

    protocol: int = 1
    ids: tuple[int, ...] = tuple(range(1, 23))
    model: str | None = None
    baud: float = 1_000_000
    return_delay_us: float = 0.0
    sensor_nodes: dict[int, str] = field(default_factory=dict)
    model_wire_time: bool = True
    spin_us: float = 50.0

    def devices(self) -> list[EmulatedDevice]:
        """Fresh emulated devices for this configuration."""
        table = servo_model(self.model or DEFAULT_MODEL[self.protocol])
        delay = self.return_delay_us * 1e-6
        out: list[EmulatedDevice] = [EmulatedServo(table, i, self.protocol, self.baud, delay) for i in self.ids]
        for node_id, kind in self.sensor_nodes.items():
            if kind not in NODE_TABLES:
                raise ValueError(f"sensor node {node_id}: kind {kind!r} is not one of {sorted(NODE_TABLES)}")
            out.append(EmulatedSensorNode(NODE_TABLES[kind], kind, node_id, self.protocol, self.baud, delay))
        ids = [d.id for d in out]
        if len(set(ids)) != len(ids):
            raise ValueError(f"emulator: duplicate device ids in {sorted(ids)}")
        return out


class DynamixelEmulator:
    """Serve a servo chain on a pty until :meth:`stop`.

    Args:
        config: what to emulate.
        backend: physics of the servos and sensor nodes (default: first-order lag).
        faults: fault plans (default: none; reachable as :attr:`faults`).
    """

    def __init__(
        self, config: EmulatorConfig, backend: ServoBackend | None = None, faults: FaultInjector | None = None
    ):
        self.config = config
        self.faults = faults or FaultInjector()
        self.backend = backend or FirstOrderBackend()
        self.chain = ServoChain(config.devices(), config.protocol, config.baud, self.backend, self.faults)
        self.chain.power_on(time.perf_counter())
        #: Exceptions raised while serving a packet (a bug if not empty).
        self.failures: list[BaseException] = []
        #: Instruction packets served.
        self.packets = 0
        self._byte_time = BITS_PER_BYTE / config.baud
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
        overhead = self.chain.codec.instruction_overhead
        bus_free = first_byte = 0.0
        while True:
            data = self._receive()
            if data is None:
                return
            now = time.perf_counter()
            if not parser.pending:
                first_byte = now
            for packet in parser.feed(data):
                end = max(first_byte, bus_free) + (overhead + len(packet.params)) * self._byte_time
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
        replies = self.chain.handle(packet, time.perf_counter())
        t = instruction_end
        spin = self.config.spin_us * 1e-6
        for reply in replies:
            t += reply.device.return_delay + len(reply.frame) * self._byte_time
            if self.config.model_wire_time:
                wait_until(t, spin)
            self._send(reply.frame)
        return t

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
