"""The spring-damper inverted pendulum a standing robot is, derived from its model and servo gains.

Thesis §5.6 models a standing humanoid as an inverted pendulum on a spring and damper at
the ankle (Fig. 5.9, Eq. 5.17), whose stiffness ``K_p`` and damping ``b`` it identifies
from an impulse response (:mod:`.identification`). In a simulator the same numbers follow
from what the simulator is made of, which is what "the true model" means here:

1. The robot stands with both soles fixed (rigid contact). Its pose is the pelvis pose
   ``p``; the legs follow it by the analytic IK (Eq. 3.42–3.50), the other joints are held.
2. Every leg joint is a spring of the servo's stiffness ``k_j`` around its reference
   (and a damper ``d_j``, the servo's derivative gain plus its motor damping), the
   references those of the home pose, so the potential is
   ``V(p) = Σ ½ k_j (q_j(p) − q_j(p₀))² + m g z_com(p)``.
3. Its Hessian ``K = ∂²V/∂p²`` (central differences of the exact IK, so the load terms of
   the bent legs are in it), the mass matrix ``M = Jᵀ M_q J`` (pinocchio's CRBA, the
   servos' armature on the diagonal, ``J = ∂q/∂p``) and the damping ``B = Jᵀ diag(d) J``
   give the sway mode per plane: the lowest mode of ``(K, M)`` in (x, z, pitch) for the
   sagittal plane, (y, z, roll) for the lateral one, ``ω_n² = φᵀKφ / φᵀMφ`` and
   ``ζ = φᵀBφ / (2 ω_n φᵀMφ)`` (the damping of the undamped mode: light damping).
4. In the thesis's terms (Eq. 5.17): ``K_p = m l² (ω_n² + g / l)`` and ``b = 2 ζ ω_n m l²``
   (Eq. 5.22–5.23), ``l`` the CoM height above the ankle axes.

What it leaves out: the contact's own softness (MuJoCo's soft contacts let a sole rock,
which makes the simulated robot softer than this model), the load term of the Hessian
(the static joint torques times the IK's curvature, ``−Σ τ_j ∂²q_j/∂p²``: the legs
straightening or buckling under the weight), the servos' dead band and the torque–speed
limit (large motions only). The servo stiffness, damping and armature are inputs
(algorithms never import a driver; the simulator drivers' ``actuator_gains`` give them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from conductor.model import RobotModel
from conductor.platform import Platform
from conductor_algorithms.ik import LEG_JOINTS, rpy, solve_legs
from conductor_algorithms.lipm import GRAVITY

#: Pelvis coordinates of each plane, indices into (x, y, z, roll, pitch, yaw).
PLANES = {"sagittal": (0, 2, 4), "lateral": (1, 2, 3)}
#: Step of the finite differences [m or rad].
STEP = 1e-4
#: Step of the second differences of the CoM height [m or rad].
STEP2 = 1e-3


@dataclass(frozen=True)
class SwayMode:
    """The sway of one plane as a spring-damper inverted pendulum (module docstring).

    Attributes:
        plane: ``sagittal`` or ``lateral``.
        omega_n: natural frequency [rad/s].
        zeta: damping ratio.
        mass: total mass ``m_t`` [kg].
        length: CoM height above the ankle axes ``l`` [m] (the soles plus the ankle height).
        com_per_pelvis: CoM displacement per pelvis displacement along the plane's horizontal
            axis with the soles fixed (the legs' mass moves less than the pelvis).
    """

    plane: str
    omega_n: float
    zeta: float
    mass: float
    length: float
    com_per_pelvis: float

    @property
    def stiffness(self) -> float:
        """``K_p = m l² (ω_n² + g / l)`` [N·m/rad] (Eq. 5.22)."""
        return self.mass * self.length**2 * (self.omega_n**2 + GRAVITY / self.length)

    @property
    def damping(self) -> float:
        """``b = 2 ζ ω_n m l²`` [N·m·s/rad] (Eq. 5.23; the thesis prints ``2 ζ ω_n + m l²``)."""
        return 2.0 * self.zeta * self.omega_n * self.mass * self.length**2


class StandingRobot:
    """A robot standing in its home pose with the soles fixed where they are.

    Args:
        platform: the robot.
    """

    def __init__(self, platform: Platform):
        self.platform = platform
        self.model = RobotModel(platform)
        self.q0 = np.array(platform.home_pose(), dtype=float)
        self.base0 = np.array([0.0, 0.0, platform.home_base_height])
        self.legs = np.array([platform.joint_names.index(j) for j in LEG_JOINTS])
        self.soles = [self.model.foot_pose(side, self.q0, self.base0) for side in ("left", "right")]
        self.mass = self.model.total_mass

    def joints(self, pose: np.ndarray) -> np.ndarray:
        """All joint positions [rad] with the pelvis at ``pose`` (x, y, z, roll, pitch, yaw) and the soles fixed."""
        rot = rpy(*(np.array([a]) for a in pose[3:]))
        (lr, lp), (rr, rp) = self.soles
        q = self.q0.copy()
        q[self.legs] = solve_legs(self.platform.legs, pose[None, :3], rot, lp[None], lr[None], rp[None], rr[None])[0]
        return q

    def com(self, pose: np.ndarray) -> np.ndarray:
        """Whole-body CoM [m] with the pelvis at ``pose``."""
        quat = pin.Quaternion(rpy(*(np.array([a]) for a in pose[3:]))[0])
        return self.model.com(self.joints(pose), pose[:3], (quat.w, quat.x, quat.y, quat.z))

    def home(self) -> np.ndarray:
        """The home pelvis pose (x, y, z, roll, pitch, yaw)."""
        return np.concatenate([self.base0, np.zeros(3)])

    def length(self) -> float:
        """CoM height above the ankle axes ``l`` [m] in the home pose."""
        ankle = 0.5 * (self.soles[0][1][2] + self.soles[1][1][2]) + self.platform.legs.ankle_z
        return float(self.com(self.home())[2] - ankle)

    def com_per_pelvis(self, axis: int) -> float:
        """CoM displacement per pelvis displacement along ``axis`` (0: x, 1: y), the soles fixed."""
        p0, dp = self.home(), np.zeros(6)
        dp[axis] = STEP
        return float((self.com(p0 + dp)[axis] - self.com(p0 - dp)[axis]) / (2 * STEP))

    def leg_jacobian(self) -> np.ndarray:
        """``∂q/∂p`` at the home pose, (n joints, 6): how every joint moves with the pelvis pose."""
        p0 = self.home()
        cols = []
        for i in range(6):
            dp = np.zeros(6)
            dp[i] = STEP
            cols.append((self.joints(p0 + dp) - self.joints(p0 - dp)) / (2 * STEP))
        return np.stack(cols, axis=1)

    def com_height_hessian(self) -> np.ndarray:
        """``∂²z_com/∂p²`` at the home pose (6, 6) [1/m, 1 or m]."""
        p0, h = self.home(), STEP2
        out = np.zeros((6, 6))
        eye = np.eye(6) * h
        for i in range(6):
            for j in range(i, 6):
                out[i, j] = out[j, i] = (self.com(p0 + eye[i] + eye[j])[2] - self.com(p0 + eye[i] - eye[j])[2]
                                         - self.com(p0 - eye[i] + eye[j])[2]
                                         + self.com(p0 - eye[i] - eye[j])[2]) / (4 * h * h)
        return out

    def mass_matrix(self, armature: np.ndarray) -> np.ndarray:
        """``M = Gᵀ M_q G`` in pelvis coordinates (6, 6): pinocchio's CRBA, ``armature`` [kg·m²]
        (platform joint order) on the joints' diagonal, ``G = [I; ∂q/∂p]`` (the free flyer's
        twist is the pelvis rate at the home pose, its frame the world's)."""
        model, data = self.model.model, self.model.data
        full = pin.crba(model, data, self.model.configuration(self.q0, self.base0))
        full = np.triu(full) + np.triu(full, 1).T
        cols = self.model._v_columns
        m_q = full[np.ix_(cols, cols)]
        m_q[6:, 6:] += np.diag(armature)
        g = np.vstack([np.eye(6), self.leg_jacobian()])
        return g.T @ m_q @ g


def sway_mode(robot: StandingRobot, plane: str, kp: np.ndarray, kd: np.ndarray, armature: np.ndarray) -> SwayMode:
    """The lowest mode of ``plane`` (module docstring).

    Args:
        robot: the standing robot.
        plane: ``sagittal`` or ``lateral``.
        kp: joint stiffness [N·m/rad], platform joint order.
        kd: joint damping [N·m·s/rad] (controller and motor), platform joint order.
        armature: reflected actuator inertia [kg·m²], platform joint order.
    """
    if plane not in PLANES:
        raise ValueError(f"plane: expected one of {sorted(PLANES)}, got {plane!r}")
    jac = robot.leg_jacobian()
    stiff = jac.T @ np.diag(kp) @ jac + robot.mass * GRAVITY * robot.com_height_hessian()
    damp = jac.T @ np.diag(kd) @ jac
    mass = robot.mass_matrix(armature)
    idx = np.array(PLANES[plane])
    k, b, m = (a[np.ix_(idx, idx)] for a in (stiff, damp, mass))
    values, vectors = np.linalg.eig(np.linalg.solve(m, k))
    lowest = int(np.argmin(values.real))
    phi = vectors[:, lowest].real
    omega = math.sqrt(float(phi @ k @ phi) / float(phi @ m @ phi))
    zeta = float(phi @ b @ phi) / (2.0 * omega * float(phi @ m @ phi))
    return SwayMode(plane, omega, zeta, robot.mass, robot.length(), robot.com_per_pelvis(int(idx[0])))
