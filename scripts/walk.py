"""Walk: plan a walk from the script parameters and play it through the stabilizer.

    conductor run configs/mini_hubo_mujoco.yaml scripts/walk.py --set script.steps=20
    conductor run configs/drc_hubo_pybullet.yaml scripts/walk.py --set script.steps=6 --set script.turn=15

Algorithms, in tick order: the state estimator, the arms held in the home pose,
the walking planner (``conductor_algorithms.walking``) and the stabilizer
(``conductor_algorithms.balance``). Every length or duration left unset comes
from the platform's legs (:func:`platform_defaults`), so the same command walks
every robot. Bad parameters, and plans the legs cannot reach within their joint
limits, are rejected in ``build``, before the driver is opened, with an error
naming ``script.<parameter>``. ``summarize`` reports the figures of
``docs/walking.md``: fall, ZMP inside the support polygon, CoM tracking, steps,
distance and heading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from conductor.dashboard import recorded_names, setup_top_view, style_series, walking_blueprint
from conductor.errors import ConfigError
from conductor.model import RobotModel
from conductor.platform import Platform
from conductor.world import Terrain
from conductor_algorithms.balance import Balance, BalanceParams
from conductor_algorithms.estimator import quat_multiply, quat_to_matrix, yaw_of
from conductor_algorithms.walk_params import WalkingRobot, WalkParams, check_walk, resolved_com_height
from conductor_algorithms.walk_plan import WalkPlan, plan_walk
from conductor_algorithms.zmp import signed_distance, support_polygon

#: Default stride as a fraction of the leg length (thigh + shin).
STRIDE_PER_LEG = 0.25
#: Default foot lift as a fraction of the leg length.
LIFT_PER_LEG = 0.08
#: Default single and double support as multiples of the pendulum time constant sqrt(z_c / g).
SSP_PER_TC = 3.4
DSP_PER_TC = 1.4
#: Default standing time around the walk [s]: the preview horizon, so the CoM starts and ends at rest.
SETTLE = 1.6
#: The estimator's contact threshold, a share of the weight (``StateEstimator.contact_fraction``).
CONTACT_FRACTION = 0.1
#: Least time in the air, as a share of the SSP, for a touchdown to count as a step.
AIR_SHARE = 0.3
#: A run that stopped early with the tilt past this share of the fall limit fell.
FALL_NEAR = 0.75
#: Lowest default CoM height, as a share of the home pose's (see :func:`fit_com_height`).
LOWEST_COM = 0.75
#: Reach share of the pelvis that follows the legs, when no constant CoM height fits.
LEG_EXTENSION = 0.95


@dataclass
class Params:
    """Walk parameters (the config's ``script:`` section; ``None`` takes the platform default).

    Attributes:
        planner: CoM planner: ``preview``, ``cycloid``, ``combined`` or ``static``.
        steps: number of steps (a closing step follows).
        stride: forward advance per step [m]; default :data:`STRIDE_PER_LEG` leg lengths.
        lateral: sideways advance per step [m], positive to the left.
        turn: heading change per step [deg], positive to the left.
        ssp: single-support duration [s]; default :data:`SSP_PER_TC` pendulum time constants.
        dsp: double-support duration [s]; default :data:`DSP_PER_TC` pendulum time constants.
        foot_lift: swing-foot lift above the highest foothold or obstacle [m]; default
            :data:`LIFT_PER_LEG` leg lengths.
        com_height: CoM height above the sole [m]; default the home pose's, lowered as far as the
            plan needs to stay within the legs' reach (:func:`fit_com_height`).
        online: per-tick preview control instead of the offline plan (preview, combined).
        stand_before: standing time before the first step [s]; default the safety ramp plus
            :data:`SETTLE` (the preview controller starts moving the CoM before the first step).
        stand_after: standing time after the last step [s]; default :data:`SETTLE`.
        weight: cycloid weight W (Eq. 3.37).
        step_to: step-to gait, the other foot lands beside the first (stairs, obstacles).
        leg_extension: the pelvis follows the legs' reach every sample, no hip-ankle distance
            beyond this share of ``thigh + shin`` (``WalkParams.leg_extension``); default: a
            constant CoM height, or :data:`LEG_EXTENSION` when none fits (:func:`fit_com_height`).
        stabilize: run the stabilizer (``conductor_algorithms.balance``); off plays the plan open loop.
        balance: the stabilizer's gains.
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
    weight: float = field(default=1.0, metadata={"min": 0.1, "max": 100.0})
    step_to: bool = False
    leg_extension: float | None = field(default=None, metadata={"min": 0.5, "max": 1.0})
    stabilize: bool = True
    balance: BalanceParams = field(default_factory=BalanceParams)


def com_offset(platform: Platform) -> np.ndarray:
    """The CoM in the pelvis frame in the home pose [m]."""
    return RobotModel(platform).com(platform.home_pose())


def platform_defaults(platform: Platform) -> dict[str, float]:
    """Stride, foot lift, SSP and DSP scaled to the platform's legs.

    Lengths scale with the leg length ``thigh + shin``; durations with the
    pendulum time constant ``sqrt(z_c / g)`` of the home CoM height (Eq. 3.15),
    so a small robot steps faster, as a pendulum of its size swings.
    """
    legs = platform.legs
    leg = legs.thigh + legs.shin
    tc = math.sqrt((platform.home_base_height + com_offset(platform)[2]) / 9.81)
    return {"stride": STRIDE_PER_LEG * leg, "foot_lift": LIFT_PER_LEG * leg,
            "ssp": round(SSP_PER_TC * tc, 3), "dsp": round(DSP_PER_TC * tc, 3)}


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


def walk_params(params: Params, platform: Platform, ramp_time: float = 0.0) -> WalkParams:
    """The planner's :class:`WalkParams` from the script parameters and the platform defaults.

    ``ramp_time`` is the safety layer's start-up ramp, during which the plan must stand still.
    """
    d = platform_defaults(platform)
    def pick(name: str) -> float:
        value = getattr(params, name)
        return value if value is not None else d[name]

    ssp, dsp = pick("ssp"), pick("dsp")
    stride = params.stride
    if stride is None:
        stride = d["stride"] if params.lateral == 0.0 and params.turn == 0.0 else 0.0
    settle = max(SETTLE, ssp + dsp)  # the cycloid sway fades in and out over a step period
    return WalkParams(
        planner=params.planner, steps=params.steps, stride=stride, lateral=params.lateral, turn=params.turn,
        ssp=ssp, dsp=dsp, foot_lift=pick("foot_lift"), com_height=params.com_height, weight=params.weight,
        step_to=params.step_to, leg_extension=params.leg_extension,
        stand_before=params.stand_before if params.stand_before is not None else ramp_time + settle,
        stand_after=params.stand_after if params.stand_after is not None else settle,
    )


def build(ctx):
    """Estimator, arms held at home, the walking planner; the plan is made (and checked) here."""
    params = ctx.params(Params)
    try:
        walk = walk_params(params, ctx.platform, ctx.config.safety.ramp_time)
        offset = tuple(com_offset(ctx.platform))
        if params.com_height is None:
            robot = WalkingRobot.from_platform(ctx.platform, offset, 1.0 / ctx.period)
            walk = fit_com_height(walk, robot, ctx.platform, ctx.config.world.terrain)
        ctx.add("estimator")
        ctx.add("posture", pose="home")
        walking = ctx.add("walking", params=walk, terrain=ctx.config.world.terrain, online=params.online,
                          com_offset=offset, rate=1.0 / ctx.period)
        check_limits(walking.plan, ctx.platform)
        if params.stabilize:
            ctx.add(Balance(ctx.platform, walking.plan.com_height, walking.robot.com_offset, params=params.balance,
                            rate=1.0 / ctx.period))
    except (ConfigError, ValueError) as exc:
        raise ConfigError(f"{ctx.config_name}: script.{exc}") from None
    style_series(ctx)
    setup_top_view(ctx, walking.plan.footholds)


def blueprint(ctx):
    """The walking dashboard (docs/dashboards.md)."""
    return walking_blueprint(ctx.platform, recorded_names(ctx), robot=ctx.config.record.robot)


def _walking(ctx):
    return next(a for a in ctx.algorithms if a.name == "walking")


def _unyaw(q0: np.ndarray) -> np.ndarray:
    half = 0.5 * yaw_of(quat_to_matrix(q0))
    return np.array([math.cos(half), 0.0, 0.0, -math.sin(half)])


def count_landings(log, platform: Platform, ssp: float) -> int:
    """Touchdowns measured by the F/T: a foot's ``est.<foot>.fz`` rising above the contact
    threshold after at least :data:`AIR_SHARE` of an SSP in the air."""
    threshold = CONTACT_FRACTION * RobotModel(platform).total_mass * 9.81
    dt = float(np.median(np.diff(log["time"])))
    landings = 0
    for key in ("lfoot", "rfoot"):
        contact = log[f"est.{key}.fz"].to_numpy() > threshold
        air = 0
        for c in contact:
            if c and air * dt >= AIR_SHARE * ssp:
                landings += 1
            air = 0 if c else air + 1
    return landings


def zmp_margins(log, platform: Platform) -> np.ndarray:
    """Signed distance of the measured ZMP to the support polygon of the feet in contact, per sample [m].

    Feet in contact: ``est.<foot>.fz`` above the estimator's threshold (the same feet
    its ZMP combines). Each contacting sole is the platform's sole rectangle at the
    estimated sole position (``est.*``), oriented by forward kinematics of the
    measured joints and the IMU. NaN ZMP (no contact) counts as outside (``-inf``).
    """
    model = RobotModel(platform)
    threshold = CONTACT_FRACTION * model.total_mass * 9.81
    q_all = log[[f"joint.{j}.pos" for j in platform.joint_names]].to_numpy()
    imu = log[[f"imu.pelvis.q{a}" for a in "wxyz"]].to_numpy()
    unyaw = _unyaw(imu[0])
    feet = [(platform.foot("left"), "lfoot"), (platform.foot("right"), "rfoot")]
    pos = {k: log[[f"est.{k}.{a}" for a in "xyz"]].to_numpy() for _, k in feet}
    fz = {k: log[f"est.{k}.fz"].to_numpy() for _, k in feet}
    zmp = log[["zmp.x", "zmp.y"]].to_numpy()
    out = np.full(len(log), -np.inf)
    for i in range(len(log)):
        if not np.all(np.isfinite(zmp[i])):
            continue
        quat = quat_multiply(unyaw, imu[i])
        soles = []
        for foot, key in feet:
            if fz[key][i] > threshold:
                rot, _ = model.foot_pose(foot.name, q_all[i], (0.0, 0.0, 0.0), quat)
                soles.append((foot.length, foot.width, (rot, pos[key][i])))
        if soles:
            out[i] = signed_distance(zmp[i], support_polygon(soles))
    return out


def summarize(log, ctx):
    """Fall, ZMP-in-support-polygon share, CoM tracking, distance and heading (docs/walking.md)."""
    walking = _walking(ctx)
    plan = walking.plan
    platform = ctx.platform
    out = {"planner": plan.params.planner, "planned_steps": plan.n_steps, "planned_duration_s": plan.duration,
           "walked_s": float(log["time"].iloc[-1])}
    out["completed"] = bool(out["walked_s"] >= plan.duration - 2 * plan.dt)
    out["steps"] = count_landings(log, platform, plan.params.ssp)
    safety = ctx.config.safety
    tilt = np.degrees(np.arccos(np.clip(1 - 2 * (log["imu.pelvis.qx"] ** 2 + log["imu.pelvis.qy"] ** 2), -1, 1)))
    fell = tilt.max() > safety.max_tilt_deg
    if not out["completed"]:  # the tick that tripped the fall detector is not recorded
        fell |= tilt.iloc[-1] > FALL_NEAR * safety.max_tilt_deg
    if "truth.base.z" in log:
        fell |= log["truth.base.z"].min() < safety.min_base_height_ratio * platform.home_base_height
    out["fell"] = bool(fell)
    out["max_tilt_deg"] = float(tilt.max())

    margin = zmp_margins(log, platform)
    out["zmp_inside_pct"] = float(100.0 * np.mean(margin >= 0.0))
    out["zmp_margin_p5_m"] = float(np.percentile(margin, 5))

    err = np.hypot(log["com.x"] - log["plan.com.x"], log["com.y"] - log["plan.com.y"])
    out["com_error_rms_m"] = float(np.sqrt(np.mean(err**2)))
    out["com_error_max_m"] = float(err.max())

    base = "truth.base" if "truth.base.x" in log else "est.base"
    start = log[[f"{base}.x", f"{base}.y"]].iloc[0].to_numpy()
    end = log[[f"{base}.x", f"{base}.y"]].iloc[-1].to_numpy()
    planned = plan.pelvis[-1, :2] - plan.pelvis[0, :2]
    out["distance_source"] = base
    out["distance_m"] = float(np.hypot(*(end - start)))
    out["planned_distance_m"] = float(np.hypot(*planned))
    out["end_error_m"] = float(np.hypot(*(end - start - planned)))
    if out["planned_distance_m"] > 0.25 * platform.foot("left").length:
        out["distance_error_pct"] = float(100.0 * (out["distance_m"] / out["planned_distance_m"] - 1.0))
    planned_yaw = np.unwrap(plan.pelvis_rpy[:, 2])
    out["planned_turn_deg"] = float(math.degrees(planned_yaw[-1] - planned_yaw[0]))
    w, x, y, z = (log[f"imu.pelvis.q{a}"].to_numpy() for a in "wxyz")
    yaw = np.unwrap(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))
    out["turn_deg"] = float(math.degrees(yaw[-1] - yaw[0]))  # measured by the IMU
    return out
