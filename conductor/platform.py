"""Platform declarations: one typed description of a robot, used by every tier.

A platform names its joints (hubo-ach names, limits), its sensors and its robot
model (a URDF). Tier-specific tables (Dynamixel servo ids, CAN boards) hang off
``hardware`` so that the joint list itself is declared exactly once.
"""

from __future__ import annotations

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
class Sensor:
    """A sensor mounted on a link of the robot model.

    Attributes:
        name: sensor name used in state variables, e.g. ``"lfoot"``.
        kind: ``"ft"`` (6-axis force/torque), ``"imu"`` or ``"camera"``.
        link: URDF link the sensor frame is attached to.
    """

    name: str
    kind: SensorKind
    link: str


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
