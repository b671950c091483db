"""Emulator code both wire tiers share, importing no driver.

- :mod:`.backend`: :class:`~.backend.JointBackend`, the part of a physics world an
  emulator drives (a MuJoCo or PyBullet world is one), and
  :class:`~.backend.FirstOrderJoints`, the first-order stand-in without a simulator;
- :mod:`.clock`: :class:`~.clock.FakeClock`, the time of the in-memory links
  that unit tests run drivers on;
- :mod:`.faults`: the ``SPEC@CYCLE`` text form of both emulators' command-line faults.

The tiers' own emulators are ``conductor_drivers.dynamixel.emulator`` and
``conductor_drivers.hubo_can.emulator``.
"""
