"""The ``remote`` driver: the controller's stand-in for a driver served by ``conductor serve-driver``.

A run whose config says ``driver.name: remote`` runs its script unchanged; each
lifecycle call becomes one request to the driver server and waits for its reply
(:mod:`conductor.remote.wire`). A tick is one round trip: ``write()`` sends the
checked ``joint.*.cmd``, the server applies its own safety layer, writes its
driver, reads it and replies with the next measurement, which the next
``read()`` returns without another round trip. So in lockstep the server's
simulator steps exactly when a command arrives, and a lockstep split run is the
single-process run tick for tick (``docs/split-processes.md``).

The variables the far driver fills must be known before anything connects (the
schema is built by ``conductor check``, which opens no socket): ``serves`` names
that driver (``mujoco``) and ``serves_options`` its options, and the proxy asks
that driver class, constructed without I/O, for its ``extra_variables()``. At
``configure()`` the server's list is checked against it.

A reply that does not come within ``reply_timeout`` is a ``no_reply`` fault; the
run then ends with the robot in the server's hands (its watchdog holds it).

Its Zenoh session comes from :func:`conductor.zenoh_config.open_session`: multicast scouting
disabled and only explicit, checked TCP endpoints (loopback unless a lab allows an address).
"""

from __future__ import annotations

import queue
import secrets
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import zenoh

from conductor import registry
from conductor.driver import Driver, DriverContext
from conductor.errors import ConfigError, DriverError, PluginError
from conductor.platform import Platform
from conductor.remote.wire import Kind, Message, decode_reply, encode_request, raise_error
from conductor.state import State, Variable
from conductor.streaming import check_key
from conductor.typed import from_data
from conductor.zenoh_config import check_endpoint, open_session


@dataclass
class RemoteOptions:
    """``driver.options`` of the ``remote`` driver.

    Attributes:
        endpoint: the driver server's listen endpoint (``conductor serve-driver --listen``).
        key: key prefix of the link; ``{platform}`` is replaced by the platform name.
        serves: the driver the server runs (its variables are declared from it).
        serves_options: that driver's options, as in the server's config (only for its variables).
        reply_timeout: longest wait for a tick's reply [s].
        setup_timeout: longest wait for the replies to hello, configure and activate [s].
    """

    endpoint: str = "tcp/127.0.0.1:7450"
    key: str = "conductor/{platform}/driver"
    serves: str = "mujoco"
    serves_options: dict[str, Any] = field(default_factory=dict)
    reply_timeout: float = field(default=1.0, metadata={"min": 0.001, "max": 60.0})
    setup_timeout: float = field(default=60.0, metadata={"min": 0.1, "max": 600.0})


