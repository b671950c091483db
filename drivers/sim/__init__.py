"""Virtual tier: MuJoCo and PyBullet physics worlds and the drivers that map them to state variables.

- :mod:`.world`: the :class:`~.world.PhysicsWorld` protocol, shared with the wire
  emulators (they put the same worlds behind their wire);
- :mod:`.base_world`, :mod:`.mujoco_world`, :mod:`.pybullet_world`: the worlds;
  :mod:`.gains` (joint PD gains), :mod:`.terrain` (terrain as solids);
- :mod:`.sim_driver`, :mod:`.mujoco_driver`, :mod:`.pybullet_driver`: the
  ``mujoco`` and ``pybullet`` drivers.
"""
