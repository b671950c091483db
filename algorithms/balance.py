"""Walking stabilizer: the plan's leg IK re-solved every tick with feedback corrections (thesis ch. 5).

A position-controlled robot that plays a plan open loop keeps its joints near
the plan, not its body: the joints give under load, double support loads the
wrong foot, the pelvis tilts and the swing foot lands off its foothold, and the
measured ZMP runs to the sole edges. Every tick this algorithm takes the plan's
CoM and foot targets (``plan.*``), corrects them from the measurements (CoM from
the estimator, ankle F/T, IMU) and solves the legs again with the analytic IK
(Eq. 3.42–3.50):

1. **Desired ZMP** (the ZMP displacement control of section 5.2, in capture-point
   form): from the LIPM (Eq. 3.15) the CoM's divergent component is
   ``ξ = c + ċ/ω``, ``ω = sqrt(g / z_c)``; ``p_d = p_ref + k_ξ (ξ - ξ_ref)`` with
   ``k_ξ > 1`` steers the measured CoM back to its plan.
2. **Ankle moment compliance** (section 5.4, Eq. 5.11 with ``x = θ`` for the ankle
   pitch and roll, no virtual mass): ``b θ̇ + k θ = M_meas - M_d``. For a foot in
   contact ``M_d`` puts its center of pressure (Eq. 3.7) at the sole center moved
   by ``p_d - p_ref`` (the thesis' ``M_ref = 0`` when the ZMP is as planned), kept
   inside the sole; ``θ`` tilts the sole target. A foot in the air returns to flat.
3. **Double-support force compliance** (section 5.5, Eq. 5.11–5.13): the reference
   ZMP splits the weight between the feet; the difference between the measured
   and reference split drives the feet's relative height (``b ż + k z = ΔF_meas -
   ΔF_ref``), so the load moves from the rear foot to the front one as planned.
4. **CoM shift** (after section 5.1, where the pelvis moves to counterbalance): a
   proportional loop on the low-passed CoM error, ``Δc = k_c (c_ref - c̄)``, leans
   the pelvis into the joints' give.
5. **Swing-foot placement**: the swing sole target moves against the error the
   measured pelvis pose (estimated position, IMU orientation) has against the
   commanded one, so the foot lands on its planned foothold in the world.

Each loop is off when its gain is zero. The algorithm overwrites the twelve leg
references the walking planner wrote in the same tick, so it comes after it.

Controllers that run before it adjust its references by name, never its output:
``com_inputs`` name variable pairs ``<prefix>.x/y`` [m] added to the planned CoM
(the LQI balance of §5.1 writes ``lqi.com.x/y``), ``torso_inputs`` pairs
``<prefix>.roll/pitch`` [rad] added to the planned pelvis orientation (the
upper-body compensator of §5.3 writes ``ub.torso.roll/pitch``), ``pelvis_inputs``
triples ``<prefix>.x/y/z`` [m] added to the pelvis position only (a plan adjusted for
the legs' mass, §5.2, writes ``plan.pelvis_shift.x/y/z``: its ``plan.com`` is the whole
body's CoM, not the pelvis plus the home pose's CoM offset). Every loop above then
works on the adjusted reference, so none of them undoes the adjustment.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from conductor.algorithm import Algorithm
from conductor.platform import Platform
from conductor.state import State, Variable
from conductor_algorithms.estimator import quat_to_matrix
from conductor_algorithms.footsteps import wrap_angle
from conductor_algorithms.ik import LEG_JOINTS, UnreachableError, rot_x, rot_y, rot_z, rpy, solve_legs
from conductor_algorithms.lipm import GRAVITY
from conductor_algorithms.ranges import check_ranges
from conductor_algorithms.zmp import foot_zmp

#: (plan and F/T name, foot side) of the two feet.
FEET = (("lfoot", "left"), ("rfoot", "right"))


@dataclass
class BalanceParams:
    """Gains of the stabilizer; a zero gain turns its loop off.

    Attributes:
        dcm_gain: ``k_ξ`` of the desired ZMP (> 1 for the CoM error to decay; 0: ``p_d = p_ref``).
        velocity_cutoff: cut-off of the low-pass on the measured CoM velocity [Hz].
        ankle_gain: ankle compliance ``1 / b`` per unit weight: sole tilt rate per metre of
            center-of-pressure error at full weight [rad/(m·s)].
        ankle_return: time constant ``b / k`` returning a sole's tilt to zero in contact [s].
        swing_return: time constant returning tilts and heights to zero in the air [s].
        max_tilt: largest sole tilt [rad].
        cop_margin: share of the half sole kept free of the desired center of pressure.
        force_gain: force compliance ``1 / b``: height rate, in leg lengths per second, per
            weight of load-split error [1/s].
        force_return: time constant ``b / k`` returning the height difference to zero [s].
        max_lift: largest height difference of the sole targets [m].
        com_gain: ``k_c`` of the CoM shift.
        com_filter: time constant of the low-pass on the CoM error [s].
        max_shift: largest CoM shift [m].
        placement: share of the pelvis pose error the swing-foot target takes back.
        placement_time: time constant of the swing-foot correction [s].
        contact_fraction: a foot is in contact above this share of the weight.
    """

    dcm_gain: float = field(default=2.0, metadata={"min": 0.0, "max": 20.0})
    velocity_cutoff: float = field(default=15.0, metadata={"min": 0.1, "max": 1000.0})
    ankle_gain: float = field(default=5.0, metadata={"min": 0.0, "max": 1e4})
    ankle_return: float = field(default=0.3, metadata={"min": 0.001, "max": 100.0})
    swing_return: float = field(default=0.05, metadata={"min": 0.001, "max": 100.0})
    max_tilt: float = field(default=0.1, metadata={"min": 0.0, "max": 1.0})
    cop_margin: float = field(default=0.4, metadata={"min": 0.0, "max": 0.95})
    force_gain: float = field(default=0.2, metadata={"min": 0.0, "max": 100.0})
    force_return: float = field(default=0.5, metadata={"min": 0.001, "max": 100.0})
    max_lift: float = field(default=0.05, metadata={"min": 0.0, "max": 1.0})
    com_gain: float = field(default=1.0, metadata={"min": 0.0, "max": 10.0})
    com_filter: float = field(default=0.03, metadata={"min": 0.001, "max": 100.0})
    max_shift: float = field(default=0.03, metadata={"min": 0.0, "max": 1.0})
    placement: float = field(default=1.0, metadata={"min": 0.0, "max": 2.0})
    placement_time: float = field(default=0.1, metadata={"min": 0.001, "max": 100.0})
    contact_fraction: float = field(default=0.1, metadata={"min": 0.0, "max": 1.0})

    def __post_init__(self) -> None:
        check_ranges(self)


def rotate_to_foot(vector: np.ndarray, yaw: float) -> np.ndarray:
    """A world-frame horizontal vector in the frame of a foot with heading ``yaw``."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([c * vector[0] + s * vector[1], -s * vector[0] + c * vector[1]])


