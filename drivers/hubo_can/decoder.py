"""Classify and decode the frames boards send to the driver.

:class:`ReplyDecoder` maps each reply id of one robot's boards to its decoder.
:meth:`ReplyDecoder.decode` returns a :class:`Reply`, None for an id no board
of the robot uses, and raises :class:`~conductor_drivers.hubo_can.frame.FrameError`
(naming id and board) for a frame that does not fit its layout. It never raises
anything else, whatever the bytes (fuzzed in ``tests/test_hubo_can_fuzz.py``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

from conductor_drivers.hubo_can import codec, sensors, status
from conductor_drivers.hubo_can.frame import CURRENT_BASE, ENC_BASE, FT_BASE, IMU_BASE, STATUS_BASE, Frame, info_id
from conductor_platforms.hubo_can_boards import POWER_BOARD_BNO, HuboCanTable

ReplyKind = Literal["encoder", "status", "current", "ft", "imu", "tilt", "info", "power"]


@dataclass(frozen=True)
class Reply:
    """One decoded reply.

    Attributes:
        kind: what the frame carries.
        source: board name (``"JMC3"``), sensor name (``"lfoot"``) or ``"power"``.
        value: ``(first_channel, counts)`` for encoders, a list of
            :class:`~conductor_drivers.hubo_can.status.MotorStatus`, a
            :class:`~conductor_drivers.hubo_can.codec.CurrentReading`,
            :class:`~conductor_drivers.hubo_can.sensors.FtReading`,
            :class:`~conductor_drivers.hubo_can.sensors.ImuReading`, tilt raw
            values, :class:`~conductor_drivers.hubo_can.codec.BoardInfo` or
            :class:`~conductor_drivers.hubo_can.sensors.PowerReading`.
    """

    kind: ReplyKind
    source: str
    value: Any


class ReplyDecoder:
    """Decoder for the replies of every board in ``table`` (optionally one bus only)."""

    def __init__(self, table: HuboCanTable, bus: int | None = None):
        self._routes: dict[int, tuple[ReplyKind, str, Callable[[Frame], Any]]] = {}
        for board in table.boards:
            if bus is not None and board.bus != bus:
                continue
            self._add(ENC_BASE + board.bno, "encoder", board.name, lambda f, b=board: codec.decode_encoder(b, f))
            self._add(STATUS_BASE + board.bno, "status", board.name, lambda f, b=board: status.decode_status(b, f))
            self._add(CURRENT_BASE + board.bno, "current", board.name, lambda f, b=board: codec.decode_current(b, f))
            self._add(info_id(board.bno), "info", board.name, lambda f, n=board.name: codec.decode_info(f, n))
        for sensor in table.sensors:
            if bus is not None and sensor.bus != bus:
                continue
            if sensor.kind == "ft":
                self._add(FT_BASE + sensor.sbno, "ft", sensor.sensor, sensors.decode_ft)
                self._add(IMU_BASE + sensor.sbno, "tilt", sensor.sensor, sensors.decode_tilt)
            else:
                self._add(IMU_BASE + sensor.sbno, "imu", sensor.sensor, sensors.decode_imu)
            self._add(info_id(sensor.bno), "info", sensor.sensor, lambda f, n=sensor.sensor: codec.decode_info(f, n))
        if table.power_board is not None and bus in (None, table.power_bus):
            self._add(sensors.POWER_REPLY_ID, "power", "power", sensors.decode_power)
            self._add(info_id(POWER_BOARD_BNO), "info", "power", lambda f: codec.decode_info(f, "power board"))

    def _add(self, can_id: int, kind: ReplyKind, source: str, decode: Callable[[Frame], Any]) -> None:
        if can_id in self._routes:
            raise ValueError(f"CAN id 0x{can_id:03X} is used by {self._routes[can_id][1]} and {source}")
        self._routes[can_id] = (kind, source, decode)

    def knows(self, can_id: int) -> bool:
        """True if some board of the robot replies on ``can_id``."""
        return can_id in self._routes

    def source(self, can_id: int) -> str | None:
        """Board or sensor that replies on ``can_id``, if any."""
        route = self._routes.get(can_id)
        return route[1] if route else None

    def decode(self, frame: Frame) -> Reply | None:
        """Decode ``frame``; None if no board of the robot uses its id."""
        route = self._routes.get(frame.can_id)
        if route is None:
            return None
        kind, source, decode = route
        return Reply(kind, source, decode(frame))
