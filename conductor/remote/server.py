"""The driver side of a split run: the driver, its safety layer, fall detection and the e-stop latch.

``conductor serve-driver CONFIG`` (:mod:`conductor.remote.cli`) builds the
config's driver and serves one controller, a run whose driver is ``remote``
(:mod:`conductor.remote.proxy`). Every command passes this side's
:class:`~conductor.safety.Safety` (velocity limits, joint limits, NaN refused;
its start-up ramp is the controller's, which ramps before it sends) and the
driver's own command check; every measurement passes its fall detection.
A fault, a fall, a refused command, an e-stop of either side or a stop signal
latches the driver in its safe state here, where the robot is.

The controller is watched: once the driver is active, a request must come within
``start_timeout`` (until the first tick) and then within ``command_timeout`` of the
one before. When none does — the controller died, hangs or lags — the driver
latches ``hold`` and this side keeps ticking it on its own wall clock (a
simulator advances, the hold frames go out), recording every tick; with
``torque_off_after`` it then escalates to ``torque_off``. A controller that comes
back is told it was latched; nothing re-arms the driver but a new run.

Time: while a controller drives, this side never paces itself. It handles each
request when it arrives, so in lockstep the simulator steps only when a command
arrives and a split run reproduces the single-process run tick for tick. After a
loss it ticks every period of the wall clock.

Its Zenoh session comes from :func:`conductor.zenoh_config.open_session`: multicast scouting
disabled and only explicit, checked TCP listen endpoints (loopback unless a lab allows an address).
"""

from __future__ import annotations

import logging
import queue
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import zenoh

from conductor.assembly import build_driver, load_platform
from conductor.config import RecordConfig, RunConfig
from conductor.driver import Phase
from conductor.errors import ConductorError, ConfigError, DriverError, FallDetected
from conductor.recording import Recorder
from conductor.remote.wire import Kind, Message, decode_request, encode_reply, error_data
from conductor.safety import Safety
from conductor.state import Schema, State, Variable
from conductor.stopping import StopRequest
from conductor.streaming import check_key
from conductor.zenoh_config import open_session, zenoh_config_data

log = logging.getLogger(__name__)

SERVE_VARIABLES = (
    Variable("serve.latched", "1", "0 active, 1 latched hold, 2 latched torque off"),
    Variable("serve.command_age", "s", "wall time since the controller's last request"),
    Variable("serve.work", "s", "time this side took for the tick (safety, write, read)"),
)
#: ``serve.latched`` of each latch mode.
LATCH_CODES = {None: 0.0, "hold": 1.0, "torque_off": 2.0}
#: Longest wait for a request before the stop request is looked at again [s].
POLL = 0.1


@dataclass
class ServeOptions:
    """How the driver server listens and keeps the robot safe without its controller.

    Attributes:
        listen: endpoints the controller connects to (``tcp/127.0.0.1:PORT``; see ``conductor.zenoh_config``).
        key: key prefix of the link; ``{platform}`` is replaced by the platform name.
        command_timeout: longest silence of the controller between two ticks before the driver holds [s].
        start_timeout: longest silence from ``activate()`` to the first tick [s] (the controller's
            algorithms start in between).
        torque_off_after: seconds of holding after a loss before every actuator is made limp;
            ``None`` holds until this side is stopped.
    """

    listen: list[str] = field(default_factory=lambda: ["tcp/127.0.0.1:7450"])
    key: str = "conductor/{platform}/driver"
    command_timeout: float = field(default=0.25, metadata={"min": 0.001, "max": 3600.0})
    start_timeout: float = field(default=30.0, metadata={"min": 0.001, "max": 3600.0})
    torque_off_after: float | None = field(default=None, metadata={"min": 0.0, "max": 86400.0})


@dataclass
class Latch:
    """Why and when the driver latched on this side.

    Attributes:
        by: ``controller`` (its run asked), ``watchdog`` (it went silent), ``fall``, ``fault``,
            ``refused`` (a command the safety layer refused) or ``signal``.
        reason: human text.
        tick: the last commanded tick before it.
        wall: ``time.monotonic()`` of the latch.
    """

    by: str
    reason: str
    tick: int
    wall: float


