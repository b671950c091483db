"""Conversions between state variables and board payloads.

- ``joint.*.cmd`` [rad] → encoder counts per board channel (the table's gearing);
- encoder counts → ``joint.*.pos`` [rad];
- current magnitude → ``joint.*.tau`` = ``I · Kt · gear ratio`` [N·m], a
  magnitude (the boards report unsigned currents);
- 3-axis F/T (Mx, My, Fz) → ``ft.*``: fx = fy = mz = 0 (not measured), the
  board's axis signs applied;
- IMU angles and rates x, y → ``imu.*``: orientation from roll and pitch with
  yaw 0 (not measured), rates (x, y, 0), and acceleration = gravity seen in the
  pelvis frame for that orientation (the board reports no acceleration; this is
  the reading of an accelerometer at rest).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from conductor.platform import Platform
from conductor_drivers.hubo_can import codec
from conductor_drivers.hubo_can.frame import Frame
from conductor_drivers.hubo_can.sensors import FtReading, ImuReading
from conductor_platforms.hubo_can_boards import HuboCanTable, JointChannel, MotorBoard, SensorBoard

GRAVITY = 9.81


@dataclass(frozen=True)
class BoardMap:
    """A motor board with its joints and their platform joint indices.

    Attributes:
        board: the board.
        joints: ``(channel entry, joint index)`` sorted by channel.
    """

    board: MotorBoard
    joints: tuple[tuple[JointChannel, int], ...]

    @property
    def joint_names(self) -> str:
        """The board's joint names, space separated."""
        return " ".join(j.joint for j, _ in self.joints)


def board_maps(platform: Platform, table: HuboCanTable) -> list[BoardMap]:
    """One :class:`BoardMap` per board that drives a platform joint.

    Raises:
        ValueError: a platform joint has no board in the table.
    """
    names = platform.joint_names
    missing = [n for n in names if n not in {j.joint for j in table.joints}]
    if missing:
        raise ValueError(f"platform {platform.name}: joints {missing} have no board in the {table.robot} table")
    out = []
    for board in table.boards:
        joints = tuple((j, names.index(j.joint)) for j in table.board_joints(board.name) if j.joint in names)
        if joints:
            out.append(BoardMap(board, joints))
    return out


class References:
    """Reference frames of every board from one vector of joint angles, the counts computed at once.

    ``counts = round(sign · q · counts_per_rad)`` per joint (the table's
    :meth:`~conductor_platforms.hubo_can_boards.JointChannel.to_counts`, vectorized);
    unused channels get 0, and a 2-channel board with only channel 0 in use
    takes a single value (the frame repeats it for motor 1).

    Args:
        maps: the motor boards with their joints.
    """

    def __init__(self, maps: list[BoardMap]):
        n = 1 + max((index for bm in maps for _, index in bm.joints), default=-1)
        self.maps = maps
        self._per_rad = np.zeros(n)
        for bm in maps:
            for joint, index in bm.joints:
                self._per_rad[index] = joint.sign * joint.counts_per_rad
        self._layout = [(bm, 2 if bm.board.kind == "2ch" else bm.board.channels, [(j.channel, i) for j, i in bm.joints],
                         bm.board.kind == "2ch" and [j.channel for j, _ in bm.joints] == [0]) for bm in maps]

    def frames(self, rad: np.ndarray) -> list[tuple[BoardMap, list[Frame]]]:
        """Each board with its reference frame(s) for joint angles ``rad`` [rad] (platform order).

        Raises:
            ValueError: a count does not fit its frame (the message names the board).
        """
        counts = np.rint(np.asarray(rad, dtype=float) * self._per_rad).tolist()
        out = []
        for bm, size, channels, single in self._layout:
            values = [0] * size
            for channel, index in channels:
                values[channel] = int(counts[index])
            out.append((bm, codec.reference_frames(bm.board, values[:1] if single else values)))
        return out


def ft_values(reading: FtReading, spec: SensorBoard) -> np.ndarray:
    """``ft.<S>.fx, fy, fz, mx, my, mz`` from a 3-axis reading."""
    return np.array([0.0, 0.0, reading.fz, spec.sign_x * reading.mx, spec.sign_y * reading.my, 0.0])


def imu_values(reading: ImuReading, spec: SensorBoard) -> np.ndarray:
    """``imu.<S>.qw, qx, qy, qz, wx, wy, wz, ax, ay, az`` from angles and rates x, y."""
    roll = math.radians(spec.sign_x * reading.angle_x)
    pitch = math.radians(spec.sign_y * reading.angle_y)
    cr, sr, cp, sp = math.cos(roll / 2), math.sin(roll / 2), math.cos(pitch / 2), math.sin(pitch / 2)
    quat = [cr * cp, sr * cp, cr * sp, -sr * sp]  # Ry(pitch) · Rx(roll), yaw 0
    rates = [math.radians(spec.sign_x * reading.rate_x), math.radians(spec.sign_y * reading.rate_y), 0.0]
    # R^T (0, 0, g) for R = Ry(pitch) Rx(roll)
    accel = [-math.sin(pitch) * GRAVITY, math.cos(pitch) * math.sin(roll) * GRAVITY,
             math.cos(pitch) * math.cos(roll) * GRAVITY]
    return np.array(quat + rates + accel)
