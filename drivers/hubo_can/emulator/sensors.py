"""Emulated Hubo sensor boards: the F/T and IMU boards, read from the joint backend's sensors.

An F/T board reports (Mx, My, Fz) with its axis signs and an offset it nulls on
command; the IMU board reports roll and pitch angles and rates in degrees
(the protocol has no yaw and no acceleration), in the codec of
:mod:`~conductor_drivers.hubo_can.sensors`.
"""

from __future__ import annotations

import math

import numpy as np

from conductor.rotations import rpy_from_quat
from conductor_drivers.emulation.backend import JointBackend
from conductor_drivers.hubo_can import codec, commands, sensors
from conductor_drivers.hubo_can.commands import Cmd, Command, SensorRequest
from conductor_drivers.hubo_can.frame import Frame
from conductor_platforms.hubo_can_boards import SensorBoard


class EmulatedSensorBoard:
    """An F/T or IMU board reading the backend's sensor of the same name."""

    def __init__(self, spec: SensorBoard, backend: JointBackend):
        self.spec = spec
        self.backend = backend
        self.null: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.unsupported = 0

    def info(self) -> Frame:
        """The board-info reply."""
        return codec.info_frame(self.spec.bno, codec.BoardInfo(0, 0))

    def command(self, cmd: Command) -> list[Frame]:
        """A board command (id 0x01) addressed to this board."""
        if cmd.code in (Cmd.INITIALIZE, Cmd.BOARD_INFO):
            return [self.info()]
        if cmd.code == Cmd.NULL_SENSOR and self.spec.kind == "ft" and cmd.arg(0, commands.NULL_FT) == commands.NULL_FT:
            self.null = self._ft_raw()
        else:
            self.unsupported += 1
        return []

    def request(self, cmd: Command) -> list[Frame]:
        """A sensor request (id 0x02) addressed to this board."""
        s = self.spec
        if s.kind == "ft" and cmd.code == SensorRequest.FT:
            mx, my, fz = (v - n for v, n in zip(self._ft_raw(), self.null))
            return [sensors.ft_frame(s.sbno, sensors.FtReading(mx, my, fz))]
        if s.kind == "imu" and cmd.code == SensorRequest.IMU:
            quat, rate, _ = self.backend.imu(s.sensor)
            roll, pitch, _ = rpy_from_quat(np.asarray(quat, dtype=float))
            reading = sensors.ImuReading(s.sign_x * math.degrees(roll), s.sign_y * math.degrees(pitch),
                                         s.sign_x * math.degrees(rate[0]), s.sign_y * math.degrees(rate[1]))
            return [sensors.imu_frame(s.sbno, reading)]
        self.unsupported += 1
        return []

    def _ft_raw(self) -> tuple[float, float, float]:
        fx, fy, fz, mx, my, mz = self.backend.wrench(self.spec.sensor)
        return self.spec.sign_x * float(mx), self.spec.sign_y * float(my), float(fz)
