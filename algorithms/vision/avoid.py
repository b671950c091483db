"""Camera-based obstacle avoidance (thesis section 4.6, Fig. 4.13): walk to a goal around what the head camera sees.

The thesis' real-time planner "processes the visual data for the next foot step which
returns the distance to travel and angle to turn". Here the robot walks in short
segments and replans between them, standing:

1. every new frame of the head camera (``reads_images``) is searched for obstacles
   (:mod:`.detect`: the colour rule, contours, the foot line) and fused into the obstacle
   map in the world frame (:mod:`.obstacle_map`), with the camera placed by forward
   kinematics of the measured joints on the estimated pelvis (``est.base.*``) and the IMU
   orientation (:mod:`.camera_model`) — where the robot believes it is, as on hardware;
2. when a segment has been walked and the robot stands (and a frame taken standing is in
   the map), a path for the walking frame from the estimated stance (the middle of the
   estimated soles, the IMU heading) to the goal is planned around the mapped obstacles
   (:mod:`.path`);
3. its first ``segment`` metres are walked by path following (section 4.5, Eq. 4.2–4.3,
   :func:`~conductor_algorithms.footsteps.follow_path` through
   :func:`~conductor_algorithms.walk_plan.plan_walk` with ``path``): a turn in place when the
   path turns more than ``max_turn`` per step, then steps along it, and a closing step.

The walk stops when the estimated stance is within ``tolerance`` of the goal
(``reached``), when no path exists (``blocked``), when a segment plan is rejected
(``rejected``) or after ``max_walks`` segments (``gave_up``). The planner never sees the
world's terrain: only what the camera showed.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from conductor.algorithm import Algorithm
from conductor.errors import ConfigError
from conductor.model import RobotModel
from conductor.platform import Platform
from conductor.rotations import quat_multiply, quat_to_matrix, yaw_of
from conductor.state import Schema, State, Variable
from conductor.typed import from_data
from conductor_algorithms.vision.camera_model import camera_pose
from conductor_algorithms.vision.detect import ColourRule, blobs_of, obstacle_mask
from conductor_algorithms.vision.obstacle_map import MapParams, ObstacleMap
from conductor_algorithms.vision.path import PathParams, PathPlanner, footprint_radius
from conductor_algorithms.walk_params import WalkParams
from conductor_algorithms.walk_plan import WalkPlan, plan_walk
from conductor_algorithms.walking import Walking

#: Grid of the obstacle cells :meth:`AvoidObstacles.metrics` reports (coarser than the map's, to stay small) [m].
MAP_REPORT_CELL = 0.02
#: Codes of ``avoid.state``.
STATES = {"standing": 0, "walking": 1, "reached": 2, "blocked": 3, "rejected": 4, "gave_up": 5}

AVOID_VARIABLES = (
    Variable("avoid.state", "1", "0 standing, 1 walking, 2 reached, 3 blocked, 4 rejected, 5 gave up"),
    Variable("avoid.goal_distance", "m", "estimated stance to goal"),
    Variable("avoid.walks", "1", "segments walked"),
    Variable("avoid.blobs", "1", "obstacles seen in the latest frame"),
    Variable("avoid.cells", "1", "occupied cells of the obstacle map"),
)


@dataclass
class AvoidParams:
    """The goal and how the robot walks to it.

    Attributes:
        goal: goal (x, y) in the world frame [m]; empty in a script on an obstacle field: the field's goal.
        tolerance: the goal is reached when the estimated stance is this close [m].
        segment: path length walked between two replans [m].
        max_turn: largest heading change of one step [deg].
        pause: standing time between two segments, before and after each [s].
        max_walks: segments after which the robot gives up.
        colour: the obstacle colour rule.
        map: obstacle map extent and evidence.
        path: path planning clearances.
    """

    goal: list[float] = field(default_factory=list)
    tolerance: float = field(default=0.03, metadata={"min": 0.001, "max": 10.0})
    segment: float = field(default=0.2, metadata={"min": 0.01, "max": 100.0})
    max_turn: float = field(default=15.0, metadata={"min": 1.0, "max": 45.0})
    pause: float = field(default=0.6, metadata={"min": 0.0, "max": 60.0})
    max_walks: int = field(default=40, metadata={"min": 1, "max": 10000})
    colour: ColourRule = field(default_factory=ColourRule)
    map: MapParams = field(default_factory=MapParams)
    path: PathParams = field(default_factory=PathParams)

    def __post_init__(self) -> None:
        if len(self.goal) not in (0, 2):
            raise ValueError(f"goal: expected [x, y] [m], got {self.goal}")


def truncate(path: np.ndarray, length: float, keep_rest: float = 0.0) -> np.ndarray:
    """The first ``length`` metres of a polyline (M, 2); all of it when less than ``keep_rest`` would remain."""
    seg = np.diff(path, axis=0)
    lengths = np.linalg.norm(seg, axis=1)
    total = float(lengths.sum())
    if total <= length + keep_rest:
        return path
    out, walked = [path[0]], 0.0
    for k, d in enumerate(lengths):
        if walked + d >= length:
            out.append(path[k] + seg[k] * (length - walked) / d)
            return np.array(out)
        walked += d
        out.append(path[k + 1])
    return np.array(out)


class AvoidObstacles(Algorithm):
    """Walk to ``params.goal`` around the obstacles the head camera sees (see the module docstring).

    Args:
        platform: the robot.
        gait: everything of a walk but the path (SSP, DSP, foot lift, CoM height, the stride
            as the largest step of path following); a mapping is validated as :class:`WalkParams`.
        params: goal, segments, colour rule, map and path parameters; a mapping is validated as
            :class:`AvoidParams`.
        com_offset: CoM in the pelvis frame in the home pose [m].
        rate: control rate [Hz]; the platform's by default.
        ready_after: standing time before the first observation [s] (the safety ramp).
        check_plan: called with every segment's plan before it plays; a ``ConfigError`` stops
            the walk (``rejected``), e.g. joint limits.
        camera: the camera to look with.
    """

    name = "avoid_obstacles"
    finite = True
    reads = ("time", "joint.*.pos", "imu.pelvis.q*", "est.base.*", "est.lfoot.*", "est.rfoot.*")
    writes = {**Walking.writes, "avoid": tuple(v.name for v in AVOID_VARIABLES)}

    def __init__(self, platform: Platform, gait: WalkParams | Mapping[str, Any],
                 params: AvoidParams | Mapping[str, Any], com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 rate: float | None = None,
                 ready_after: float = 0.0, check_plan: Callable[[WalkPlan], None] | None = None,
                 camera: str = "head"):
        super().__init__(platform)
        if isinstance(gait, Mapping):
            gait = from_data(WalkParams, dict(gait), "gait")
        if isinstance(params, Mapping):
            params = from_data(AvoidParams, dict(params), "avoid")
        if len(params.goal) != 2:
            raise ConfigError(f"goal: expected [x, y] [m], got {params.goal}")
        sensors = {s.name: s for s in platform.sensors_of("camera")}
        if camera not in sensors:
            raise ConfigError(f"camera: platform {platform.name} has no camera {camera!r} (has {sorted(sensors)})")
        self.sensor = sensors[camera]
        self.reads_images = (camera,)
        self.params, self.check_plan = params, check_plan
        self.gait = replace(gait, steps=0, lateral=0.0, turn=params.max_turn, path=[], stand_before=params.pause,
                            stand_after=params.pause)
        stance = replace(self.gait, stride=0.0, turn=0.0, stand_before=ready_after, stand_after=0.0)
        self.walk = Walking(platform, stance, None, com_offset=com_offset, rate=rate)
        """The segment being walked (or, done, holding its last stance)."""
        self.model = RobotModel(platform)
        self.map = ObstacleMap(params.map)
        self.planner = PathPlanner(params.path, footprint_radius(platform, gait.stride))
        self.goal = np.asarray(params.goal, dtype=float)
        self.outcome: str | None = None
        """How the walk ended (a key of :data:`STATES`), None while it goes on."""
        self.rejection: str | None = None
        """Why a segment plan was rejected (``outcome == "rejected"``)."""
        self.paths: list[np.ndarray] = []
        """The path planned before each segment, from the stance to the goal."""
        self.plan_seconds_max = 0.0
        self._unyaw = np.array([1.0, 0.0, 0.0, 0.0])
        self._last_frame = -1
        self._blobs = self._cells = 0
        self._still_from = 0.0
        self._observe_seconds: list[float] = []

    def outputs(self) -> list[Variable]:
        """The walking planner's ``plan.*`` variables and ``avoid.*``."""
        return self.walk.outputs() + list(AVOID_VARIABLES)

    def bind(self, schema: Schema) -> None:
        """Resolve this algorithm's variables and the walk's (which every segment shares)."""
        super().bind(schema)
        self.walk.bind(schema)

    def start(self, state: State) -> None:
        """Fix the world heading as the estimator does (the IMU yaw at start) and start standing."""
        half = 0.5 * yaw_of(quat_to_matrix(self._imu(state)))
        self._unyaw = np.array([math.cos(half), 0.0, 0.0, -math.sin(half)])
        self.walk.start(state)
        self._still_from = state["time"]

    def step(self, state: State) -> None:
        """Map a new frame, plan the next segment when standing, play the walk, report."""
        frame = self.frames.get(self.sensor.name)
        if frame is not None and frame.index != self._last_frame:
            self._observe(frame.image, state)
            self._last_frame = frame.index
        if self.walk.done() and self.outcome is None and frame is not None and frame.stamp >= self._still_from:
            self._next_segment(state)
        self.walk.step(state)
        stance = self._stance(state)
        status = self.outcome or ("standing" if self.walk.done() else "walking")
        self.output("avoid").write(state, (STATES[status], float(np.hypot(*(self.goal - stance[:2]))),
                                           len(self.paths), self._blobs, self._cells))

    def _imu(self, state: State) -> np.ndarray:
        quat = np.asarray(state.view("imu.pelvis.q[wxyz]"), dtype=float)
        return quat / np.linalg.norm(quat)

    def _stance(self, state: State) -> np.ndarray:
        """Estimated walking frame (x, y, yaw): the middle of the estimated soles, the IMU heading."""
        left, right = state.view("est.lfoot.[xy]"), state.view("est.rfoot.[xy]")
        yaw = yaw_of(quat_to_matrix(quat_multiply(self._unyaw, self._imu(state))))
        return np.array([(left[0] + right[0]) / 2.0, (left[1] + right[1]) / 2.0, yaw])

    def _observe(self, image: np.ndarray, state: State) -> None:
        """Detect the obstacles of a frame and fuse them into the map at the camera's estimated pose."""
        started = time.perf_counter()
        quat = quat_multiply(self._unyaw, self._imu(state))
        q = np.asarray(state.view("joint.*.pos"), dtype=float)
        pose = camera_pose(self.model, self.sensor, q, np.asarray(state.view("est.base.[xyz]")), quat)
        mask = obstacle_mask(image, self.params.colour)
        blobs = blobs_of(mask, self.params.colour)
        self.map.add_frame(self.sensor.camera, pose, blobs, mask)
        self._blobs, self._cells = len(blobs), int(self.map.occupied().sum())
        self._observe_seconds.append(time.perf_counter() - started)

    def _next_segment(self, state: State) -> None:
        stance = self._stance(state)
        if np.hypot(*(self.goal - stance[:2])) <= self.params.tolerance:
            self.outcome = "reached"
            return
        if len(self.paths) >= self.params.max_walks:
            self.outcome = "gave_up"
            return
        started = time.perf_counter()
        path = self.planner.plan(self.map, (float(stance[0]), float(stance[1])), tuple(self.goal))
        if path is None:
            self.outcome = "blocked"
            return
        self.paths.append(path)
        segment = truncate(path, self.params.segment, keep_rest=self.gait.stride)
        params = replace(self.gait, path=segment.tolist())
        try:
            plan = plan_walk(params, self.walk.robot, None, tuple(float(v) for v in stance))
            if self.check_plan is not None:
                self.check_plan(plan)
        except ConfigError as exc:
            self.outcome, self.rejection = "rejected", str(exc)
            return
        walk = copy.copy(self.walk)  # the same bound walking algorithm, playing the next segment
        walk.params, walk.plan, walk.plan_seconds = params, plan, time.perf_counter() - started
        walk.start(state)
        self.walk = walk
        self.plan_seconds_max = max(self.plan_seconds_max, walk.plan_seconds)
        self._still_from = state["time"] + plan.duration - params.stand_after

    def done(self) -> bool:
        """True once the walk has ended (reached, blocked, rejected or given up)."""
        return self.outcome is not None

    def metrics(self) -> dict[str, Any]:
        """How the walk ended, the segments, planning and mapping times, the paths planned and the final map's
        obstacle cells (centers on a :data:`MAP_REPORT_CELL` grid)."""
        observe = np.asarray(self._observe_seconds) * 1e3
        cells = np.unique(np.round(self.map.occupied_points() / MAP_REPORT_CELL) * MAP_REPORT_CELL, axis=0)
        return {"outcome": self.outcome, "rejection": self.rejection, "walks": len(self.paths),
                "frames_mapped": self.map.frames, "plan_seconds_max": self.plan_seconds_max,
                "observe_ms_mean": float(observe.mean()) if observe.size else None,
                "observe_ms_max": float(observe.max()) if observe.size else None,
                "goal": self.goal.tolist(),
                "paths": [np.round(p, 4).tolist() for p in self.paths],
                "map_cells": np.round(cells, 4).tolist()}
