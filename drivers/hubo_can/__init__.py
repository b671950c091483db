"""The full-size tier: Hubo2+ and DRC-Hubo motor-controller boards on CAN.

Wire code for the Hubo CAN protocol that hubo-ach used on the robots
(``hubo-can-protocol.md``), layered as:

- :mod:`.frame`, :mod:`.codec`, :mod:`.status`, :mod:`.sensors`,
  :mod:`.commands`: pure encoders/decoders of every message; ``hubo.dbc``
  describes the same layouts for CAN tools (:mod:`.dbc` generates it);
- :mod:`.decoder`: classify a received frame by id for one robot's boards;
- :mod:`.busload`: bit time of each frame (exact or worst-case stuffing) and
  per-bus load meters;
- :mod:`.transport`: python-can buses (virtual, SocketCAN, loopback remote hub);
- :mod:`.emulator` with :mod:`.emu_boards`, :mod:`.emu_backend`, :mod:`.faults`
  and :mod:`.emulator_cli`: emulated boards behind a bus, backed by a
  first-order joint model or a physics world;
- :mod:`.driver`: the ``hubo_can`` driver, with :mod:`.bus_io` (send, collect,
  meter), :mod:`.poll` (one request/reply exchange and its fault checks),
  :mod:`.bringup` (initialize → home → controller on), :mod:`.state_map`
  (state variables ↔ payloads) and :mod:`.tables` (which board table).

Board tables (board number, channel, bus, gearing) live with the platforms in
``conductor_platforms.hubo_can_boards``.
"""
