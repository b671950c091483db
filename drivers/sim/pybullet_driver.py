"""The ``pybullet`` driver: the platform simulated by PyBullet (see :mod:`.pybullet_world`)."""

from __future__ import annotations

from dataclasses import dataclass, field

from conductor.world import World
from conductor_drivers.sim.gains import JointGains
from conductor_drivers.sim.pybullet_world import PybulletWorld
from conductor_drivers.sim.sim_driver import SimDriver, SimOptions


@dataclass
class PybulletOptions(SimOptions):
    """``driver.options`` of the ``pybullet`` driver: the :class:`SimOptions` fields and one more.

    Attributes:
        solver_iterations: Bullet constraint-solver iterations per physics step;
            fewer run faster with softer joint servos (see :class:`PybulletWorld`).
    """

    solver_iterations: int = field(default=50, metadata={"min": 5, "max": 500})


class PybulletDriver(SimDriver[PybulletOptions]):
    """Virtual tier on PyBullet: one DIRECT client, implicit joint servos, TinyRenderer camera."""

    name = "pybullet"
    Options = PybulletOptions

    def _make_world(self, world: World, gains: JointGains) -> PybulletWorld:
        opts = self.options
        return PybulletWorld(self.platform, world, opts.physics_rate, gains, opts.solver_iterations)