class RemoteDriver(Driver[RemoteOptions]):
    """The far side's driver over Zenoh (module docstring).

    Raises:
        ConfigError: a bad endpoint or key, or ``serves`` is no driver (at construction, no I/O).
    """

    name = "remote"
    Options = RemoteOptions

    def __init__(self, platform: Platform, options: RemoteOptions, context: DriverContext):
        super().__init__(platform, options, context)
        check_endpoint(options.endpoint, "driver.options.endpoint", False)
        self.key = check_key(options.key.replace("{platform}", platform.name), "driver.options.key")
        if options.serves == self.name:
            raise ConfigError("driver.options.serves: the server's driver cannot itself be remote")
        try:
            cls = registry.load("driver", options.serves)
        except PluginError as exc:
            raise ConfigError(f"driver.options.serves: {exc}") from None
        far = cls(platform, from_data(cls.Options, options.serves_options, "driver.options.serves_options"), context)
        self._extra, self._provides = far.extra_variables(), far.provides()
        self.device = f"driver server {options.endpoint}"
        self.session: zenoh.Session | None = None
        self._session_id = secrets.randbits(32)
        self._seq = 0
        self._replies: queue.Queue[bytes] = queue.Queue()
        self._names: list[str] = []
        self._index: np.ndarray | None = None
        self._fresh: np.ndarray | None = None
        self.round_trips: list[float] = []
        """Wall time of every tick's request and reply [s] (the added latency of the split)."""

    def extra_variables(self) -> list[Variable]:
        """The far driver's extra variables (``truth.*`` for a simulator)."""
        return list(self._extra)

    def provides(self) -> list[str]:
        """The far driver's patterns."""
        return list(self._provides)

    # -- one request, one reply ----------------------------------------------------------------

    def _call(self, kind: Kind, timeout: float, data: dict[str, Any] | None = None,
              values: np.ndarray | None = None) -> Message:
        self._seq += 1
        while not self._replies.empty():  # a late reply to an earlier request
            self._replies.get_nowait()
        self._publisher.put(encode_request(kind, self._session_id, self._seq, data, values))
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            try:
                reply = decode_reply(self._replies.get(timeout=left))
            except queue.Empty:
                break
            except ValueError as exc:
                raise DriverError.corrupt_reply(self.device, f"to {kind.name}: {exc}") from None
            if reply.session != self._session_id or reply.seq != self._seq:
                continue
            if "error" in reply.data:
                raise_error(reply.data["error"], self.device)
            return reply
        raise DriverError.no_reply(self.device, f"to {kind.name} within {timeout:g} s",
                                   hint=f"that `conductor serve-driver` runs and listens on {self.options.endpoint}")

    def _take(self, reply: Message) -> None:
        if len(reply.values) != len(self._names):
            raise DriverError.corrupt_reply(self.device, f"{len(reply.values)} values for {len(self._names)} names")
        self._fresh = reply.values

    # -- hooks ---------------------------------------------------------------------------------

    def _configure(self) -> None:
        """Connect, introduce this run (platform, period, clock, safe mode), then configure the far driver."""
        self.session = open_session([], [self.options.endpoint], "driver.options")
        self.session.declare_subscriber(f"{self.key}/reply",
                                        zenoh.handlers.Callback(lambda s: self._replies.put(s.payload.to_bytes())))
        self._publisher = self.session.declare_publisher(f"{self.key}/request",
                                                         congestion_control=zenoh.CongestionControl.BLOCK)
        hello = {"platform": self.platform.name, "period": self.context.period, "lockstep": self.context.lockstep,
                 "safe_mode": self.context.safe_mode, "serves": self.options.serves}
        deadline = time.monotonic() + self.options.setup_timeout
        while True:  # the link may take a moment to come up: say hello until the server answers
            try:
                reply = self._call(Kind.HELLO, min(1.0, self.options.setup_timeout), hello)
                break
            except DriverError as exc:
                if exc.kind != "no_reply" or time.monotonic() > deadline:
                    raise
        self._names = list(reply.data["names"])
        self._call(Kind.CONFIGURE, self.options.setup_timeout)

    def _activate(self) -> None:
        self._take(self._call(Kind.ACTIVATE, self.options.setup_timeout))

    def _read(self, state: State) -> None:
        if self._index is None:
            missing = [n for n in self._names if n not in state.schema]
            if missing:
                raise DriverError.setup(self.device, f"serves {', '.join(missing[:5])}, which this run lacks",
                                        hint="driver.options.serves and serves_options against the server's config")
            self._index = np.array([state.schema.index(n) for n in self._names], dtype=np.intp)
        if self._fresh is None:
            self._take(self._call(Kind.READ, self.options.reply_timeout))
        state.values[self._index] = self._fresh
        self._fresh = None
        self._time = state["time"]

    def _send_targets(self, cmd: np.ndarray) -> None:
        started = time.perf_counter()
        self._take(self._call(Kind.WRITE, self.options.reply_timeout, values=np.concatenate([[self._time], cmd])))
        self.round_trips.append(time.perf_counter() - started)

    def _send_held(self) -> None:
        self._take(self._call(Kind.HELD, self.options.reply_timeout, values=np.array([self._time])))

    def _hold(self) -> None:
        self._call(Kind.SAFE_STATE, self.options.reply_timeout, {"mode": "hold"})

    def _limp(self) -> None:
        self._call(Kind.SAFE_STATE, self.options.reply_timeout, {"mode": "torque_off"})

    def _close(self) -> None:
        if self.session is None:
            return
        try:
            self._call(Kind.CLOSE, self.options.reply_timeout)
        finally:
            self.session.close()
            self.session = None

    def _metrics(self) -> dict[str, Any]:
        trips = np.array(self.round_trips) * 1e3
        figures = {"endpoint": self.options.endpoint, "serves": self.options.serves, "ticks": len(trips)}
        if len(trips):
            figures["round_trip_ms"] = {q: round(float(np.percentile(trips, p)), 4)
                                        for q, p in (("p50", 50), ("p99", 99), ("max", 100))}
        return figures
