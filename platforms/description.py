"""Typed robot description (links, joints) and its URDF serialization.

A :class:`Robot` is a tree of :class:`Link` bodies connected by
:class:`JointSpec` joints, all with zero-rotation origins (every link frame is
parallel to the pelvis frame in the zero pose). :func:`to_urdf` writes it as
deterministic URDF text, so that committed files can be compared with freshly
generated ones.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Box:
    """An axis-aligned box in a link frame.

    Attributes:
        size: edge lengths along x, y, z [m].
        center: box center in the link frame [m].
    """

    size: Vec3
    center: Vec3 = (0.0, 0.0, 0.0)

    def inertia(self, mass: float) -> np.ndarray:
        """Rotational inertia of a solid box of ``mass`` about its center [kg·m²], (3, 3)."""
        x, y, z = self.size
        return np.diag([y * y + z * z, x * x + z * z, x * x + y * y]) * mass / 12.0


@dataclass(frozen=True)
class Link:
    """A rigid body: its mass, modeled as a solid box, and its geometry.

    Attributes:
        name: URDF link name.
        mass: mass [kg]; must be positive (simulators reject massless moving bodies).
        body: box whose solid inertia and center model the link's mass distribution.
        collision: collision boxes (``()`` for none).
        visual: visual boxes.
    """

    name: str
    mass: float
    body: Box
    collision: tuple[Box, ...] = ()
    visual: tuple[Box, ...] = ()

    def __post_init__(self) -> None:
        if not self.mass > 0.0:
            raise ValueError(f"link {self.name}: mass {self.mass} must be positive")


@dataclass(frozen=True)
class Limits:
    """Limits of a revolute joint.

    Attributes:
        lower: lower position limit [rad].
        upper: upper position limit [rad].
        velocity: maximum speed [rad/s].
        effort: maximum torque [N·m].
    """

    lower: float
    upper: float
    velocity: float
    effort: float

    def __post_init__(self) -> None:
        if not self.lower < self.upper:
            raise ValueError(f"limits: lower {self.lower} >= upper {self.upper}")

    def mirrored(self) -> Limits:
        """Limits of the mirror joint (roll and yaw axes flip sign across the sagittal plane)."""
        return Limits(-self.upper, -self.lower, self.velocity, self.effort)


@dataclass(frozen=True)
class JointSpec:
    """A joint between two links.

    Attributes:
        name: URDF joint name (hubo-ach name for actuated joints).
        parent: parent link name.
        child: child link name; its frame is the joint frame.
        origin: joint frame position in the parent frame [m].
        axis: rotation axis in the joint frame (unit vector); unused when fixed.
        limits: limits of a revolute joint; ``None`` makes the joint fixed.
    """

    name: str
    parent: str
    child: str
    origin: Vec3
    axis: Vec3 = (0.0, 0.0, 1.0)
    limits: Limits | None = None

    @property
    def kind(self) -> Literal["revolute", "fixed"]:
        """URDF joint type."""
        return "fixed" if self.limits is None else "revolute"


@dataclass(frozen=True)
class Robot:
    """A robot description: the root link first, joints in depth-first order.

    Attributes:
        name: robot name.
        links: all links, root first.
        joints: all joints; a parent always appears before its children.
    """

    name: str
    links: tuple[Link, ...]
    joints: tuple[JointSpec, ...]

    def __post_init__(self) -> None:
        names = [link.name for link in self.links]
        if len(set(names)) != len(names):
            raise ValueError(f"robot {self.name}: duplicate link names")
        known = {names[0]}
        for joint in self.joints:
            if joint.parent not in known:
                raise ValueError(f"robot {self.name}: joint {joint.name} parent {joint.parent!r} not yet defined")
            if joint.child not in names or joint.child in known:
                raise ValueError(f"robot {self.name}: joint {joint.name} child {joint.child!r} unknown or reused")
            known.add(joint.child)
        if known != set(names):
            raise ValueError(f"robot {self.name}: links {sorted(set(names) - known)} are not connected")

    @property
    def actuated(self) -> list[JointSpec]:
        """Revolute joints in description order."""
        return [j for j in self.joints if j.limits is not None]

    @property
    def mass(self) -> float:
        """Total mass [kg]."""
        return float(sum(link.mass for link in self.links))


def _f(value: float) -> str:
    """Shortest round-trip text of a float, with ``-0`` normalized."""
    return repr(float(value) + 0.0)


def _v(values) -> str:
    return " ".join(_f(v) for v in values)


def _geometry(tag: str, box: Box) -> list[str]:
    return [
        f"    <{tag}>",
        f'      <origin xyz="{_v(box.center)}" rpy="0 0 0"/>',
        f'      <geometry><box size="{_v(box.size)}"/></geometry>',
        f"    </{tag}>",
    ]


def _link(link: Link) -> list[str]:
    inertia = link.body.inertia(link.mass)
    lines = [
        f'  <link name="{link.name}">',
        "    <inertial>",
        f'      <origin xyz="{_v(link.body.center)}" rpy="0 0 0"/>',
        f'      <mass value="{_f(link.mass)}"/>',
        f'      <inertia ixx="{_f(inertia[0, 0])}" ixy="0" ixz="0" '
        f'iyy="{_f(inertia[1, 1])}" iyz="0" izz="{_f(inertia[2, 2])}"/>',
        "    </inertial>",
    ]
    for box in link.visual:
        lines += _geometry("visual", box)
    for box in link.collision:
        lines += _geometry("collision", box)
    return lines + ["  </link>"]


def _joint(joint: JointSpec) -> list[str]:
    lines = [
        f'  <joint name="{joint.name}" type="{joint.kind}">',
        f'    <parent link="{joint.parent}"/>',
        f'    <child link="{joint.child}"/>',
        f'    <origin xyz="{_v(joint.origin)}" rpy="0 0 0"/>',
    ]
    if joint.limits is not None:
        lim = joint.limits
        lines += [
            f'    <axis xyz="{_v(joint.axis)}"/>',
            f'    <limit lower="{_f(lim.lower)}" upper="{_f(lim.upper)}" '
            f'velocity="{_f(lim.velocity)}" effort="{_f(lim.effort)}"/>',
        ]
    return lines + ["  </joint>"]


def to_urdf(robot: Robot, comment: str = "") -> str:
    """URDF text of ``robot``; links and joints interleaved in tree order.

    The ``<mujoco>`` extension keeps fixed links (feet, camera, hands) as their
    own bodies when MuJoCo imports the file (it fuses them by default); other
    URDF readers ignore the element.
    """
    lines = ['<?xml version="1.0"?>']
    if comment:
        lines.append(f"<!-- {comment} -->")
    lines += [
        f'<robot name="{robot.name}">',
        "  <mujoco>",
        '    <compiler fusestatic="false" discardvisual="true" balanceinertia="false"/>',
        "  </mujoco>",
    ]
    by_name = {link.name: link for link in robot.links}
    lines += _link(robot.links[0])
    for joint in robot.joints:
        lines += _joint(joint)
        lines += _link(by_name[joint.child])
    lines.append("</robot>")
    return "\n".join(lines) + "\n"
