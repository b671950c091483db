"""Mini tier: Dynamixel servos on a serial bus, and a wire-level emulator of them.

Wire code, bottom up:

- :mod:`.packets`, :mod:`.protocol1`, :mod:`.protocol2`, :mod:`.protocol`: frames,
  checksum / CRC-16 and byte stuffing, incremental parsers;
- :mod:`.status_error`: status error bytes as named flags;
- :mod:`.control_table`, :mod:`.models`, :mod:`.sensor_node`: control tables as data;
- :mod:`.timing`, :mod:`.port`, :mod:`.bus`, :mod:`.errors`: transactions with
  deadlines from wire time, bounded retries, errors naming servo ids;
- :mod:`.hardware`, :mod:`.calibration`, :mod:`.joint_map`, :mod:`.driver`: the
  platform's servo table and the :class:`~.driver.DynamixelDriver`.

Emulation: :mod:`.emulated_device`, :mod:`.chain`, :mod:`.faults`,
:mod:`.backends`, :mod:`.physics_backend`, :mod:`.emulator`,
:mod:`.physics_setup`, :mod:`.emulator_cli` (``conductor emulate dynamixel``).
See ``README.md`` in this folder.
"""
