"""Platform declarations: one typed description of a robot, used by every tier.

A platform names its joints (hubo-ach names, limits), its sensors and its robot
model (a URDF). Tier-specific tables (Dynamixel servo ids, CAN boards) hang off
``hardware`` so that the joint list itself is declared exactly once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

SensorKind = Literal["ft", "imu", "camera"]


@dataclass(frozen=True)
class Joint:
    """One actuated revolute joint.

    Attributes:
        name: hubo-ach joint name, e.g. ``"LHP"``.
        lower: lower position limit [rad].
        upper: upper position limit [rad].
        velocity_limit: maximum reference speed [rad/s].
        torque_limit: maximum actuator torque [N·m].
    """

    name: str
    lower: float
    upper: float
    velocity_limit: float
    torque_limit: float

    def __post_init__(self) -> None:
        if not self.lower < self.upper:
            raise ValueError(f"joint {self.name}: lower limit {self.lower} >= upper {self.upper}")


@dataclass(frozen=True)
class CameraIntrinsics:
    """A pinhole camera: image size, field of view and how its optical axis sits in its link.

    Square pixels and the principal point at the image center, so the horizontal field of
    view fixes the focal length. Pixel coordinates: ``u`` to the right, ``v`` down, pixel
    ``(i, j)`` spans ``[i, i + 1) x [j, j + 1)``; a point ``(X, Y, Z)`` of the optical frame
    (x right, y down, z along the optical axis) lands at ``u = cx + fx X / Z``, ``v = cy + fy Y / Z``.

    The optical axis is the link's +x pitched down by ``tilt_deg`` about the link's y axis
    (a pan/tilt head held at a fixed tilt); image right is the link's -y.

    Attributes:
        width: image width [px].
        height: image height [px].
        hfov_deg: horizontal field of view [deg].
        tilt_deg: optical axis below the link's +x [deg], positive looking down.
    """

    width: int
    height: int
    hfov_deg: float
    tilt_deg: float = 0.0

    def __post_init__(self) -> None:
        if not (self.width >= 8 and self.height >= 8):
            raise ValueError(f"camera: image {self.width}x{self.height} px is smaller than 8x8")
        if not 1.0 <= self.hfov_deg <= 170.0:
            raise ValueError(f"camera: hfov_deg {self.hfov_deg} is outside [1, 170]")
        if not -90.0 <= self.tilt_deg <= 90.0:
            raise ValueError(f"camera: tilt_deg {self.tilt_deg} is outside [-90, 90]")

    @property
    def fx(self) -> float:
        """Horizontal focal length [px]."""
        return 0.5 * self.width / math.tan(math.radians(self.hfov_deg) / 2.0)

    @property
    def fy(self) -> float:
        """Vertical focal length [px] (square pixels: ``fx``)."""
        return self.fx

    @property
    def cx(self) -> float:
        """Principal point, horizontal [px]."""
        return 0.5 * self.width

    @property
    def cy(self) -> float:
        """Principal point, vertical [px]."""
        return 0.5 * self.height

    @property
    def vfov_deg(self) -> float:
        """Vertical field of view [deg] (what MuJoCo's ``fovy`` and PyBullet's ``fov`` take)."""
        return math.degrees(2.0 * math.atan(0.5 * self.height / self.fy))

    def optical_axes(self) -> tuple[tuple[float, float, float], ...]:
        """The optical frame's x (right), y (down) and z (forward) axes in the link frame."""
        tilt = math.radians(self.tilt_deg)
        c, s = math.cos(tilt), math.sin(tilt)
        return (0.0, -1.0, 0.0), (-s, 0.0, -c), (c, 0.0, -s)


