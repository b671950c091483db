"""The physics world behind a physics-backed emulator: the virtual tier's MuJoCo or PyBullet robot.

Both wire emulators put the same simulated robot behind their wire, so the mini
and full-size tiers' drivers move what the virtual tier's drivers move.
"""

from __future__ import annotations

from conductor.platform import Platform
from conductor.world import World
from conductor_drivers.sim.world import PhysicsWorld

#: Physics backends an emulator can run on.
PHYSICS = ("mujoco", "pybullet")


def physics_world(physics: str, platform: Platform, world: World | None = None,
                  physics_rate: float = 1000.0) -> PhysicsWorld:
    """A ``"mujoco"`` or ``"pybullet"`` world of ``platform`` in ``world`` (None: flat ground).

    The simulator is imported only when asked for.
    """
    if physics == "mujoco":
        from conductor_drivers.sim.mujoco_world import MujocoWorld

        return MujocoWorld(platform, world, physics_rate)
    if physics == "pybullet":
        from conductor_drivers.sim.pybullet_world import PybulletWorld

        return PybulletWorld(platform, world, physics_rate)
    raise ValueError(f"physics must be one of {', '.join(PHYSICS)}, got {physics!r}")
