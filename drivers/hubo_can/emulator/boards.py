"""Every emulated board of one robot on its two buses: one frame in, the reply frames out.

:class:`Boards` is pure bus logic, like the Dynamixel :class:`ServoChain`: it
hands each received frame to the addressed board (:mod:`.device`,
:mod:`.sensors`), applies the injected faults (:mod:`.faults`), meters every
frame with its exact bit time and keeps the emulator's time. It has no thread
and no bus object, so the python-can server (:mod:`.server`) and the in-memory
bus pair (:mod:`.link`) share it; each gives it its clock and its way of
waiting for a cycle.

Time: in **lockstep** the backend advances one control period per reference
cycle, i.e. once every board whose controller is on (every board, while none
is on) has a reference not yet stepped (references are counted per board, so
two rounds make two steps). A data request (encoder, current, F/T, IMU) or a
command that changes which boards run (controller on or off, driver, initialize)
that arrives while a cycle is partly received waits for the step (the caller's
``wait_for_cycle``): the driver reads the state after its last references, and
the cycle is judged by the boards that ran when its references were sent. The
threaded server serves each bus in its own thread, so without that wait the
bring-up references (sent to every board, then "controller on") made a step
only when bus 1 handled its references before bus 0 handled "controller on",
and runs differed in the 4th digit. After ``defer_timeout`` the caller closes
the cycle without the missing references. In **real time** the caller steps every period. Either way each
step closes a cycle of the per-bus :class:`~conductor_drivers.hubo_can.busload.BusMeter`.
"""

from __future__ import annotations

import random
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from conductor.platform import Platform
from conductor_drivers.emulation.backend import FirstOrderJoints, JointBackend
from conductor_drivers.hubo_can.busload import BusMeter
from conductor_drivers.hubo_can.commands import Cmd, decode_command
from conductor_drivers.hubo_can.frame import (
    CMD_ID,
    CURRENT_BASE,
    ENC_BASE,
    FT_BASE,
    IMU_BASE,
    INFO_BASE,
    REF_BASE,
    SENSOR_BOARD_MIN_BNO,
    SENSOR_REQUEST_ID,
    STATUS_BASE,
    Frame,
    FrameError,
)
from conductor_platforms.hubo_can_boards import HuboCanTable

from .backend import Joints
from .device import BoardConfig, EmulatedMotorBoard, EmulatedPowerBoard
from .faults import Fault
from .sensors import EmulatedSensorBoard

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


