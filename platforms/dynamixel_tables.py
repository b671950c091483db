"""Dynamixel servo tables a platform declares: which servo drives which joint.

A platform puts a :class:`DynamixelHardware` under ``hardware["dynamixel"]``
(the Dynamixel driver in ``conductor_drivers.dynamixel`` reads it).
It holds one :class:`ServoTable` per build variant (e.g. RX-28 on protocol
1.0, XM430 on protocol 2.0); each lists per joint the servo id, the
direction (+1 when joint and servo angles grow together) and the zero offset
(raw servo units at joint angle 0), plus the bus sensor nodes. The module is
plain data with no I/O so platform declarations can import it cheaply.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class ServoSpec:
    """One joint's servo.

    Attributes:
        joint: platform joint name.
        id: bus id.
        direction: +1 or -1; joint angle = direction × (servo angle − zero angle).
        zero: raw servo position at joint angle 0.
        model: control table name (see ``conductor_drivers.dynamixel.models``).
    """

    joint: str
    id: int
    direction: int
    zero: int
    model: str

    def __post_init__(self) -> None:
        if self.direction not in (1, -1):
            raise ValueError(f"servo table: joint {self.joint} direction must be +1 or -1, got {self.direction}")


@dataclass(frozen=True)
class SensorNodeSpec:
    """A sensor node on the bus (see ``conductor_drivers.dynamixel.sensor_node``).

    Attributes:
        id: bus id.
        kind: ``"ft"`` or ``"imu"``.
        sensor: platform sensor name it measures (``"lfoot"``, ``"pelvis"``).
    """

    id: int
    kind: Literal["ft", "imu"]
    sensor: str


@dataclass(frozen=True)
class ServoTable:
    """Servos and sensor nodes of one build variant.

    Attributes:
        protocol: protocol version the variant's devices speak.
        servos: one entry per actuated joint.
        sensor_nodes: bus sensor nodes.
    """

    protocol: int
    servos: tuple[ServoSpec, ...]
    sensor_nodes: tuple[SensorNodeSpec, ...] = ()

    def __post_init__(self) -> None:
        ids = [s.id for s in self.servos] + [n.id for n in self.sensor_nodes]
        duplicates = sorted({i for i in ids if ids.count(i) > 1})
        if duplicates:
            raise ValueError(f"servo table: ids {duplicates} used more than once")
        joints = [s.joint for s in self.servos]
        if len(set(joints)) != len(joints):
            raise ValueError("servo table: a joint is listed twice")

    def servo(self, joint: str) -> ServoSpec:
        """The servo of ``joint``; ``KeyError`` naming the joint otherwise."""
        for spec in self.servos:
            if spec.joint == joint:
                return spec
        raise KeyError(f"servo table has no servo for joint {joint!r}")


@dataclass(frozen=True)
class DynamixelHardware:
    """``platform.hardware["dynamixel"]``: the build variants of a Dynamixel robot.

    Attributes:
        variants: variant name → table; the first is the default.
    """

    variants: dict[str, ServoTable]

    def table(self, variant: str | None = None) -> ServoTable:
        """The table of ``variant`` (default: the first); ``KeyError`` listing the variants."""
        if variant is None:
            return next(iter(self.variants.values()))
        try:
            return self.variants[variant]
        except KeyError:
            raise KeyError(f"no Dynamixel variant {variant!r}; known: {', '.join(self.variants)}") from None


def hardware_of(platform) -> DynamixelHardware:
    """``platform.hardware["dynamixel"]``.

    Raises:
        KeyError: the platform declares no Dynamixel table; the message names it.
    """
    try:
        return platform.hardware["dynamixel"]
    except KeyError:
        raise KeyError(f"platform {platform.name} has no Dynamixel servo table (hardware['dynamixel'])") from None
