"""What the world does to the robot besides carrying it: pushes, payloads, the actuators' realism.

Plain typed dataclasses of the ``world:`` config section (validated by
:mod:`conductor.typed`), shared by the simulators and the physics behind the wire
emulators. The simulators apply them (``conductor_drivers.sim``); the walk figures
report them (``conductor_algorithms.walk_metrics``). Forces and velocities are in
the world frame (x forward at the start, z up), times in simulated seconds since reset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

#: Longest push [s].
MAX_PUSH_DURATION = 10.0


@dataclass
class Push:
    """One push: a constant force on a body for ``duration``, or the force that changes the
    whole robot's CoM velocity by ``velocity_change`` over ``duration`` (``m Δv / duration``,
    m the simulated mass, payloads included).

    Attributes:
        time: start of the push [s].
        body: URDF link pushed at its centre of mass; empty: the platform's base link (pelvis).
        force: force [N], world frame, (x, y, z).
        velocity_change: CoM velocity change [m/s], world frame, (x, y, z).
        duration: how long the force acts [s].
    """

    time: float = field(default=1.0, metadata={"min": 0.0, "max": 1e5})
    body: str = ""
    force: list[float] | None = field(default=None, metadata={"min": -1e5, "max": 1e5})
    velocity_change: list[float] | None = field(default=None, metadata={"min": -100.0, "max": 100.0})
    duration: float = field(default=0.1, metadata={"min": 1e-3, "max": MAX_PUSH_DURATION})

    def __post_init__(self) -> None:
        given = [name for name in ("force", "velocity_change") if getattr(self, name) is not None]
        if len(given) != 1:
            raise ValueError(f"a push takes exactly one of force or velocity_change, got {given or 'neither'}")
        if len(getattr(self, given[0])) != 3:
            raise ValueError(f"{given[0]}: expected [x, y, z], got {getattr(self, given[0])}")

    def force_on(self, mass: float) -> np.ndarray:
        """The push's force [N] on a robot of ``mass`` [kg]."""
        if self.force is not None:
            return np.array(self.force, dtype=float)
        return mass * np.array(self.velocity_change, dtype=float) / self.duration


@dataclass
class RandomPushes:
    """Seeded random pushes: ``count`` pushes, the k-th at ``start + k * interval`` (± ``jitter``),
    each a velocity change of a magnitude drawn uniformly from ``[min_speed, max_speed]`` in one of
    ``directions``, horizontal.

    Attributes:
        count: number of pushes (0: none).
        start: time of the first push [s].
        interval: time between pushes [s].
        jitter: largest random shift of each push time [s].
        min_speed: smallest CoM velocity change [m/s].
        max_speed: largest CoM velocity change [m/s].
        directions: headings a push may take [deg], 0 forward (+x), 90 to the left (+y).
        duration: duration of each push [s].
        body: URDF link pushed; empty: the base link.
        seed: random seed; the same seed gives the same pushes.
    """

    count: int = field(default=0, metadata={"min": 0, "max": 1000})
    start: float = field(default=2.0, metadata={"min": 0.0, "max": 1e5})
    interval: float = field(default=2.0, metadata={"min": 0.0, "max": 1e4})
    jitter: float = field(default=0.0, metadata={"min": 0.0, "max": 1e4})
    min_speed: float = field(default=0.1, metadata={"min": 0.0, "max": 100.0})
    max_speed: float = field(default=0.3, metadata={"min": 0.0, "max": 100.0})
    directions: list[float] = field(default_factory=lambda: [0.0, 90.0, 180.0, 270.0],
                                    metadata={"min": -360.0, "max": 360.0})
    duration: float = field(default=0.1, metadata={"min": 1e-3, "max": MAX_PUSH_DURATION})
    body: str = ""
    seed: int = field(default=0, metadata={"min": 0, "max": 2**31 - 1})

    def __post_init__(self) -> None:
        if self.max_speed < self.min_speed:
            raise ValueError(f"max_speed {self.max_speed} is below min_speed {self.min_speed}")
        if self.count and not self.directions:
            raise ValueError("directions: empty, a push needs at least one heading")

    def pushes(self) -> list[Push]:
        """The pushes this seed draws, in time order."""
        rng = np.random.default_rng(self.seed)
        out = []
        for k in range(self.count):
            time = max(0.0, self.start + k * self.interval + rng.uniform(-self.jitter, self.jitter))
            speed = rng.uniform(self.min_speed, self.max_speed)
            heading = math.radians(self.directions[int(rng.integers(len(self.directions)))])
            dv = [speed * math.cos(heading), speed * math.sin(heading), 0.0]
            out.append(Push(time=time, body=self.body, velocity_change=dv, duration=self.duration))
        return sorted(out, key=lambda p: p.time)


@dataclass
class Payload:
    """A rigid box fixed to a link (the thesis's 5.35 kg tool box, §5.7 Fig. 5.12). It adds mass and
    inertia; it does not collide.

    Attributes:
        body: URDF link it is fixed to.
        mass: mass [kg].
        offset: box centre in the link frame [m], (x, y, z).
        size: box edge lengths [m], (x, y, z).
    """

    body: str = ""
    mass: float = field(default=5.35, metadata={"min": 1e-4, "max": 1000.0})
    offset: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0], metadata={"min": -10.0, "max": 10.0})
    size: list[float] = field(default_factory=lambda: [0.3, 0.2, 0.15], metadata={"min": 1e-3, "max": 10.0})

    def __post_init__(self) -> None:
        if not self.body:
            raise ValueError("body: a payload needs the URDF link it is fixed to")
        for name in ("offset", "size"):
            if len(getattr(self, name)) != 3:
                raise ValueError(f"{name}: expected [x, y, z], got {getattr(self, name)}")

    def inertia(self) -> np.ndarray:
        """Principal moments of inertia of the solid box about its centre [kg·m²]."""
        x, y, z = self.size
        return self.mass / 12.0 * np.array([y * y + z * z, x * x + z * z, x * x + y * y])


@dataclass
class Actuators:
    """How the simulated joints are driven (``conductor_drivers.sim.actuators``).

    Attributes:
        model: ``ideal``: the stiff PD sized from the torque limits (the default, which today's
            stabilizer is tuned for); ``realistic``: the servos' own stiffness and damping
            (Dynamixel compliance or PID settings, the Hubo joints' position loop through their
            harmonic drives) and a torque–speed limit.
        variant: hardware variant whose servos are modelled (e.g. ``rx28``, ``xm430``);
            empty: the platform's default.
        backlash: add the gear backlash of the servo model (a dead band around the target).
        coulomb: Coulomb joint friction as a share of each servo's stall torque (realistic model).
        viscous: viscous joint friction [N·m·s/rad] (realistic model), beyond the motor's back-EMF.
    """

    model: Literal["ideal", "realistic"] = "ideal"
    variant: str = ""
    backlash: bool = False
    coulomb: float = field(default=0.0, metadata={"min": 0.0, "max": 0.5})
    viscous: float = field(default=0.0, metadata={"min": 0.0, "max": 1e4})
