"""The wire-level emulator of a Dynamixel chain: every emulator-side module of the mini tier.

It imports the tier's codecs and tables (packets, protocols, control tables,
sensor node tables, status error bytes, wire timing, the robot's joint map),
never the driver side (link, transactions, bus, driver); ``tests/test_layout.py``
checks both directions.

- :mod:`.device`: one emulated servo's control-table memory with real semantics;
- :mod:`.sensors`: the F/T and IMU bus sensor nodes;
- :mod:`.chain`: :class:`~.chain.ServoChain`, instruction semantics of the chain
  (pure bus logic, given the time), and :class:`~.chain.EmulatorConfig`;
- :mod:`.backend`: the servos' view of the shared joint backend
  (:mod:`conductor_drivers.emulation.backend`), in servo coordinates, and its clocks;
- :mod:`.faults`: fault injection (drop, corrupt, remove, silence, alarms);
- :mod:`.server`: :class:`~.server.DynamixelEmulator`, the chain on a pty, modeling wire time;
- :mod:`.link`: :class:`~.link.ChainLink`, the chain as an in-memory byte link on a fake clock;
- :mod:`.physics_setup`: a platform's chain backed by the MuJoCo or PyBullet robot;
- :mod:`.cli`: ``conductor emulate dynamixel``.
"""
