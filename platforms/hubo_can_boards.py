"""Hubo CAN board tables for Hubo2+ (``hubo2``) and DRC-Hubo (``drc_hubo``).

Which motor-controller board drives each joint (board number, channel, bus),
the gearing between motor encoder and joint (drive:driven pulleys, harmonic
drive ratio, encoder counts per motor revolution) and the sensor boards. Facts
from ``hubo-can-protocol.md`` (hubo-ach tables, HuboCan ``.dd`` files).

Encoder counts of a joint at angle ``q`` [rad]::

    counts = round(sign · q · (driven / drive) · harmonic · encoder / (2π))

hubo-ach truncates toward zero; rounding halves the quantization error and
makes rad → counts → rad → counts stable. ``sign`` is +1 for every joint here:
the reference facts give no per-joint direction, the field lets a robot whose
model axis disagrees with its encoder flip one joint.

Board kinds: ``2ch`` is a 1- or 2-channel JMC (24-bit references, int32
encoders, 4 status bytes per motor), ``3ch`` and ``5ch`` are EJMC boards
(int16 encoders, one status byte per motor).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

BoardKind = Literal["2ch", "3ch", "5ch"]
SensorBoardKind = Literal["ft", "imu"]

#: Channels of each board kind.
CHANNELS: dict[str, int] = {"2ch": 2, "3ch": 3, "5ch": 5}

#: Board number of the smart power board (JMC14) on the upper bus.
POWER_BOARD_BNO = 0x0E

#: A sensor board's number is its sensor number plus this offset (BNO = SBNO + 0x2F).
SENSOR_BNO_OFFSET = 0x2F

#: Motor torque constant [N·m/A] Conductor assumes for every joint motor, so that
#: joint torque = current · MOTOR_TORQUE_CONSTANT · gear ratio. Not in the reference
#: facts: 36.9 mN·m/A is the order of the Maxon EC brushless motors Hubo uses.
MOTOR_TORQUE_CONSTANT = 0.0369


@dataclass(frozen=True)
class JointChannel:
    """One joint on one motor-board channel.

    Attributes:
        joint: hubo-ach joint name, e.g. ``"RKN"``.
        board: board name, e.g. ``"JMC2"``.
        channel: motor channel on the board (0-based).
        drive: teeth of the motor-side pulley.
        driven: teeth of the joint-side pulley.
        harmonic: harmonic-drive reduction ratio.
        encoder: encoder counts per motor revolution.
        sign: +1 or -1, joint direction relative to the encoder.
    """

    joint: str
    board: str
    channel: int
    drive: int
    driven: int
    harmonic: int
    encoder: int
    sign: int = 1

    def __post_init__(self) -> None:
        if self.sign not in (1, -1):
            raise ValueError(f"joint {self.joint}: sign must be +1 or -1, got {self.sign}")
        if min(self.drive, self.driven, self.harmonic, self.encoder) <= 0:
            raise ValueError(f"joint {self.joint}: gearing and encoder resolution must be positive")

    @property
    def gear_ratio(self) -> float:
        """Motor turns per joint turn: (driven / drive) · harmonic."""
        return self.driven / self.drive * self.harmonic

    @property
    def counts_per_rad(self) -> float:
        """Encoder counts per joint radian (always positive)."""
        return self.gear_ratio * self.encoder / (2.0 * math.pi)

    def to_counts(self, rad: float) -> int:
        """Joint angle [rad] to the nearest encoder count."""
        return int(round(self.sign * rad * self.counts_per_rad))

    def to_rad(self, counts: int) -> float:
        """Encoder counts to joint angle [rad]."""
        return self.sign * counts / self.counts_per_rad


@dataclass(frozen=True)
class MotorBoard:
    """A JMC/EJMC motor-controller board.

    Attributes:
        name: board name, e.g. ``"JMC0"`` or ``"EJMC3"``.
        bno: board number (CAN ids are offsets from it).
        bus: 0 = lower body, 1 = upper body.
        kind: ``"2ch"``, ``"3ch"`` or ``"5ch"``.
    """

    name: str
    bno: int
    bus: int
    kind: BoardKind

    @property
    def channels(self) -> int:
        """Motor channels of the board kind."""
        return CHANNELS[self.kind]


@dataclass(frozen=True)
class SensorBoard:
    """A force/torque or IMU board.

    Attributes:
        sensor: platform sensor name, e.g. ``"lfoot"`` or ``"pelvis"``.
        kind: ``"ft"`` (3-axis: Mx, My, Fz) or ``"imu"`` (angles and rates x, y).
        sbno: sensor board number (the board number is ``sbno + 0x2F``).
        bus: 0 = lower body, 1 = upper body.
        sign_x: sign applied to the x-axis reading (Mx, angle/rate x).
        sign_y: sign applied to the y-axis reading (My, angle/rate y).
    """

    sensor: str
    kind: SensorBoardKind
    sbno: int
    bus: int
    sign_x: int = 1
    sign_y: int = 1

    @property
    def bno(self) -> int:
        """Board number of the sensor board."""
        return self.sbno + SENSOR_BNO_OFFSET


@dataclass(frozen=True)
class HuboCanTable:
    """All CAN boards of one robot.

    Attributes:
        robot: platform name.
        boards: motor boards.
        joints: joint channels, one per actuated joint.
        sensors: F/T and IMU boards.
        power_board: board number of the power board, or None.
        power_bus: bus of the power board.
        bitrate: CAN bit rate of both buses [bit/s].
    """

    robot: str
    boards: tuple[MotorBoard, ...]
    joints: tuple[JointChannel, ...]
    sensors: tuple[SensorBoard, ...]
    power_board: int | None = POWER_BOARD_BNO
    power_bus: int = 1
    bitrate: int = 1_000_000

    def __post_init__(self) -> None:
        boards = {b.name: b for b in self.boards}
        if len(boards) != len(self.boards) or len({b.bno for b in self.boards}) != len(self.boards):
            raise ValueError(f"{self.robot}: duplicate board name or number")
        seen: set[tuple[str, int]] = set()
        for j in self.joints:
            board = boards.get(j.board)
            if board is None:
                raise ValueError(f"{self.robot}: joint {j.joint} names unknown board {j.board!r}")
            if not 0 <= j.channel < board.channels:
                raise ValueError(f"{self.robot}: joint {j.joint} channel {j.channel} "
                                 f"not on {board.kind} board {j.board}")
            if (j.board, j.channel) in seen:
                raise ValueError(f"{self.robot}: two joints on {j.board} channel {j.channel}")
            seen.add((j.board, j.channel))

    def joint(self, name: str) -> JointChannel:
        """The channel of joint ``name``; ``KeyError`` names the robot."""
        for j in self.joints:
            if j.joint == name:
                return j
        raise KeyError(f"{self.robot} has no CAN joint {name!r}")

    def board(self, name: str) -> MotorBoard:
        """The motor board called ``name``."""
        for b in self.boards:
            if b.name == name:
                return b
        raise KeyError(f"{self.robot} has no board {name!r}")

    def board_joints(self, board: str) -> list[JointChannel]:
        """Joints on ``board`` sorted by channel."""
        return sorted((j for j in self.joints if j.board == board), key=lambda j: j.channel)

    def sensor(self, name: str) -> SensorBoard:
        """The sensor board of platform sensor ``name``."""
        for s in self.sensors:
            if s.sensor == name:
                return s
        raise KeyError(f"{self.robot} has no CAN sensor board for {name!r}")


def _pair(joint: str, boards: tuple[str, str], channel: int, gearing: tuple[int, int, int, int]) -> list[JointChannel]:
    """Right and left joint ``joint`` (without side letter) on boards (right, left)."""
    drive, driven, harmonic, encoder = gearing
    return [JointChannel(side + joint, board, channel, drive, driven, harmonic, encoder)
            for side, board in zip("RL", boards)]


def _legs(knee: tuple[int, int, int, int]) -> list[JointChannel]:
    return (_pair("HY", ("JMC0", "JMC4"), 0, (10, 25, 100, 4000))
            + _pair("HR", ("JMC0", "JMC4"), 1, (324, 1024, 160, 4000))
            + _pair("HP", ("JMC1", "JMC5"), 0, (16, 20, 160, 4000))
            + _pair("KN", ("JMC2", "JMC6"), 0, knee)
            + _pair("AP", ("JMC3", "JMC7"), 0, (10, 25, 100, 4000))
            + _pair("AR", ("JMC3", "JMC7"), 1, (324, 1024, 100, 4000)))


def _arms(sp: tuple[int, int], eb: tuple[int, int], wp: tuple[int, int]) -> list[JointChannel]:
    return (_pair("SP", ("JMC8", "JMC10"), 0, (*sp, 100, 4000))
            + _pair("SR", ("JMC8", "JMC10"), 1, (1, 1, 100, 4000))
            + _pair("SY", ("JMC9", "JMC11"), 0, (1, 1, 100, 4000))
            + _pair("EB", ("JMC9", "JMC11"), 1, (*eb, 100, 4000))
            + _pair("WY", ("EJMC0", "EJMC1"), 0, (1, 1, 100, 4000))
            + _pair("WP", ("EJMC0", "EJMC1"), 1, (*wp, 100, 4000)))


def _body_boards(ejmc4_kind: BoardKind, neck: bool) -> tuple[MotorBoard, ...]:
    lower = [MotorBoard(f"JMC{i}", i, 0, "2ch") for i in range(8)] + [MotorBoard("EJMC3", 0x23, 0, "2ch")]
    upper = [MotorBoard(f"JMC{i}", i, 1, "2ch") for i in range(8, 12)]
    upper += [MotorBoard("EJMC0", 0x20, 1, "2ch"), MotorBoard("EJMC1", 0x21, 1, "2ch")]
    if neck:
        upper.append(MotorBoard("EJMC2", 0x22, 1, "3ch"))
    upper += [MotorBoard("EJMC4", 0x24, 1, ejmc4_kind), MotorBoard("EJMC5", 0x25, 1, ejmc4_kind)]
    return tuple(lower + upper)


def _sensors(right_foot_sign: int) -> tuple[SensorBoard, ...]:
    return (
        SensorBoard("rfoot", "ft", 1, 0, right_foot_sign, right_foot_sign),
        SensorBoard("lfoot", "ft", 2, 0),
        SensorBoard("pelvis", "imu", 3, 0),
        SensorBoard("rwrist", "ft", 6, 1),
        SensorBoard("lwrist", "ft", 7, 1),
    )


_WAIST = JointChannel("WST", "EJMC3", 0, 10, 25, 100, 4000)

#: Hubo2+: 38 joints on 18 motor boards; fingers on the 5-channel EJMC4/5, neck on the 3-channel EJMC2.
HUBO2 = HuboCanTable(
    robot="hubo2",
    boards=_body_boards("5ch", neck=True),
    joints=tuple(
        _legs((16, 16, 160, 4000))
        + _arms((11, 16), (20, 20), (1, 1))
        + [_WAIST]
        + [JointChannel(n, "EJMC2", i, 1, 1, 100, 128) for i, n in enumerate(("NKY", "NK1", "NK2"))]
        + [JointChannel(f"{side}F{i + 1}", board, i, 1, 1, 256, 128)
           for side, board in (("R", "EJMC4"), ("L", "EJMC5")) for i in range(5)]
    ),
    sensors=_sensors(right_foot_sign=1),
)

#: DRC-Hubo: 27 joints on 17 motor boards; wrist roll on channel 0 of the 3-channel EJMC4/5;
#: the right-foot F/T board reads x and y with the opposite sign.
DRC_HUBO = HuboCanTable(
    robot="drc_hubo",
    boards=_body_boards("3ch", neck=False),
    joints=tuple(
        _legs((13, 25, 160, 4000))
        + _arms((10, 25), (10, 20), (1, 2))
        + [_WAIST]
        + _pair("WR", ("EJMC4", "EJMC5"), 0, (1, 2, 100, 128))
    ),
    sensors=_sensors(right_foot_sign=-1),
)

#: Tables by platform name.
TABLES: dict[str, HuboCanTable] = {t.robot: t for t in (HUBO2, DRC_HUBO)}
