"""The multibody ZMP: where the whole body's motion puts the zero-moment point (Newton–Euler).

For a robot of mass ``m`` with CoM ``c``, linear momentum ``P`` and angular momentum ``L``
about the CoM, the ground must supply ``f = Ṗ + m g ẑ`` and, about the CoM, ``L̇``. On a
horizontal plane at height ``z0`` the point where that wrench has no horizontal moment is

    p_x = c_x − ((c_z − z0) f_x + L̇_y) / f_z,    p_y = c_y − ((c_z − z0) f_y − L̇_x) / f_z.

:func:`zmp_from_momentum` applies it to sampled momenta (rates by central differences);
:func:`planned_multibody_zmp` to a walk plan's joint trajectory through the platform's
pinocchio model (the legs as planned, the other joints at home, the pelvis as planned): the
ZMP the plan really asks for, where the cart-table model (Eq. 3.16–3.17) ignores the legs'
own mass and the angular momentum (thesis §5.2).

The plan's evaluation is vectorized over the samples (the §5.2 adjustment evaluates it
inside the planner): forward kinematics joint by joint down pinocchio's tree, each step
one batch of rotations over all samples, then each body's velocity and angular velocity
by central differences of its centre of mass and orientation. A per-sample loop of
``pinocchio.computeCentroidalMomentum`` (``tests/multibody_reference.py``) agrees to
0.01 mm and takes 10–20 times longer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from conductor.model import RobotModel
from conductor.platform import Platform
from conductor_algorithms.ik import rpy
from conductor_algorithms.walk_plan import LEFT, RIGHT, WalkPlan

#: Gravity [m/s²].
GRAVITY = 9.81


def zmp_from_momentum(t: np.ndarray, com: np.ndarray, momentum: np.ndarray, angular: np.ndarray, mass: float,
                      plane: np.ndarray) -> np.ndarray:
    """ZMP (x, y) per sample [m] from times ``t`` (N,) [s], CoM (N, 3) [m], linear momentum (N, 3)
    [kg·m/s], angular momentum about the CoM (N, 3) [kg·m²/s], ``mass`` [kg] and the ground plane's
    height per sample (N,) [m]; NaN where the plane is NaN or the ground would have to pull."""
    force = np.gradient(momentum, t, axis=0) + np.array([0.0, 0.0, mass * GRAVITY])
    torque = np.gradient(angular, t, axis=0)
    height = com[:, 2] - plane
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.column_stack([com[:, 0] - (height * force[:, 0] + torque[:, 1]) / force[:, 2],
                               com[:, 1] - (height * force[:, 1] - torque[:, 0]) / force[:, 2]])
    out[~(force[:, 2] > 0.0)] = np.nan
    return out


#: Revolute joint kinds pinocchio builds from the URDF: the columns of ``F R(q)`` from those of ``F``
#: (``F`` a batch of frames, ``c, s`` the cosine and sine of q), so a joint step costs no batched matmul.
_REVOLUTE = {
    "JointModelRX": lambda f, c, s: (f[..., 0], c * f[..., 1] + s * f[..., 2], c * f[..., 2] - s * f[..., 1]),
    "JointModelRY": lambda f, c, s: (c * f[..., 0] - s * f[..., 2], f[..., 1], s * f[..., 0] + c * f[..., 2]),
    "JointModelRZ": lambda f, c, s: (c * f[..., 0] + s * f[..., 1], c * f[..., 1] - s * f[..., 0], f[..., 2]),
}
#: The column of a joint's frame its axis is (a rotation about it leaves that column as it was).
_AXIS = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}


def _apply(rot: np.ndarray, m: np.ndarray) -> np.ndarray:
    """``rot @ m`` for a batch ``rot`` (N, 3, 3) and one ``m`` (3, 3) or (3,), as one matrix product."""
    n = len(rot)
    return (rot.reshape(3 * n, 3) @ m).reshape((n, 3, 3) if m.ndim == 2 else (n, 3))


class MovingBodies:
    """The bodies of a platform that move relative to the pelvis when only ``moving`` joints move.

    Every joint not in ``moving`` is held at its home angle, so its body is rigid with the
    nearest moving joint up the tree (or the pelvis), and its inertia is merged into that body:
    the whole upper body is one body with the pelvis when only the legs move.

    Attributes:
        model: the platform's model.
        joints: pinocchio joint index of each moving joint, parents first.
        parents: body index each moving joint hangs from (0: the pelvis, k: ``joints[k - 1]``).
        placements: the moving joint's frame at zero angle in its parent body's frame.
        kinds: each moving joint's pinocchio kind (a key of the revolute table).
        inertias: per body (pelvis first), the merged ``pinocchio.Inertia`` in its frame.
    """

    def __init__(self, model: RobotModel, moving: tuple[str, ...]):
        pm = model.model
        platform = model.platform
        data = pm.createData()
        pin.forwardKinematics(pm, data, model.configuration(platform.home_pose()))
        owner = {1: 0}  # pinocchio joint -> body index
        self.model, self.joints, self.parents, self.placements, self.kinds = model, [], [], [], []
        for i in range(2, pm.njoints):
            name, parent = pm.names[i], pm.parents[i]
            if name not in moving:
                owner[i] = owner[parent]
                continue
            kind = pm.joints[i].shortname()
            if kind not in _REVOLUTE:
                raise ValueError(f"platform {platform.name}: joint {name} is a {kind}, not a revolute "
                                 "joint about x, y or z")
            base = 1 if owner[parent] == 0 else self.joints[owner[parent] - 1]
            self.joints.append(i)
            self.parents.append(owner[parent])
            self.placements.append(data.oMi[base].inverse() * data.oMi[parent] * pm.jointPlacements[i])
            self.kinds.append(kind)
            owner[i] = len(self.joints)
        frames = [data.oMi[1], *(data.oMi[i] for i in self.joints)]
        self.inertias = [pin.Inertia.Zero() for _ in frames]
        for i, body in owner.items():
            self.inertias[body] += (frames[body].inverse() * data.oMi[i]).act(pm.inertias[i])
        self.columns = [model.joint_names.index(pm.names[i]) for i in self.joints]

    def motion(self, t: np.ndarray, q: np.ndarray, base_position: np.ndarray,
               base_rotation: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each body's frame and angular velocity over N samples at times ``t`` (N,) [s]:
        orientations (N, B, 3, 3), origins (N, B, 3) [m] and angular velocities (N, B, 3)
        [rad/s], from joint positions ``q`` (N, J) in platform order and the pelvis poses
        (N, 3), (N, 3, 3). Rates by central differences: the pelvis's ``Ṙ Rᵀ`` and each
        joint's ``q̇`` along its axis, added down the tree."""
        base_rotation = np.asarray(base_rotation, dtype=float)
        rot, pos, omega = [base_rotation], [np.asarray(base_position, dtype=float)], [_vee(
            np.gradient(base_rotation, t, axis=0) @ np.swapaxes(base_rotation, -1, -2))]
        rates = np.gradient(q[:, self.columns], t, axis=0)
        for k, (parent, placement, kind) in enumerate(zip(self.parents, self.placements, self.kinds)):
            frame = _apply(rot[parent], placement.rotation)
            angle = q[:, self.columns[k], None]
            rot.append(np.stack(_REVOLUTE[kind](frame, np.cos(angle), np.sin(angle)), axis=-1))
            pos.append(pos[parent] + _apply(rot[parent], placement.translation))
            omega.append(omega[parent] + frame[..., _AXIS[kind]] * rates[:, k, None])
        return np.stack(rot, axis=1), np.stack(pos, axis=1), np.stack(omega, axis=1)


