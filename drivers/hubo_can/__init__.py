"""The full-size tier: Hubo2+ and DRC-Hubo motor-controller boards on CAN, and a wire-level emulator of them.

Wire code for the Hubo CAN protocol that hubo-ach used on the robots
(``hubo-can-protocol.md``), layered as:

- shared with the emulator (codecs and tables): :mod:`.frame`, :mod:`.codec`,
  :mod:`.status`, :mod:`.sensors`, :mod:`.commands` (pure encoders/decoders of
  every message; ``hubo.dbc`` describes the same layouts for CAN tools,
  :mod:`.dbc` generates it), :mod:`.busload` (bit time of each frame, per-bus
  load meters), :mod:`.transport` (python-can buses: virtual, SocketCAN,
  loopback remote) and :mod:`.tables` (which board table);
- the driver: :mod:`.link` (the :class:`~.link.FrameLink` seam and its
  python-can implementation), :mod:`.decoder` (classify a received frame by
  id), :mod:`.bus_io` (send, collect, meter), :mod:`.poll` (one request/reply
  exchange and its fault checks), :mod:`.bringup` (initialize → home →
  controller on), :mod:`.state_map` (state variables ↔ payloads) and
  :mod:`.driver` (the ``hubo_can`` driver);
- :mod:`.emulator`: the emulated boards (``conductor emulate hubo-can``), which
  import only the shared modules.

Board tables (board number, channel, bus, gearing) live with the platforms in
``conductor_platforms.hubo_can_boards``. See ``README.md`` in this folder.
"""
