"""From a script's walk settings to a checked plan: platform defaults, CoM height fitting, joint limits.

Any walking script composes these: :class:`WalkSettings` is the ``script:`` section a user
writes (``None`` takes the platform default), :func:`walk_params` turns it into the
planner's :class:`~conductor_algorithms.walk_params.WalkParams` with the lengths and
durations scaled to the platform's legs (:func:`platform_defaults`), :func:`fit_com_height`
lowers the CoM until the legs reach the whole plan, and :func:`check_limits` rejects a plan
that drives a leg joint beyond its limits, before the driver is opened.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from conductor.errors import ConfigError
from conductor.model import RobotModel
from conductor.platform import Platform
from conductor.world import Terrain
from conductor_algorithms.balance import BalanceParams
from conductor_algorithms.walk_params import WalkingRobot, WalkParams, check_walk, resolved_com_height
from conductor_algorithms.walk_plan import WalkPlan, plan_walk

#: Default stride as a fraction of the leg length (thigh + shin).
STRIDE_PER_LEG = 0.25
#: Default foot lift as a fraction of the leg length.
LIFT_PER_LEG = 0.08
#: Default single and double support as multiples of the pendulum time constant sqrt(z_c / g).
SSP_PER_TC = 3.4
DSP_PER_TC = 1.4
#: Default double support of the ``static`` planner, in pendulum time constants. Static walking takes the
#: CoM for the ZMP (section 4.2), true only while the CoM's acceleration is small: the cubic ramps of
#: the CoM over ``dsp / 2`` put the cart-table ZMP up to ``(z_c/g) 6 d / (dsp/2)²`` beyond the support
#: foot (``d`` the ramp's length); at :data:`DSP_PER_TC` that is 0.4–1.1 m on the three robots. At 6 time
#: constants the plans of the three robots keep it on the soles (``tests/test_planner_zmp.py``).
STATIC_DSP_PER_TC = 6.0
#: Default cycloid weight W (Eq. 3.37) of the ``cycloid`` and ``combined`` planners: at W = 1 the
#: cart-table ZMP of DRC-Hubo's plan leaves its soles by 6 mm (82 % of the samples inside); at 2 it
#: keeps ≥ 10 mm inside on the three robots (``tests/test_planner_zmp.py``).
CYCLOID_WEIGHT = 2.0
#: Default standing time around the walk [s]: the preview horizon, so the CoM starts and ends at rest.
SETTLE = 1.6
#: Lowest default CoM height, as a share of the home pose's (see :func:`fit_com_height`).
LOWEST_COM = 0.75
#: Reach share of the pelvis that follows the legs, when no constant CoM height fits.
LEG_EXTENSION = 0.95


@dataclass
class StabilizedGait:
    """The gait timing and the stabilizer of a script that plans its walks as it goes (obstacle
    avoidance, tele-operation); ``None`` takes the platform default.

    Attributes:
        planner: CoM planner of every walk.
        ssp: single-support duration [s].
        dsp: double-support duration [s].
        foot_lift: swing-foot lift [m].
        com_height: CoM height above the sole [m]; default fitted to the script's largest step.
        stabilize: run the stabilizer (``conductor_algorithms.balance``).
        balance: the stabilizer's gains.
    """

    planner: Literal["preview", "cycloid", "combined", "static"] = "preview"
    ssp: float | None = field(default=None, metadata={"min": 0.0, "max": 60.0})
    dsp: float | None = field(default=None, metadata={"min": 0.0, "max": 60.0})
    foot_lift: float | None = field(default=None, metadata={"min": 0.0, "max": 1.0})
    com_height: float | None = field(default=None, metadata={"min": 0.01, "max": 3.0})
    stabilize: bool = True
    balance: BalanceParams = field(default_factory=BalanceParams)


@dataclass
class WalkSettings:
    """What a walking script asks for (``None`` takes the platform default).

    Attributes:
        planner: CoM planner: ``preview``, ``cycloid``, ``combined`` or ``static``.
        steps: number of steps (a closing step follows).
        stride: forward advance per step [m]; default :data:`STRIDE_PER_LEG` leg lengths.
        lateral: sideways advance per step [m], positive to the left.
        turn: heading change per step [deg], positive to the left.
        ssp: single-support duration [s]; default :data:`SSP_PER_TC` pendulum time constants.
        dsp: double-support duration [s]; default :data:`DSP_PER_TC` pendulum time constants
            (:data:`STATIC_DSP_PER_TC` with the ``static`` planner).
        foot_lift: swing-foot lift above the highest foothold or obstacle [m]; default
            :data:`LIFT_PER_LEG` leg lengths.
        com_height: CoM height above the sole [m]; default the home pose's, lowered as far as the
            plan needs to stay within the legs' reach (:func:`fit_com_height`).
        online: per-tick preview control instead of the offline plan (preview, combined).
        stand_before: standing time before the first step [s]; default the safety ramp plus
            :data:`SETTLE` (the preview controller starts moving the CoM before the first step).
        stand_after: standing time after the last step [s]; default :data:`SETTLE`.
        weight: cycloid weight W (Eq. 3.37); default :data:`CYCLOID_WEIGHT`.
        step_to: step-to gait, the other foot lands beside the first (stairs, obstacles).
        leg_extension: the pelvis follows the legs' reach every sample, no hip-ankle distance
            beyond this share of ``thigh + shin`` (``WalkParams.leg_extension``); default: a
            constant CoM height, or :data:`LEG_EXTENSION` when none fits (:func:`fit_com_height`).
    """

    planner: Literal["preview", "cycloid", "combined", "static"] = "preview"
    steps: int = field(default=20, metadata={"min": 0, "max": 1000})
    stride: float | None = field(default=None, metadata={"min": -2.0, "max": 2.0})
    lateral: float = field(default=0.0, metadata={"min": -1.0, "max": 1.0})
    turn: float = field(default=0.0, metadata={"min": -90.0, "max": 90.0})
    ssp: float | None = field(default=None, metadata={"min": 0.0, "max": 60.0})
    dsp: float | None = field(default=None, metadata={"min": 0.0, "max": 60.0})
    foot_lift: float | None = field(default=None, metadata={"min": 0.0, "max": 1.0})
    com_height: float | None = field(default=None, metadata={"min": 0.01, "max": 3.0})
    online: bool = False
    stand_before: float | None = field(default=None, metadata={"min": 0.0, "max": 60.0})
    stand_after: float | None = field(default=None, metadata={"min": 0.0, "max": 60.0})
    weight: float = field(default=CYCLOID_WEIGHT, metadata={"min": 0.1, "max": 100.0})
    step_to: bool = False
    leg_extension: float | None = field(default=None, metadata={"min": 0.5, "max": 1.0})


def com_offset(platform: Platform) -> np.ndarray:
    """The CoM in the pelvis frame in the home pose [m]."""
    return RobotModel(platform).com(platform.home_pose())


def platform_defaults(platform: Platform) -> dict[str, float]:
    """Stride, foot lift, SSP and DSP (and the static planner's DSP) scaled to the platform's legs.

    Lengths scale with the leg length ``thigh + shin``; durations with the
    pendulum time constant ``sqrt(z_c / g)`` of the home CoM height (Eq. 3.15),
    so a small robot steps faster, as a pendulum of its size swings.
    """
    legs = platform.legs
    leg = legs.thigh + legs.shin
    tc = math.sqrt((platform.home_base_height + com_offset(platform)[2]) / 9.81)
    return {"stride": STRIDE_PER_LEG * leg, "foot_lift": LIFT_PER_LEG * leg,
            "ssp": round(SSP_PER_TC * tc, 3), "dsp": round(DSP_PER_TC * tc, 3),
            "static_dsp": round(STATIC_DSP_PER_TC * tc, 3)}


def check_limits(plan: WalkPlan, platform: Platform) -> None:
    """Reject a plan that drives a leg joint beyond the platform's limits (the safety layer would clamp it).

    Raises:
        ConfigError: ``"stride: ..."`` naming the joint, its angle and limits, the sample and step.
    """
    lower = np.array([platform.joint(j).lower for j in plan.joint_names])
    upper = np.array([platform.joint(j).upper for j in plan.joint_names])
    excess = np.maximum(plan.joints - upper, lower - plan.joints)
    if np.all(excess <= 0.0):
        return
    k, j = np.unravel_index(int(np.argmax(excess)), excess.shape)
    name = plan.joint_names[j]
    raise ConfigError(f"stride: the walk drives {name} to {plan.joints[k, j]:.3f} rad, beyond its limits "
                      f"[{lower[j]:.3f}, {upper[j]:.3f}], at sample {k} (t = {plan.t[k]:.3f} s), step {plan.step[k]}, "
                      f"com_height {plan.com_height:.4f} m")


def fit_com_height(walk: WalkParams, robot: WalkingRobot, platform: Platform, terrain: Terrain | None) -> WalkParams:
    """``walk`` at the highest CoM height, from the home pose's down to :data:`LOWEST_COM` of it,
    whose whole plan the legs reach within their joint limits (long strides, stairs and
    obstacles need the hips lower).

    When no constant height fits and ``walk.leg_extension`` is unset, the same heights are
    tried with the pelvis following the legs' reach (:data:`LEG_EXTENSION`): a step as long
    as most of the leg needs the hips low only while a foot is far behind or ahead, and a
    constantly low pelvis folds the trailing leg past its ankle limit (docs/walking.md).

    Raises:
        ConfigError: the parameters fail at every height; the error at the lowest is raised.
    """
    home = resolved_com_height(walk, robot)
    check_walk(replace(walk, com_height=LOWEST_COM * home), robot)  # timing, lift, planner; reach at the lowest
    tries = [walk] if walk.leg_extension is not None else [walk, replace(walk, leg_extension=LEG_EXTENSION)]
    error = None
    for base in tries:
        for height in np.linspace(home, LOWEST_COM * home, 9):
            trial = replace(base, com_height=float(height))
            try:
                check_limits(plan_walk(trial, robot, terrain), platform)
                return trial
            except ConfigError as exc:
                error = exc
    raise error


def walk_params(settings: WalkSettings, platform: Platform, ramp_time: float = 0.0) -> WalkParams:
    """The planner's :class:`WalkParams` from the script's settings and the platform defaults.

    ``ramp_time`` is the safety layer's start-up ramp [s], during which the plan must stand still.
    """
    d = platform_defaults(platform)

    def pick(name: str) -> float:
        value = getattr(settings, name)
        return value if value is not None else d[name]

    ssp, dsp = pick("ssp"), pick("dsp")
    if settings.planner == "static" and settings.dsp is None:
        dsp = d["static_dsp"]
    stride = settings.stride
    if stride is None:
        stride = d["stride"] if settings.lateral == 0.0 and settings.turn == 0.0 else 0.0
    settle = max(SETTLE, ssp + dsp)  # the cycloid sway fades in and out over a step period
    return WalkParams(
        planner=settings.planner, steps=settings.steps, stride=stride, lateral=settings.lateral, turn=settings.turn,
        ssp=ssp, dsp=dsp, foot_lift=pick("foot_lift"), com_height=settings.com_height, weight=settings.weight,
        step_to=settings.step_to, leg_extension=settings.leg_extension,
        stand_before=settings.stand_before if settings.stand_before is not None else ramp_time + settle,
        stand_after=settings.stand_after if settings.stand_after is not None else settle,
    )


def plan_for(settings: WalkSettings, platform: Platform, terrain: Terrain | None, rate: float,
             ramp_time: float = 0.0) -> tuple[WalkParams, tuple[float, float, float]]:
    """The walk's :class:`WalkParams`, its CoM height fitted when the settings leave it unset,
    and the home CoM offset in the pelvis frame [m] that the planner places the pelvis by.

    ``rate`` is the control rate [Hz] the plan is sampled at.
    """
    walk = walk_params(settings, platform, ramp_time)
    offset = tuple(float(v) for v in com_offset(platform))
    if settings.com_height is None:
        robot = WalkingRobot.from_platform(platform, offset, rate)
        walk = fit_com_height(walk, robot, platform, terrain)
    return walk, offset
