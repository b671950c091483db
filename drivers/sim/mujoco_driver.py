"""The ``mujoco`` driver: the platform simulated by MuJoCo (see :mod:`.mujoco_world`)."""

from __future__ import annotations

from conductor.world import World
from conductor_drivers.sim.gains import JointGains
from conductor_drivers.sim.mujoco_world import MujocoWorld
from conductor_drivers.sim.sim_driver import SimDriver, SimOptions


class MujocoDriver(SimDriver[SimOptions]):
    """Virtual tier on MuJoCo: PD at physics rate on motor actuators, headless EGL camera.

    Options: :class:`~conductor_drivers.sim.sim_driver.SimOptions`.
    """

    name = "mujoco"
    Options = SimOptions

    def _make_world(self, world: World, gains: JointGains) -> MujocoWorld:
        return MujocoWorld(self.platform, world, self.options.physics_rate, gains)
