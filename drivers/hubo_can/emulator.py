"""The Hubo CAN emulator: every board of a robot answering on two python-can buses.

One thread per bus receives frames, hands them to the addressed emulated board
(:mod:`~conductor_drivers.hubo_can.emu_boards`) and sends the replies on the
same bus object (one bus object per emulated bus, never one per board).

Time: in **lockstep** the backend advances one control period per reference
cycle, i.e. once every board whose controller is on (every board, while none
is on) has a reference not yet stepped (references are counted per board, so
two rounds make two steps). A
data request (encoder, current, F/T, IMU) that arrives while a cycle is partly
received waits for the step, so the driver reads the state after its last
references; after ``defer_timeout`` the cycle is closed without the missing
references. In **real time** a clock thread
advances the backend every period. Either way each step closes a cycle of the
per-bus :class:`~conductor_drivers.hubo_can.busload.BusMeter`, which counts
every frame seen on the bus (requests and replies) with its exact bit time.

Faults (:mod:`~conductor_drivers.hubo_can.faults`) are injected with
:meth:`HuboCanEmulator.inject`.
"""

from __future__ import annotations

import random
import threading
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import can
import numpy as np

from conductor.platform import Platform
from conductor_drivers.hubo_can.busload import BusMeter
from conductor_drivers.hubo_can.commands import Cmd, decode_command
from conductor_drivers.hubo_can.emu_backend import FirstOrderBackend, JointBackend
from conductor_drivers.hubo_can.emu_boards import (
    BoardConfig,
    EmulatedMotorBoard,
    EmulatedPowerBoard,
    EmulatedSensorBoard,
    Joints,
)
from conductor_drivers.hubo_can.faults import Fault
from conductor_drivers.hubo_can.frame import CAN_ERR_BUSOFF, CMD_ID, REF_BASE, SENSOR_REQUEST_ID, Frame, FrameError
from conductor_platforms.hubo_can_boards import HuboCanTable

_DATA_REQUESTS = (Cmd.ENCODER, Cmd.CURRENT, Cmd.POWER_READ)
_RUN_CHANGES = (Cmd.CONTROLLER_ON, Cmd.CONTROLLER_OFF, Cmd.DRIVER, Cmd.INITIALIZE)


@dataclass
class EmulatorConfig:
    """How the emulator keeps time.

    Attributes:
        period: control period [s]; the backend advances by it per step.
        lockstep: step per reference cycle (True) or by the wall clock (False).
        defer_timeout: longest wait of a data request for its cycle to complete [s].
        boards: behaviour of the emulated boards.
        seed: seed of the garbled-frame generator.
    """

    period: float = 0.005
    lockstep: bool = True
    defer_timeout: float = 0.5
    boards: BoardConfig = field(default_factory=BoardConfig)
    seed: int = 0


