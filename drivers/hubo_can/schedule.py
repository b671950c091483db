"""What the driver asks the boards for in each control cycle, within a bus-time budget.

One cycle on each bus carries the references of every motor board (sent by
``write()``) and the requests of ``read()`` with their replies. A 1 Mbit/s bus
has 5000 bit times per 5 ms cycle; an 8-byte frame takes up to 135 of them with
worst-case bit stuffing (:func:`~.busload.frame_bits`). :class:`PollSchedule`
decides each cycle's requests:

- encoders of each board every ``encoder_divider[bus]`` cycles, F/T boards every
  ``ft_divider`` and the IMU every ``imu_divider`` cycles, staggered (item ``i``
  is due when ``(cycle + i) % divider == 0``) so every cycle carries about the
  same number of frames;
- the status of one board per bus every ``status_divider`` cycles, round robin,
  so a status flag (JAM, BIG, a controller that switched itself off) shows
  within ``boards on the bus × status_divider`` cycles;
- the currents of one board per bus, round robin, once each board's last
  current reading is at least ``current_divider`` cycles old, and only when
  the cycle's worst-case bus time stays within ``budget``: currents fill the
  room the other polls leave and never push a cycle over it. (On a bus whose
  other polls alone can exceed the budget, which the driver warns about,
  currents go at their divider regardless.)

The references, encoders, sensors and status are fixed by the dividers;
:meth:`PollSchedule.busiest` gives their busiest cycle, so a configuration that
cannot fit is known before the first cycle (the driver warns).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from conductor_drivers.hubo_can import codec, commands, sensors, status
from conductor_drivers.hubo_can.busload import frame_bits
from conductor_drivers.hubo_can.frame import Frame
from conductor_drivers.hubo_can.state_map import BoardMap
from conductor_platforms.hubo_can_boards import MotorBoard, SensorBoard


def worst_bits(frames: Sequence[Frame]) -> int:
    """Bus time of ``frames`` with worst-case bit stuffing [bit times]."""
    return sum(frame_bits(f, "worst") for f in frames)


def reference_bits(board: MotorBoard) -> int:
    """Worst-case bits of the reference frame(s) one cycle sends ``board``."""
    return worst_bits(codec.reference_frames(board, [0] * (2 if board.kind == "2ch" else board.channels)))


def encoder_bits(board: MotorBoard) -> int:
    """Worst-case bits of reading ``board``'s encoders: request(s) and reply(ies)."""
    parts = codec.encoder_parts(board)
    return sum(worst_bits([commands.encoder_request(board.bno, part if parts > 1 else None),
                           codec.encoder_frame(board, [0] * board.channels, part)]) for part in range(parts))


def status_bits(board: MotorBoard) -> int:
    """Worst-case bits of a status request and its reply."""
    return worst_bits([commands.status_request(board.bno),
                       status.status_frame(board, [status.MotorStatus()] * board.channels)])


def current_bits(board: MotorBoard) -> int:
    """Worst-case bits of a current request and its reply."""
    return worst_bits([commands.current_request(board.bno), codec.current_frame(board, [0.0] * board.channels)])


def sensor_bits(sensor: SensorBoard) -> int:
    """Worst-case bits of an F/T or IMU request and its reply."""
    if sensor.kind == "ft":
        return worst_bits([commands.ft_request(sensor.sbno), sensors.ft_frame(sensor.sbno, sensors.FtReading(0, 0, 0))])
    return worst_bits([commands.imu_request(sensor.sbno),
                       sensors.imu_frame(sensor.sbno, sensors.ImuReading(0, 0, 0, 0))])


@dataclass
class Polls:
    """The requests of one cycle.

    Attributes:
        encoders: boards whose encoders to read.
        ft: F/T boards to read.
        imu: IMU boards to read.
        status: boards whose status to read.
        currents: boards whose currents to read.
        bits: planned worst-case bits on bus 0 and bus 1, references included.
    """

    encoders: list[BoardMap] = field(default_factory=list)
    ft: list[SensorBoard] = field(default_factory=list)
    imu: list[SensorBoard] = field(default_factory=list)
    status: list[BoardMap] = field(default_factory=list)
    currents: list[BoardMap] = field(default_factory=list)
    bits: list[int] = field(default_factory=lambda: [0, 0])


