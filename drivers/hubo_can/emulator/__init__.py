"""The wire-level emulator of a Hubo robot's boards: every emulator-side module of the full-size tier.

It imports the tier's codecs and tables (frames, codec, commands, status,
sensors, bus load, board tables, python-can transport), never the driver side
(link, bus I/O, decoder, poll, bring-up, state map, driver);
``tests/test_layout.py`` checks both directions.

- :mod:`.device`: one emulated JMC/EJMC motor board, and the power board;
- :mod:`.sensors`: the F/T and IMU boards;
- :mod:`.boards`: :class:`~.boards.Boards`, every board of the robot on its two
  buses (pure bus logic, given the time), lockstep cycles, faults, bus meters,
  and :class:`~.boards.EmulatorConfig`;
- :mod:`.backend`: the boards' view of the shared joint backend
  (:mod:`conductor_drivers.emulation.backend`): the robot's targets and enables;
- :mod:`.faults`: fault kinds and their text form (``silent:JMC3``, ``bus_off:0``, ...);
- :mod:`.server`: :class:`~.server.HuboCanEmulator`, the boards on two python-can
  buses, and :class:`~.server.RemoteHub` for a driver in another process;
- :mod:`.link`: :class:`~.link.BoardsLink`, the boards as an in-memory bus pair on a fake clock;
- :mod:`.physics_setup`: the joint backend (first-order, or the MuJoCo or PyBullet robot);
- :mod:`.cli`: ``conductor emulate hubo-can``.
"""
