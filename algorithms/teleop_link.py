"""The operator link's configuration and messages: gait commands, stop, e-stop, heartbeat.

Every message is one JSON object on the command key, signed with the shared key
(:mod:`conductor_algorithms.teleop_auth`). Besides its signature it is one of:

- a gait command (:class:`GaitCommand`): ``{"steps": 4, "stride": 0.04, "id": "fwd"}``;
- ``{"stop": true}``: stop walking at the next safe phase (:mod:`conductor_algorithms.walk_stop`);
- ``{"estop": true}``: e-stop the run, the same latch as ``conductor estop``;
- ``{"heartbeat": true}``: nothing but "the operator is still there" (every message counts).

Each may carry an ``id`` (a string) that the statuses about it repeat.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field, replace
from typing import Any, Literal

from conductor.errors import ConfigError
from conductor.typed import from_data
from conductor_algorithms.teleop_auth import Verifier
from conductor_algorithms.walk_params import Planner, WalkingRobot, WalkParams, check_walk

_WALK_FIELDS = {f.name: f for f in dataclasses.fields(WalkParams)}
#: Command fields named differently from :class:`WalkParams`.
RENAMED = {"turn": "turn_deg"}
#: The control messages: their one field, which must be ``true``.
CONTROLS = ("stop", "estop", "heartbeat")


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


@dataclass(frozen=True)
class Control:
    """A stop, an e-stop or a heartbeat.

    Attributes:
        kind: ``stop``, ``estop`` or ``heartbeat``.
        id: the operator's tag, or None.
    """

    kind: Literal["stop", "estop", "heartbeat"]
    id: str | None = None


@dataclass
class TeleopLink:
    """Where commands come from and statuses go (keys take ``{platform}``), and how the link is kept safe.

    Attributes:
        command_key: key the operator publishes its messages on.
        status_key: key the robot publishes its status JSON on.
        listen: endpoints this session listens on (``tcp/127.0.0.1:PORT``; see ``conductor.zenoh_config``).
        connect: endpoints of other sessions to connect to.
        queue: accepted commands that may wait behind the walk in progress (0: reject while walking).
        status_period: heartbeat period of the status [s of run time].
        key_file: the shared key commands are signed with; ``None``: ``teleop.key`` in this user's
            private run directory, created with a random key when missing
            (:func:`~conductor_algorithms.teleop_auth.default_key_file`).
        auth_window: largest difference between a command's time stamp and the robot's clock [s].
        watchdog: operator silence that stops a walk [s of wall time], counted from its last valid
            message once it has sent one; 0 turns the watchdog off.
    """

    command_key: str = "conductor/{platform}/teleop/command"
    status_key: str = "conductor/{platform}/teleop/status"
    listen: list[str] = field(default_factory=lambda: ["tcp/127.0.0.1:7448"])
    connect: list[str] = field(default_factory=list)
    queue: int = field(default=2, metadata={"min": 0, "max": 16})
    status_period: float = field(default=0.5, metadata={"min": 0.01, "max": 60.0})
    key_file: str | None = None
    auth_window: float = field(default=30.0, metadata={"min": 0.1, "max": 3600.0})
    watchdog: float = field(default=1.0, metadata={"min": 0.0, "max": 3600.0})


def decode(payload: bytes, path: str = "command") -> dict[str, Any]:
    """The JSON object of a message.

    Raises:
        ConfigError: ``"command: not valid JSON ..."`` or ``"command: expected a mapping ..."``.
    """
    try:
        data = json.loads(payload)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ConfigError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping, got {type(data).__name__}")
    return data


def parse_message(payload: bytes, verifier: Verifier | None = None, path: str = "command") -> GaitCommand | Control:
    """Decode, authenticate (when ``verifier`` is given) and validate one message.

    Raises:
        ConfigError: ``"command: ..."``, ``"auth: ..."`` or ``"command.<field>: ..."``.
    """
    data = decode(payload, path)
    if verifier is not None:
        data = verifier.check(data)
    controls = [c for c in CONTROLS if c in data]
    if not controls:
        return from_data(GaitCommand, data, path)
    kind = controls[0]
    others = sorted(set(data) - {kind, "id"})
    if others:
        raise ConfigError(f"{path}: {kind} takes no other field than id (got {', '.join(others)})")
    if data[kind] is not True:
        raise ConfigError(f"{path}.{kind}: expected true, got {data[kind]!r}")
    ident = data.get("id")
    if ident is not None and not isinstance(ident, str):
        raise ConfigError(f"{path}.id: expected a string, got {ident!r}")
    return Control(kind, ident)


def parse_command(payload: bytes, path: str = "command") -> GaitCommand:
    """Decode and validate one unsigned gait command (what :func:`parse_message` checks after the signature).

    Raises:
        ConfigError: ``"command: not valid JSON ..."`` or ``"command.<field>: ..."``.
    """
    return from_data(GaitCommand, decode(payload, path), path)


def command_id(payload: bytes) -> str | None:
    """The ``id`` of a message, if it has a string one (also for messages that fail validation)."""
    try:
        data = json.loads(payload)
    except (UnicodeDecodeError, json.JSONDecodeError):
        return None
    ident = data.get("id") if isinstance(data, dict) else None
    return ident if isinstance(ident, str) else None


def command_error(exc: Exception, path: str = "command") -> ConfigError:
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
        raise command_error(exc) from None
    return params
