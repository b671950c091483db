"""Teleoperated walking: an operator sends gait commands over Zenoh, the robot walks them one by one.

Thesis chapter 7 (section 7.1, Piloting; Fig. 7.3, walking control mode): the
pilot chooses the walking mode (dynamic: ``preview``, ``cycloid`` or
``combined``; static: ``static``) and commands gait parameters (number of
steps, stride, turning angle); the robot plans the walk itself (sections
3.3–4.5) and its feedback controllers stabilize it.

Messages (:mod:`conductor_algorithms.teleop_link`) are signed with a shared key
(:mod:`conductor_algorithms.teleop_auth`); an unsigned or badly signed one is
rejected with a status saying so. A gait command is validated as
:class:`GaitCommand` (ranges shared with :class:`WalkParams`) and checked
against the robot's reach (:func:`check_walk`) the moment it arrives; a bad
command is rejected with a status naming the field and never reaches the
planner. An accepted command waits in a bounded queue (``TeleopLink.queue``,
full means rejected) until the robot stands; then it is planned with
:func:`plan_walk` from the stance the previous walk ended in (the planned
feet), checked by the optional ``check_plan`` (joint limits) and played by a
:class:`~conductor_algorithms.walking.Walking`. Between walks the last sample
of the last plan holds the robot standing. Before the first command the robot
stands in the gait's stance: a zero-step plan whose standing time is
``ready_after`` (the safety ramp).

``{"stop": true}`` stops a walk at the next safe phase
(:func:`~conductor_algorithms.walk_stop.stop_plan`) and drops the queue; the
heartbeat watchdog does the same when the operator has been silent longer than
``TeleopLink.watchdog``, and the robot then holds its stance. ``{"estop": true}``
asks the run's stop request for an e-stop: the loop ends after the tick, and the
runtime latches the driver in its safe state (``Driver.safe_state()``, outcome
``e-stop``), as ``conductor estop`` does.

Statuses go to the status key as JSON: on every change, for every rejected
command, and every ``status_period`` seconds of run time as a heartbeat.

The Zenoh session comes from :func:`conductor.zenoh_config.open_session`: peer
mode, multicast scouting disabled, explicit endpoints only.
"""

from __future__ import annotations

import copy
import json
import logging
import math
import time
import weakref
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import Any

import zenoh

from conductor.algorithm import Algorithm
from conductor.errors import ConfigError
from conductor.platform import Platform
from conductor.state import Schema, State, Variable
from conductor.stopping import StopRequest
from conductor.streaming import check_key
from conductor.typed import from_data
from conductor.world import Terrain
from conductor.zenoh_config import open_session, zenoh_config_data
from conductor_algorithms.footsteps import wrap_angle
from conductor_algorithms.ik import UnreachableError
from conductor_algorithms.teleop_auth import Verifier, default_key_file, load_key
from conductor_algorithms.teleop_link import (
    Control,
    GaitCommand,
    TeleopLink,
    command_error,
    command_id,
    command_params,
    parse_command,
    parse_message,
)
from conductor_algorithms.walk_params import WalkParams
from conductor_algorithms.walk_plan import WalkPlan, plan_walk
from conductor_algorithms.walk_stop import stop_plan
from conductor_algorithms.walking import Walking

__all__ = ["GaitCommand", "TeleopLink", "TeleopWalking", "command_params", "parse_command", "stance_pose"]

log = logging.getLogger(__name__)

#: Messages buffered between two ticks by the Zenoh subscriber; more are dropped unanswered.
RECEIVE_BUFFER = 64
#: ``loop.stop`` code of an e-stop (:data:`conductor.stopping.STOP_CODES`).
ESTOP_CODE = 3

TELEOP_VARIABLES = (
    Variable("teleop.walking", "1", "1 while a commanded walk plays, else 0"),
    Variable("teleop.walks", "1", "commanded walks started"),
    Variable("teleop.rejected", "1", "commands rejected"),
    Variable("teleop.queued", "1", "accepted commands waiting"),
    Variable("teleop.stopping", "1", "1 while a walk is being stopped (stop command or watchdog)"),
    Variable("teleop.stops", "1", "stops of a walk so far (stop commands and watchdog)"),
    Variable("teleop.operator_age", "s", "wall time since the operator's last valid message (NaN before one)"),
)


