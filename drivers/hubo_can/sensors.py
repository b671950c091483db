"""Sensor-board payloads: 3-axis F/T, pelvis IMU, foot tilt and the power board.

- F/T (0x40 + SBNO): Mx, My as int16 LE in 0.01 N·m, Fz as int16 LE in 0.1 N.
- IMU (0x50 + SBNO, SBNO 3): angle x, angle y [0.01 deg], rate x, rate y
  [0.01 deg/s], int16 LE.
- Foot tilt (0x50 + SBNO of a foot board): three int16 LE, raw units (the
  reference facts give no scale).
- Power board (0x6E): bus voltage and total current as uint16 LE in 0.01 V and
  0.01 A. This layout is a Conductor convention; the facts only name the id.

Encoders round to the nearest unit and saturate at the int16 range, as a
saturated sensor would.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from conductor_drivers.hubo_can.frame import ENC_BASE, FT_BASE, IMU_BASE, Frame, expect_min_dlc
from conductor_platforms.hubo_can_boards import POWER_BOARD_BNO

FT_MOMENT_SCALE = 0.01  # N·m per unit
FT_FORCE_SCALE = 0.1  # N per unit
IMU_SCALE = 0.01  # deg or deg/s per unit
POWER_SCALE = 0.01  # V or A per unit
POWER_REPLY_ID = ENC_BASE + POWER_BOARD_BNO


def _i16(value: float, scale: float) -> int:
    return max(-0x8000, min(0x7FFF, int(round(value / scale))))


def _u16(value: float, scale: float) -> int:
    return max(0, min(0xFFFF, int(round(value / scale))))


@dataclass(frozen=True)
class FtReading:
    """A 3-axis force/torque reading in the board's frame.

    Attributes:
        mx: moment about x [N·m].
        my: moment about y [N·m].
        fz: force along z [N].
    """

    mx: float
    my: float
    fz: float


def ft_frame(sbno: int, reading: FtReading) -> Frame:
    """F/T reply of sensor board ``sbno``."""
    raw = (_i16(reading.mx, FT_MOMENT_SCALE), _i16(reading.my, FT_MOMENT_SCALE), _i16(reading.fz, FT_FORCE_SCALE))
    return Frame(FT_BASE + sbno, struct.pack("<3h", *raw))


def decode_ft(frame: Frame) -> FtReading:
    """The reading in an F/T reply."""
    expect_min_dlc(frame, 6, f"F/T reply from sensor board {frame.can_id - FT_BASE}")
    mx, my, fz = struct.unpack_from("<3h", frame.data)
    return FtReading(mx * FT_MOMENT_SCALE, my * FT_MOMENT_SCALE, fz * FT_FORCE_SCALE)


@dataclass(frozen=True)
class ImuReading:
    """Pelvis IMU reading.

    Attributes:
        angle_x: roll angle [deg].
        angle_y: pitch angle [deg].
        rate_x: roll rate [deg/s].
        rate_y: pitch rate [deg/s].
    """

    angle_x: float
    angle_y: float
    rate_x: float
    rate_y: float


def imu_frame(sbno: int, reading: ImuReading) -> Frame:
    """IMU reply of sensor board ``sbno``."""
    raw = [_i16(v, IMU_SCALE) for v in (reading.angle_x, reading.angle_y, reading.rate_x, reading.rate_y)]
    return Frame(IMU_BASE + sbno, struct.pack("<4h", *raw))


def decode_imu(frame: Frame) -> ImuReading:
    """The reading in an IMU reply."""
    expect_min_dlc(frame, 8, f"IMU reply from sensor board {frame.can_id - IMU_BASE}")
    return ImuReading(*(v * IMU_SCALE for v in struct.unpack_from("<4h", frame.data)))


def tilt_frame(sbno: int, raw: tuple[int, int, int]) -> Frame:
    """Foot-tilt reply of foot sensor board ``sbno`` (raw int16 values)."""
    return Frame(IMU_BASE + sbno, struct.pack("<3h", *(max(-0x8000, min(0x7FFF, int(v))) for v in raw)))


def decode_tilt(frame: Frame) -> tuple[int, int, int]:
    """Raw int16 values of a foot-tilt reply."""
    expect_min_dlc(frame, 6, f"tilt reply from sensor board {frame.can_id - IMU_BASE}")
    return struct.unpack_from("<3h", frame.data)


@dataclass(frozen=True)
class PowerReading:
    """Power-board reading.

    Attributes:
        voltage: bus voltage [V].
        current: total current [A].
    """

    voltage: float
    current: float


def power_frame(reading: PowerReading) -> Frame:
    """Power-board reply (id 0x6E)."""
    data = struct.pack("<2H", _u16(reading.voltage, POWER_SCALE), _u16(reading.current, POWER_SCALE))
    return Frame(POWER_REPLY_ID, data)


def decode_power(frame: Frame) -> PowerReading:
    """The reading in a power-board reply."""
    expect_min_dlc(frame, 4, "power-board reply from JMC14")
    voltage, current = struct.unpack_from("<2H", frame.data)
    return PowerReading(voltage * POWER_SCALE, current * POWER_SCALE)