def _vee(skew: np.ndarray) -> np.ndarray:
    """The vector of the skew-symmetric part of each matrix of a batch (..., 3, 3)."""
    return 0.5 * np.stack([skew[..., 2, 1] - skew[..., 1, 2], skew[..., 0, 2] - skew[..., 2, 0],
                           skew[..., 1, 0] - skew[..., 0, 1]], axis=-1)


@dataclass(frozen=True)
class PlanBodies:
    """A plan's bodies over its samples (:class:`MovingBodies` of its leg joints).

    Attributes:
        masses: per body [kg], (B,).
        centers: each body's centre of mass, (N, B, 3) [m].
        rotations: each body's orientation, (N, B, 3, 3).
        omega: each body's angular velocity, (N, B, 3) [rad/s].
        inertias: each body's rotational inertia about its centre in its frame, (B, 3, 3) [kg·m²].
    """

    masses: np.ndarray
    centers: np.ndarray
    rotations: np.ndarray
    omega: np.ndarray
    inertias: np.ndarray

    @property
    def com(self) -> np.ndarray:
        """The whole body's centre of mass, (N, 3) [m]."""
        return np.einsum("b,nbi->ni", self.masses, self.centers) / self.masses.sum()


def plan_bodies(plan: WalkPlan, platform: Platform) -> PlanBodies:
    """The bodies of ``plan``'s joint trajectory: the legs as planned, every other joint at home,
    the pelvis as planned."""
    bodies = MovingBodies(RobotModel(platform), plan.joint_names)
    q = np.tile(np.array(platform.home_pose()), (len(plan), 1))
    for j, name in enumerate(plan.joint_names):
        q[:, platform.joint_names.index(name)] = plan.joints[:, j]
    rot, pos, omega = bodies.motion(plan.t, q, plan.pelvis, rpy(*plan.pelvis_rpy.T))
    levers = np.array([b.lever for b in bodies.inertias])
    return PlanBodies(np.array([b.mass for b in bodies.inertias]), pos + np.einsum("nbij,bj->nbi", rot, levers),
                      rot, omega, np.array([b.inertia for b in bodies.inertias]))


def planned_multibody_zmp(plan: WalkPlan, platform: Platform) -> np.ndarray:
    """The multibody ZMP of ``plan``'s joint trajectory (:func:`plan_bodies`), per sample (x, y) [m],
    on the plane of the support sole (in double support, midway between the two soles' heights)."""
    b = plan_bodies(plan, platform)
    com = b.com
    velocity = np.gradient(b.centers, plan.t, axis=0)
    body_omega = np.einsum("nbji,nbj->nbi", b.rotations, b.omega)  # Rᵀ ω
    spin = np.einsum("nbij,nbj->ni", b.rotations, np.einsum("bjk,nbk->nbj", b.inertias, body_omega))  # Σ R I Rᵀ ω
    momentum = np.einsum("b,nbi->ni", b.masses, velocity)
    angular = np.einsum("b,nbi->ni", b.masses, np.cross(b.centers - com[:, None], velocity)) + spin
    plane = np.where(plan.support == LEFT, plan.lfoot[:, 2],
                     np.where(plan.support == RIGHT, plan.rfoot[:, 2], 0.5 * (plan.lfoot[:, 2] + plan.rfoot[:, 2])))
    return zmp_from_momentum(plan.t, com, momentum, angular, b.masses.sum(), plane)