def stance_pose(plan: WalkPlan) -> tuple[float, float, float]:
    """Walking frame (x, y, yaw) between the feet at the end of ``plan``: where the next walk starts."""
    left, right = plan.lfoot[-1], plan.rfoot[-1]
    yaw = right[3] + float(wrap_angle(left[3] - right[3])) / 2.0
    return (float(left[0] + right[0]) / 2.0, float(left[1] + right[1]) / 2.0, float(wrap_angle(yaw)))


class TeleopWalking(Algorithm):
    """Walk the operator's gait commands, one plan at a time (thesis ch. 7, Fig. 7.3; see the module docstring).

    Args:
        platform: the robot.
        gait: everything of a walk but what a command sets (SSP, DSP, foot lift, CoM height,
            standing times, default planner); a mapping is validated as :class:`WalkParams`.
        link: keys, endpoints, queue length, key file, watchdog; a mapping is validated as :class:`TeleopLink`.
        terrain: ground for footholds and obstacles; flat when ``None``.
        com_offset: CoM in the pelvis frame in the home pose [m].
        rate: control rate [Hz]; the platform's by default.
        ready_after: standing time before the first command may start [s] (the safety ramp).
        check_plan: called with every commanded plan (and stop plan) before it plays; a ``ConfigError``
            ``"<WalkParams field>: ..."`` it raises rejects the command (e.g. joint limits).
        stop: the run's stop request (``ctx.stop``) an e-stop command goes to; None rejects e-stops.

    Raises:
        ConfigError: a gait the robot cannot stand or walk with, a bad key or key file; named in the message.
    """

    name = "teleop_walking"
    finite = False
    reads = ("time",)
    writes = {**Walking.writes, "teleop": tuple(v.name for v in TELEOP_VARIABLES)}

    def __init__(self, platform: Platform, gait: WalkParams | Mapping[str, Any] | None = None,
                 link: TeleopLink | Mapping[str, Any] | None = None, terrain: Terrain | None = None,
                 com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0), rate: float | None = None,
                 ready_after: float = 0.0, check_plan: Callable[[WalkPlan], None] | None = None,
                 stop: StopRequest | None = None):
        super().__init__(platform)
        if gait is None or isinstance(gait, Mapping):
            gait = from_data(WalkParams, dict(gait or {}), "gait")
        if link is None or isinstance(link, Mapping):
            link = from_data(TeleopLink, dict(link or {}), "teleop")
        self.gait, self.link, self.terrain, self.check_plan, self.stop_request = gait, link, terrain, check_plan, stop
        stance = replace(gait, steps=0, stride=0.0, lateral=0.0, turn=0.0, path=[], stand_before=ready_after,
                         stand_after=0.0)
        self.walk = Walking(platform, stance, terrain, com_offset=com_offset, rate=rate)
        """The walk being played (or, done, holding its last stance)."""
        self.robot = self.walk.robot
        zenoh_config_data(link.listen, link.connect, "teleop")  # bad endpoints fail here, before the run starts
        self.command_key = check_key(link.command_key.replace("{platform}", platform.name), "teleop.command_key")
        self.status_key = check_key(link.status_key.replace("{platform}", platform.name), "teleop.status_key")
        self.key_file = link.key_file or str(default_key_file())
        # a named key file must be usable now; the default one may be created when the run starts
        self._key = load_key(link.key_file) if link.key_file or default_key_file().exists() else None
        self.command: GaitCommand | None = None
        """The command being walked (or last walked); ``None`` before the first."""
        self.queue: deque[tuple[GaitCommand, WalkParams]] = deque()
        self.walks = 0
        self.rejected = 0
        self.rejections: deque[str] = deque(maxlen=10)
        """Reasons of the last ten rejected commands, in order."""
        self.stops: list[dict[str, Any]] = []
        """Every stop of a walk: reason, run time, steps kept, planned time to both feet down and to the end."""
        self.stopping: str | None = None
        """Why the walk in progress is being stopped, or None."""
        self.stop_reason: str | None = None
        """Why the robot last stopped (None since the last walk began without a stop)."""
        self.plan_seconds_max = 0.0
        self._start = (0.0, 0.0, 0.0)  # walking frame the current walk started from
        self._t0 = 0.0  # run time the current walk started at [s]
        self._heard: float | None = None  # time.monotonic() of the operator's last valid message
        self._silent = False  # the watchdog fired and no message has come since
        self._status = ""
        self._next_status = -math.inf
        self._session: zenoh.Session | None = None

    def outputs(self) -> list[Variable]:
        """The walking planner's ``plan.*`` variables and ``teleop.*``."""
        return self.walk.outputs() + list(TELEOP_VARIABLES)

    def bind(self, schema: Schema) -> None:
        """Resolve this algorithm's variables and the walk's (which every later walk shares)."""
        super().bind(schema)
        self.walk.bind(schema)

    def start(self, state: State) -> None:
        """Load (or create) the key, open the Zenoh session, subscribe to commands and start standing."""
        key = self._key if self._key is not None else load_key(self.key_file, create=True)
        self.verifier = Verifier(key, self.link.auth_window)
        self.walk.start(state)
        session = open_session(self.link.listen, self.link.connect, "teleop")
        self._finalizer = weakref.finalize(self, session.close)
        self._session = session
        self._commands = session.declare_subscriber(self.command_key, zenoh.handlers.RingChannel(RECEIVE_BUFFER))
        self._publisher = session.declare_publisher(self.status_key)

    @property
    def busy(self) -> bool:
        """True while a commanded walk plays."""
        return self.command is not None and not self.walk.done()

    def step(self, state: State) -> None:
        """Take new messages, watch the operator, start the next walk when standing, play the walk, report."""
        t, now = state["time"], time.monotonic()
        while (sample := self._commands.try_recv()) is not None:
            self._receive(sample.payload.to_bytes(), state, now)
        self._watch(state, now)
        while self.walk.done() and self.queue:
            self._begin(state)
        self.walk.step(state)
        if self.stopping and self.walk.done():
            self.stopping = None
        status = "stopping" if self.stopping else "walking" if self.busy else "idle"
        if status != self._status or t + 1e-9 >= self._next_status:
            self._publish(status, t, self.command.id if self.command else None)
            self._status, self._next_status = status, t + self.link.status_period
        age = now - self._heard if self._heard is not None else math.nan
        self.output("teleop").write(state, (float(self.busy), self.walks, self.rejected, len(self.queue),
                                            float(self.stopping is not None), len(self.stops), age))

    def _receive(self, payload: bytes, state: State, now: float) -> None:
        t = state["time"]
        try:
            message = parse_message(payload, self.verifier)
            if isinstance(message, GaitCommand):
                params = command_params(self.gait, message, self.robot)
        except ConfigError as exc:
            self._reject(str(exc), t, command_id(payload))
            return
        self._heard, self._silent = now, False
        if isinstance(message, Control):
            self._control(message, state)
            return
        room = self.link.queue + (0 if self.busy else 1)  # standing: the command starts now, it does not wait
        if len(self.queue) >= room:
            self._reject(f"busy: {len(self.queue)} command(s) already wait (queue {self.link.queue})", t, message.id)
            return
        self.queue.append((message, params))
        if not self.walk.done():  # it waits: say so now (a command that starts now is told by the status change)
            self._publish("stopping" if self.stopping else "walking" if self.busy else "idle", t, message.id)

    def _control(self, message: Control, state: State) -> None:
        t = state["time"]
        if message.kind == "stop":
            self._stop(f"stop command{f' {message.id}' if message.id else ''}", state, message.id)
        elif message.kind == "estop":
            if self.stop_request is None:
                self._reject("estop: this run gave the teleop link no e-stop (TeleopWalking(stop=...))", t,
                             message.id)
                return
            self.stop_request.request(ESTOP_CODE, f"operator link, command {message.id or '(no id)'}")
            log.warning("teleop: e-stop by the operator at t=%.3f s", t)
            self._publish("e-stop", t, message.id)

    def _watch(self, state: State, now: float) -> None:
        """Stop the walk (then hold) when the operator has been silent longer than the watchdog allows."""
        limit = self.link.watchdog
        if limit <= 0.0 or self._heard is None or self._silent or now - self._heard <= limit:
            return
        self._silent = True
        reason = f"watchdog: operator silent for {now - self._heard:.2f} s (limit {limit:g} s)"
        log.warning("teleop: %s at t=%.3f s", reason, state["time"])
        self._stop(reason, state, None)

    def _stop(self, reason: str, state: State, ident: str | None) -> None:
        """Drop the queue; stop a walk in progress at its next safe phase; say why."""
        t, dropped = state["time"], len(self.queue)
        self.queue.clear()
        self.stop_reason = reason + (f"; {dropped} queued command(s) dropped" if dropped else "")
        if self.busy and not self.stopping:
            started, plan = time.perf_counter(), self.walk.plan
            k = min(int(round((t - self._t0) / plan.dt)), len(plan) - 1)
            try:
                stopped = stop_plan(plan, k, self.robot, self.terrain, self._start)
                if stopped is not None and self.check_plan is not None:
                    self.check_plan(stopped)
            except (ConfigError, UnreachableError) as exc:  # never happened in tests; finish the walk instead
                log.warning("teleop: no stop plan (%s); the walk finishes as planned", exc)
                stopped = None
            final = stopped or plan
            if stopped is not None:
                walk = copy.copy(self.walk)  # the same walk and clock, playing the stop plan from sample k
                walk.params, walk.plan = stopped.params, stopped
                self.walk = walk
            down = next((i for i in range(k, len(final)) if final.step[i] >= final.n_steps), len(final) - 1)
            self.stopping = reason
            self.stops.append({"reason": reason, "id": ident, "time": t, "steps_kept": final.params.steps,
                               "steps_commanded": plan.params.steps, "feet_down_s": final.t[down] - final.t[k],
                               "stand_s": final.duration - final.t[k],
                               "plan_ms": 1e3 * (time.perf_counter() - started)})
        self._publish("stopping" if self.stopping else "idle", t, ident)

    def _begin(self, state: State) -> None:
        command, params = self.queue.popleft()
        started, start = time.perf_counter(), stance_pose(self.walk.plan)
        try:
            plan = plan_walk(params, self.robot, self.terrain, start)
            if self.check_plan is not None:
                self.check_plan(plan)
        except ConfigError as exc:
            self._reject(str(command_error(exc)), state["time"], command.id)
            return
        walk = copy.copy(self.walk)  # the same bound walking algorithm, playing the next plan
        walk.params, walk.plan, walk.plan_seconds = params, plan, time.perf_counter() - started
        walk.start(state)
        self.walk, self.command, self._start, self._t0 = walk, command, start, state["time"]
        self.stop_reason = None
        self.walks += 1
        self.plan_seconds_max = max(self.plan_seconds_max, walk.plan_seconds)

    def _reject(self, reason: str, t: float, ident: str | None) -> None:
        self.rejected += 1
        self.rejections.append(reason)
        log.warning("teleop: rejected command %s: %s", ident or "(no id)", reason)
        self._publish(f"rejected: {reason}", t, ident)

    def _publish(self, status: str, t: float, ident: str | None) -> None:
        x, y, yaw = stance_pose(self.walk.plan)
        age = time.monotonic() - self._heard if self._heard is not None else None
        message = {"status": status, "id": ident, "time": round(t, 6), "queued": len(self.queue),
                   "walks": self.walks, "rejected": self.rejected,
                   "stance": [round(x, 6), round(y, 6), round(math.degrees(yaw), 4)],
                   "reason": self.stopping or self.stop_reason, "stops": len(self.stops),
                   "operator_age": round(age, 3) if age is not None else None, "watchdog": self.link.watchdog}
        self._publisher.put(json.dumps(message))

    def close(self) -> None:
        """Close the Zenoh session (also done when the algorithm is garbage-collected)."""
        if self._session is not None:
            self._finalizer()

    def metrics(self) -> dict[str, Any]:
        """Commands walked and rejected, the stops, the longest planning time, the final stance."""
        x, y, yaw = stance_pose(self.walk.plan)
        return {"walks": self.walks, "rejected": self.rejected, "rejections": list(self.rejections),
                "stops": self.stops, "plan_seconds_max": self.plan_seconds_max,
                "stance": {"x": x, "y": y, "yaw_deg": math.degrees(yaw)}}