def left_share(left: np.ndarray, right: np.ndarray, zmp: np.ndarray) -> float:
    """Share of the weight on the left foot when the ZMP is ``zmp`` (Eq. 5.12–5.13): its
    position along the segment from the right sole center to the left one, in [0, 1]."""
    axis = left - right
    return float(np.clip((zmp - right) @ axis / max(float(axis @ axis), 1e-12), 0.0, 1.0))


class Balance(Algorithm):
    """Feedback-IK walking stabilizer (Eq. 3.15, 3.42–3.50, 5.11–5.13; see the module docstring).

    Args:
        platform: the robot.
        com_height: ``z_c`` of the walk's plan [m].
        com_offset: CoM in the pelvis frame in the home pose [m], as given to the planner.
        torso: planned pelvis roll and pitch [rad].
        params: gains.
        rate: control rate [Hz]; the platform's by default.
        com_inputs: prefixes of ``<prefix>.x/y`` CoM adjustments [m] to add to the plan's CoM.
        torso_inputs: prefixes of ``<prefix>.roll/pitch`` adjustments [rad] to add to ``torso``.
        pelvis_inputs: prefixes of ``<prefix>.x/y/z`` pelvis shifts [m] to add to the pelvis placement.
    """

    name = "balance"
    reads = ("time", "com.x", "com.y", "est.base.*", "plan.*", "ft.lfoot.*", "ft.rfoot.*", "imu.pelvis.*")
    writes = {"legs": tuple(f"joint.{j}.ref" for j in LEG_JOINTS), "bal": "bal.*"}

    def __init__(self, platform: Platform, com_height: float, com_offset: tuple[float, float, float],
                 torso: tuple[float, float] = (0.0, 0.0), params: BalanceParams | None = None,
                 rate: float | None = None, com_inputs: Sequence[str] = (), torso_inputs: Sequence[str] = (),
                 pelvis_inputs: Sequence[str] = ()):
        super().__init__(platform)
        self.com_inputs = [(f"{p}.x", f"{p}.y") for p in com_inputs]
        self.torso_inputs = [(f"{p}.roll", f"{p}.pitch") for p in torso_inputs]
        self.pelvis_inputs = [tuple(f"{p}.{a}" for a in "xyz") for p in pelvis_inputs]
        inputs = self.com_inputs + self.torso_inputs + self.pelvis_inputs
        self.reads = (*type(self).reads, *(n for names in inputs for n in names))
        self.params = params or BalanceParams()
        self.dt = 1.0 / (rate or platform.control_rate)
        self.omega = math.sqrt(GRAVITY / com_height)
        self.com_offset = np.asarray(com_offset, dtype=float)
        self.torso = np.asarray(torso, dtype=float)
        self.weight = platform.mass * GRAVITY
        self.threshold = self.params.contact_fraction * self.weight
        self.leg = platform.legs.thigh + platform.legs.shin
        feet = [platform.foot(side) for _, side in FEET]
        self.half_sole = [(1.0 - self.params.cop_margin) * 0.5 * np.array([f.length, f.width]) for f in feet]
        self.ft_height = [f.ft_height for f in feet]
        self.tilts = np.zeros((2, 2))
        """Tilts (pitch, roll) of the left and right sole targets [rad]."""
        self.lift = 0.0
        """Height of the left sole target above the right one, half each way [m]."""
        self.shift = np.zeros(2)
        """CoM shift (x, y) [m]."""
        self.placement = np.zeros((2, 2))
        """Horizontal corrections of the left and right sole targets [m]."""
        self.unreachable = 0
        """Ticks whose corrected targets were out of reach (the planner's references were kept)."""
        self._com_error = np.zeros(2)
        self._previous: tuple[np.ndarray, np.ndarray] | None = None
        self._velocity = np.zeros(2)
        self._alpha = 1.0 - math.exp(-2.0 * math.pi * self.params.velocity_cutoff * self.dt)
        self._unyaw: np.ndarray | None = None

    def outputs(self) -> list[Variable]:
        """``bal.zmp.x/y`` (desired ZMP), sole tilts, ``bal.lift``, CoM shift and foot corrections."""
        out = [Variable(f"bal.zmp.{a}", "m", "desired ZMP of the stabilizer, world frame") for a in "xy"]
        for key, _ in FEET:
            out += [Variable(f"bal.{key}.{j}", "rad", "sole tilt of the ankle compliance") for j in ("pitch", "roll")]
            out += [Variable(f"bal.{key}.d{a}", "m", "swing-foot placement correction") for a in "xy"]
        out.append(Variable("bal.lift", "m", "left sole target above the right one"))
        out += [Variable(f"bal.shift.{a}", "m", "CoM shift") for a in "xy"]
        return out

    def _dcm_error(self, com: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """``ξ - ξ_ref`` from the measured and planned CoM and their velocities."""
        if self._previous is None:
            self._previous = (com, ref)
            return np.zeros(2)
        last_com, last_ref = self._previous
        self._velocity += self._alpha * ((com - last_com) / self.dt - self._velocity)
        self._previous = (com, ref)
        return (com - ref) + (self._velocity - (ref - last_ref) / self.dt) / self.omega

    def _loaded(self, state: State) -> np.ndarray:
        return np.array([state.view(f"ft.{key}.*")[2] > self.threshold for key, _ in FEET])

    def _update_ankles(self, state: State, zmp_shift: np.ndarray) -> None:
        """Ankle moment compliance (Eq. 5.11) towards the desired center of pressure of each sole."""
        p = self.params
        for i, (key, _) in enumerate(FEET):
            wrench, tilt = state.view(f"ft.{key}.*"), self.tilts[i]
            if wrench[2] > self.threshold and np.all(np.isfinite(wrench)) and p.ankle_gain > 0.0:
                target = np.clip(rotate_to_foot(zmp_shift, state[f"plan.{key}.yaw"]),
                                 -self.half_sole[i], self.half_sole[i])
                error = foot_zmp(wrench, self.ft_height[i]) - target
                # toe up when the pressure is ahead of its target; raise the side it leans to
                rate = p.ankle_gain * wrench[2] / self.weight * np.array([-error[0], error[1]])
                tilt += self.dt * (rate - tilt / p.ankle_return)
            else:
                tilt -= self.dt * tilt / p.swing_return
            np.clip(tilt, -p.max_tilt, p.max_tilt, out=tilt)

    def _update_forces(self, state: State) -> None:
        """Double-support force compliance (Eq. 5.11–5.13) on the feet's height difference."""
        p = self.params
        fz = np.array([state.view(f"ft.{key}.*")[2] for key, _ in FEET])
        if p.force_gain > 0.0 and np.all(fz > self.threshold):
            share = left_share(np.array([state["plan.lfoot.x"], state["plan.lfoot.y"]]),
                               np.array([state["plan.rfoot.x"], state["plan.rfoot.y"]]),
                               np.array([state["plan.zmp.x"], state["plan.zmp.y"]]))
            error = ((fz[0] - fz[1]) - (2.0 * share - 1.0) * fz.sum()) / self.weight  # measured - reference
            self.lift += self.dt * (p.force_gain * self.leg * error - self.lift / p.force_return)
        else:
            self.lift -= self.dt * self.lift / p.swing_return
        self.lift = float(np.clip(self.lift, -p.max_lift, p.max_lift))

    def _update_shift(self, com: np.ndarray, ref: np.ndarray) -> None:
        """CoM shift ``Δc = k_c (c_ref - c̄)``."""
        p = self.params
        self._com_error += self.dt / p.com_filter * ((ref - com) - self._com_error)
        self.shift = np.clip(p.com_gain * self._com_error, -p.max_shift, p.max_shift)

    def _update_placement(self, state: State, pelvis: np.ndarray, pelvis_rot: np.ndarray) -> None:
        """Swing-foot placement against the pelvis pose error.

        With the leg ``r`` as commanded, the sole lands off by ``(b + R r) - (b* + R* r)``:
        the measured pelvis (estimated position ``b``, IMU orientation ``R`` in the
        estimator's world frame) against the commanded one (``b*``, ``R*``).
        """
        p = self.params
        imu = quat_to_matrix(np.asarray(state.view("imu.pelvis.q[wxyz]"), dtype=float))
        if self._unyaw is None:
            self._unyaw = rot_z(np.array([-math.atan2(imu[1, 0], imu[0, 0])]))[0]
        measured = self._unyaw @ imu
        base = np.array([state["est.base.x"], state["est.base.y"], state["est.base.z"]])
        for i, ((key, _), loaded) in enumerate(zip(FEET, self._loaded(state))):
            leg = pelvis_rot.T @ (np.array([state[f"plan.{key}.{a}"] for a in "xyz"]) - pelvis)
            error = (base + measured @ leg) - (pelvis + pelvis_rot @ leg)
            goal = np.zeros(2) if loaded or not np.all(np.isfinite(error)) else -p.placement * error[:2]
            self.placement[i] += self.dt / p.placement_time * (goal - self.placement[i])

    def step(self, state: State) -> None:
        """Correct this tick's plan from the measurements and write the leg references."""
        p = self.params
        com = np.array([state["com.x"], state["com.y"]])
        plan_com = np.array([state["plan.com.x"], state["plan.com.y"], state["plan.com.z"]])
        for x, y in self.com_inputs:
            plan_com[:2] += state[x], state[y]
        torso = self.torso.copy()
        for roll, pitch in self.torso_inputs:
            torso += state[roll], state[pitch]
        zmp_ref = np.array([state["plan.zmp.x"], state["plan.zmp.y"]])
        measured = bool(np.all(np.isfinite(com)))
        zmp_shift = p.dcm_gain * self._dcm_error(com, plan_com[:2]) if measured else np.zeros(2)
        self._update_ankles(state, zmp_shift)
        self._update_forces(state)
        if measured and p.com_gain > 0.0:
            self._update_shift(com, plan_com[:2])

        lyaw, ryaw = state["plan.lfoot.yaw"], state["plan.rfoot.yaw"]
        heading = lyaw + float(wrap_angle(ryaw - lyaw)) / 2.0
        pelvis_rot = rpy(np.array([torso[0]]), np.array([torso[1]]), np.array([heading]))
        target = plan_com.copy()
        target[:2] += self.shift
        for names in self.pelvis_inputs:
            target += [state[n] for n in names]
        pelvis = target[None] - pelvis_rot @ self.com_offset
        if p.placement > 0.0:
            self._update_placement(state, pelvis[0], pelvis_rot[0])
        feet = []
        for i, (key, _) in enumerate(FEET):
            pitch, roll = self.tilts[i]
            rot = rot_z(np.array([state[f"plan.{key}.yaw"]])) @ rot_y(np.array([pitch])) @ rot_x(np.array([roll]))
            position = np.array([[state[f"plan.{key}.{a}"] for a in "xyz"]])
            position[0, 2] += (0.5 if i == 0 else -0.5) * self.lift
            position[0, :2] += self.placement[i]
            feet += [position, rot]
        try:
            self.output("legs").write(state, solve_legs(self.platform.legs, pelvis, pelvis_rot, *feet)[0])
        except UnreachableError:
            self.unreachable += 1  # the planner's references of this tick stand
        state["bal.zmp.x"], state["bal.zmp.y"] = zmp_ref + zmp_shift
        for i, (key, _) in enumerate(FEET):
            state[f"bal.{key}.pitch"], state[f"bal.{key}.roll"] = self.tilts[i]
            state[f"bal.{key}.dx"], state[f"bal.{key}.dy"] = self.placement[i]
        state["bal.lift"] = self.lift
        state["bal.shift.x"], state["bal.shift.y"] = self.shift

    def metrics(self) -> dict[str, Any]:
        """Ticks whose corrected targets were out of reach."""
        return {"unreachable_ticks": self.unreachable}
