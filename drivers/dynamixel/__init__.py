"""Mini tier: Dynamixel servos on a serial bus, and a wire-level emulator of them.

Shared with the emulator (codecs and tables), bottom up:

- :mod:`.packets`, :mod:`.protocol1`, :mod:`.protocol2`, :mod:`.protocol`: frames,
  checksum / CRC-16 and byte stuffing, incremental parsers;
- :mod:`.status_error`: status error bytes as named flags;
- :mod:`.control_table`, :mod:`.models`, :mod:`.sensor_node`: control tables as data;
- :mod:`.timing`: wire time and reply timeouts;
- :mod:`.calibration`, :mod:`.joint_map`: a robot's zero trims and joint ↔ servo units.

The driver: :mod:`.link` (the :class:`~.link.ByteLink` seam and the pyserial
link), :mod:`.transactions` and :mod:`.bus` (deadlines, bounded retries,
resync), :mod:`.errors` (faults naming servo ids) and :mod:`.driver` (the
:class:`~.driver.DynamixelDriver`; the servo tables are the platform's,
``conductor_platforms.dynamixel_tables``).

Emulation: :mod:`.emulator` (``conductor emulate dynamixel``), which imports
only the shared modules. See ``README.md`` in this folder.
"""
