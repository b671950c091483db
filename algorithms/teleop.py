"""Teleoperated walking: an operator sends gait commands over Zenoh, the robot walks them one by one.

Thesis chapter 7 (section 7.1, Piloting; Fig. 7.3, walking control mode): the
pilot chooses the walking mode (dynamic: ``preview``, ``cycloid`` or
``combined``; static: ``static``) and commands gait parameters (number of
steps, stride, turning angle); the robot plans the walk itself (sections
3.3–4.5) and its feedback controllers stabilize it.

A command is a JSON object on the command key, validated as
:class:`GaitCommand` (ranges shared with :class:`WalkParams`) and checked
against the robot's reach (:func:`check_walk`) the moment it arrives; a bad
command is rejected with a status naming the field and never reaches the
planner. An accepted command waits in a bounded queue (``TeleopLink.queue``,
full means rejected) until the robot stands; then it is planned with
:func:`plan_walk` from the stance the previous walk ended in (the planned
feet), checked by the optional ``check_plan`` (joint limits) and played by a
:class:`~conductor_algorithms.walking.Walking`. Between
walks the last sample of the last plan holds the robot standing. Before the
first command the robot stands in the gait's stance: a zero-step plan whose
standing time is ``ready_after`` (the safety ramp).

Statuses go to the status key as JSON: on every change, for every rejected
command, and every ``status_period`` seconds of run time as a heartbeat.

The Zenoh session comes from :func:`conductor.zenoh_config.open_session`: peer
mode, multicast scouting disabled, explicit 127.0.0.1 endpoints only.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import logging
import math
import time
import weakref
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import zenoh

from conductor.algorithm import Algorithm
from conductor.errors import ConfigError
from conductor.platform import Platform
from conductor.state import Schema, State, Variable
from conductor.streaming import check_key
from conductor.typed import from_data
from conductor.world import Terrain
from conductor.zenoh_config import open_session, zenoh_config_data
from conductor_algorithms.footsteps import wrap_angle
from conductor_algorithms.walk_params import Planner, WalkingRobot, WalkParams, check_walk
from conductor_algorithms.walk_plan import WalkPlan, plan_walk
from conductor_algorithms.walking import Walking

log = logging.getLogger(__name__)

_WALK_FIELDS = {f.name: f for f in dataclasses.fields(WalkParams)}
#: Command fields named differently from :class:`WalkParams`.
RENAMED = {"turn": "turn_deg"}
#: Commands buffered between two ticks by the Zenoh subscriber; more are dropped unanswered.
RECEIVE_BUFFER = 64

TELEOP_VARIABLES = (
    Variable("teleop.walking", "1", "1 while a commanded walk plays, else 0"),
    Variable("teleop.walks", "1", "commanded walks started"),
    Variable("teleop.rejected", "1", "commands rejected"),
    Variable("teleop.queued", "1", "accepted commands waiting"),
)


def _walk_limits(name: str, **override: float) -> dict[str, Any]:
    return {**_WALK_FIELDS[name].metadata, **override}


@dataclass
class GaitCommand:
    """One operator command (section 7.1: steps, stride, turning angle, walking mode).

    Attributes:
        steps: number of steps (a closing step follows).
        stride: forward advance per step [m]; negative walks backward.
        lateral: sideways advance per step [m], positive to the left.
        turn_deg: heading change per step [deg], positive to the left.
        planner: walking mode; ``None`` keeps the gait's.
        id: the operator's tag, repeated in the statuses about this command.
    """

    steps: int = field(metadata=_walk_limits("steps", min=1))
    stride: float = field(default=0.0, metadata=_walk_limits("stride"))
    lateral: float = field(default=0.0, metadata=_walk_limits("lateral"))
    turn_deg: float = field(default=0.0, metadata=_walk_limits("turn"))
    planner: Planner | None = None
    id: str | None = None


@dataclass
class TeleopLink:
    """Where commands come from and statuses go (keys take ``{platform}``).

    Attributes:
        command_key: key the operator publishes :class:`GaitCommand` JSON on.
        status_key: key the robot publishes its status JSON on.
        listen: endpoints this session listens on (``tcp/127.0.0.1:PORT`` only).
        connect: endpoints of other sessions to connect to (``tcp/127.0.0.1:PORT`` only).
        queue: accepted commands that may wait behind the walk in progress (0: reject while walking).
        status_period: heartbeat period of the status [s of run time].
    """

    command_key: str = "conductor/{platform}/teleop/command"
    status_key: str = "conductor/{platform}/teleop/status"
    listen: list[str] = field(default_factory=lambda: ["tcp/127.0.0.1:7448"])
    connect: list[str] = field(default_factory=list)
    queue: int = field(default=2, metadata={"min": 0, "max": 16})
    status_period: float = field(default=0.5, metadata={"min": 0.01, "max": 60.0})


def parse_command(payload: bytes, path: str = "command") -> GaitCommand:
    """Decode and validate one command.

    Raises:
        ConfigError: ``"command: not valid JSON ..."`` or ``"command.<field>: ..."``.
    """
    try:
        data = json.loads(payload)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ConfigError(f"{path}: not valid JSON ({exc})") from None
    return from_data(GaitCommand, data, path)


def command_id(payload: bytes) -> str | None:
    """The ``id`` of a command payload, if it has a string one (also for commands that fail validation)."""
    try:
        data = json.loads(payload)
    except (UnicodeDecodeError, json.JSONDecodeError):
        return None
    ident = data.get("id") if isinstance(data, dict) else None
    return ident if isinstance(ident, str) else None


def _command_error(exc: Exception, path: str = "command") -> ConfigError:
    """A planner error ``"<WalkParams field>: ..."`` restated as ``"command.<command field>: ..."``."""
    name, _, rest = str(exc).partition(":")
    return ConfigError(f"{path}.{RENAMED.get(name, name)}:{rest}")


def command_params(gait: WalkParams, command: GaitCommand, robot: WalkingRobot) -> WalkParams:
    """The gait with the command's steps, stride, lateral step, turn and planner, checked against the robot.

    Raises:
        ConfigError: naming the command field the robot cannot walk with.
    """
    try:
        params = replace(gait, steps=command.steps, stride=command.stride, lateral=command.lateral,
                         turn=command.turn_deg, planner=command.planner or gait.planner, path=[])
        check_walk(params, robot)
    except (ValueError, ConfigError) as exc:
        raise _command_error(exc) from None
    return params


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
        link: keys, endpoints, queue length; a mapping is validated as :class:`TeleopLink`.
        terrain: ground for footholds and obstacles; flat when ``None``.
        com_offset: CoM in the pelvis frame in the home pose [m].
        rate: control rate [Hz]; the platform's by default.
        ready_after: standing time before the first command may start [s] (the safety ramp).
        check_plan: called with every commanded plan before it plays; a ``ConfigError``
            ``"<WalkParams field>: ..."`` it raises rejects the command (e.g. joint limits).

    Raises:
        ConfigError: a gait the robot cannot stand or walk with, or a bad key; named in the message.
    """

    name = "teleop_walking"
    finite = False
    reads = ("time",)
    writes = {**Walking.writes, "teleop": tuple(v.name for v in TELEOP_VARIABLES)}

    def __init__(self, platform: Platform, gait: WalkParams | Mapping[str, Any] | None = None,
                 link: TeleopLink | Mapping[str, Any] | None = None, terrain: Terrain | None = None,
                 com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0), rate: float | None = None,
                 ready_after: float = 0.0, check_plan: Callable[[WalkPlan], None] | None = None):
        super().__init__(platform)
        if gait is None or isinstance(gait, Mapping):
            gait = from_data(WalkParams, dict(gait or {}), "gait")
        if link is None or isinstance(link, Mapping):
            link = from_data(TeleopLink, dict(link or {}), "teleop")
        self.gait, self.link, self.terrain, self.check_plan = gait, link, terrain, check_plan
        stance = replace(gait, steps=0, stride=0.0, lateral=0.0, turn=0.0, path=[], stand_before=ready_after,
                         stand_after=0.0)
        self.walk = Walking(platform, stance, terrain, com_offset=com_offset, rate=rate)
        """The walk being played (or, done, holding its last stance)."""
        self.robot = self.walk.robot
        zenoh_config_data(link.listen, link.connect, "teleop")  # bad endpoints fail here, before the run starts
        self.command_key = check_key(link.command_key.replace("{platform}", platform.name), "teleop.command_key")
        self.status_key = check_key(link.status_key.replace("{platform}", platform.name), "teleop.status_key")
        self.command: GaitCommand | None = None
        """The command being walked (or last walked); ``None`` before the first."""
        self.queue: deque[tuple[GaitCommand, WalkParams]] = deque()
        self.walks = 0
        self.rejected = 0
        self.rejections: deque[str] = deque(maxlen=10)
        """Reasons of the last ten rejected commands, in order."""
        self.plan_seconds_max = 0.0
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
        """Open the Zenoh session, subscribe to commands and start standing."""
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
        """Take new commands, start the next one when standing, play the walk, report."""
        t = state["time"]
        while (sample := self._commands.try_recv()) is not None:
            self._receive(sample.payload.to_bytes(), t)
        while self.walk.done() and self.queue:
            self._begin(state)
        self.walk.step(state)
        status = "walking" if self.busy else "idle"
        if status != self._status or t + 1e-9 >= self._next_status:
            self._publish(status, t, self.command.id if self.command else None)
            self._status, self._next_status = status, t + self.link.status_period
        self.output("teleop").write(state, (float(self.busy), self.walks, self.rejected, len(self.queue)))

    def _receive(self, payload: bytes, t: float) -> None:
        try:
            command = parse_command(payload)
            params = command_params(self.gait, command, self.robot)
        except ConfigError as exc:
            self._reject(str(exc), t, command_id(payload))
            return
        room = self.link.queue + (0 if self.busy else 1)  # standing: the command starts now, it does not wait
        if len(self.queue) >= room:
            self._reject(f"busy: {len(self.queue)} command(s) already wait (queue {self.link.queue})", t, command.id)
            return
        self.queue.append((command, params))
        if not self.walk.done():  # it waits: say so now (a command that starts now is told by the status change)
            self._publish("walking" if self.busy else "idle", t, command.id)

    def _begin(self, state: State) -> None:
        command, params = self.queue.popleft()
        started = time.perf_counter()
        try:
            plan = plan_walk(params, self.robot, self.terrain, stance_pose(self.walk.plan))
            if self.check_plan is not None:
                self.check_plan(plan)
        except ConfigError as exc:
            self._reject(str(_command_error(exc)), state["time"], command.id)
            return
        walk = copy.copy(self.walk)  # the same bound walking algorithm, playing the next plan
        walk.params, walk.plan, walk.plan_seconds = params, plan, time.perf_counter() - started
        walk.start(state)
        self.walk, self.command = walk, command
        self.walks += 1
        self.plan_seconds_max = max(self.plan_seconds_max, walk.plan_seconds)

    def _reject(self, reason: str, t: float, ident: str | None) -> None:
        self.rejected += 1
        self.rejections.append(reason)
        log.warning("teleop: rejected command %s: %s", ident or "(no id)", reason)
        self._publish(f"rejected: {reason}", t, ident)

    def _publish(self, status: str, t: float, ident: str | None) -> None:
        x, y, yaw = stance_pose(self.walk.plan)
        message = {"status": status, "id": ident, "time": round(t, 6), "queued": len(self.queue),
                   "walks": self.walks, "rejected": self.rejected,
                   "stance": [round(x, 6), round(y, 6), round(math.degrees(yaw), 4)]}
        self._publisher.put(json.dumps(message))

    def close(self) -> None:
        """Close the Zenoh session (also done when the algorithm is garbage-collected)."""
        if self._session is not None:
            self._finalizer()

    def metrics(self) -> dict[str, Any]:
        """Commands walked and rejected, the longest planning time, the final stance."""
        x, y, yaw = stance_pose(self.walk.plan)
        return {"walks": self.walks, "rejected": self.rejected, "rejections": list(self.rejections),
                "plan_seconds_max": self.plan_seconds_max,
                "stance": {"x": x, "y": y, "yaw_deg": math.degrees(yaw)}}
