"""Push a wall with both hands in a double-inverted-pendulum posture, force measured at the wrists (§6.3).

The experiment of Fig. 6.4–6.5 on a fixed box: the robot takes a posture
(``lean`` = θ1 of the ankle-to-hip line, ``trunk`` = the pelvis pitch, both
toward the wall), puts its hands on the wall at ``height`` and pushes with a
force that ramps up to a share of the force that would tip it, while the ZMP
(from the ankle F/T, ``zmp.x`` of the estimator) is recorded against the force
the wrist F/T sensors measure. Eq. 6.6 predicts a straight line of slope
``-height / (m g)`` (the lever measured from the ground; see :mod:`~conductor_algorithms.dip`).

Phases (``push.phase``):

0. *posture*: the stance offsets (``push.cmd.dx/dz/pitch`` for
   :class:`~conductor_algorithms.stance_ik.StanceIk`) and the arm joints move from
   the start pose to the posture on a minimum-jerk profile; the hands stop
   ``standoff`` short of the wall.
1. *approach*: each hand advances at ``approach_speed`` until its wrist force
   exceeds ``contact_force``.
2. *push*: the reference force ramps to its target; each hand's target moves
   along x by ``force_gain · (F_ref / 2 - F_hand)`` per second (an admittance).
3. *hold*: the reference stays at its target, then the task is done.

Wrist force: a 3-axis sensor measures the force along the hand (``f_z`` of the
hand frame: positive when pressed), which is what is used on every tier; the
weight of the hand and fingers along that axis is removed with the hand's
orientation from forward kinematics and the IMU. ``push.force`` is the sum of
both hands.

The posture is held against the joints' compliance: from phase 1 on, the
pelvis moves by ``com_hold · (c_ref - c_x)`` per second, ``c`` the estimator's
CoM and ``c_ref`` its value at the end of phase 0 (Eq. 6.6 is for a given
posture; without the hold the position-controlled joints let the body lean
back as the force grows, which steepens the measured slope: docs/posture.md).

The wall is the first terrain box ahead of the robot that spans the hands and
rises above the pushing height (:func:`wall_face`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from conductor.algorithm import Algorithm
from conductor.errors import ConfigError
from conductor.model import RobotModel
from conductor.platform import Platform
from conductor.state import State, Variable
from conductor.world import Box, Terrain
from conductor_algorithms.arm_ik import HAND_AXIS, ArmIk, hand_length
from conductor_algorithms.dip import DoubleInvertedPendulum
from conductor_algorithms.ranges import check_ranges
from conductor_algorithms.stance_ik import COMPONENTS, StanceIk

#: Phase numbers written to ``push.phase``.
POSTURE, APPROACH, PUSH, HOLD, DONE = 0, 1, 2, 3, 4
#: (hand, wrist F/T) of the two arms.
HANDS = (("left", "lwrist"), ("right", "rwrist"))
#: Each hand's ``push.<l/r>hand.*`` values, in the order they are written.
HAND_VALUES = ("force", "x", "y", "z", "fx", "fy", "fz")
#: The stance offsets of the posture, written as ``push.cmd.*``.
POSTURE_COMPONENTS = ("dx", "dz", "pitch")
#: Arm IK steps per tick: the targets move little from one tick to the next.
TICK_ITERATIONS = 3
#: The hands point at the wall: their long axis along +x (the spin about it is left free).
PUSH_AXIS = np.array([1.0, 0.0, 0.0])


@dataclass
class PushParams:
    """The pushing experiment (see the module docstring).

    Attributes:
        lean: θ1, the ankle-to-hip line's lean toward the wall [deg].
        trunk: pelvis pitch toward the wall [deg].
        height: contact height above the soles [m]; default: the elbow height of the home pose
            (shoulder height less the upper arm).
        hand_y: lateral position of each hand [m]; default 0.7 of the shoulder offset.
        standoff: distance of the fingertips from the wall after phase 0 [m].
        posture_time: duration of the move to the posture [s].
        settle_time: rest in the posture before the approach (the end of phase 0) [s].
        approach_speed: fingertip speed toward the wall in phase 1 [m/s].
        contact_force: per-hand wrist force that ends the approach [N].
        force_share: the pushing target as a share of the force that would tip the robot.
        ramp_time: duration of the force ramp [s].
        hold_time: duration of phase 3 [s].
        force_gain: admittance of each hand [m/(N·s)].
        com_hold: gain of the posture hold [1/s]; 0 turns it off.
        filter: time constant of the low-pass on the wrist forces [s].
    """

    lean: float = field(default=0.0, metadata={"min": -15.0, "max": 15.0})
    trunk: float = field(default=0.0, metadata={"min": -20.0, "max": 30.0})
    height: float | None = field(default=None, metadata={"min": 0.05, "max": 2.0})
    hand_y: float | None = field(default=None, metadata={"min": 0.0, "max": 1.0})
    standoff: float = field(default=0.03, metadata={"min": 0.0, "max": 0.2})
    posture_time: float = field(default=2.0, metadata={"min": 0.1, "max": 60.0})
    settle_time: float = field(default=1.0, metadata={"min": 0.0, "max": 60.0})
    approach_speed: float = field(default=0.02, metadata={"min": 0.001, "max": 0.5})
    contact_force: float = field(default=1.0, metadata={"min": 0.01, "max": 100.0})
    force_share: float = field(default=0.6, metadata={"min": 0.0, "max": 0.9})
    ramp_time: float = field(default=10.0, metadata={"min": 0.1, "max": 600.0})
    hold_time: float = field(default=2.0, metadata={"min": 0.0, "max": 600.0})
    force_gain: float = field(default=8e-4, metadata={"min": 0.0, "max": 0.1})
    com_hold: float = field(default=1.0, metadata={"min": 0.0, "max": 20.0})
    filter: float = field(default=0.02, metadata={"min": 0.0, "max": 1.0})

    def __post_init__(self) -> None:
        check_ranges(self)


def default_height(platform: Platform, model: RobotModel) -> float:
    """Elbow height of the home pose: the shoulder pitch axis less the upper arm [m]."""
    q = platform.home_pose()
    shoulder = model.frame_pose("LSP", q, (0.0, 0.0, platform.home_base_height))[1][2]
    elbow = model.frame_pose("LEB", q, (0.0, 0.0, platform.home_base_height))[1][2]
    return float(elbow) if elbow < shoulder else float(shoulder)


def wall_face(terrain: Terrain, height: float, hand_y: float) -> float:
    """x of the near face of the first box ahead of the robot (x > 0) spanning ``±hand_y`` above ``height`` [m].

    Raises:
        ConfigError: naming ``world.terrain.boxes`` when there is none.
    """
    faces = [b.x - b.length / 2 for b in terrain.obstacles()
             if b.x - b.length / 2 > 0.0 and b.height > height and abs(b.y) + hand_y <= b.width / 2]
    if not faces:
        raise ConfigError(f"world.terrain.boxes: no box ahead of the robot (x > 0) spans the hands "
                          f"(y = ±{hand_y:.3f} m) and rises above the pushing height {height:.3f} m: nothing to push")
    return min(faces)


def default_wall(platform: Platform, reach_share: float = 0.8, model: RobotModel | None = None) -> Box:
    """A wall for ``platform`` (``world.terrain.boxes``): its face ``reach_share`` of the arm's reach ahead.

    The reach is horizontal, from the shoulder to the fingertip at :func:`default_height`.
    """
    model = model or RobotModel(platform)
    q = platform.home_pose()
    base = (0.0, 0.0, platform.home_base_height)
    shoulder = model.frame_pose("LSP", q, base)[1]
    wrist = model.frame_pose("left_hand", q, base)[1]
    reach = float(np.linalg.norm(shoulder - wrist)) + hand_length(platform, "left")
    drop = shoulder[2] - default_height(platform, model)
    face = math.sqrt(max(reach * reach - drop * drop, 0.0)) * reach_share
    return Box(x=round(face + 0.1, 3), y=0.0, length=0.2, width=1.2, height=round(1.5 * float(shoulder[2]), 3))


def hand_mass(model: RobotModel, link: str) -> float:
    """Mass below a wrist F/T sensor: the hand link and the joints (fingers) it carries [kg]."""
    pm = model.model
    body = model.frame_id(link)
    attach = pm.frames[pm.frames[body].parentFrame]
    mass = attach.inertia.mass if attach.type == pin.FrameType.FIXED_JOINT else 0.0
    data = pm.createData()
    pin.computeSubtreeMasses(pm, data)
    children = {f.parentJoint for f in pm.frames if f.type == pin.FrameType.JOINT and f.parentFrame == body}
    return float(mass + sum(data.mass[j] for j in children))


def pushing_offsets(dip: DoubleInvertedPendulum, platform: Platform, lean: float, trunk: float) -> np.ndarray:
    """Stance offsets (:data:`~conductor_algorithms.stance_ik.COMPONENTS`) of the posture ``lean``, ``trunk`` [rad].

    The hips sit ``l1`` from the ankles along the leaned line; the pelvis is
    pitched by ``trunk`` about its origin above them.
    """
    legs = platform.legs
    hip = np.array([dip.l1 * math.sin(lean), 0.0, legs.ankle_z + dip.l1 * math.cos(lean)])
    pelvis = hip + np.array([math.sin(trunk), 0.0, math.cos(trunk)]) * legs.hip_z
    out = np.zeros(len(COMPONENTS))
    out[COMPONENTS.index("dx")] = pelvis[0]
    out[COMPONENTS.index("dz")] = pelvis[2] - platform.home_base_height
    out[COMPONENTS.index("pitch")] = trunk
    return out


def minimum_jerk(s: float) -> float:
    """The minimum-jerk profile ``10 s³ - 15 s⁴ + 6 s⁵`` on [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


class WallPush(Algorithm):
    """The pushing experiment (see the module docstring); writes the arm references and ``push.*``.

    Args:
        platform: the robot (needs ``lwrist``/``rwrist`` F/T sensors).
        terrain: the world's terrain, holding the wall.
        params: the experiment (a :class:`PushParams`).
        rate: control rate [Hz]; the platform's by default.
    """

    name = "wall_push"
    finite = True
    reads = ("time", "joint.*.pos", "ft.lwrist.*", "ft.rwrist.*", "imu.pelvis.q[wxyz]", "com.x", "zmp.x")

    def __init__(self, platform: Platform, terrain: Terrain, params: PushParams | None = None,
                 rate: float | None = None):
        super().__init__(platform)
        self.params = p = params or PushParams()
        self.dt = 1.0 / (rate or platform.control_rate)
        self.model = RobotModel(platform)
        self.dip = DoubleInvertedPendulum.from_model(platform, model=self.model)
        self.height = p.height if p.height is not None else default_height(platform, self.model)
        """Contact height above the soles [m]."""
        shoulder_y = float(self.model.frame_pose("LSP", platform.home_pose())[1][1])
        self.hand_y = p.hand_y if p.hand_y is not None else 0.7 * shoulder_y
        self.face = wall_face(terrain, self.height, self.hand_y)
        """x of the wall's face [m]."""
        self.arms = {side: ArmIk(platform, side, tuple(hand_length(platform, side) * HAND_AXIS), model=self.model)
                     for side, _ in HANDS}
        self.writes = {"arms": tuple(f"joint.{j}.ref" for ik in self.arms.values() for j in ik.joints),
                       "push": tuple(f"push.{v}" for v in ("phase", "force", "force_ref", "zmp_model", "shift")),
                       **{side: tuple(f"push.{side[0]}hand.{v}" for v in HAND_VALUES) for side, _ in HANDS},
                       "posture": tuple(f"push.cmd.{c}" for c in POSTURE_COMPONENTS)}
        self.hand_mass = {side: hand_mass(self.model, f"{side}_hand") for side, _ in HANDS}
        self.stance = StanceIk(platform)
        self.posture = pushing_offsets(self.dip, platform, math.radians(p.lean), math.radians(p.trunk))
        self.slope = float(self.dip.ground_slope(self.height - self.dip.ankle_height))
        """Eq. 6.6 about the ground for this contact height [m/N]."""
        self.phase = POSTURE
        self.target_force = 0.0
        """Pushing target [N] (set at start: ``force_share`` of the tipping force)."""
        self.tipping_force = 0.0
        """Force that would put the ZMP on the heels, from the posture's model CoM and Eq. 6.6 [N]."""
        self.offset = {side: 0.0 for side, _ in HANDS}
        self.force = {side: 0.0 for side, _ in HANDS}
        self.shift = 0.0
        self.zmp0 = math.nan
        """ZMP at the end of phase 0, before any push [m]."""
        self._t0 = 0.0
        self._phase_start = 0.0
        self._com_ref = math.nan
        self._q = np.array(platform.home_pose(), dtype=float)
        self._start_q = self._q.copy()
        self._final_q = self._solve_arms(self._q, self.posture, {side: 0.0 for side, _ in HANDS}, strict=True)
        pelvis, quat = self._pelvis(self.posture)
        com = self.model.com(self._final_q, pelvis, quat)
        heel = -0.5 * min(f.length for f in platform.feet)
        self.tipping_force = float((com[0] - heel) / self.slope)
        self.target_force = p.force_share * self.tipping_force

    def _pelvis(self, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Commanded pelvis position and (w, x, y, z) quaternion of the stance ``offsets``."""
        pelvis, rot = self.stance.pelvis_and_soles(offsets)[:2]
        quat = pin.Quaternion(rot)
        return pelvis, np.array([quat.w, quat.x, quat.y, quat.z])

    def _target(self, side: str, offset: float) -> np.ndarray:
        sign = 1.0 if side == "left" else -1.0
        return np.array([self.face - self.params.standoff + offset, sign * self.hand_y, self.height])

    def _solve_arms(self, q: np.ndarray, offsets: np.ndarray, hand_offsets: dict[str, float],
                    strict: bool = False, iterations: int | None = None) -> np.ndarray:
        """Both arms' joints putting the fingertips at their targets for the stance ``offsets``.

        Raises:
            ConfigError: with ``strict``, when a fingertip ends more than 2 mm off its target.
        """
        pelvis, quat = self._pelvis(offsets)
        for side, ik in self.arms.items():
            sol = ik.solve(q, self._target(side, hand_offsets[side]), axis=PUSH_AXIS, base_position=pelvis,
                           base_quat=quat, iterations=iterations)
            if strict and sol.position_error > 2e-3:
                raise ConfigError(f"script: the {side} hand cannot reach the wall at x = {self.face:.3f} m, "
                                  f"height {self.height:.3f} m (off by {sol.position_error * 1e3:.1f} mm, joints at "
                                  f"their limits: {sol.at_limit or 'none'}); move the wall or change script.height")
            q = sol.q
        return q

    def outputs(self) -> list[Variable]:
        """Phase, forces, the model's ZMP line, the posture hold and the stance offsets (``push.cmd.*``)."""
        out = [Variable("push.phase", "1", "0 posture, 1 approach, 2 push, 3 hold, 4 done"),
               Variable("push.force", "N", "pushing force of both hands, wrist F/T"),
               Variable("push.force_ref", "N", "pushing force reference"),
               Variable("push.zmp_model", "m", "ZMP Eq. 6.6 predicts for the measured force"),
               Variable("push.shift", "m", "pelvis shift holding the CoM")]
        for side, _ in HANDS:
            key = f"push.{side[0]}hand"
            out += [Variable(f"{key}.force", "N", "force along the hand, wrist F/T, hand weight removed")]
            out += [Variable(f"{key}.{a}", "m", "hand contact point target, world frame") for a in "xyz"]
            out += [Variable(f"{key}.f{a}", "N", "force of the wall on the hand, world frame") for a in "xyz"]
        out += [Variable(f"push.cmd.{c}", "m" if c.startswith("d") else "rad", "stance offset of the posture")
                for c in POSTURE_COMPONENTS]
        return out

    def start(self, state: State) -> None:
        """Begin phase 0 from the measured pose."""
        self._t0 = state["time"]
        measured = np.asarray(state.view("joint.*.pos"), dtype=float)
        self._start_q = np.where(np.isfinite(measured), measured, self._q)
        self._q = self._final_q.copy()
        self.step(state)

    def _hand_forces(self, state: State, q: np.ndarray) -> dict[str, tuple[float, np.ndarray]]:
        """Per hand: force along the hand [N] (filtered, weight removed) and the hand's rotation in the world."""
        quat = np.asarray(state.view("imu.pelvis.q[wxyz]"), dtype=float)
        alpha = 1.0 if self.params.filter <= 0.0 else 1.0 - math.exp(-self.dt / self.params.filter)
        out = {}
        for side, sensor in HANDS:
            rot = self.model.frame_pose(f"{side}_hand", q, (0.0, 0.0, 0.0), quat)[0]
            axial = state[f"ft.{sensor}.fz"] + self.hand_mass[side] * self.dip.gravity * rot[2, 2]
            self.force[side] += alpha * (axial - self.force[side])
            out[side] = (self.force[side], rot)
        return out

    def _advance(self, t: float, state: State) -> float:
        """Move through the phases; returns the force reference [N]."""
        p = self.params
        elapsed = t - self._phase_start
        if self.phase == POSTURE and t >= p.posture_time + p.settle_time:
            self._com_ref, self.zmp0 = state["com.x"], state["zmp.x"]
            self._enter(APPROACH, t)
        elif self.phase == APPROACH and all(f > p.contact_force for f in self.force.values()):
            self._enter(PUSH, t)
        elif self.phase == PUSH and elapsed >= p.ramp_time:
            self._enter(HOLD, t)
        elif self.phase == HOLD and elapsed >= p.hold_time:
            self._enter(DONE, t)
        start = 2.0 * p.contact_force
        if self.phase == PUSH:
            return start + (self.target_force - start) * min(1.0, (t - self._phase_start) / p.ramp_time)
        return self.target_force if self.phase in (HOLD, DONE) else 0.0

    def _enter(self, phase: int, t: float) -> None:
        self.phase = phase
        self._phase_start = t

    def step(self, state: State) -> None:
        """Advance the phase, move the hands and the posture, write the arm references and ``push.*``."""
        p = self.params
        t = state["time"] - self._t0
        measured = np.asarray(state.view("joint.*.pos"), dtype=float)
        forces = self._hand_forces(state, np.where(np.isfinite(measured), measured, self._q))
        force_ref = self._advance(t, state)
        offsets = self.posture.copy()
        if self.phase == POSTURE:
            s = minimum_jerk(t / p.posture_time)
            offsets *= s
            q = self._start_q + s * (self._final_q - self._start_q)
        else:
            for side, _ in HANDS:
                if self.phase == APPROACH and self.force[side] <= p.contact_force:
                    self.offset[side] += p.approach_speed * self.dt
                elif self.phase in (PUSH, HOLD):
                    self.offset[side] += self.dt * p.force_gain * (0.5 * force_ref - self.force[side])
            if p.com_hold > 0.0 and math.isfinite(state["com.x"]):
                self.shift += self.dt * p.com_hold * (self._com_ref - state["com.x"])
            offsets[COMPONENTS.index("dx")] += self.shift
            q = self._solve_arms(self._q, offsets, self.offset, iterations=TICK_ITERATIONS)
        self._q = q
        self.output("arms").write(state, np.concatenate([q[ik.index] for ik in self.arms.values()]))
        total = sum(f for f, _ in forces.values())
        zmp_model = self.zmp0 - self.slope * total if self.phase > POSTURE else math.nan
        self.output("push").write(state, (self.phase, total, force_ref, zmp_model, self.shift))
        for side, (force, rot) in forces.items():
            self.output(side).write(state, np.concatenate(
                [[force], self._target(side, self.offset[side]), rot @ np.array([0.0, 0.0, force])]))
        self.output("posture").write(state, [offsets[COMPONENTS.index(c)] for c in POSTURE_COMPONENTS])

    def done(self) -> bool:
        """True once the hold is over."""
        return self.phase == DONE

    def metrics(self) -> dict[str, Any]:
        """The posture, the wall, the forces and Eq. 6.6's slope for this contact height."""
        return {"phase": self.phase, "height_m": self.height, "wall_face_m": self.face,
                "target_force_N": self.target_force, "tipping_force_N": self.tipping_force,
                "model_slope_m_per_N": -self.slope, "zmp_before_push_m": self.zmp0,
                "posture_hold_shift_m": self.shift}