class DriverServer:
    """Serves one controller (see the module docstring).

    Args:
        config: the run config of this side (platform, driver, loop rate, safety, world, record).
        options: listen endpoints, key and watchdog.
        config_name: its file, for messages.

    Raises:
        ConfigError: a bad config, endpoint or key, or a ``remote`` driver (no I/O happens here).
    """

    def __init__(self, config: RunConfig, options: ServeOptions, config_name: str = "<config>"):
        self.config, self.options = config, options
        self.platform = load_platform(config.platform)
        self.period = 1.0 / (config.loop.rate or self.platform.control_rate)
        self.driver = build_driver(config, self.platform, self.period, config_name)
        if self.driver.name == "remote":
            raise ConfigError(f"{config_name}: driver.name: serve-driver serves a real driver, not 'remote'")
        zenoh_config_data(options.listen, [], "serve")
        self.key = check_key(options.key.replace("{platform}", self.platform.name), "serve.key")
        self.safety = Safety(self.platform, replace(config.safety, ramp_time=0.0), self.period)
        self.schema = Schema.for_platform(self.platform, self.driver.extra_variables() + list(SERVE_VARIABLES))
        self.provided = self.schema.resolve(self.driver.provides())
        self.names = [self.schema.names[i] for i in self.provided]
        self.state = State(self.schema)
        self.state["time"] = 0.0
        self.session_id: int | None = None
        self.latch: Latch | None = None
        self.closed = False
        self.stopped_by: str | None = None
        """The stop request's outcome when a signal latched the driver first (``terminated``, ``e-stop``)."""
        self.tick = -1
        self.ticks = self.held_ticks = 0
        self.work: list[float] = []
        self.errors: list[str] = []
        self._heard = time.monotonic()
        self._next_hold = 0.0
        self._inbox: queue.Queue[bytes] = queue.Queue()

    # -- the loop ------------------------------------------------------------------------------

    def serve(self, out: Path, stop: StopRequest) -> dict[str, Any]:
        """Serve until the controller closes the session or ``stop`` is requested; the summary's figures.

        Every path ends with the driver latched unless the controller closed it normally,
        the recording closed and the driver closed.
        """
        record = RecordConfig(parquet=self.config.record.parquet, rerun=False,
                              flush_period=self.config.record.flush_period)
        self.recorder = Recorder(self.schema, out, record, self.period, application="conductor_serve_driver")
        session = open_session(self.options.listen, [], "serve")
        try:
            session.declare_subscriber(f"{self.key}/request",
                                       zenoh.handlers.Callback(lambda s: self._inbox.put(s.payload.to_bytes())))
            self._replies = session.declare_publisher(f"{self.key}/reply",
                                                      congestion_control=zenoh.CongestionControl.BLOCK)
            while not self.closed and not stop.code:
                self._wait_and_handle()
        finally:
            if stop.code and self.latch is None:
                self.stopped_by = stop.outcome
                self._latch("signal", f"{stop.outcome} ({stop.signal or stop.source})")
            elif not self.closed:
                self._latch("signal", "the server ended without its controller closing the session")
            for name, step in (("recording", self.recorder.close), ("driver.close()", self.driver.close),
                               ("session", session.close)):
                try:
                    step()
                except Exception as exc:  # every step runs; the summary lists what failed
                    self.errors.append(f"{name}: {type(exc).__name__}: {exc}")
        return self.figures()

    def _wait_and_handle(self) -> None:
        timeout = POLL
        active = self.driver.phase is Phase.ACTIVE
        if active:
            limit = self.options.command_timeout if self.ticks else self.options.start_timeout
            timeout = min(POLL, max(0.0, self._heard + limit - time.monotonic()))
        elif self.driver.phase is Phase.LATCHED:
            timeout = min(POLL, max(0.0, self._next_hold - time.monotonic()))
        try:
            payload = self._inbox.get(timeout=timeout)
        except queue.Empty:
            if active and time.monotonic() - self._heard > limit:
                self._latch("watchdog", f"no command from the controller for {time.monotonic() - self._heard:.3f} s "
                                        f"after tick {self.tick} (limit {limit:g} s)")
            if self.driver.phase is Phase.LATCHED and time.monotonic() >= self._next_hold \
                    and time.monotonic() - self._heard > self.options.command_timeout:
                self._hold_tick()
            return
        try:
            message = decode_request(payload)
        except ValueError as exc:
            self.errors.append(str(exc))
            log.warning("serve-driver: %s", exc)
            return
        if self.session_id is None and message.kind is Kind.HELLO:
            self.session_id = message.session
        if message.session != self.session_id:
            self._reply(message, {"error": {"type": "ConfigError",
                                            "message": f"busy: serving controller session {self.session_id}"}})
            return
        self._heard = time.monotonic()
        self._reply(message, *self._handle(message))

    def _reply(self, request: Message, data: dict[str, Any], values: np.ndarray | None = None) -> None:
        self._replies.put(encode_reply(request.kind, request.session, request.seq, data, values))

    # -- requests ------------------------------------------------------------------------------

    def _handle(self, message: Message) -> tuple[dict[str, Any], np.ndarray | None]:
        d, s = self.driver, self.state
        try:
            if message.kind is Kind.HELLO:
                return self._hello(message.data), None
            if message.kind is Kind.CONFIGURE:
                d.configure()
            elif message.kind is Kind.ACTIVATE:
                d.activate()
                d.read(s)
            elif message.kind is Kind.READ:
                d.read(s)
            elif message.kind is Kind.WRITE:
                return self._write(message.values)
            elif message.kind is Kind.HELD:
                s["time"] = float(message.values[0])
                d.write(s)
                self._record(0.0)
                d.read(s)
            elif message.kind is Kind.SAFE_STATE:
                self._latch("controller", f"the controller's run asked for {message.data.get('mode')}",
                            message.data.get("mode"))
                return {}, None
            elif message.kind is Kind.CLOSE:
                self.closed = True
                return {}, None
        except ConductorError as exc:
            self._latch("fault", str(exc))
            return {"error": error_data(exc)}, None
        return {}, s.values[self.provided]

    def _hello(self, data: dict[str, Any]) -> dict[str, Any]:
        mine = {"platform": self.platform.name, "period": self.period, "lockstep": self.driver.context.lockstep,
                "safe_mode": self.driver.context.safe_mode, "serves": self.driver.name}
        differ = [f"{k}: the controller's {data.get(k)!r}, this side's {v!r}" for k, v in mine.items()
                  if (abs(data.get(k, -1.0) - v) > 1e-12 if k == "period" else data.get(k) != v)]
        if differ:
            raise ConfigError("the two configs do not agree (platform, loop.rate, loop.clock, safety.safe_mode, "
                              "driver.options.serves): " + "; ".join(differ))
        return {"names": self.names, "driver": self.driver.name}

    def _write(self, values: np.ndarray) -> tuple[dict[str, Any], np.ndarray | None]:
        s, started = self.state, time.perf_counter()
        if self.latch is not None:
            return {"error": {"type": "DriverError", "fault": {"kind": "status", "device": "driver server",
                                                               "hint": "start a new split run"},
                              "message": f"latched ({self.latch.by}): {self.latch.reason}"}}, None
        s["time"] = float(values[0])
        s.assign("joint.*.ref", values[1:])
        try:
            self.safety.apply(s)
            self.driver.write(s)
        except ConductorError as exc:
            self._latch("refused" if not isinstance(exc, DriverError) else "fault", str(exc))
            return {"error": error_data(exc)}, None
        self.tick, self.ticks = self.tick + 1, self.ticks + 1
        self._record(time.perf_counter() - started)
        try:
            self.driver.read(s)
            self.safety.check_fall(s, self.platform.home_base_height)
        except FallDetected as exc:
            self._latch("fall", str(exc))
            return {"error": error_data(exc)}, None
        self.work.append(time.perf_counter() - started)
        return {}, s.values[self.provided]

    # -- latched: hold, then the torque policy -------------------------------------------------

    def _latch(self, by: str, reason: str, mode: str | None = None) -> None:
        """Latch the driver: ``hold`` after a loss, the mode the controller asks, else ``safety.safe_mode``."""
        if self.latch is None:
            self.latch = Latch(by, reason, self.tick, time.monotonic())
            log.warning("serve-driver: latched (%s): %s", by, reason)
        self.driver.safe_state(mode or ("hold" if by == "watchdog" else None))
        self._next_hold = time.monotonic() + self.period

    def _hold_tick(self) -> None:
        """One tick of the latched driver on this side's clock; escalate to torque off when it is time."""
        s, d = self.state, self.driver
        after = self.options.torque_off_after
        if after is not None and d.latched_mode == "hold" and time.monotonic() - self.latch.wall >= after:
            d.safe_state("torque_off")
            log.warning("serve-driver: torque off %.3f s after the latch", time.monotonic() - self.latch.wall)
        s["time"] = s["time"] + self.period
        try:
            d.write(s)
            self._record(0.0)
            d.read(s)
            self.safety.check_fall(s, self.platform.home_base_height)
        except FallDetected as exc:
            self.errors.append(f"while latched: {exc}")
        except DriverError as exc:
            self.errors.append(f"while latched: {exc}")
        self.held_ticks += 1
        self._next_hold += self.period
        if self._next_hold < time.monotonic():  # late (a loaded machine): no catching up in a burst
            self._next_hold = time.monotonic() + self.period

    def _record(self, work: float) -> None:
        s = self.state
        s["serve.latched"] = LATCH_CODES[self.driver.latched_mode]
        s["serve.command_age"] = time.monotonic() - self._heard
        s["serve.work"] = work
        self.recorder.record(self.ticks + self.held_ticks, s)

    def figures(self) -> dict[str, Any]:
        """What ``summary.json`` reports: outcome, latch, ticks, this side's work per tick, the driver's figures."""
        if self.latch is None:
            outcome = "completed" if self.closed else "error"
        else:
            outcome = {"controller": "latched_by_controller", "watchdog": "controller_lost", "fall": "fell",
                       "fault": "driver_fault", "refused": "safety_stop"}.get(self.latch.by, self.stopped_by or "error")
        work = np.array(self.work) * 1e3
        return {"outcome": outcome, "latch": None if self.latch is None else
                {"by": self.latch.by, "reason": self.latch.reason, "after_tick": self.latch.tick,
                 "mode": self.driver.latched_mode},
                "ticks": self.ticks, "held_ticks": self.held_ticks,
                "work_ms": {q: round(float(np.percentile(work, p)), 4) for q, p in (("p50", 50), ("p99", 99))}
                if len(work) else None,
                "max_tilt_deg": round(self.safety.max_tilt, 3), "rows_recorded": self.recorder.rows_written,
                "errors": self.errors, "driver_metrics": self.driver.metrics()}