class Boards:
    """All boards of ``table`` (see the module docstring).

    Args:
        platform: joint order and sensors; every platform joint must be in the table.
        table: the robot's boards.
        backend: what moves the joints; default
            :meth:`~conductor_drivers.emulation.backend.FirstOrderJoints.standing`.
        config: timing and board behaviour.

    Attributes:
        motors: motor boards by name.
        sensors: F/T and IMU boards by sensor name.
        power: the power board, if the robot has one.
        joints: the robot's joint targets and enables.
        meters: per-bus frame meters (requests and replies).
        cycles: steps taken.
        incomplete_cycles: cycles closed without every reference.
        bad_frames: frames that did not decode.
        silent, bus_off: boards (buses) under those faults.
        garbled: board → probability each of its replies is garbled.
        muted: (board, reply kind) pairs never sent.
    """

    def __init__(self, platform: Platform, table: HuboCanTable, backend: JointBackend | None = None,
                 config: EmulatorConfig | None = None):
        names = platform.joint_names
        missing = [n for n in names if n not in {j.joint for j in table.joints}]
        unknown = [j.joint for j in table.joints if j.joint not in names]
        if missing or unknown:
            raise ValueError(f"{table.robot} board table vs platform {platform.name}: "
                             f"joints without a board {missing}, board joints not in the platform {unknown}")
        self.platform, self.table = platform, table
        self.config = config or EmulatorConfig()
        self.backend = backend if backend is not None else FirstOrderJoints.standing(platform)
        self.joints = Joints(self.backend, len(names))
        self.motors: dict[str, EmulatedMotorBoard] = {}
        self._motor: list[dict[int, EmulatedMotorBoard]] = [{}, {}]
        for board in table.boards:
            on_board = {j.channel: j for j in table.board_joints(board.name)}
            channels = [on_board.get(ch) for ch in range(board.channels)]
            indices = [names.index(j.joint) if j is not None else None for j in channels]
            emu = EmulatedMotorBoard(board, channels, indices, self.joints, self.config.boards)
            self.motors[board.name] = emu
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
        self.garbled: dict[str, float] = {}
        self.muted: set[tuple[str, str]] = set()
        self.bus_off: set[int] = set()
        self._rng = random.Random(self.config.seed)
        self._pending: Counter[str] = Counter()  # references received per running board, not yet stepped
        self._expected_boards: set[str] | None = None  # cache of _expected()
        self._scheduled: list[tuple[int, Fault]] = []  # (cycle, fault), by cycle
        self._notices: list[int] = []  # buses that went bus-off and must say so with an error frame

    # -- serving ---------------------------------------------------------------

    def handle(self, bus: int, frame: Frame, now: Callable[[], float],
               wait_for_cycle: Callable[[], None]) -> list[Frame]:
        """The reply frames to ``frame`` received on ``bus``; ``now()`` is the time [s].

        ``wait_for_cycle()`` is called for a lockstep data request that arrives
        while :meth:`cycle_open`; it returns once the cycle stepped or was closed.
        """
        if bus in self.bus_off:
            return []
        self.meters[bus].add(frame)
        try:
            source, replies = self._dispatch(bus, frame, now, wait_for_cycle)
        except FrameError:
            self.bad_frames += 1
            return []
        if source in self.silent or bus in self.bus_off:
            return []
        if self.muted:
            replies = [r for r in replies if (source, reply_kind(r)) not in self.muted]
        if source in self.garbled:
            rate = self.garbled[source]
            replies = [self._garble(r) if self._rng.random() < rate else r for r in replies]
        for reply in replies:
            self.meters[bus].add(reply)
        return replies

    def take_notices(self) -> list[int]:
        """Buses that went bus-off since the last call: the caller sends one error frame on each."""
        notices, self._notices = self._notices, []
        return notices

    def _dispatch(self, bus: int, frame: Frame, now: Callable[[], float],
                  wait_for_cycle: Callable[[], None]) -> tuple[str | None, list[Frame]]:
        can_id = frame.can_id
        if REF_BASE <= can_id < REF_BASE + 0x30:
            board = self._motor[bus].get(can_id - REF_BASE)
            if board is None:
                return None, []
            if board.reference(frame) and board.board.name in self._expected():
                self._pending[board.board.name] += 1
            if self.config.lockstep and self._cycle_complete():
                self.step(self.config.period)
            return board.board.name, []
        if can_id not in (CMD_ID, SENSOR_REQUEST_ID):
            return None, []
        cmd = decode_command(frame)
        defer = self.config.lockstep and (can_id == SENSOR_REQUEST_ID or cmd.code in _DATA_REQUESTS + _RUN_CHANGES)
        if can_id == SENSOR_REQUEST_ID:
            sensor = self._sensor_by_sbno[bus].get(cmd.target)
            if sensor is None:
                return None, []
            if defer and self.cycle_open():
                wait_for_cycle()
            return sensor.spec.sensor, sensor.request(cmd)
        if defer and self.cycle_open():
            wait_for_cycle()
        motor = self._motor[bus].get(cmd.target)
        if motor is not None:
            q, _, tau = self.backend.joint_state()
            replies = motor.command(cmd, now(), q, tau)
            if cmd.code in _RUN_CHANGES:  # a cycle counts references received while running
                self._pending.pop(motor.board.name, None)
                self._expected_boards = None
            return motor.board.name, replies
        sensor = self._sensor_by_bno[bus].get(cmd.target)
        if sensor is not None:
            return sensor.spec.sensor, sensor.command(cmd)
        if self.power is not None and cmd.target == self.power.bno and bus == self.table.power_bus:
            _, _, tau = self.backend.joint_state()
            total = sum(sum(b.currents(tau)) for b in self.motors.values())
            return "power", self.power.command(cmd, total)
        return None, []

    # -- time ------------------------------------------------------------------

    def cycle_open(self) -> bool:
        """True while a lockstep reference cycle is partly received (a data request must wait)."""
        expected = self._expected()
        return any(self._pending[name] > 0 for name in expected) and not self._cycle_complete()

    def close_incomplete_cycle(self) -> None:
        """Step although a board's references never came (the wait for them timed out)."""
        self.incomplete_cycles += 1
        self.step(self.config.period)

    def step(self, dt: float) -> None:
        """Advance the backend by ``dt`` [s], close the cycle, apply the faults due."""
        self.backend.advance(dt)
        for name in list(self._pending):
            self._pending[name] -= 1
            if self._pending[name] <= 0:
                del self._pending[name]
        self.cycles += 1
        for meter in self.meters:
            meter.end_cycle()
        while self._scheduled and self._scheduled[0][0] <= self.cycles:
            self.inject(self._scheduled.pop(0)[1])

    def _expected(self) -> set[str]:
        """Boards whose references make a cycle: the running ones, or every board while none runs.

        Asked for every frame; recomputed only after a command that changes which boards run or a bus-off.
        """
        if self._expected_boards is None:
            live = {name: b for name, b in self.motors.items() if b.board.bus not in self.bus_off}
            self._expected_boards = {name for name, b in live.items() if b.running} or set(live)
        return self._expected_boards

    def _cycle_complete(self) -> bool:
        expected = self._expected()
        return bool(expected) and all(self._pending[name] > 0 for name in expected)

    # -- faults ----------------------------------------------------------------

    def inject(self, fault: Fault) -> None:
        """Inject ``fault`` from now on (see :mod:`.faults`); a bus-off queues its error frame."""
        if fault.kind == "bus_off":
            self.bus_off.add(fault.bus)
            self._expected_boards = None
            self._notices.append(fault.bus)
            return
        board = self.motors.get(fault.board)
        power = fault.board == "power" and self.power is not None
        if board is None and fault.board not in self.sensors and not power:
            raise ValueError(f"{self.table.robot} has no board {fault.board!r}")
        if fault.kind == "mute":
            self.muted.add((fault.board, fault.reply))
        elif fault.kind == "silent":
            self.silent.add(fault.board)
        elif fault.kind == "garble":
            self.garbled[fault.board] = fault.rate
        elif board is None:
            raise ValueError(f"{fault.kind} fault needs a motor board, {fault.board!r} is a sensor board")
        elif fault.kind == "encoder_jump":
            board.jumps[fault.channel] += fault.counts
        else:
            board.forced[fault.channel].add(fault.flag)

    def schedule(self, fault: Fault, cycle: int) -> None:
        """Inject ``fault`` once :attr:`cycles` reaches ``cycle`` (at once if it has)."""
        if cycle <= self.cycles:
            self.inject(fault)
            return
        self._scheduled.append((cycle, fault))
        self._scheduled.sort(key=lambda item: item[0])

    def clear_faults(self) -> None:
        """Remove every injected and scheduled fault."""
        self.silent.clear()
        self.garbled.clear()
        self.muted.clear()
        self.bus_off.clear()
        self._expected_boards = None
        self._scheduled.clear()
        for board in self.motors.values():
            board.jumps = [0] * len(board.jumps)
            board.forced = [set() for _ in board.forced]

    def _garble(self, frame: Frame) -> Frame:
        length = self._rng.randrange(frame.dlc) if frame.dlc else 0
        return Frame(frame.can_id, bytes(self._rng.getrandbits(8) for _ in range(length)))

    # -- figures ---------------------------------------------------------------

    def stats(self) -> dict[str, Any]:
        """Cycles (and those closed without every reference), bus load per bus, unanswered commands."""
        return {
            "cycles": self.cycles,
            "incomplete_cycles": self.incomplete_cycles,
            "bad_frames": self.bad_frames,
            "buses": [m.summary(self.config.period) for m in self.meters],
            "unsupported_commands": sum(b.unsupported for b in self.motors.values())
            + sum(s.unsupported for s in self.sensors.values()) + (self.power.unsupported if self.power else 0),
        }

    def reset_stats(self) -> None:
        """Start the bus meters and counters afresh."""
        self.meters = [BusMeter(self.table.bitrate), BusMeter(self.table.bitrate)]
        self.cycles = self.incomplete_cycles = self.bad_frames = 0

    def joint_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The backend's (positions, velocities, torques)."""
        return self.backend.joint_state()


#: Reply kinds by the first CAN id of their range (:mod:`~conductor_drivers.hubo_can.frame`), highest first.
_REPLY_RANGES = ((CURRENT_BASE, "current"), (INFO_BASE, "info"), (STATUS_BASE, "status"), (ENC_BASE, "encoder"),
                 (IMU_BASE, "imu"), (FT_BASE, "ft"))


def reply_kind(frame: Frame) -> str:
    """What a reply frame carries, from its id: ``info``, ``current``, ``status``, ``encoder``, ``imu``, ``ft``.

    A sensor board's info reply (0x190 + BNO + 0x80) lies above the current
    range; the power board's reading (0x6E) counts as ``encoder``.
    """
    if frame.can_id >= INFO_BASE + 0x80 + SENSOR_BOARD_MIN_BNO:
        return "info"
    return next(kind for base, kind in _REPLY_RANGES if frame.can_id >= base)
