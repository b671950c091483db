"""One request/reply exchange of the driver: what to ask, and what the answers mean.

:meth:`Poller.exchange` sends every request of the exchange, waits once for
all replies, then checks them in this order and raises
:class:`~conductor.errors.DriverError` on the first fault, naming the board,
its bus and joints:

1. a reply that did not arrive before the deadline,
2. (garbled frames are rejected while collecting, see :class:`~.bus_io.BusIO`),
3. a status error flag, or a controller that is off while it should run,
4. an encoder step larger than ``max_joint_step`` per cycle since the joint's last reading.

Decoded values land in :class:`Readings`.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field

import can
import numpy as np

from conductor.errors import DriverError
from conductor_drivers.hubo_can import commands
from conductor_drivers.hubo_can.bus_io import BusIO, Exchange, ReplyKey, as_message
from conductor_drivers.hubo_can.codec import PARTS_5CH, encoder_parts
from conductor_drivers.hubo_can.frame import Frame
from conductor_drivers.hubo_can.state_map import BoardMap, ft_values, imu_values
from conductor_drivers.hubo_can.status import MotorStatus
from conductor_platforms.hubo_can_boards import SensorBoard


@dataclass
class Readings:
    """The latest measured values, platform joint order.

    Attributes:
        pos: joint positions [rad].
        vel: joint velocities from successive cycles [rad/s].
        tau: joint torque magnitudes from the last current reply [N·m].
        counts: raw encoder counts by (board, channel).
        sensors: state-variable pattern (``ft.lfoot.*``) → values.
        status: board → per-channel status of its last status reply.
    """

    pos: np.ndarray
    vel: np.ndarray
    tau: np.ndarray
    counts: dict[tuple[str, int], int] = field(default_factory=dict)
    sensors: dict[str, np.ndarray] = field(default_factory=dict)
    status: dict[str, list[MotorStatus]] = field(default_factory=dict)


class Poller:
    """Requests, collects and checks the replies of the driver's boards.

    Args:
        io: the buses.
        maps: motor boards with their joints.
        period: control period, for velocities [s].
        max_joint_step: largest credible encoder change per cycle [rad].
        torque_constant: motor torque constant [N·m/A].
    """

    def __init__(self, io: BusIO, maps: list[BoardMap], period: float, max_joint_step: float,
                 torque_constant: float):
        self.io, self.maps = io, maps
        self.period = period
        self.max_joint_step = max_joint_step
        self.torque_constant = torque_constant
        n = sum(len(bm.joints) for bm in maps)
        self.readings = Readings(np.full(n, np.nan), np.zeros(n), np.full(n, np.nan))
        self.age = np.zeros(n)  # control cycles since each joint's last encoder reading
        self.timeouts = 0
        self.max_latency = 0.0
        self._bus = {bm.board.name: bm.board.bus for bm in maps} | {s.sensor: s.bus for s in io.table.sensors}
        self._maps = {bm.board.name: bm for bm in maps}
        self._requests = self._prepare_requests()

    def exchange(self, *, timeout: float, encoders: Sequence[BoardMap] | None = None,
                 ft: Sequence[SensorBoard] = (), imu: Sequence[SensorBoard] = (), currents: Sequence[BoardMap] = (),
                 status: Sequence[BoardMap] = (), running: bool = False, velocity: bool = False) -> None:
        """Send the requests, collect, check and decode (see the module docstring).

        Args:
            timeout: deadline for all replies [s].
            encoders: boards whose encoders to read; None = every board.
            ft: F/T boards to read.
            imu: IMU boards to read.
            currents: boards whose currents to read.
            status: boards whose status to read.
            running: the controllers must be on (checked on the status replies).
            velocity: one control period passed since the last exchange: update
                velocities (over the cycles since each joint's last reading) and
                check encoder jumps.

        Raises:
            DriverError: ``no_reply`` naming the boards whose replies are missing;
                ``bus_off`` when every board of a bus is silent and nothing at
                all arrived on it; the faults the replies show.
        """
        result = self._ask(timeout, encoders, ft, imu, currents, status)
        if result.missing:
            self.timeouts += 1
            raise self._missing_error(result, timeout)
        self._decode(result.replies, ft, imu, running, velocity)

    def exchange_optional(self, *, timeout: float, currents: Sequence[BoardMap]) -> set[str]:
        """Like :meth:`exchange` for replies a board may not send: returns the boards that did not answer."""
        result = self._ask(timeout, [], (), (), currents, ())
        self._decode(result.replies, [], [], False, False)
        return {source for _, source, _ in result.missing}

    def _ask(self, timeout: float, encoders: Sequence[BoardMap] | None, ft: Sequence[SensorBoard],
             imu: Sequence[SensorBoard], currents: Sequence[BoardMap], status: Sequence[BoardMap]) -> Exchange:
        """Send the requests and collect their replies."""
        io = self.io
        io.drain()
        expected: set[ReplyKey] = set()
        asked = [("encoder", bm.board.name) for bm in (self.maps if encoders is None else encoders)]
        asked += [("ft", s.sensor) for s in ft] + [("imu", s.sensor) for s in imu]
        asked += [("status", bm.board.name) for bm in status] + [("current", bm.board.name) for bm in currents]
        for what in asked:
            for bus, frame, message, key in self._requests[what]:
                io.send(bus, frame, what[0], message)
                expected.add(key)
        result = io.collect(expected, timeout)
        self.max_latency = max(self.max_latency, result.latency)
        return result

    def _prepare_requests(self) -> dict[tuple[str, str], list[tuple[int, Frame, can.Message, ReplyKey]]]:
        """Every request frame the driver sends, made once: (kind, source) → (bus, frame, message, reply key)."""
        out: dict[tuple[str, str], list[tuple[int, Frame, can.Message, ReplyKey]]] = {}

        def add(kind: str, source: str, bus: int, frame: Frame, first: int = 0) -> None:
            out.setdefault((kind, source), []).append((bus, frame, as_message(frame), (kind, source, first)))

        for bm in self.maps:
            board = bm.board
            parts = encoder_parts(board)
            for part in range(parts):
                add("encoder", board.name, board.bus, commands.encoder_request(board.bno, part if parts > 1 else None),
                    PARTS_5CH[part][0] if parts > 1 else 0)
            add("status", board.name, board.bus, commands.status_request(board.bno))
            add("current", board.name, board.bus, commands.current_request(board.bno))
        for s in self.io.table.sensors:
            request = commands.ft_request if s.kind == "ft" else commands.imu_request
            add(s.kind, s.sensor, s.bus, request(s.sbno))
        return out

    def _missing_error(self, result: Exchange, timeout: float) -> DriverError:
        """``no_reply`` naming every board whose replies are missing, or ``bus_off`` for a bus silent as a whole."""
        by_source: dict[str, list[str]] = defaultdict(list)
        for kind, source, _ in sorted(result.missing):
            by_source[source].append(kind)
        for bus in (0, 1):
            asked = {source for _, source, _ in result.missing | result.replies.keys() if self._bus[source] == bus}
            if len(asked) >= 2 and bus not in result.heard and all(s in by_source for s in asked):
                return self._silent_bus(bus, len(asked), timeout, (1 - bus) in result.heard)
        maps = {bm.board.name: bm for bm in self.maps}
        boards = [maps[s] for s in by_source if s in maps]
        where = [f"board{'s' if len(boards) > 1 else ''} "
                 + ", ".join(f"{bm.board.name} on bus {bm.board.bus}" for bm in boards)] if boards else []
        where += [f"{s.kind} board {s.sensor} on bus {s.bus}" for s in self.io.table.sensors if s.sensor in by_source]
        what = "; ".join(f"{source}: no {'/'.join(sorted(set(kinds)))}" for source, kinds in by_source.items())
        return DriverError.no_reply(", ".join(where), f"within {timeout * 1e3:.1f} ms ({what})",
                                    ids=[bm.board.bno for bm in boards],
                                    joints=[j.joint for bm in boards for j, _ in bm.joints])

    def _silent_bus(self, bus: int, boards: int, timeout: float, other_answered: bool) -> DriverError:
        """``bus_off``: none of the ``boards`` asked on ``bus`` answered, and no frame arrived on it."""
        io = self.io
        names, joints = io.on_bus(bus)
        other = f"while bus {1 - bus} answered" if other_answered else f"(bus {1 - bus} too was silent)"
        io.mark_down(bus, f"silent: no frame from any of its boards within {timeout * 1e3:.1f} ms")
        return DriverError.bus_off(
            io.bus_name(bus), f"no frame from any of the {boards} boards asked within {timeout * 1e3:.1f} ms "
            f"{other}; no bus-off error frame came (the route may not forward them); "
            f"unreachable boards {' '.join(names)}", joints=joints,
            hint="CAN wiring, termination, bitrate and board power, and that the bus's adapter or hub is running")

    def _decode(self, replies: dict, ft: list[SensorBoard], imu: list[SensorBoard], running: bool,
                velocity: bool) -> None:
        r = self.readings
        counts: dict[str, dict[int, int]] = {}
        for (kind, source, _), reply in replies.items():
            if kind == "encoder":
                first, values = reply.value
                board = counts.setdefault(source, {})
                for i, v in enumerate(values):
                    board[first + i] = v
            elif kind == "status":
                bm = self._maps[source]
                self._check_status(bm, reply.value, running)
                r.status[source] = reply.value
            elif kind == "current":
                for joint, index in self._maps[source].joints:
                    r.tau[index] = reply.value.amps[joint.channel] * self.torque_constant * joint.gear_ratio
        new_pos = r.pos.copy()
        updated = np.zeros(len(new_pos), dtype=bool)
        for name, board_counts in counts.items():
            for joint, index in self._maps[name].joints:
                value = board_counts.get(joint.channel)
                if value is not None:
                    r.counts[(name, joint.channel)] = value
                    new_pos[index] = joint.to_rad(value)
                    updated[index] = True
        if velocity:
            self.age += 1
            step = new_pos - r.pos
            jumped = updated & (np.abs(step) > self.max_joint_step * self.age)
            if np.any(jumped):
                raise self._jump_error(step, jumped)
            r.vel = np.where(updated, step / (self.age * self.period), r.vel)
            self.age[updated] = 0
        r.pos = new_pos
        for s in ft:
            reply = replies.get(("ft", s.sensor, 0))
            if reply is not None:
                r.sensors[f"ft.{s.sensor}.*"] = ft_values(reply.value, s)
        for s in imu:
            reply = replies.get(("imu", s.sensor, 0))
            if reply is not None:
                r.sensors[f"imu.{s.sensor}.*"] = imu_values(reply.value, s)

    def _check_status(self, bm: BoardMap, motors: list[MotorStatus], running: bool) -> None:
        board = f"board {bm.board.name} on bus {bm.board.bus}"
        for joint, _ in bm.joints:
            motor = motors[joint.channel]
            if motor.errors:
                raise DriverError.status(board, f"{' '.join(motor.errors)} on channel {joint.channel}",
                                         ids=[bm.board.bno], joints=[joint.joint])
            if running and not motor.controller_on:
                raise DriverError.status(board, f"its controller off on channel {joint.channel} (it switched "
                                         "itself off)", ids=[bm.board.bno], joints=[joint.joint])

    def _jump_error(self, step: np.ndarray, jumped: np.ndarray) -> DriverError:
        parts, boards, joints = [], [], []
        for bm in self.maps:
            for joint, index in bm.joints:
                if jumped[index]:
                    parts.append(f"{bm.board.name} channel {joint.channel} {step[index]:+.3f} rad")
                    boards.append(bm)
                    joints.append(joint.joint)
        names = sorted({f"{bm.board.name} on bus {bm.board.bus}" for bm in boards})
        return DriverError.encoder_jump(f"board{'s' if len(names) > 1 else ''} {', '.join(names)}",
                                        f"larger than {self.max_joint_step} rad in one cycle: {'; '.join(parts)}",
                                        ids=sorted({bm.board.bno for bm in boards}), joints=joints)
