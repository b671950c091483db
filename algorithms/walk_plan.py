"""One walk, planned offline: footholds → reference ZMP → CoM → feet → leg joints.

:func:`plan_walk` turns typed :class:`~conductor_algorithms.walk_params.WalkParams`
into a :class:`WalkPlan` of arrays sampled at the control rate, chaining the
thesis' planning stack: footholds (sections 3.3, 4.5), phase timing (4.3), the
reference ZMP (3.3), the CoM from the chosen planner (3.4, 3.5, 4.1, 4.2), the
vertical CoM and pelvis height (4.3, 4.4), cycloid swing feet (3.6, 4.3) and
the analytic vector IK (3.7). Bad parameters are rejected before anything is
planned, with an error naming the parameter.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from conductor.errors import ConfigError
from conductor.platform import LegGeometry
from conductor.world import Terrain
from conductor_algorithms import cycloid, footsteps, phases, preview, swing
from conductor_algorithms.footsteps import Footstep, StepTable
from conductor_algorithms.ik import LEG_JOINTS, UnreachableError, rot_z, rpy, solve_legs
from conductor_algorithms.lipm import GRAVITY, zmp_from_com
from conductor_algorithms.walk_params import WalkingRobot, WalkParams, check_walk, resolved_com_height
from conductor_algorithms.zmp_reference import reference_zmp

#: Half-width of the smoothing of the reach-following pelvis height, as a share of the SSP.
REACH_SMOOTHING = 1.0 / 16.0
#: Codes of :attr:`WalkPlan.support`.
DOUBLE, LEFT, RIGHT = 0, 1, 2


@dataclass(frozen=True)
class WalkPlan:
    """A walk sampled every ``dt``; all positions in the world frame [m], angles [rad].

    Attributes:
        params: the parameters the plan was made from.
        dt: control period [s].
        com_height: LIPM height ``z_c`` above the support sole [m].
        t: sample times, (N,) [s].
        zmp_ref: reference ZMP (x, y), (N, 2).
        com: planned CoM (x, y, z), (N, 3).
        pelvis: pelvis origin, (N, 3).
        pelvis_rpy: pelvis roll, pitch, yaw, (N, 3).
        lfoot: left sole center and yaw (x, y, z, yaw), (N, 4).
        rfoot: right sole center and yaw, (N, 4).
        swing: swing height of the left and right sole above the line between its footholds, (N, 2).
        support: :data:`DOUBLE`, :data:`LEFT` or :data:`RIGHT` per sample, (N,).
        phase: :class:`~conductor_algorithms.phases.Phase` code per sample, (N,).
        step: step index per sample (-1 before the first, ``n_steps`` after the last), (N,).
        joints: leg joint references in :attr:`joint_names` order, (N, 12).
        joint_names: hubo-ach names of the leg joints.
        footholds: the initial left and right footholds, then one per step.
        com_correction: horizontal correction added to the CoM planner's output, (N, 2) [m]
            (the §5.2 ZMP adjustment, :mod:`conductor_algorithms.zmp_adjust`); ``None``: not adjusted.
            :attr:`com` includes it: ``com`` is where the pelvis is placed from (``pelvis = com - R
            com_offset``, the home pose's offset).
        body_com: the whole body's CoM of the planned joints (pinocchio's model), (N, 3) [m], when
            the plan was adjusted; it differs from :attr:`com` by what the home pose's CoM offset
            misses (the legs' configuration) and stays near the CoM planner's output.
    """

    params: WalkParams
    dt: float
    com_height: float
    t: np.ndarray
    zmp_ref: np.ndarray
    com: np.ndarray
    pelvis: np.ndarray
    pelvis_rpy: np.ndarray
    lfoot: np.ndarray
    rfoot: np.ndarray
    swing: np.ndarray
    support: np.ndarray
    phase: np.ndarray
    step: np.ndarray
    joints: np.ndarray
    joint_names: tuple[str, ...]
    footholds: tuple[Footstep, ...]
    com_correction: np.ndarray | None = None
    body_com: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        """Time of the last sample [s]."""
        return float(self.t[-1])

    @property
    def n_steps(self) -> int:
        """Number of steps, the closing step included."""
        return len(self.footholds) - 2

    def joint(self, name: str) -> np.ndarray:
        """Reference of one leg joint, (N,) [rad]; raises ``KeyError`` naming the joint."""
        try:
            return self.joints[:, self.joint_names.index(name)]
        except ValueError:
            raise KeyError(f"walk plan has no joint {name!r} (legs: {', '.join(self.joint_names)})") from None

    def planned_zmp(self, gravity: float = GRAVITY) -> np.ndarray:
        """Cart-table ZMP of the planned CoM (Eq. 3.16–3.17), (N, 2)."""
        return zmp_from_com(self.com[:, :2], self.dt, self.com_height, gravity)


def plan_walk(params: WalkParams, robot: WalkingRobot, terrain: Terrain | None = None,
              start: tuple[float, float, float] = (0.0, 0.0, 0.0), gravity: float = GRAVITY,
              timings: dict[str, float] | None = None, com_correction: np.ndarray | None = None) -> WalkPlan:
    """Plan a whole walk.

    Args:
        params: walking parameters.
        robot: leg geometry, feet, control rate and home pose of the robot.
        terrain: ground for foothold heights and obstacles; flat when ``None``.
        start: walking-frame pose (x, y, yaw) between the feet at the start.
        gravity: ``g`` [m/s²].
        timings: if given, receives the CPU time of this thread in each stage [s] (``bench/walking.py``;
            unlike wall time it does not count the time the thread waits for a core).
        com_correction: added to the planner's horizontal CoM, (N, 2) [m], N the samples of the
            walk's timeline (the §5.2 adjustment of :func:`conductor_algorithms.zmp_adjust.adjusted_plan`).

    Raises:
        ConfigError: a parameter the robot cannot walk with (named in the message), including
            a plan whose leg targets are out of reach (the message names the step, sample and foot).
    """
    lap = _Stopwatch(timings)
    check_walk(params, robot)
    dt, legs = robot.dt, robot.legs
    zc = resolved_com_height(params, robot)
    spacing = params.foot_spacing if params.foot_spacing is not None else 2.0 * legs.hip_y
    first = None if params.first_foot == "auto" else params.first_foot
    if params.path:
        try:
            sides, inc = footsteps.follow_path(params.path, start, abs(params.stride), math.radians(abs(params.turn)),
                                               first or "left")
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
    else:
        sides, inc = footsteps.step_increments(params.steps, params.stride, params.lateral,
                                               math.radians(params.turn), first, params.step_to)
    left0, right0, steps = footsteps.place_footsteps(sides, inc, spacing, start, terrain,
                                                     robot.foot_length, robot.foot_width)
    table = footsteps.step_table(left0, right0, steps)
    lap("footsteps")
    timeline = phases.make_timeline(table.n, params.ssp, params.dsp, dt, params.stand_before, params.stand_after)
    lap("timeline")
    zmp_ref = reference_zmp(timeline, table, smooth=params.planner == "static")
    lap("zmp_ref")
    lfoot, rfoot, lift = swing.foot_trajectories(timeline, table, params.foot_lift)
    heading = lfoot[:, 3] + footsteps.wrap_angle(rfoot[:, 3] - lfoot[:, 3]) / 2.0
    lap("swing")
    com_xy = _plan_com(params, timeline, table, zmp_ref, heading, zc, dt, gravity)
    if com_correction is not None:
        if np.shape(com_correction) != com_xy.shape:
            raise ValueError(f"plan_walk: com_correction has shape {np.shape(com_correction)}, "
                             f"the plan {com_xy.shape}")
        com_xy = com_xy + com_correction
    lap("com")
    com_z = _vertical_com(params, timeline, table, zc, robot)
    com = np.column_stack([com_xy, com_z])
    lap("com_z")

    roll, pitch = math.radians(params.torso_roll), math.radians(params.torso_pitch)
    pelvis_rpy = np.column_stack([np.full_like(heading, roll), np.full_like(heading, pitch), heading])
    pelvis_rot = rpy(pelvis_rpy[:, 0], pelvis_rpy[:, 1], pelvis_rpy[:, 2])
    pelvis = com - pelvis_rot @ np.asarray(robot.com_offset, dtype=float)
    if params.leg_extension is not None:
        drop = _reach_drop(pelvis, pelvis_rot, lfoot, rfoot, legs, params.leg_extension * (legs.thigh + legs.shin),
                           REACH_SMOOTHING * params.ssp, dt)
        com[:, 2] += drop
        pelvis[:, 2] += drop
    lap("pelvis")
    try:
        joints = solve_legs(legs, pelvis, pelvis_rot, lfoot[:, :3], rot_z(lfoot[:, 3]), rfoot[:, :3],
                            rot_z(rfoot[:, 3]), label=timeline.step, dt=dt)
    except UnreachableError as exc:
        raise ConfigError(f"stride: the walk (stride {params.stride} m, lateral {params.lateral} m, turn "
                          f"{params.turn} deg, com_height {zc:.4f} m) is out of {robot.name}'s reach: {exc}") from None

    lap("ik")
    swinging = np.isin(timeline.phase, (phases.Phase.USSP, phases.Phase.DSSP))
    left_swings = table.left_swings[timeline.step_index] if table.n else np.zeros(len(timeline.t), bool)
    support = np.where(swinging, np.where(left_swings, RIGHT, LEFT), DOUBLE)
    lap("support")
    return WalkPlan(params, dt, zc, timeline.t, zmp_ref, com, pelvis, pelvis_rpy, lfoot, rfoot, lift, support,
                    timeline.phase, timeline.step, joints, LEG_JOINTS, (left0, right0, *steps), com_correction)


class _Stopwatch:
    """Thread CPU time since the previous lap, added to ``timings[stage]`` [s]; nothing without ``timings``."""

    def __init__(self, timings: dict[str, float] | None):
        self.timings = timings
        self.last = time.thread_time()

    def __call__(self, stage: str) -> None:
        if self.timings is not None:
            now = time.thread_time()
            self.timings[stage] = self.timings.get(stage, 0.0) + now - self.last
            self.last = now


def _plan_com(params: WalkParams, timeline: phases.Timeline, table: StepTable, zmp_ref: np.ndarray,
              heading: np.ndarray, zc: float, dt: float, gravity: float) -> np.ndarray:
    """Horizontal CoM of the chosen planner, (N, 2)."""
    if params.planner == "static":
        return zmp_ref.copy()  # section 4.2: CoM = ZMP
    if params.planner == "cycloid":
        return cycloid.cycloid_com(timeline, table, zc, params.weight, gravity)
    gains = preview.preview_gains(dt, zc, params.preview, gravity)
    lateral = preview.preview_plan(zmp_ref, gains)[:, 0]
    if params.planner == "preview":
        return lateral
    forward = cycloid.cycloid_com(timeline, table, zc, params.weight, gravity)
    return cycloid.combine(forward, lateral, heading)


def _vertical_com(params: WalkParams, timeline: phases.Timeline, table: StepTable, zc: float,
                  robot: WalkingRobot) -> np.ndarray:
    """CoM height per sample: ground levels (section 4.3) and the pelvis adjustment (Eq. 4.1)."""
    initial = float(min(table.left[0, 2], table.right[0, 2]))
    if table.n == 0:
        return np.full(len(timeline.t), initial + zc)
    levels = phases.ground_levels(table.support[:, 2], table.land[:, 2], initial)
    drop = None
    if params.pelvis_adjust:
        legs = robot.legs
        nominal = zc - robot.com_offset[2] - legs.hip_z - legs.ankle_z
        rel = table.land[:, :2] - table.support[:, :2]
        yaw = table.support[:, 3]
        stride = np.abs(np.cos(yaw) * rel[:, 0] + np.sin(yaw) * rel[:, 1])
        height = phases.pelvis_height(stride, robot.leg_reach, params.crouch, robot.com_offset[0])
        drop = np.minimum(0.0, height - nominal)
    return phases.vertical_com(timeline, levels, zc, drop)


def _reach_drop(pelvis: np.ndarray, pelvis_rot: np.ndarray, lfoot: np.ndarray, rfoot: np.ndarray,
                legs: LegGeometry, reach: float, window: float, dt: float) -> np.ndarray:
    """Pelvis drop (``<= 0``) per sample that keeps both hip-ankle distances within ``reach`` [m].

    Eq. 4.1, ``h = sqrt(l² - s²)``, applied every sample instead of once per step, with
    ``s`` the horizontal hip-ankle distance of each leg (the ankle ``ankle_z`` above its
    sole): the pelvis dips only while a foot is far from under its hip (lift-off of
    the trailing foot, touchdown of the leading one) and stays up in between, where a
    low pelvis would fold the trailing leg past its ankle limit. The cap is smoothed
    without being exceeded: a moving minimum over ``±2 window``, then two moving
    averages over ``±window``.
    """
    cap = np.full(len(pelvis), np.inf)
    for foot, sign in ((lfoot, 1.0), (rfoot, -1.0)):
        hip = pelvis_rot @ np.array([0.0, sign * legs.hip_y, -legs.hip_z])
        ankle = foot[:, :3] + np.array([0.0, 0.0, legs.ankle_z])
        horizontal = np.sum((pelvis[:, :2] + hip[:, :2] - ankle[:, :2]) ** 2, axis=1)
        height = np.sqrt(np.maximum(reach * reach - horizontal, 0.0))
        cap = np.minimum(cap, ankle[:, 2] + height - hip[:, 2])
    drop = np.minimum(0.0, cap - pelvis[:, 2])
    half = max(1, int(round(window / dt)))
    padded = np.pad(drop, 2 * half, mode="edge")
    low = np.lib.stride_tricks.sliding_window_view(padded, 4 * half + 1).min(axis=1)
    kernel = np.ones(2 * half + 1) / (2 * half + 1)
    for _ in range(2):
        low = np.convolve(np.pad(low, half, mode="edge"), kernel, mode="valid")
    return low
