"""The joint backend behind the emulated boards: first-order joints, or the virtual tier's simulated robot.

With ``mujoco`` or ``pybullet`` the boards drive the same MuJoCo or PyBullet
robot the virtual tier's drivers do
(:func:`~conductor_drivers.emulation.physics.physics_world`), so the full-size
tier's driver moves a simulated robot; ``none`` is
:meth:`~conductor_drivers.emulation.backend.FirstOrderJoints.standing`.
"""

from __future__ import annotations

from conductor.platform import Platform
from conductor.world import World
from conductor_drivers.emulation.backend import FirstOrderJoints, JointBackend
from conductor_drivers.emulation.physics import PHYSICS, physics_world

#: Backends ``make_backend`` knows.
BACKENDS = ("none", *PHYSICS)


def make_backend(platform: Platform, physics: str, world: World | None = None,
                 physics_rate: float = 1000.0) -> JointBackend:
    """The joint backend ``physics`` (one of :data:`BACKENDS`) for ``platform`` in ``world``."""
    if physics == "none":
        return FirstOrderJoints.standing(platform)
    if physics not in PHYSICS:
        raise ValueError(f"unknown physics backend {physics!r} ({', '.join(BACKENDS)})")
    return physics_world(physics, platform, world, physics_rate)