class HuboCanEmulator:
    """All boards of ``table`` answering on ``buses`` (index = bus number).

    Args:
        platform: joint order and sensors; every platform joint must be in the table.
        table: the robot's boards.
        buses: one python-can bus object per robot bus (0 lower body, 1 upper body).
        backend: what moves the joints; default :class:`FirstOrderBackend`.
        config: timing and board behaviour.
    """

    def __init__(self, platform: Platform, table: HuboCanTable, buses: Sequence[can.BusABC],
                 backend: JointBackend | None = None, config: EmulatorConfig | None = None):
        names = platform.joint_names
        missing = [n for n in names if n not in {j.joint for j in table.joints}]
        unknown = [j.joint for j in table.joints if j.joint not in names]
        if missing or unknown:
            raise ValueError(f"{table.robot} board table vs platform {platform.name}: "
                             f"joints without a board {missing}, board joints not in the platform {unknown}")
        if len(buses) != 2:
            raise ValueError(f"the Hubo emulator needs 2 buses (lower, upper body), got {len(buses)}")
        self.platform, self.table, self.buses = platform, table, list(buses)
        self.config = config or EmulatorConfig()
        self.backend = backend if backend is not None else FirstOrderBackend(platform)
        self.joints = Joints(self.backend, len(names))
        self.boards: dict[str, EmulatedMotorBoard] = {}
        self._motor: list[dict[int, EmulatedMotorBoard]] = [{}, {}]
        for board in table.boards:
            on_board = {j.channel: j for j in table.board_joints(board.name)}
            channels = [on_board.get(ch) for ch in range(board.channels)]
            indices = [names.index(j.joint) if j is not None else None for j in channels]
            emu = EmulatedMotorBoard(board, channels, indices, self.joints, self.config.boards)
            self.boards[board.name] = emu
            self._motor[board.bus][board.bno] = emu
        self.sensors = {s.sensor: EmulatedSensorBoard(s, self.backend) for s in table.sensors}
        self._sensor_by_bno = [{s.spec.bno: s for s in self.sensors.values() if s.spec.bus == b} for b in (0, 1)]
        self._sensor_by_sbno = [{s.spec.sbno: s for s in self.sensors.values() if s.spec.bus == b} for b in (0, 1)]
        self.power = (EmulatedPowerBoard(table.power_board, self.config.boards)
                      if table.power_board is not None else None)
        self.meters = [BusMeter(table.bitrate), BusMeter(table.bitrate)]
        self.cycles = 0
        self.incomplete_cycles = 0
        self.bad_frames = 0
        self.silent: set[str] = set()
        self.garbled: set[str] = set()
        self.bus_off: set[int] = set()
        self._rng = random.Random(self.config.seed)
        self._pending: Counter[str] = Counter()  # references received per running board, not yet stepped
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

    # -- faults ----------------------------------------------------------------

    def inject(self, fault: Fault) -> None:
        """Inject ``fault`` from now on (see :mod:`~conductor_drivers.hubo_can.faults`)."""
        with self._lock:
            if fault.kind == "bus_off":
                self.bus_off.add(fault.bus)
                error = can.Message(arbitration_id=CAN_ERR_BUSOFF, is_error_frame=True, is_extended_id=False,
                                    dlc=8, data=bytes(8))
                self.buses[fault.bus].send(error)
                self._stepped.notify_all()
                return
            board = self.boards.get(fault.board)
            if board is None and fault.board not in self.sensors:
                raise ValueError(f"{self.table.robot} has no board {fault.board!r}")
            if fault.kind == "silent":
                self.silent.add(fault.board)
            elif fault.kind == "garble":
                self.garbled.add(fault.board)
            elif board is None:
                raise ValueError(f"{fault.kind} fault needs a motor board, {fault.board!r} is a sensor board")
            elif fault.kind == "encoder_jump":
                board.jumps[fault.channel] += fault.counts
            else:
                board.forced[fault.channel].add(fault.flag)

    def clear_faults(self) -> None:
        """Remove every injected fault."""
        with self._lock:
            self.silent.clear()
            self.garbled.clear()
            self.bus_off.clear()
            for board in self.boards.values():
                board.jumps = [0] * len(board.jumps)
                board.forced = [set() for _ in board.forced]

    # -- figures ---------------------------------------------------------------

    def stats(self) -> dict[str, Any]:
        """Cycles (and those closed without every reference), bus load per bus, unanswered commands."""
        with self._lock:
            return {
                "cycles": self.cycles,
                "incomplete_cycles": self.incomplete_cycles,
                "bad_frames": self.bad_frames,
                "buses": [m.summary(self.config.period) for m in self.meters],
                "unsupported_commands": sum(b.unsupported for b in self.boards.values())
                + sum(s.unsupported for s in self.sensors.values()) + (self.power.unsupported if self.power else 0),
            }

    def reset_stats(self) -> None:
        """Start the bus meters and counters afresh."""
        with self._lock:
            self.meters = [BusMeter(self.table.bitrate), BusMeter(self.table.bitrate)]
            self.cycles = self.incomplete_cycles = self.bad_frames = 0

    def joint_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The backend's (positions, velocities, torques), read under the emulator lock."""
        with self._lock:
            return self.backend.joint_state()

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
            for reply in self._handle(bus, frame):
                try:
                    channel.send(can.Message(arbitration_id=reply.can_id, data=reply.data, is_extended_id=False))
                except can.CanError:
                    break

    def _clock(self) -> None:
        period = self.config.period
        deadline = time.monotonic() + period
        while not self._stop.wait(max(0.0, deadline - time.monotonic())):
            with self._lock:
                self._step(period)
            deadline += period

    def _handle(self, bus: int, frame: Frame) -> list[Frame]:
        with self._lock:
            if bus in self.bus_off:
                return []
            self.meters[bus].add(frame)
            try:
                source, replies = self._dispatch(bus, frame)
            except FrameError:
                self.bad_frames += 1
                return []
            if source in self.silent or bus in self.bus_off:
                return []
            if source in self.garbled:
                replies = [self._garble(r) for r in replies]
            for reply in replies:
                self.meters[bus].add(reply)
            return replies

    def _dispatch(self, bus: int, frame: Frame) -> tuple[str | None, list[Frame]]:
        can_id = frame.can_id
        if REF_BASE <= can_id < REF_BASE + 0x30:
            board = self._motor[bus].get(can_id - REF_BASE)
            if board is None:
                return None, []
            if board.reference(frame) and board.board.name in self._expected():
                self._pending[board.board.name] += 1
            if self.config.lockstep and self._cycle_complete():
                self._step(self.config.period)
            return board.board.name, []
        if can_id not in (CMD_ID, SENSOR_REQUEST_ID):
            return None, []
        cmd = decode_command(frame)
        if can_id == SENSOR_REQUEST_ID:
            sensor = self._sensor_by_sbno[bus].get(cmd.target)
            if sensor is None:
                return None, []
            self._wait_for_cycle()
            return sensor.spec.sensor, sensor.request(cmd)
        if cmd.code in _DATA_REQUESTS:
            self._wait_for_cycle()
        now = time.monotonic()
        motor = self._motor[bus].get(cmd.target)
        if motor is not None:
            q, _, tau = self.backend.joint_state()
            replies = motor.command(cmd, now, q, tau)
            if cmd.code in _RUN_CHANGES:  # a cycle counts references received while running
                self._pending.pop(motor.board.name, None)
            return motor.board.name, replies
        sensor = self._sensor_by_bno[bus].get(cmd.target)
        if sensor is not None:
            return sensor.spec.sensor, sensor.command(cmd)
        if self.power is not None and cmd.target == self.power.bno and bus == self.table.power_bus:
            _, _, tau = self.backend.joint_state()
            total = sum(sum(b.currents(tau)) for b in self.boards.values())
            return "power", self.power.command(cmd, total)
        return None, []

    # -- time ----------------------------------------------------------------------

    def _expected(self) -> set[str]:
        """Boards whose references make a cycle: the running ones, or every board while none runs."""
        live = {name: b for name, b in self.boards.items() if b.board.bus not in self.bus_off}
        running = {name for name, b in live.items() if b.running}
        return running or set(live)

    def _cycle_complete(self) -> bool:
        expected = self._expected()
        return bool(expected) and all(self._pending[name] > 0 for name in expected)

    def _wait_for_cycle(self) -> None:
        """Hold a data request while a reference cycle is partly received; step anyway on timeout."""
        if not self.config.lockstep:
            return
        deadline = time.monotonic() + self.config.defer_timeout
        cycles = self.cycles
        while self.cycles == cycles and not self._stop.is_set():
            expected = self._expected()
            if not any(self._pending[name] > 0 for name in expected) or self._cycle_complete():
                return
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                self.incomplete_cycles += 1  # a board's references never came: close the cycle anyway
                self._step(self.config.period)
                return
            self._stepped.wait(remaining)

    def _step(self, dt: float) -> None:
        self.backend.advance(dt)
        for name in list(self._pending):
            self._pending[name] -= 1
            if self._pending[name] <= 0:
                del self._pending[name]
        self.cycles += 1
        for meter in self.meters:
            meter.end_cycle()
        self._stepped.notify_all()

    def _garble(self, frame: Frame) -> Frame:
        length = self._rng.randrange(frame.dlc) if frame.dlc else 0
        return Frame(frame.can_id, bytes(self._rng.getrandbits(8) for _ in range(length)))
