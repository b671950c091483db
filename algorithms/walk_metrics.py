"""The figures of a recorded walk (``docs/walking.md``): fall, ZMP margins, CoM tracking, steps, distance, pushes.

Every function reads the run's log (one row per control tick, the state variables as
columns). Figures on the robot's own measurements (the estimator's ZMP and CoM, the F/T)
stand beside figures on simulator truth (``truth.*``, when the driver has it), because the
two differ: the estimator's CoM error is smaller than the true one, and the contact centre
of pressure lies inside the loaded soles by construction (a contact force pushes only where
a sole touches), so it alone says little about balance. The multibody ZMP from the true
momentum (:func:`multibody_zmp`) is the same point by Newton–Euler; computed from the
momentum's rate it shows what the contacts had to absorb, and it leaves the soles where
the CoP cannot.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from conductor.model import RobotModel
from conductor.platform import Platform
from conductor.rotations import quat_multiply, quat_to_matrix, yaw_of
from conductor_algorithms.multibody_zmp import planned_multibody_zmp, zmp_from_momentum
from conductor_algorithms.walk_plan import WalkPlan
from conductor_algorithms.zmp import signed_distance, support_polygon

#: The estimator's contact threshold, a share of the weight (``StateEstimator.contact_fraction``).
CONTACT_FRACTION = 0.1
#: Least time in the air, as a share of the SSP, for a touchdown to count as a step.
AIR_SHARE = 0.3
#: A run that stopped early with the tilt past this share of the fall limit fell.
FALL_NEAR = 0.75
#: A ZMP closer than this to the support edge (or outside) is near the edge [m].
NEAR_EDGE = 0.005
#: Gravity [m/s²].
GRAVITY = 9.81
FEET = (("left", "lfoot"), ("right", "rfoot"))


def _unyaw(q0: np.ndarray) -> np.ndarray:
    half = 0.5 * yaw_of(quat_to_matrix(q0))
    return np.array([math.cos(half), 0.0, 0.0, -math.sin(half)])


def contact_threshold(platform: Platform) -> float:
    """Normal force above which a foot is in contact [N]: :data:`CONTACT_FRACTION` of the weight."""
    return CONTACT_FRACTION * RobotModel(platform).total_mass * GRAVITY


def count_landings(log, platform: Platform, ssp: float, prefix: str = "est") -> int:
    """Touchdowns: a foot's ``<prefix>.<foot>.fz`` rising above the contact threshold after at
    least :data:`AIR_SHARE` of an SSP in the air (``est``: the F/T; ``truth``: the simulator's contacts)."""
    threshold = contact_threshold(platform)
    dt = float(np.median(np.diff(log["time"])))
    landings = 0
    for _, key in FEET:
        contact = log[f"{prefix}.{key}.fz"].to_numpy() > threshold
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
    threshold = contact_threshold(platform)
    q_all = log[[f"joint.{j}.pos" for j in platform.joint_names]].to_numpy()
    imu = log[[f"imu.pelvis.q{a}" for a in "wxyz"]].to_numpy()
    unyaw = _unyaw(imu[0])
    feet = [(platform.foot(side), key) for side, key in FEET]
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


def _rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rz(yaw) · Ry(pitch) · Rx(roll), the convention of ``truth.*.roll/pitch/yaw``."""
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), \
        math.cos(yaw), math.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def true_soles(log, platform: Platform) -> list[list[tuple[float, float, tuple[np.ndarray, np.ndarray]]]]:
    """Per sample, the soles in contact on simulator truth (``truth.<foot>.fz`` above the threshold),
    at their true pose (``truth.<foot>.x/y/z/roll/pitch/yaw``), as :func:`support_polygon` takes them."""
    threshold = contact_threshold(platform)
    columns = {key: log[[f"truth.{key}.{a}" for a in ("x", "y", "z", "roll", "pitch", "yaw", "fz")]].to_numpy()
               for _, key in FEET}
    out = []
    for i in range(len(log)):
        soles = []
        for side, key in FEET:
            x, y, z, roll, pitch, yaw, fz = columns[key][i]
            if fz > threshold:
                foot = platform.foot(side)
                soles.append((foot.length, foot.width, (_rpy_matrix(roll, pitch, yaw), np.array([x, y, z]))))
        out.append(soles)
    return out


def multibody_zmp(log, mass: float, soles: list) -> np.ndarray:
    """The ZMP of the whole body's true motion, per sample, world xy [m] (NaN without contact):
    :func:`~conductor_algorithms.multibody_zmp.zmp_from_momentum` of the true CoM, momentum
    ``m ċ`` and centroidal angular momentum (``truth.com.*``, ``truth.comvel.*``, ``truth.angmom.*``)
    on the plane of the loaded soles. ``mass`` is the simulated mass [kg] (robot and payloads).
    Samples while a push acts are NaN: the momentum's rate then includes the push, not only the ground."""
    plane = np.array([np.mean([pose[1][2] for _, _, pose in loaded]) if loaded else np.nan for loaded in soles])
    out = zmp_from_momentum(log["time"].to_numpy(), log[[f"truth.com.{a}" for a in "xyz"]].to_numpy(),
                            mass * log[[f"truth.comvel.{a}" for a in "xyz"]].to_numpy(),
                            log[[f"truth.angmom.{a}" for a in "xyz"]].to_numpy(), mass, plane)
    out[pushed_samples(log)] = np.nan
    return out


def pushed_samples(log) -> np.ndarray:
    """Samples a push acts on, or one tick next to one (the central differences reach a tick out), (N,)."""
    pushed = np.linalg.norm(log[[f"truth.push.f{a}" for a in "xyz"]].to_numpy(), axis=1) > 0.0
    return pushed | np.roll(pushed, 1) | np.roll(pushed, -1)


def margins_to(points: np.ndarray, soles: list) -> np.ndarray:
    """Signed distance of each sample's point to its support polygon [m] (``-inf``: no contact or NaN)."""
    out = np.full(len(points), -np.inf)
    for i, loaded in enumerate(soles):
        if loaded and np.all(np.isfinite(points[i])):
            out[i] = signed_distance(points[i], support_polygon(loaded))
    return out


def margin_figures(margin: np.ndarray, name: str) -> dict[str, float]:
    """``<name>_inside_pct``, ``<name>_margin_p5_m`` and ``<name>_near_edge_pct`` (closer than
    :data:`NEAR_EDGE` to the edge, or outside) of per-sample margins [m]."""
    with np.errstate(invalid="ignore"):  # -inf samples (no contact) interpolate to -inf or NaN, as they should
        p5 = float(np.percentile(margin, 5))
    return {f"{name}_inside_pct": float(100.0 * np.mean(margin >= 0.0)), f"{name}_margin_p5_m": p5,
            f"{name}_near_edge_pct": float(100.0 * np.mean(margin < NEAR_EDGE))}


def max_foot_tilt_deg(soles: list) -> float:
    """Largest tilt of a loaded sole from the world vertical over the run [deg]."""
    tilts = [math.degrees(math.acos(min(1.0, max(-1.0, pose[0][2, 2])))) for loaded in soles for _, _, pose in loaded]
    return float(max(tilts, default=0.0))


def trunk_tilt_deg(log) -> np.ndarray:
    """Tilt of the pelvis from the vertical, per sample, from the IMU quaternion [deg]."""
    x, y = log["imu.pelvis.qx"], log["imu.pelvis.qy"]
    return np.degrees(np.arccos(np.clip(1 - 2 * (x**2 + y**2), -1, 1)))


def fell(log, tilt: np.ndarray, completed: bool, max_tilt_deg: float, min_base_height: float) -> bool:
    """The trunk tilt passed ``max_tilt_deg`` or the true base sank below ``min_base_height`` [m], or the
    run stopped early with the last recorded tilt past :data:`FALL_NEAR` of the limit (the tick
    that tripped the fall detector is not recorded)."""
    out = tilt.max() > max_tilt_deg
    if not completed:
        out |= tilt.iloc[-1] > FALL_NEAR * max_tilt_deg
    if "truth.base.z" in log:
        out |= log["truth.base.z"].min() < min_base_height
    return bool(out)


def com_errors(log, source: str = "com") -> dict[str, float]:
    """RMS and largest horizontal distance of ``<source>.x/y`` from ``plan.com.x/y`` [m]."""
    err = np.hypot(log[f"{source}.x"] - log["plan.com.x"], log[f"{source}.y"] - log["plan.com.y"])
    return {"rms": float(np.sqrt(np.mean(err**2))), "max": float(err.max())}


def travel(log, plan: WalkPlan, platform: Platform) -> dict[str, Any]:
    """Pelvis displacement and heading change against the plan's (truth when the driver has it)."""
    base = "truth.base" if "truth.base.x" in log else "est.base"
    start = log[[f"{base}.x", f"{base}.y"]].iloc[0].to_numpy()
    end = log[[f"{base}.x", f"{base}.y"]].iloc[-1].to_numpy()
    planned = plan.pelvis[-1, :2] - plan.pelvis[0, :2]
    out: dict[str, Any] = {"distance_source": base, "distance_m": float(np.hypot(*(end - start))),
                           "planned_distance_m": float(np.hypot(*planned)),
                           "end_error_m": float(np.hypot(*(end - start - planned)))}
    if out["planned_distance_m"] > 0.25 * platform.foot("left").length:
        out["distance_error_pct"] = float(100.0 * (out["distance_m"] / out["planned_distance_m"] - 1.0))
    planned_yaw = np.unwrap(plan.pelvis_rpy[:, 2])
    out["planned_turn_deg"] = float(math.degrees(planned_yaw[-1] - planned_yaw[0]))
    w, x, y, z = (log[f"imu.pelvis.q{a}"].to_numpy() for a in "wxyz")
    yaw = np.unwrap(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))
    out["turn_deg"] = float(math.degrees(yaw[-1] - yaw[0]))  # measured by the IMU
    return out


