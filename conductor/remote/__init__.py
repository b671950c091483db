"""Split processes: the driver and its safety layer in one process, the algorithms in another, over Zenoh.

- :mod:`conductor.remote.server`: ``DriverServer``, the driver side (driver, safety layer,
  fall detection, e-stop latch, the controller watchdog and the torque policy);
- :mod:`conductor.remote.proxy`: ``RemoteDriver``, the ``remote`` driver of the controller's run;
- :mod:`conductor.remote.wire`: their request and reply messages;
- :mod:`conductor.remote.cli`: ``conductor serve-driver``.

See ``docs/split-processes.md``.
"""
