"""Peg-in-hole while standing (thesis §6.7, Fig. 6.21–6.23): reach, align on motion capture, insert.

The robot holds a peg (``world.peg``) and stands before a square hole in a
block (:class:`~conductor_algorithms.hole.Hole`, terrain boxes). The controller knows the peg's nominal
length and grip, not the exact grasp; the motion-capture stand-in
(:mod:`~conductor_algorithms.pose_feed`) gives it the peg tip and the hole, with
noise and latency. Phases (``peg.phase``):

0. *wait* until ``start_time``: the stance (CRPC) settles.
1. *lift*: from the first motion-capture frame the reach is planned:
   :class:`~conductor_algorithms.whole_body_ik.WholeBodyIk` finds the
   configuration with the peg in the hole, the feet where they stand and
   the CoM over the support center; its pelvis offset goes to the stance as
   ``peg.cmd.dx/dy/dz`` (feed-forward, CRPC's ZMP loop removes the rest). The arm
   moves in joint space to a lift pose, the tip raised where it is (and
   short of the block's near wall) to ``clearance`` above the approach point
   (a seeded arm IK, :func:`arm_seeds`: Hubo2+'s wrist turns half a turn to
   point the hand down). Of the arm configurations that reach the lift pose,
   the one whose straight joint path keeps the peg farthest from the block is
   taken (the thesis planned its path with CBiRRT), among those from which
   the arm, moving continuously, reaches the approach point and the goal with
   the planned pelvis.
2. *over*: the tip's target runs in a straight line to ``approach`` above the
   hole (arm IK every tick, relative to the measured pelvis).
3. *align*: the target moves by ``align_gain · e`` per second, ``e`` the hole's
   pre-insertion point minus the peg tip, until its horizontal part stays below
   ``align_tolerance`` for ``align_hold`` seconds. Every use of motion capture
   (the plan too) takes the hole-minus-tip vector low-passed over ``error_filter``
   from the first frame on, against the capture noise. The thesis moved the
   pelvis to remove this last error; here the arm does, because CRPC holds
   the pelvis where the ZMP is centered.
4. *insert*: the target descends at ``insert_speed`` while the horizontal
   error keeps being corrected, until the measured tip is ``insert_depth``
   below the rim: *done* (5); the target never goes more than :data:`GOAL_MARGIN`
   below that goal, so a jammed peg is not driven in. A task that overruns
   ``timeout`` ends *failed* (6).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from conductor.algorithm import Algorithm
from conductor.model import RobotModel
from conductor.platform import Platform
from conductor.rotations import quat_multiply, quat_to_matrix, yaw_of
from conductor.state import State, Variable
from conductor.world import Box
from conductor_algorithms.arm_ik import ArmIk
from conductor_algorithms.hole import Hole
from conductor_algorithms.ik import UnreachableError
from conductor_algorithms.ranges import check_ranges
from conductor_algorithms.wall_push import minimum_jerk
from conductor_algorithms.whole_body_ik import HandTask, WholeBodyIk

WAIT, LIFT, OVER, ALIGN, INSERT, DONE, FAILED = range(7)
#: How far below the insertion goal the tip's target may go [m].
GOAL_MARGIN = 0.01
#: Arm IK steps per tick: the target moves little from one tick to the next.
TICK_ITERATIONS = 3
#: How close the lift pose must get to its target; it only has to clear the block [m].
LIFT_TOLERANCE = 0.01
#: Samples along the lift's joint path, and points along the hand's axis (shares of the way to the tip),
#: whose distance from the block chooses the lift's arm configuration.
PATH_SAMPLES = 40
PEG_POINTS = (1.0, 0.8, 0.6)
#: The peg points down.
DOWN = np.array([0.0, 0.0, -1.0])


@dataclass
class PegTaskParams:
    """The task's timing and gains.

    Attributes:
        start_time: run time at which the reach starts [s].
        lift_time: duration of the lift [s].
        over_time: duration of the move over the hole [s].
        approach: height of the tip above the rim before it goes in [m].
        clearance: extra height of the lift pose above the approach [m].
        align_gain: gain of the alignment on motion capture [1/s].
        align_tolerance: horizontal error that ends the alignment [m].
        align_hold: how long the error must stay below it [s].
        error_filter: time constant of the low-pass on the motion-capture error [s].
        insert_speed: descent speed [m/s].
        insert_depth: tip depth below the rim that completes the task [m].
        timeout: run time after which an unfinished task fails [s].
    """

    start_time: float = field(default=3.0, metadata={"min": 0.0, "max": 600.0})
    lift_time: float = field(default=2.5, metadata={"min": 0.1, "max": 60.0})
    over_time: float = field(default=2.5, metadata={"min": 0.1, "max": 60.0})
    approach: float = field(default=0.03, metadata={"min": 0.0, "max": 0.5})
    clearance: float = field(default=0.06, metadata={"min": 0.0, "max": 0.5})
    align_gain: float = field(default=1.5, metadata={"min": 0.0, "max": 50.0})
    align_tolerance: float = field(default=0.002, metadata={"min": 1e-4, "max": 0.1})
    align_hold: float = field(default=0.3, metadata={"min": 0.0, "max": 10.0})
    error_filter: float = field(default=0.2, metadata={"min": 0.0, "max": 10.0})
    insert_speed: float = field(default=0.02, metadata={"min": 1e-4, "max": 1.0})
    insert_depth: float = field(default=0.04, metadata={"min": 0.0, "max": 1.0})
    timeout: float = field(default=25.0, metadata={"min": 1.0, "max": 3600.0})

    def __post_init__(self) -> None:
        check_ranges(self)


def arm_seeds(platform: Platform, hand: str) -> list[dict[str, float]]:
    """Start poses for the seeded arm IK of a hand pointing down: the wrist yaw half a turn either way
    (Hubo2+'s wrist pitch bends up to 0.35 rad one way), with the arm straight, the elbow bent, and the
    shoulder pitched back with the elbow folded."""
    side = hand[0].upper()
    if f"{side}WY" not in platform.joint_names:
        return []
    bent = {f"{side}SP": -0.5, f"{side}EB": -1.5}
    back = {f"{side}SP": 1.0, f"{side}EB": -2.5}
    return [{f"{side}WY": s * math.pi, **extra} for s in (1.0, -1.0) for extra in ({}, bent, back)]


class PegInHole(Algorithm):
    """The peg-in-hole task (see the module docstring); writes the peg arm's references and ``peg.*``.

    Args:
        platform: the robot.
        hand: ``left`` or ``right``, the hand holding the peg.
        tip: the peg tip the controller assumes, in the hand frame [m].
        hole: the hole (its rim height and depth; its position comes from motion capture).
        params: timing and gains.
        rate: control rate [Hz]; the platform's by default.
    """

    name = "peg_in_hole"
    finite = True
    reads = ("time", "joint.*.pos", "imu.pelvis.q[wxyz]", "est.base.[xyz]", "mocap.peg.[xyz]", "mocap.hole.[xyz]")

    def __init__(self, platform: Platform, hand: str, tip: np.ndarray, hole: Hole,
                 params: PegTaskParams | None = None, rate: float | None = None):
        super().__init__(platform)
        self.params = params or PegTaskParams()
        self.hole = hole
        self.dt = 1.0 / (rate or platform.control_rate)
        self.model = RobotModel(platform)
        self.arm = ArmIk(platform, hand, tuple(tip), model=self.model)
        self.wbik = WholeBodyIk(platform, model=self.model)
        self.tip = np.asarray(tip, dtype=float)
        self.hand = hand
        self.writes = {"arm": tuple(f"joint.{j}.ref" for j in self.arm.joints), "phase": "peg.phase",
                       "err": tuple(f"peg.err.{a}" for a in "xyz"), "target": tuple(f"peg.target.{a}" for a in "xyz"),
                       "feedforward": tuple(f"peg.cmd.d{a}" for a in "xyz")}
        self.seeds = arm_seeds(platform, hand)
        self.phase = WAIT
        self.target = np.full(3, np.nan)
        """Commanded tip position, estimator frame [m]."""
        self.feedforward = np.zeros(3)
        """Pelvis offset the whole-body plan asks of the stance [m]."""
        self.planned_shift = np.zeros(3)
        self.lift_clearance = math.nan
        """Least distance of the peg from the block along the chosen lift path [m]."""
        self.lift_onward = False
        """Whether the chosen lift configuration reaches the approach point and the goal continuously."""
        self.reached: dict[int, float] = {}
        self._phase_start = 0.0
        self._unyaw = np.array([1.0, 0.0, 0.0, 0.0])
        self._q = np.array(platform.home_pose(), dtype=float)
        self._start_arm = self._q[self.arm.index].copy()
        self._lift_arm = self._start_arm.copy()
        self._path = (np.zeros(3), np.zeros(3))
        self._goal = np.zeros(3)
        self._held = 0.0
        self._filtered = np.full(3, np.nan)

    def outputs(self) -> list[Variable]:
        """Phase, motion-capture error, tip target and the stance feed-forward (``peg.cmd.*``)."""
        out = [Variable("peg.phase", "1", "0 wait, 1 lift, 2 over, 3 align, 4 insert, 5 done, 6 failed")]
        out += [Variable(f"peg.err.{a}", "m", "hole's target point minus peg tip, motion capture") for a in "xyz"]
        out += [Variable(f"peg.target.{a}", "m", "commanded peg tip, estimator frame") for a in "xyz"]
        out += [Variable(f"peg.cmd.d{a}", "m", "pelvis offset of the whole-body plan (stance feed-forward)")
                for a in "xyz"]
        return out

    # -- frames ------------------------------------------------------------------------------------

    def _base(self, state: State) -> tuple[np.ndarray, np.ndarray]:
        """Pelvis position (estimator) and orientation (IMU less the start yaw), as the estimator has them."""
        quat = quat_multiply(self._unyaw, np.asarray(state.view("imu.pelvis.q[wxyz]"), dtype=float))
        return np.asarray(state.view("est.base.[xyz]"), dtype=float), quat / np.linalg.norm(quat)

    def _measured(self, state: State) -> np.ndarray:
        q = np.asarray(state.view("joint.*.pos"), dtype=float)
        return np.where(np.isfinite(q), q, self._q)

    def _capture(self, state: State) -> None:
        """Low-pass the captured hole-minus-tip vector (from the first frame on)."""
        raw = np.asarray(state.view("mocap.hole.[xyz]"), dtype=float) - np.asarray(state.view("mocap.peg.[xyz]"),
                                                                                    dtype=float)
        if not np.all(np.isfinite(raw)):
            return
        tau = self.params.error_filter
        if tau <= 0.0 or not np.all(np.isfinite(self._filtered)):
            self._filtered = raw.copy()
        else:
            self._filtered += (1.0 - math.exp(-self.dt / tau)) * (raw - self._filtered)

    def _error(self, height: float) -> np.ndarray:
        """The point ``height`` above the hole's opening minus the peg tip, motion capture low-passed [m]."""
        return self._filtered + np.array([0.0, 0.0, height])

    # -- phases ----------------------------------------------------------------------------------------

    def start(self, state: State) -> None:
        """Fix the heading reference, as the estimator does."""
        half = 0.5 * yaw_of(quat_to_matrix(np.asarray(state.view("imu.pelvis.q[wxyz]"), dtype=float)))
        self._unyaw = np.array([math.cos(half), 0.0, 0.0, -math.sin(half)])
        self._q = self._measured(state)
        self._start_arm = self._q[self.arm.index].copy()
        self.step(state)

    def _enter(self, phase: int, now: float) -> None:
        self.phase = phase
        self.reached[phase] = now
        self._phase_start = now
        self._held = 0.0

    def _plan(self, state: State, q: np.ndarray) -> None:
        """From the filtered captures: the whole-body plan and feed-forward, the lift pose, the straight path."""
        p = self.params
        base, quat = self._base(state)
        _, tip = self.arm.tool_pose(q, base, quat)
        over = tip + self._error(p.approach)  # the tip's target above the hole, estimator frame
        self._goal = over - np.array([0.0, 0.0, p.approach + p.insert_depth])
        near_wall = over[0] - self.hole.half_width - self.hole.wall - p.clearance
        lift = np.array([min(tip[0], near_wall), over[1], over[2] + p.clearance])  # raised, short of the block
        found = [sol for sol in self.arm.candidates(q, lift, self.seeds, axis=DOWN, base_position=base,
                                                    base_quat=quat) if sol.position_error < LIFT_TOLERANCE]
        if not found:
            raise UnreachableError(f"peg_in_hole: the {self.hand} arm cannot lift the peg to {lift.round(3).tolist()}")
        feet = {side: self.model.foot_pose(side, q, base, quat) for side in ("left", "right")}
        center = 0.5 * (feet["left"][1] + feet["right"][1])
        start = found[0].q
        plan = self.wbik.solve(start, base, quat, feet, com_xy=center[:2], pelvis_rot=quat_to_matrix(quat),
                               hands={self.hand: HandTask(self.tip, self._goal, DOWN)}, reference=start)
        self.planned_shift = plan.base_position - base
        hole = np.asarray(state.view("mocap.hole.[xyz]"), dtype=float)
        block = Hole(x=hole[0], y=hole[1], rim=hole[2], half_width=self.hole.half_width,
                     depth=min(self.hole.depth, 0.5 * hole[2]), wall=self.hole.wall).boxes()[:4]

        # Of the arm configurations that lift the peg, the one whose straight joint path keeps it farthest from
        # the block (the thesis planned this path with CBiRRT), among those from which the arm, moving
        # continuously, still reaches the approach point and the goal with the planned pelvis.
        def score(sol) -> tuple[bool, float]:
            above = self.arm.solve(sol.q, over, axis=DOWN, base_position=plan.base_position, base_quat=quat)
            down = self.arm.solve(above.q, self._goal, axis=DOWN, base_position=plan.base_position, base_quat=quat)
            onward = max(above.position_error, down.position_error) < 1e-3
            return onward, self._clearance(q, sol.q, base, quat, block)

        scored = [(score(sol), sol) for sol in found]
        (self.lift_onward, self.lift_clearance), best = max(scored, key=lambda item: item[0])
        self._lift_arm = best.q[self.arm.index]
        self._path = (lift, over)

    def _clearance(self, start: np.ndarray, end: np.ndarray, base: np.ndarray, quat: np.ndarray,
                   block: list[Box]) -> float:
        """Least distance from the block's walls of points along the peg on the straight joint path [m]."""
        least = math.inf
        frame = f"{self.hand}_hand"
        for s in np.linspace(0.0, 1.0, PATH_SAMPLES):
            rot, wrist = self.model.frame_pose(frame, start + s * (end - start), base, quat)
            for share in PEG_POINTS:
                point = wrist + rot @ (share * self.tip)
                for b in block:
                    gap = np.maximum(np.abs(point[:2] - [b.x, b.y]) - [b.length / 2, b.width / 2], 0.0)
                    least = min(least, float(np.linalg.norm([*gap, max(point[2] - b.height, 0.0)])))
        return least

    def _advance(self, state: State, now: float, q: np.ndarray) -> None:
        p = self.params
        elapsed = now - self._phase_start
        if self.phase not in (DONE, FAILED) and now >= p.timeout:
            self._enter(FAILED, now)
        elif self.phase == WAIT and now >= p.start_time and np.all(np.isfinite(self._filtered)):
            self._plan(state, q)
            self._enter(LIFT, now)
        elif self.phase == LIFT and elapsed >= p.lift_time:
            self.target = self._path[0].copy()
            self._enter(OVER, now)
        elif self.phase == OVER and elapsed >= p.over_time:
            self._enter(ALIGN, now)
        elif self.phase == ALIGN:
            close = np.linalg.norm(self._filtered[:2]) < p.align_tolerance
            self._held = self._held + self.dt if close else 0.0
            if self._held >= p.align_hold:
                self._enter(INSERT, now)
        elif self.phase == INSERT and -self._error(-p.insert_depth)[2] <= 0.0:
            self._enter(DONE, now)

    def step(self, state: State) -> None:
        """Advance the phase, move the tip's target, solve the arm and write ``peg.*``."""
        p = self.params
        now = state["time"]
        q = self._measured(state)
        self._capture(state)
        self._advance(state, now, q)
        s = minimum_jerk((now - self._phase_start) / p.lift_time) if self.phase == LIFT else 1.0
        self.feedforward = self.planned_shift * (s if self.phase == LIFT else float(self.phase > WAIT))
        cmd = self._q.copy()
        if self.phase == LIFT:
            cmd[self.arm.index] = self._start_arm + s * (self._lift_arm - self._start_arm)
        elif self.phase in (OVER, ALIGN, INSERT):
            if self.phase == OVER:
                lift, over = self._path
                self.target = lift + minimum_jerk((now - self._phase_start) / p.over_time) * (over - lift)
            else:
                height = p.approach if self.phase == ALIGN else -p.insert_depth
                error = self._error(height)
                if self.phase == INSERT:  # descend at the set speed, correct sideways
                    error[2] = max(error[2], -p.insert_speed / max(p.align_gain, 1e-9))
                self.target = self.target + self.dt * p.align_gain * np.nan_to_num(error)
                self.target[2] = max(self.target[2], self._goal[2] - GOAL_MARGIN)  # a jammed peg is not driven in
            base, quat = self._base(state)
            cmd = self.arm.solve(self._q, self.target, axis=DOWN, base_position=base, base_quat=quat,
                                 iterations=TICK_ITERATIONS).q
        self._q = cmd
        self.output("arm").write(state, cmd[self.arm.index])
        self.output("phase").write(state, float(self.phase))
        self.output("err").write(state, self._error(p.approach if self.phase <= ALIGN else -p.insert_depth))
        self.output("target").write(state, self.target)
        self.output("feedforward").write(state, self.feedforward)

    def done(self) -> bool:
        """True when the peg is in, or the task timed out."""
        return self.phase in (DONE, FAILED)

    def metrics(self) -> dict[str, Any]:
        """The phase reached, when each began and the planned pelvis shift."""
        return {"phase": self.phase, "inserted": self.phase == DONE,
                "phase_start_s": {str(k): v for k, v in self.reached.items()},
                "planned_pelvis_shift_m": self.planned_shift.tolist(), "lift_clearance_m": self.lift_clearance,
                "lift_reaches_goal": self.lift_onward}