@dataclass(frozen=True)
class Sensor:
    """A sensor mounted on a link of the robot model.

    Attributes:
        name: sensor name used in state variables, e.g. ``"lfoot"``.
        kind: ``"ft"`` (6-axis force/torque), ``"imu"`` or ``"camera"``.
        link: URDF link the sensor frame is attached to.
        camera: a camera's intrinsics and tilt; required for ``kind == "camera"``, else None.
    """

    name: str
    kind: SensorKind
    link: str
    camera: CameraIntrinsics | None = None

    def __post_init__(self) -> None:
        if (self.kind == "camera") != (self.camera is not None):
            raise ValueError(f"sensor {self.name}: a camera sensor needs intrinsics and only a camera has them")


@dataclass(frozen=True)
class Foot:
    """A foot sole: the link, its rectangle and the F/T sensor above it.

    Attributes:
        name: ``"left"`` or ``"right"``.
        link: URDF link whose frame sits at the sole center.
        length: sole length along x [m].
        width: sole width along y [m].
        ft_sensor: name of the ankle F/T sensor of this foot.
        ft_height: height of the F/T sensor origin above the sole [m].
    """

    name: str
    link: str
    length: float
    width: float
    ft_sensor: str
    ft_height: float


@dataclass(frozen=True)
class LegGeometry:
    """Leg dimensions for the analytic leg inverse kinematics [m].

    Attributes:
        hip_y: lateral offset of each hip from the pelvis origin.
        hip_z: height of the pelvis origin above the hip joint center.
        thigh: hip pitch axis to knee axis.
        shin: knee axis to ankle axis.
        ankle_z: ankle axis to sole.
    """

    hip_y: float
    hip_z: float
    thigh: float
    shin: float
    ankle_z: float


@dataclass(frozen=True)
class Platform:
    """The single declaration of a robot.

    Attributes:
        name: registry name, e.g. ``"mini_hubo"``.
        description: one line for ``conductor platforms``.
        joints: actuated joints; their order is the joint order everywhere.
        sensors: F/T, IMU and camera sensors.
        feet: left and right foot soles.
        legs: leg geometry for inverse kinematics.
        urdf: path of the robot description.
        base_link: URDF root link (the pelvis, where the IMU sits).
        mass: total mass the URDF sums to [kg].
        home: standing joint positions [rad]; unnamed joints stand at zero.
        home_base_height: pelvis height above the ground in the home pose [m].
        control_rate: default control rate [Hz].
        hardware: tier-specific tables keyed by driver family
            (e.g. ``"dynamixel"``, ``"hubo_can"``).
    """

    name: str
    description: str
    joints: tuple[Joint, ...]
    sensors: tuple[Sensor, ...]
    feet: tuple[Foot, Foot]
    legs: LegGeometry
    urdf: Path
    base_link: str
    mass: float
    home: dict[str, float] = field(default_factory=dict)
    home_base_height: float = 0.0
    control_rate: float = 200.0
    hardware: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        names = [j.name for j in self.joints]
        if len(set(names)) != len(names):
            raise ValueError(f"platform {self.name}: duplicate joint names")
        for joint in self.home:
            if joint not in names:
                raise ValueError(f"platform {self.name}: home pose names unknown joint {joint!r}")

    @property
    def joint_names(self) -> list[str]:
        """Joint names in platform order."""
        return [j.name for j in self.joints]

    def joint(self, name: str) -> Joint:
        """Return the joint called ``name`` or raise ``KeyError`` naming the platform."""
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(f"platform {self.name} has no joint {name!r}")

    def sensors_of(self, kind: SensorKind) -> list[Sensor]:
        """Sensors of one kind, in declaration order."""
        return [s for s in self.sensors if s.kind == kind]

    def home_pose(self) -> list[float]:
        """Home joint positions in joint order [rad]."""
        return [self.home.get(j.name, 0.0) for j in self.joints]

    def foot(self, side: str) -> Foot:
        """The ``"left"`` or ``"right"`` foot."""
        for f in self.feet:
            if f.name == side:
                return f
        raise KeyError(f"platform {self.name} has no {side!r} foot")
