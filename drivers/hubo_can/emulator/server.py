"""The Hubo CAN emulator: every board of a robot answering on two python-can buses, and the loopback hub.

One thread per bus receives frames, hands them to the robot's :class:`~.boards.Boards`
and sends the replies on the same bus object (one bus object per emulated
bus, never one per board). A lockstep data request that arrives while a
reference cycle is partly received waits here (the other bus's thread may
still be delivering references) until the cycle steps or ``defer_timeout``
passes; in real time a clock thread steps the boards every period.
:class:`RemoteHub` serves the emulator's virtual buses to a driver in another
process (python-can-remote, 127.0.0.1 only). See
:mod:`.boards` for the time model and :mod:`.faults` for what
:meth:`HuboCanEmulator.inject` can do.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from typing import Any

import can
import numpy as np

from conductor.platform import Platform
from conductor_drivers.emulation.backend import JointBackend
from conductor_drivers.hubo_can.frame import Frame, FrameError
from conductor_platforms.hubo_can_boards import HuboCanTable

from .boards import Boards, EmulatorConfig
from .faults import Fault, bus_off_message


class HuboCanEmulator:
    """All boards of ``table`` answering on ``buses`` (index = bus number).

    Args:
        platform: joint order and sensors; every platform joint must be in the table.
        table: the robot's boards.
        buses: one python-can bus object per robot bus (0 lower body, 1 upper body).
        backend: what moves the joints (default: first-order joints, robot standing).
        config: timing and board behaviour.

    Attributes:
        boards: the emulated boards (the bus threads hold the emulator's lock while they use them).
    """

    def __init__(self, platform: Platform, table: HuboCanTable, buses: Sequence[can.BusABC],
                 backend: JointBackend | None = None, config: EmulatorConfig | None = None):
        if len(buses) != 2:
            raise ValueError(f"the Hubo emulator needs 2 buses (lower, upper body), got {len(buses)}")
        self.boards = Boards(platform, table, backend, config)
        self.config = self.boards.config
        self.buses = list(buses)
        self._lock = threading.RLock()
        self._stepped = threading.Condition(self._lock)
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []

    # -- lifecycle -------------------------------------------------------------

    def start(self) -> HuboCanEmulator:
        """Start serving both buses (and the clock thread in real time)."""
        self._stop.clear()
        targets = [(self._serve, (b,)) for b in range(2)]
        if not self.config.lockstep:
            targets.append((self._clock, ()))
        for target, args in targets:
            thread = threading.Thread(target=target, args=args, name=f"hubo-can-emulator-{len(self._threads)}",
                                      daemon=True)
            thread.start()
            self._threads.append(thread)
        return self

    def stop(self) -> None:
        """Stop the threads (the buses stay open; their owner shuts them down)."""
        self._stop.set()
        with self._stepped:
            self._stepped.notify_all()
        for thread in self._threads:
            thread.join(timeout=2.0)
        self._threads.clear()

    def __enter__(self) -> HuboCanEmulator:
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        self.stop()

    # -- faults and figures, under the lock --------------------------------------

    def inject(self, fault: Fault) -> None:
        """Inject ``fault`` from now on (see :mod:`.faults`)."""
        with self._lock:
            self.boards.inject(fault)
            self._announce()

    def schedule(self, fault: Fault, cycle: int) -> None:
        """Inject ``fault`` when the emulator reaches ``cycle``."""
        with self._lock:
            self.boards.schedule(fault, cycle)
            self._announce()

    def clear_faults(self) -> None:
        """Remove every injected and scheduled fault."""
        with self._lock:
            self.boards.clear_faults()

    def stats(self) -> dict[str, Any]:
        """Cycles (and those closed without every reference), bus load per bus, unanswered commands."""
        with self._lock:
            return self.boards.stats()

    def reset_stats(self) -> None:
        """Start the bus meters and counters afresh."""
        with self._lock:
            self.boards.reset_stats()

    def joint_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The backend's (positions, velocities, torques), read under the emulator lock."""
        with self._lock:
            return self.boards.joint_state()

    # -- serving -----------------------------------------------------------------

    def _serve(self, bus: int) -> None:
        channel = self.buses[bus]
        while not self._stop.is_set():
            try:
                msg = channel.recv(timeout=0.05)
            except can.CanError:
                continue
            if msg is None or msg.is_error_frame or msg.is_remote_frame or msg.is_extended_id:
                continue
            try:
                frame = Frame(msg.arbitration_id, bytes(msg.data))
            except FrameError:
                continue
            with self._lock:
                before = self.boards.cycles
                replies = self.boards.handle(bus, frame, time.monotonic, self._wait_for_cycle)
                if self.boards.cycles != before:
                    self._stepped.notify_all()
                self._announce()
            for reply in replies:
                try:
                    channel.send(can.Message(arbitration_id=reply.can_id, data=reply.data, is_extended_id=False))
                except can.CanError:
                    break

    def _announce(self) -> None:
        """Send the error frame of every bus that went bus-off; wake waiting requests (lock held)."""
        notices = self.boards.take_notices()
        for bus in notices:
            self.buses[bus].send(bus_off_message())
        if notices:
            self._stepped.notify_all()

    def _clock(self) -> None:
        period = self.config.period
        deadline = time.monotonic() + period
        while not self._stop.wait(max(0.0, deadline - time.monotonic())):
            with self._lock:
                self.boards.step(period)
                self._stepped.notify_all()
                self._announce()
            deadline += period

    def _wait_for_cycle(self) -> None:
        """Hold a data request (lock held) while a reference cycle is partly received; close it on timeout."""
        boards = self.boards
        deadline = time.monotonic() + self.config.defer_timeout
        cycles = boards.cycles
        while boards.cycles == cycles and not self._stop.is_set() and boards.cycle_open():
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                boards.close_incomplete_cycle()
                self._stepped.notify_all()
                return
            self._stepped.wait(remaining)


class RemoteHub:
    """Serves virtual channels to other processes with python-can-remote, on 127.0.0.1 only.

    Args:
        channels: virtual channel names, one server each.
        ports: TCP port per channel; 0 picks a free port.
    """

    HOST = "127.0.0.1"

    def __init__(self, channels: Sequence[str], ports: Sequence[int] | None = None):
        from can_remote.server import RemoteServer

        ports = list(ports) if ports is not None else [0] * len(channels)
        if len(ports) != len(channels):
            raise ValueError(f"{len(channels)} channels but {len(ports)} ports")
        self.channels = list(channels)
        self._servers = []
        try:
            for channel, port in zip(channels, ports):
                self._servers.append(RemoteServer(self.HOST, port, channel=channel, interface="virtual"))
        except BaseException:
            self.close()
            raise
        self._threads: list[threading.Thread] = []

    @property
    def urls(self) -> list[str]:
        """``ws://127.0.0.1:PORT/`` of each channel, for :func:`open_bus` with ``remote``."""
        return [f"ws://{self.HOST}:{server.server_port}/" for server in self._servers]

    def start(self) -> RemoteHub:
        """Serve in background threads."""
        for server in self._servers:
            thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.1},
                                      name="hubo-can-remote-hub", daemon=True)
            thread.start()
            self._threads.append(thread)
        return self

    def close(self) -> None:
        """Stop serving and release the ports."""
        for server in self._servers:
            if self._threads:
                server.shutdown()
            server.server_close()
        for thread in self._threads:
            thread.join(timeout=2.0)
        self._threads.clear()
        self._servers.clear()
