"""Board commands (id 0x01) and sensor requests (id 0x02): builders and parsers.

A board command is ``0x01 [BNO, code, args...]``; a sensor request is
``0x02 [SBNO, request, args...]``. Argument layouts follow hubo-ach: gains are
uint16 LE (Kp, Ki, Kd), position limits ``[(update << 1) | enable, int32 LE]``,
homing ``((ch + 1) << 4) | 0x02`` or 0xF2 for all channels (padded to 8 bytes),
zeroing the channel number or 0x0F for all.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from enum import IntEnum

from conductor_drivers.hubo_can.frame import CMD_ID, SENSOR_REQUEST_ID, Frame, FrameError, expect_min_dlc
from conductor_platforms.hubo_can_boards import POWER_BOARD_BNO, SENSOR_BNO_OFFSET


class Cmd(IntEnum):
    """Board command codes (byte 1 of id 0x01)."""

    BOARD_INFO = 0x01
    STATUS = 0x02
    ENCODER = 0x03
    CURRENT = 0x04
    ZERO_ENCODER = 0x06
    POS_GAIN_0 = 0x07
    POS_GAIN_1 = 0x08
    DRIVER = 0x0B
    OPEN_LOOP_PWM = 0x0D
    CONTROLLER_ON = 0x0E
    CONTROLLER_OFF = 0x0F
    CONTROL_MODE = 0x10
    HOME = 0x11
    LOWER_LIMIT = 0x50  # + channel
    UPPER_LIMIT = 0x56  # + channel
    NULL_SENSOR = 0x81
    POWER_READ = 0xE0  # hubo-ach H_VCREAD: voltage and current of the power board
    INITIALIZE = 0xFA


class SensorRequest(IntEnum):
    """Sensor request codes (byte 1 of id 0x02)."""

    IMU = 0x00  # with byte 2 = 0x01
    FT = 0x12
    TILT = 0x22


#: Byte 2 of a sensor-null command: F/T or tilt (an IMU null has no byte 2).
NULL_FT = 0x00
NULL_TILT = 0x04
ALL_CHANNELS_ZERO = 0x0F
ALL_CHANNELS_HOME = 0xF2
LIMIT_CHANNELS = 6


@dataclass(frozen=True)
class Command:
    """A parsed board command or sensor request.

    Attributes:
        target: BNO for id 0x01, SBNO for id 0x02.
        code: command or request code.
        args: bytes after the code.
    """

    target: int
    code: int
    args: bytes

    def arg(self, index: int, default: int | None = None) -> int:
        """Argument byte ``index`` (0 = frame byte 2); ``default`` if absent, else :class:`FrameError`."""
        if index < len(self.args):
            return self.args[index]
        if default is not None:
            return default
        raise FrameError(f"command 0x{self.code:02X} to board 0x{self.target:02X}: missing argument byte {index + 2}")


def decode_command(frame: Frame) -> Command:
    """Parse a frame on id 0x01 or 0x02 into a :class:`Command`."""
    if frame.can_id not in (CMD_ID, SENSOR_REQUEST_ID):
        raise FrameError(f"CAN id 0x{frame.can_id:03X} is not a command or sensor request")
    expect_min_dlc(frame, 2, "command" if frame.can_id == CMD_ID else "sensor request")
    return Command(frame.data[0], frame.data[1], bytes(frame.data[2:]))


def _cmd(bno: int, code: int, *args: int) -> Frame:
    return Frame(CMD_ID, bytes([bno, code, *args]))


def initialize(bno: int) -> Frame:
    """Initialize board ``bno`` (it answers with its board-info frame)."""
    return _cmd(bno, Cmd.INITIALIZE)


def board_info_request(bno: int, can_rate_ms: int = 0) -> Frame:
    """Ask board ``bno`` for its board info."""
    return _cmd(bno, Cmd.BOARD_INFO, can_rate_ms)


def status_request(bno: int) -> Frame:
    """Ask board ``bno`` for its status flags."""
    return _cmd(bno, Cmd.STATUS)


def encoder_request(bno: int, part: int | None = None) -> Frame:
    """Ask board ``bno`` for its encoders; ``part`` selects channels 0–2 / 3–4 of a 5-channel board."""
    return _cmd(bno, Cmd.ENCODER) if part is None else _cmd(bno, Cmd.ENCODER, part)


def current_request(bno: int) -> Frame:
    """Ask board ``bno`` for its motor currents."""
    return _cmd(bno, Cmd.CURRENT)


def zero_encoder(bno: int, channel: int | None = None) -> Frame:
    """Set the encoder of ``channel`` (None: all channels) to zero; also clears fault flags."""
    return _cmd(bno, Cmd.ZERO_ENCODER, ALL_CHANNELS_ZERO if channel is None else channel)


def position_gains(bno: int, channel: int, kp: int, ki: int, kd: int) -> Frame:
    """Position-controller gains of channel 0 or 1 (uint16 each)."""
    if channel not in (0, 1):
        raise ValueError(f"board 0x{bno:02X}: position gains exist for channels 0 and 1, not {channel}")
    return Frame(CMD_ID, bytes([bno, Cmd.POS_GAIN_0 + channel]) + struct.pack("<3H", kp, ki, kd))


def driver_enable(bno: int, on: bool) -> Frame:
    """Switch the motor driver (FETs, HIP) on or off."""
    return _cmd(bno, Cmd.DRIVER, int(on))


def controller_on(bno: int) -> Frame:
    """Start the position controller (also enables the driver)."""
    return _cmd(bno, Cmd.CONTROLLER_ON)


def controller_off(bno: int) -> Frame:
    """Stop the position controller; the motors go limp."""
    return _cmd(bno, Cmd.CONTROLLER_OFF)


def control_mode(bno: int, current: bool) -> Frame:
    """Select position (False) or current (True) control."""
    return _cmd(bno, Cmd.CONTROL_MODE, int(current))


def home(bno: int, channel: int | None = None) -> Frame:
    """Run the homing search on ``channel`` (None: all channels)."""
    arg = ALL_CHANNELS_HOME if channel is None else ((channel + 1) << 4) | 0x02
    return _cmd(bno, Cmd.HOME, arg, 0, 0, 0, 0, 0)


def position_limit(bno: int, channel: int, upper: bool, counts: int, enable: bool = True, update: bool = True) -> Frame:
    """Set the lower or upper position limit of ``channel`` [encoder counts]."""
    if not 0 <= channel < LIMIT_CHANNELS:
        raise ValueError(f"board 0x{bno:02X}: no position limit for channel {channel}")
    code = (Cmd.UPPER_LIMIT if upper else Cmd.LOWER_LIMIT) + channel
    flags = (int(update) << 1) | int(enable)
    return Frame(CMD_ID, bytes([bno, code, flags]) + struct.pack("<i", counts))


def null_sensor(sbno: int, target: int | None) -> Frame:
    """Zero sensor board ``sbno``: ``NULL_FT``, ``NULL_TILT`` or None for an IMU."""
    bno = sbno + SENSOR_BNO_OFFSET
    return _cmd(bno, Cmd.NULL_SENSOR) if target is None else _cmd(bno, Cmd.NULL_SENSOR, target)


def power_request() -> Frame:
    """Ask the power board for bus voltage and current."""
    return _cmd(POWER_BOARD_BNO, Cmd.POWER_READ)


def ft_request(sbno: int) -> Frame:
    """Ask F/T board ``sbno`` for its scaled reading."""
    return Frame(SENSOR_REQUEST_ID, bytes([sbno, SensorRequest.FT]))


def tilt_request(sbno: int) -> Frame:
    """Ask foot board ``sbno`` for its tilt reading."""
    return Frame(SENSOR_REQUEST_ID, bytes([sbno, SensorRequest.TILT]))


def imu_request(sbno: int) -> Frame:
    """Ask IMU board ``sbno`` for angles and rates."""
    return Frame(SENSOR_REQUEST_ID, bytes([sbno, SensorRequest.IMU, 0x01]))


def home_channels(command: Command, channels: int) -> list[int]:
    """Channels a homing command selects."""
    arg = command.arg(0)
    if arg == ALL_CHANNELS_HOME:
        return list(range(channels))
    channel = (arg >> 4) - 1
    if arg & 0x0F != 0x02 or not 0 <= channel < channels:
        raise FrameError(f"home command to board 0x{command.target:02X}: bad channel byte 0x{arg:02X}")
    return [channel]


def zero_channels(command: Command, channels: int) -> list[int]:
    """Channels a zero-encoder command selects."""
    arg = command.arg(0)
    if arg == ALL_CHANNELS_ZERO:
        return list(range(channels))
    if not 0 <= arg < channels:
        raise FrameError(f"zero-encoder command to board 0x{command.target:02X}: no channel {arg}")
    return [arg]


def gains_of(command: Command) -> tuple[int, int, int, int]:
    """(channel, Kp, Ki, Kd) of a position-gain command."""
    if len(command.args) < 6:
        raise FrameError(f"gain command to board 0x{command.target:02X}: {len(command.args)} argument bytes, needs 6")
    return (command.code - Cmd.POS_GAIN_0, *struct.unpack_from("<3H", command.args))


def limit_of(command: Command) -> tuple[bool, int, bool, bool, int]:
    """(upper, channel, enable, update, counts) of a position-limit command."""
    if len(command.args) < 5:
        raise FrameError(f"limit command to board 0x{command.target:02X}: {len(command.args)} argument bytes, needs 5")
    upper = command.code >= Cmd.UPPER_LIMIT
    channel = command.code - (Cmd.UPPER_LIMIT if upper else Cmd.LOWER_LIMIT)
    flags = command.args[0]
    return upper, channel, bool(flags & 1), bool(flags & 2), struct.unpack_from("<i", command.args, 1)[0]
