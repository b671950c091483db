"""Driver plugins (``conductor_drivers``): each maps state variables to one kind of simulator or bus.

- :mod:`.sim`: the virtual tier, MuJoCo and PyBullet (``mujoco``, ``pybullet``);
- :mod:`.dynamixel`: the mini tier, Dynamixel servos over pyserial (``dynamixel``),
  with its wire-level emulator in :mod:`.dynamixel.emulator`;
- :mod:`.hubo_can`: the full-size tier, Hubo motor boards over python-can
  (``hubo_can``), with its emulator in :mod:`.hubo_can.emulator`;
- :mod:`.emulation`: emulator code both wire tiers share (joint backend, fake clock).

Drivers derive from :class:`conductor.driver.Driver`; ``docs/adding-a-driver.md``
says how. Driver-side modules never import emulator modules, nor the reverse
(``tests/test_layout.py``).
"""