def push_figures(log) -> dict[str, Any]:
    """Pushes the simulator applied, counted from ``truth.push.*``: how many (a rise of the applied
    force from zero) and the total impulse [N·s]."""
    force = np.linalg.norm(log[[f"truth.push.f{a}" for a in "xyz"]].to_numpy(), axis=1) > 0.0
    starts = int(np.count_nonzero(force[1:] & ~force[:-1]) + force[0])
    return {"pushes_applied": starts, "push_impulse_Ns": float(log["truth.push.impulse"].iloc[-1])}


def walk_figures(log, plan: WalkPlan, platform: Platform, safety, world) -> dict[str, Any]:
    """Every figure of ``docs/walking.md`` for a walk of ``plan`` recorded in ``log``.

    ``safety`` is the run's :class:`~conductor.config.SafetyConfig` (fall limits), ``world``
    its :class:`~conductor.world.World` (payload masses, the pushes it scheduled).
    """
    out: dict[str, Any] = {"planner": plan.params.planner, "planned_steps": plan.n_steps,
                           "planned_duration_s": plan.duration, "walked_s": float(log["time"].iloc[-1])}
    out["completed"] = bool(out["walked_s"] >= plan.duration - 2 * plan.dt)
    out["steps"] = count_landings(log, platform, plan.params.ssp)
    tilt = trunk_tilt_deg(log)
    out["fell"] = fell(log, tilt, out["completed"], safety.max_tilt_deg,
                       safety.min_base_height_ratio * platform.home_base_height)
    out["max_tilt_deg"] = float(tilt.max())
    out.update(margin_figures(zmp_margins(log, platform), "zmp"))
    com = com_errors(log)
    out["com_error_rms_m"], out["com_error_max_m"] = com["rms"], com["max"]
    out.update(travel(log, plan, platform))
    planned = np.linalg.norm(planned_multibody_zmp(plan, platform) - plan.zmp_ref, axis=1)
    out["plan_multibody_zmp_error_max_m"] = float(np.nanmax(planned))  # §5.2: the legs' mass, the plan alone
    if "truth.lfoot.roll" in log:
        true_com = com_errors(log, "truth.com")
        out["com_error_truth_rms_m"], out["com_error_truth_max_m"] = true_com["rms"], true_com["max"]
        soles = true_soles(log, platform)
        out.update(margin_figures(margins_to(log[["truth.zmp.x", "truth.zmp.y"]].to_numpy(), soles), "truth_cop"))
        mass = RobotModel(platform).total_mass + sum(p.mass for p in world.payloads)
        quiet = ~pushed_samples(log)  # the multibody ZMP's figures leave out the pushes' ticks
        out.update(margin_figures(margins_to(multibody_zmp(log, mass, soles), soles)[quiet], "multibody_zmp"))
        out["max_foot_tilt_deg"] = max_foot_tilt_deg(soles)
        out["truth_touchdowns"] = count_landings(log, platform, plan.params.ssp, prefix="truth")
    if "truth.push.impulse" in log:
        out.update(push_figures(log))
        out["pushes_scheduled"] = len(world.push_schedule())
        out["survived"] = bool(out["completed"] and not out["fell"])
    return out
