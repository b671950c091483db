"""Typed walking parameters and the robot facts the walking planner needs.

:class:`WalkParams` is the ``walking`` section of a config (or ``--set`` values):
every field declares its range, and :func:`check_walk` rejects what the robot
cannot do (a stride beyond the legs' reach, an SSP shorter than a control
tick) with a :class:`conductor.errors.ConfigError` naming the parameter,
before any plan exists.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from conductor.errors import ConfigError
from conductor.platform import LegGeometry, Platform
from conductor_algorithms.preview import PreviewParams
from conductor_algorithms.ranges import check_ranges

PLANNERS = ("preview", "cycloid", "combined", "static")
Planner = Literal["preview", "cycloid", "combined", "static"]

#: Smallest knee angle a plan may use [rad]: a straight knee is an IK singularity (section 4.4).
KNEE_MIN = 0.15


@dataclass
class WalkParams:
    """Parameters of one walk.

    Attributes:
        planner: CoM planner: ``preview`` (section 3.4), ``cycloid`` (3.5), ``combined``
            (cycloid forward, preview sideways; 4.1) or ``static`` (CoM = ZMP; 4.2).
        steps: number of steps; a closing step that brings the feet together follows.
        stride: forward advance per step [m]; negative walks backward. With ``path``, the largest stride.
        lateral: sideways advance per step [m], positive to the left.
        turn: heading change per step [deg], positive to the left. With ``path``, the largest turn.
        ssp: single-support duration [s].
        dsp: double-support duration [s].
        foot_lift: swing-foot lift above the highest foothold or obstacle [m].
        com_height: CoM height above the support sole [m]; ``None``: the home pose's.
        stand_before: standing time before the first step [s].
        stand_after: standing time after the last step [s].
        weight: cycloid weight ``W`` of Eq. 3.37 (1: plain cycloid).
        preview: preview-control weights and horizon.
        foot_spacing: lateral distance of the sole centers [m]; ``None``: twice the hip offset.
        path: waypoints (x, y) [m] to follow instead of ``steps``/``stride``/``lateral``/``turn``
            (section 4.5).
        first_foot: foot of the first step; ``auto`` leads with the foot on the side of the motion.
        step_to: step-to gait: the first foot leads every step and the other lands beside it
            (``2 stride`` per leading step; stairs and obstacles).
        torso_roll: commanded pelvis roll [deg].
        torso_pitch: commanded pelvis pitch [deg].
        pelvis_adjust: lower the pelvis for long strides (Eq. 4.1).
        crouch: ``h_crouch`` of Eq. 4.1 [m], ``<= 0``.
        leg_extension: when set, the pelvis follows the legs' reach every sample (Eq. 4.1 per
            sample): it is lowered wherever a hip-ankle distance would exceed this share of
            the stretched leg ``thigh + shin``; ``None`` keeps the CoM height constant.
    """

    planner: Planner = field(default="combined", metadata={"choices": PLANNERS})
    steps: int = field(default=4, metadata={"min": 0, "max": 1000})
    stride: float = field(default=0.0, metadata={"min": -2.0, "max": 2.0})
    lateral: float = field(default=0.0, metadata={"min": -1.0, "max": 1.0})
    turn: float = field(default=0.0, metadata={"min": -90.0, "max": 90.0})
    ssp: float = field(default=0.8, metadata={"min": 0.0, "max": 60.0})
    dsp: float = field(default=0.2, metadata={"min": 0.0, "max": 60.0})
    foot_lift: float = field(default=0.03, metadata={"min": 0.0, "max": 1.0})
    com_height: float | None = field(default=None, metadata={"min": 0.01, "max": 3.0})
    stand_before: float = field(default=1.0, metadata={"min": 0.0, "max": 60.0})
    stand_after: float = field(default=1.0, metadata={"min": 0.0, "max": 60.0})
    weight: float = field(default=1.0, metadata={"min": 0.1, "max": 100.0})
    preview: PreviewParams = field(default_factory=PreviewParams)
    foot_spacing: float | None = field(default=None, metadata={"min": 0.0, "max": 2.0})
    path: list[list[float]] = field(default_factory=list)
    first_foot: Literal["auto", "left", "right"] = field(default="auto",
                                                          metadata={"choices": ("auto", "left", "right")})
    step_to: bool = False
    torso_roll: float = field(default=0.0, metadata={"min": -30.0, "max": 30.0})
    torso_pitch: float = field(default=0.0, metadata={"min": -45.0, "max": 45.0})
    pelvis_adjust: bool = False
    crouch: float = field(default=0.0, metadata={"min": -1.0, "max": 0.0})
    leg_extension: float | None = field(default=None, metadata={"min": 0.5, "max": 1.0})

    def __post_init__(self) -> None:
        if isinstance(self.preview, dict):
            self.preview = PreviewParams(**self.preview)
        check_ranges(self)
        for i, point in enumerate(self.path):
            if len(point) != 2:
                raise ValueError(f"path[{i}]: expected an (x, y) pair, got {point!r}")
        if self.path and len(self.path) < 2:
            raise ValueError("path: expected at least two waypoints")


@dataclass(frozen=True)
class WalkingRobot:
    """What the planner needs to know about a robot.

    Attributes:
        name: platform name, for messages.
        legs: leg dimensions.
        foot_length: sole length [m].
        foot_width: sole width [m].
        rate: control rate [Hz].
        pelvis_height: pelvis height above the soles in the home pose [m].
        com_offset: CoM in the pelvis frame in the home pose [m].
    """

    name: str
    legs: LegGeometry
    foot_length: float
    foot_width: float
    rate: float
    pelvis_height: float
    com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @classmethod
    def from_platform(cls, platform: Platform, com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0),
                      rate: float | None = None) -> WalkingRobot:
        """The walking facts of a platform (``com_offset`` from its model, e.g. ``RobotModel.com``)."""
        foot = platform.foot("left")
        return cls(platform.name, platform.legs, foot.length, foot.width, rate or platform.control_rate,
                   platform.home_base_height, tuple(float(v) for v in com_offset))

    @property
    def dt(self) -> float:
        """Control period [s]."""
        return 1.0 / self.rate

    @property
    def leg_reach(self) -> float:
        """Largest hip-ankle distance a plan may use, with the knee bent by :data:`KNEE_MIN` [m]."""
        up, low = self.legs.thigh, self.legs.shin
        return math.sqrt(up * up + low * low + 2.0 * up * low * math.cos(KNEE_MIN))


def resolved_com_height(params: WalkParams, robot: WalkingRobot) -> float:
    """The CoM height of a walk: ``params.com_height`` or the home pose's [m]."""
    return params.com_height if params.com_height is not None else robot.pelvis_height + robot.com_offset[2]


