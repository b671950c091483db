"""Pytest fixtures and helpers that start the emulated Hubo CAN boards.

- :func:`running_emulator`: an in-process emulator on two fresh python-can
  ``virtual`` channels (one bus object per emulated bus); the driver side opens
  its own bus objects on ``robot.channels``.
- :func:`emulator_process`: the ``conductor emulate hubo-can`` CLI in a
  subprocess behind the loopback remote hub; yields the two ``ws://`` URLs.
- :func:`fake_robot`: the emulated boards on the in-memory bus pair and a fake
  clock (no thread, no python-can bus): deterministic unit tests of timeouts,
  bring-up and fault paths; :func:`on_link` puts a driver on it.
- :class:`RawClient`: send frames and collect replies, for wire-level tests;
  :func:`settle` waits until the emulator handled every frame sent so far.
- fixtures ``drc_emulator`` and ``hubo2_emulator``.

Registered for every test module by ``tests/conftest.py`` (``pytest_plugins``).
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import time
import uuid
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import can
import pytest

from conductor.driver import Driver, DriverContext
from conductor.platform import Platform
from conductor.runtime import load_platform
from conductor.state import Schema, State
from conductor_drivers.emulation.backend import JointBackend
from conductor_drivers.emulation.clock import FakeClock
from conductor_drivers.hubo_can import commands
from conductor_drivers.hubo_can.decoder import Reply, ReplyDecoder
from conductor_drivers.hubo_can.driver import HuboCanDriver, HuboCanOptions
from conductor_drivers.hubo_can.emulator.boards import Boards, EmulatorConfig
from conductor_drivers.hubo_can.emulator.device import BoardConfig
from conductor_drivers.hubo_can.emulator.faults import Fault
from conductor_drivers.hubo_can.emulator.link import BoardsLink
from conductor_drivers.hubo_can.emulator.server import HuboCanEmulator
from conductor_drivers.hubo_can.frame import Frame
from conductor_drivers.hubo_can.link import CanLink, FrameLink
from conductor_drivers.hubo_can.tables import board_table
from conductor_drivers.hubo_can.transport import open_bus, open_buses
from conductor_platforms.hubo_can_boards import HuboCanTable

#: Channel names a driver on the in-memory bus pair reports (they name nothing real).
FAKE_CHANNELS = ["memory0", "memory1"]


@dataclass
class EmulatedRobot:
    """A running emulator and what a driver needs to reach it.

    Attributes:
        platform: the robot.
        table: its boards.
        emulator: the running emulator.
        interface: python-can interface of ``channels``.
        channels: bus 0 and bus 1 channels for the driver side.
    """

    platform: Platform
    table: HuboCanTable
    emulator: HuboCanEmulator
    interface: str
    channels: list[str]

    @property
    def boards(self) -> Boards:
        """The emulated boards."""
        return self.emulator.boards

    def inject(self, fault: Fault) -> None:
        """Inject ``fault`` now."""
        self.emulator.inject(fault)


@contextlib.contextmanager
def running_emulator(platform_name: str = "drc_hubo", *, backend: JointBackend | None = None,
                     lockstep: bool = True, home_duration: float = 0.01,
                     period: float = 0.005) -> Iterator[EmulatedRobot]:
    """Start an emulator on two new virtual channels; stop it and close its buses on exit."""
    platform = load_platform(platform_name)
    table = board_table(platform)
    tag = uuid.uuid4().hex[:8]
    channels = [f"test-{tag}-bus0", f"test-{tag}-bus1"]
    buses = open_buses("virtual", channels)
    config = EmulatorConfig(period=period, lockstep=lockstep, boards=BoardConfig(home_duration=home_duration))
    emulator = HuboCanEmulator(platform, table, buses, backend, config)
    try:
        with emulator:
            yield EmulatedRobot(platform, table, emulator, "virtual", channels)
    finally:
        for bus in buses:
            bus.shutdown()


@contextlib.contextmanager
def emulator_process(platform_name: str, *extra: str,
                     timeout: float = 60.0) -> Iterator[tuple[list[str], subprocess.Popen]]:
    """Run the emulator CLI with ``--interface remote`` in a subprocess; yields (bus URLs, process)."""
    cmd = [sys.executable, "-c", "import sys; from conductor_drivers.hubo_can.emulator.cli import main; "
           "sys.exit(main(sys.argv[1:]))", "--platform", platform_name, "--interface", "remote", *extra]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        deadline = time.monotonic() + timeout
        line = ""
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if "emulator ready" in line or proc.poll() is not None:
                break
        if "emulator ready" not in line:
            proc.kill()
            raise RuntimeError(f"emulator did not start: {line!r} {proc.stderr.read()}")
        fields = dict(part.split("=", 1) for part in line.split() if "=" in part)
        yield [fields["bus0"], fields["bus1"]], proc
    finally:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


@dataclass
class FakeRobot:
    """Emulated boards on the in-memory bus pair (see :func:`fake_robot`).

    Attributes:
        platform: the robot.
        table: its boards.
        boards: the emulated boards.
        link: the bus pair (a driver's :class:`FrameLink`).
    """

    platform: Platform
    table: HuboCanTable
    boards: Boards
    link: BoardsLink

    def inject(self, fault: Fault) -> None:
        """Inject ``fault`` now."""
        self.link.inject(fault)


def fake_robot(platform_name: str = "drc_hubo", *, backend: JointBackend | None = None,
               home_duration: float = 0.01, period: float = 0.005) -> FakeRobot:
    """Lockstep emulated boards of ``platform_name`` on a :class:`BoardsLink` and a fresh :class:`FakeClock`."""
    platform = load_platform(platform_name)
    table = board_table(platform)
    config = EmulatorConfig(period=period, boards=BoardConfig(home_duration=home_duration))
    boards = Boards(platform, table, backend, config)
    return FakeRobot(platform, table, boards, BoardsLink(boards, FakeClock()))


def on_link(driver: Driver, link: FrameLink) -> Driver:
    """``driver`` opening ``link`` at configure instead of its python-can buses."""
    driver._open_link = lambda: link
    return driver


@contextlib.contextmanager
def driven(platform_name: str = "drc_hubo", safe_mode: str = "torque_off", backend=None, activate: bool = True,
           memory: bool = False, period: float = 0.005, faults: Sequence[Fault] = (),
           **options) -> Iterator[tuple[HuboCanDriver, State, Any]]:
    """A configured (and active) ``hubo_can`` driver on fresh emulated boards, its first-read state, the robot.

    Args:
        backend: ``backend(platform_name)`` makes the joint backend (default: first-order joints).
        memory: the boards on the in-memory bus pair and a fake clock (a :class:`FakeRobot`) rather than
            the threaded emulator on python-can virtual buses (an :class:`EmulatedRobot`).
        faults: injected before the driver configures.
        options: :class:`HuboCanOptions` fields.
    """
    joints = backend(platform_name) if backend else None
    route = (contextlib.nullcontext(fake_robot(platform_name, backend=joints, period=period)) if memory
             else running_emulator(platform_name, backend=joints, period=period))
    with route as robot:
        for fault in faults:
            robot.inject(fault)
        opts = HuboCanOptions(interface="virtual", channels=FAKE_CHANNELS if memory else robot.channels, **options)
        driver = HuboCanDriver(robot.platform, opts, DriverContext(period, True, safe_mode=safe_mode))
        if memory:
            on_link(driver, robot.link)
        state = State(Schema.for_platform(robot.platform))
        state["time"] = 0.0
        try:
            driver.configure()
            if activate:
                driver.activate()
                driver.read(state)
                state.assign("joint.*.cmd", state.view("joint.*.pos"))
            yield driver, state, robot
        finally:
            driver.safe_state()
            driver.close()


class RawClient:
    """Driver-side buses for wire-level tests: send frames, read decoded replies.

    Args:
        link: the two buses (see :meth:`to`).
        table: the robot's boards (for decoding).
    """

    def __init__(self, link: FrameLink, table: HuboCanTable):
        self.link = link
        self.decoder = ReplyDecoder(table)

    @classmethod
    def to(cls, robot: EmulatedRobot) -> RawClient:
        """A client on new python-can bus objects on ``robot.channels``."""
        return cls(CanLink([open_bus(robot.interface, ch) for ch in robot.channels]), robot.table)

    def send(self, bus: int, frame: Frame) -> None:
        """Send one frame on ``bus``."""
        self.link.send(bus, can.Message(arbitration_id=frame.can_id, data=frame.data, is_extended_id=False))

    def recv_frame(self, bus: int, timeout: float = 1.0) -> can.Message | None:
        """The next raw message on ``bus`` (None on timeout; messages on the other bus are dropped)."""
        deadline = self.link.now() + timeout
        while (item := self.link.receive(deadline)) is not None:
            if item[0] == bus:
                return item[1]
        return None

    def ask(self, bus: int, frame: Frame, timeout: float = 1.0) -> Reply | None:
        """Send ``frame`` and decode the reply (None on timeout); FrameError if it is malformed."""
        msg = self._exchange(bus, frame, timeout)
        return None if msg is None else self.decoder.decode(Frame(msg.arbitration_id, bytes(msg.data)))

    def ask_raw(self, bus: int, frame: Frame, timeout: float = 1.0) -> Frame | None:
        """Send ``frame`` and return the undecoded reply frame."""
        msg = self._exchange(bus, frame, timeout)
        return None if msg is None else Frame(msg.arbitration_id, bytes(msg.data))

    def close(self) -> None:
        """Release the buses."""
        self.link.close()

    def _exchange(self, bus: int, frame: Frame, timeout: float) -> can.Message | None:
        self.send(bus, frame)
        return self.recv_frame(bus, timeout)


def settle(robot: EmulatedRobot, buses: tuple[int, ...] = (0, 1)) -> None:
    """Return once the emulator has handled every frame already sent on ``buses``.

    Each bus object's frames reach the emulator in order, so the reply to a
    request sent now comes after everything sent before it.
    """
    client = RawClient.to(robot)
    try:
        for bus in buses:
            board = next(b for b in robot.table.boards if b.bus == bus)
            if client.ask(bus, commands.board_info_request(board.bno)) is None:
                raise TimeoutError(f"emulator bus {bus} did not answer")
    finally:
        client.close()


@pytest.fixture
def drc_emulator() -> Iterator[EmulatedRobot]:
    """DRC-Hubo's boards on a first-order backend, lockstep."""
    with running_emulator("drc_hubo") as robot:
        yield robot


@pytest.fixture
def hubo2_emulator() -> Iterator[EmulatedRobot]:
    """Hubo2+'s boards on a first-order backend, lockstep."""
    with running_emulator("hubo2") as robot:
        yield robot


__all__ = ["FAKE_CHANNELS", "EmulatedRobot", "FakeRobot", "RawClient", "drc_emulator", "driven", "emulator_process",
           "fake_robot", "hubo2_emulator", "on_link", "running_emulator", "settle"]