class PollSchedule:
    """The requests of each control cycle (see the module docstring).

    Args:
        maps: motor boards with their joints.
        ft: F/T boards the driver reads.
        imu: IMU boards the driver reads.
        encoder_divider: bus 0 / bus 1 encoder dividers.
        ft_divider: F/T divider.
        imu_divider: IMU divider.
        status_divider: cycles between two status requests on a bus.
        current_divider: cycles a board's currents stay fresh.
        budget: bit times per cycle the requests may fill on each bus, references included.

    Attributes:
        current_boards: boards whose currents are polled (the driver drops those that never answered).
    """

    def __init__(self, maps: Sequence[BoardMap], ft: Sequence[SensorBoard], imu: Sequence[SensorBoard], *,
                 encoder_divider: Sequence[int], ft_divider: int, imu_divider: int, status_divider: int,
                 current_divider: int, budget: float):
        self.maps = list(maps)
        self.ft, self.imu = list(ft), list(imu)
        self.encoder_divider = list(encoder_divider)
        self.ft_divider, self.imu_divider = ft_divider, imu_divider
        self.status_divider, self.current_divider = status_divider, current_divider
        self.budget = budget
        self.current_boards: set[str] = {bm.board.name for bm in self.maps}
        self.on_bus = [[bm for bm in self.maps if bm.board.bus == b] for b in (0, 1)]
        self.references = [sum(reference_bits(bm.board) for bm in on_bus) for on_bus in self.on_bus]
        self._encoder = {bm.board.name: encoder_bits(bm.board) for bm in self.maps}
        self._status = {bm.board.name: status_bits(bm.board) for bm in self.maps}
        self._current = {bm.board.name: current_bits(bm.board) for bm in self.maps}
        self._sensor = {s.sensor: sensor_bits(s) for s in self.ft + self.imu}
        self._status_next = [0, 0]
        self._current_next = [0, 0]
        self._current_read: dict[str, int] = {}  # board → cycle of its last current request
        costliest = [max((self._current[bm.board.name] for bm in on_bus), default=0) for on_bus in self.on_bus]
        busiest, lightest = self._extremes()
        #: Per bus: whether current polls wait for room: the other polls fit the budget and leave room for a
        #: current in some cycle (else currents go at their divider regardless; the driver warns).
        self.capped = [high <= budget and low + cost <= budget for high, low, cost in zip(busiest, lightest, costliest)]

    def polls(self, cycle: int) -> Polls:
        """The requests of cycle ``cycle`` (cycles must come in order: round robins advance)."""
        polls = self._fixed(cycle)
        self._status_next = [n + 1 if on_bus and cycle % self.status_divider == 0 else n
                             for n, on_bus in zip(self._status_next, self.on_bus)]
        for bus, on_bus in enumerate(self.on_bus):
            for k in range(len(on_bus)):
                bm = on_bus[(self._current_next[bus] + k) % len(on_bus)]
                name = bm.board.name
                if name not in self.current_boards:
                    continue
                if cycle - self._current_read.get(name, -self.current_divider) < self.current_divider:
                    continue
                if self.capped[bus] and polls.bits[bus] + self._current[name] > self.budget:
                    break
                polls.currents.append(bm)
                polls.bits[bus] += self._current[name]
                self._current_read[name] = cycle
                self._current_next[bus] = (self._current_next[bus] + k + 1) % len(on_bus)
                break
        return polls

    def busiest(self) -> list[int]:
        """Worst-case bits of the busiest cycle on bus 0 and bus 1 without currents (one round of every divider)."""
        return self._extremes()[0]

    def _extremes(self) -> tuple[list[int], list[int]]:
        """Worst-case bits of the busiest and the lightest cycle per bus, without currents."""
        span = math.lcm(*self.encoder_divider, self.ft_divider, self.imu_divider, self.status_divider)
        saved = list(self._status_next)
        busiest, lightest = [0, 0], [math.inf, math.inf]
        for turn in range(max(len(b) for b in self.on_bus)):  # whichever board's status is due
            self._status_next = [turn, turn]
            for cycle in range(span):
                bits = self._fixed(cycle).bits
                busiest = [max(w, b) for w, b in zip(busiest, bits)]
                lightest = [min(w, b) for w, b in zip(lightest, bits)]
        self._status_next = saved
        return busiest, lightest

    def _fixed(self, cycle: int) -> Polls:
        """The cycle's encoders, sensors and status (no currents), with their planned bits."""
        polls = Polls(bits=list(self.references))
        for bus, on_bus in enumerate(self.on_bus):
            for bm in _due(on_bus, cycle, self.encoder_divider[bus]):
                polls.encoders.append(bm)
                polls.bits[bus] += self._encoder[bm.board.name]
            if on_bus and cycle % self.status_divider == 0:
                bm = on_bus[self._status_next[bus] % len(on_bus)]
                polls.status.append(bm)
                polls.bits[bus] += self._status[bm.board.name]
        for kind, sensors_, divider in (("ft", self.ft, self.ft_divider), ("imu", self.imu, self.imu_divider)):
            for s in _due(sensors_, cycle, divider):
                getattr(polls, kind).append(s)
                polls.bits[s.bus] += self._sensor[s.sensor]
        return polls


def _due(items: list, cycle: int, divider: int) -> list:
    """The items due this cycle when each is read every ``divider`` cycles, staggered."""
    return [item for i, item in enumerate(items) if (cycle + i) % divider == 0]