def check_walk(params: WalkParams, robot: WalkingRobot) -> None:
    """Reject parameters this robot cannot walk with; the error names the parameter.

    Raises:
        ConfigError: ``"<parameter>: <what is wrong>"``.
    """
    dt = robot.dt
    if params.ssp < dt:
        raise ConfigError(f"ssp: {params.ssp} s is shorter than one control tick ({dt:.4f} s at {robot.rate:g} Hz)")
    if 0.0 < params.dsp < dt:
        raise ConfigError(f"dsp: {params.dsp} s is shorter than one control tick ({dt:.4f} s at {robot.rate:g} Hz)")
    if params.foot_lift < 0.0:
        raise ConfigError(f"foot_lift: {params.foot_lift} m is negative")
    if params.planner not in PLANNERS:
        raise ConfigError(f"planner: unknown planner {params.planner!r} (choose from {', '.join(PLANNERS)})")
    period = params.ssp + params.dsp
    if params.planner == "cycloid" and params.steps > 0:
        for name in ("stand_before", "stand_after"):
            if getattr(params, name) < period - 1e-9:
                raise ConfigError(f"{name}: {getattr(params, name)} s is shorter than the step period {period} s "
                                  "the cycloid sway needs to fade in and out")
    legs = robot.legs
    zc = resolved_com_height(params, robot)
    height = zc - robot.com_offset[2] - legs.hip_z - legs.ankle_z  # hip above ankle, standing
    reach = robot.leg_reach
    if not 0.0 < height <= reach:
        raise ConfigError(f"com_height: {zc:.4f} m puts the hips {height:.4f} m above the ankles of {robot.name}; "
                          f"the legs reach (0, {reach:.4f}] m with the knees bent")
    spread = math.hypot(params.stride * (1.0 if params.step_to else 0.5), params.lateral)
    need = math.hypot(spread, height)
    if need > reach:
        name = "stride" if abs(params.stride) / 2.0 >= abs(params.lateral) else "lateral"
        value = getattr(params, name)
        limit = math.sqrt(reach * reach - height * height)
        raise ConfigError(
            f"{name}: {value} m is beyond the legs' reach of {robot.name} at com_height {zc:.4f} m: double support "
            f"needs a hip-ankle distance of {need:.4f} m, the legs reach {reach:.4f} m "
            f"(largest stride {(1.0 if params.step_to else 2.0) * limit:.4f} m, largest lateral step {limit:.4f} m)"
        )
