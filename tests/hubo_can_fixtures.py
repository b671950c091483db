"""Pytest fixtures and helpers that start the emulated Hubo CAN boards.

- :func:`running_emulator`: an in-process emulator on two fresh python-can
  ``virtual`` channels (one bus object per emulated bus); the driver side opens
  its own bus objects on ``robot.channels``.
- :func:`emulator_process`: the ``conductor emulate hubo-can`` CLI in a
  subprocess behind the loopback remote hub; yields the two ``ws://`` URLs.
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
from collections.abc import Iterator
from dataclasses import dataclass

import can
import pytest

from conductor.platform import Platform
from conductor.runtime import load_platform
from conductor_drivers.hubo_can import commands
from conductor_drivers.hubo_can.decoder import Reply, ReplyDecoder
from conductor_drivers.hubo_can.emu_backend import JointBackend
from conductor_drivers.hubo_can.emu_boards import BoardConfig
from conductor_drivers.hubo_can.emulator import EmulatorConfig, HuboCanEmulator
from conductor_drivers.hubo_can.frame import Frame
from conductor_drivers.hubo_can.tables import board_table
from conductor_drivers.hubo_can.transport import open_bus, open_buses
from conductor_platforms.hubo_can_boards import HuboCanTable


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
    cmd = [sys.executable, "-c", "import sys; from conductor_drivers.hubo_can.emulator_cli import main; "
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


class RawClient:
    """Driver-side buses for wire-level tests: send frames, read decoded replies."""

    def __init__(self, robot: EmulatedRobot):
        self.buses = [open_bus(robot.interface, ch) for ch in robot.channels]
        self.decoder = ReplyDecoder(robot.table)

    def send(self, bus: int, frame: Frame) -> None:
        """Send one frame on ``bus``."""
        self.buses[bus].send(can.Message(arbitration_id=frame.can_id, data=frame.data, is_extended_id=False))

    def recv_frame(self, bus: int, timeout: float = 1.0) -> can.Message | None:
        """The next raw message on ``bus`` (None on timeout)."""
        return self.buses[bus].recv(timeout)

    def ask(self, bus: int, frame: Frame, timeout: float = 1.0) -> Reply | None:
        """Send ``frame`` and decode the reply (None on timeout); FrameError if it is malformed."""
        self.send(bus, frame)
        msg = self.buses[bus].recv(timeout)
        if msg is None:
            return None
        return self.decoder.decode(Frame(msg.arbitration_id, bytes(msg.data)))

    def ask_raw(self, bus: int, frame: Frame, timeout: float = 1.0) -> Frame | None:
        """Send ``frame`` and return the undecoded reply frame."""
        self.send(bus, frame)
        msg = self.buses[bus].recv(timeout)
        return None if msg is None else Frame(msg.arbitration_id, bytes(msg.data))

    def close(self) -> None:
        """Shut the buses down."""
        for bus in self.buses:
            bus.shutdown()


def settle(robot: EmulatedRobot, buses: tuple[int, ...] = (0, 1)) -> None:
    """Return once the emulator has handled every frame already sent on ``buses``.

    Each bus object's frames reach the emulator in order, so the reply to a
    request sent now comes after everything sent before it.
    """
    client = RawClient(robot)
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


__all__ = ["EmulatedRobot", "RawClient", "drc_emulator", "emulator_process", "hubo2_emulator",
           "running_emulator", "settle"]
