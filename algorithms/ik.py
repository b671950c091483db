"""Analytic vector inverse kinematics of a 6-DOF leg, thesis section 3.7, Eq. 3.42–3.50.

The leg is hip yaw (z), hip roll (x), hip pitch (y) meeting at the hip point,
knee pitch (y), ankle pitch (y) and ankle roll (x) meeting at the ankle point,
then the sole ``ankle_z`` below the ankle (the Hubo family; see
:class:`conductor.platform.LegGeometry`). The solution works on the vector
``r`` from the ankle point to the hip point written in the foot frame:

- knee (Eq. 3.45, law of cosines): ``cos θ₃ = (|r|² - l_up² - l_low²) / (2 l_up l_low)``;
- ankle roll (Eq. 3.42, the back-plane angle of ``r``): ``θ₁ = atan2(r_y, r_z)``;
- ankle pitch (Eq. 3.47–3.49, the lateral-plane angle of ``r`` less the knee triangle's angle);
- hip yaw, roll and pitch (Eq. 3.50): the remaining rotation ``R_e = R_pelvisᵀ R_foot R_x(-θ₁) R_y(-θ₂-θ₃)``
  read as ``R_z(θ₆) R_x(θ₄) R_y(θ₅)``.

With an upright torso, zero yaw and flat feet this reduces to the thesis'
planar equations (``θ₄ = -θ₁``, Eq. 3.43); the general form takes the hip yaw
of a turn and a commanded torso orientation. Every function is vectorized over
samples: poses are (N, 3) positions and (N, 3, 3) rotations.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from conductor.errors import ConductorError
from conductor.platform import LegGeometry

#: Joint suffixes of one leg in chain order.
LEG_SUFFIXES = ("HY", "HR", "HP", "KN", "AP", "AR")
#: hubo-ach names of both legs, left then right: the column order of :func:`solve_legs`.
LEG_JOINTS = tuple(f"L{s}" for s in LEG_SUFFIXES) + tuple(f"R{s}" for s in LEG_SUFFIXES)


class UnreachableError(ConductorError):
    """A foot target lies outside the leg's workspace; the message names the sample, step and foot."""


def rot_x(a: np.ndarray) -> np.ndarray:
    """Rotations about x by angles ``a``, (N,) → (N, 3, 3)."""
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([o, z, z, z, c, -s, z, s, c], axis=-1).reshape(*np.shape(a), 3, 3)


def rot_y(a: np.ndarray) -> np.ndarray:
    """Rotations about y by angles ``a``, (N,) → (N, 3, 3)."""
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([c, z, s, z, o, z, -s, z, c], axis=-1).reshape(*np.shape(a), 3, 3)


def rot_z(a: np.ndarray) -> np.ndarray:
    """Rotations about z by angles ``a``, (N,) → (N, 3, 3)."""
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([c, -s, z, s, c, z, z, z, o], axis=-1).reshape(*np.shape(a), 3, 3)


def rpy(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Rotation ``R_z(yaw) R_y(pitch) R_x(roll)``, (N, 3, 3)."""
    roll, pitch, yaw = np.broadcast_arrays(roll, pitch, yaw)
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
                     sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
                     -sp, cp * sr, cp * cr], axis=-1).reshape(*np.shape(roll), 3, 3)


def solve_leg(legs: LegGeometry, side: str, pelvis_pos: np.ndarray, pelvis_rot: np.ndarray,
              foot_pos: np.ndarray, foot_rot: np.ndarray, label: np.ndarray | None = None,
              dt: float | None = None) -> np.ndarray:
    """Joint angles (HY, HR, HP, KN, AP, AR) of one leg reaching a sole pose, (N, 6) [rad].

    Args:
        legs: leg dimensions.
        side: ``"left"`` or ``"right"`` (the hip lies at ``±hip_y``).
        pelvis_pos: pelvis origin, (N, 3) [m].
        pelvis_rot: pelvis orientation, (N, 3, 3).
        foot_pos: sole center, (N, 3) [m].
        foot_rot: sole orientation, (N, 3, 3).
        label: step index per sample, named in errors.
        dt: sample period, to name the time of a failing sample.

    Raises:
        UnreachableError: a target is non-finite, beyond the stretched leg or closer than
            the folded leg allows; the message names the first such sample, its step and the foot.
    """
    pelvis_pos, foot_pos = np.atleast_2d(pelvis_pos), np.atleast_2d(foot_pos)
    p, f = _as_rotations(pelvis_rot), _as_rotations(foot_rot)
    offset = _hip_offset(legs, side)
    d = [pelvis_pos[:, i] + offset[1] * p[:, i, 1] + offset[2] * p[:, i, 2] - foot_pos[:, i]
         - legs.ankle_z * f[:, i, 2] for i in range(3)]  # hip - ankle, world frame
    r = [d[0] * f[:, 0, j] + d[1] * f[:, 1, j] + d[2] * f[:, 2, j] for j in range(3)]  # foot frame
    m = [p[:, 0, i] * f[:, 0, j] + p[:, 1, i] * f[:, 1, j] + p[:, 2, i] * f[:, 2, j] for i, j in _M_ENTRIES]
    cos_knee = _cos_knee(legs, r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    bad = ~(cos_knee <= 1.0 + 1e-12) | (cos_knee < -1.0) | ~(r[2] > 0.0)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise _unreachable(legs, side, i, math.sqrt(r[0][i] ** 2 + r[1][i] ** 2 + r[2][i] ** 2), r[2][i], label, dt)
    with np.errstate(invalid="ignore"):
        angles = np.stack(_angles(np, legs, *r, *m, np.minimum(cos_knee, 1.0)), axis=1)
    bad = ~np.isfinite(angles).all(axis=1)  # a non-finite orientation
    if bad.any():
        raise _unreachable(legs, side, int(np.flatnonzero(bad)[0]), math.nan, math.nan, label, dt)
    return angles


def solve_legs(legs: LegGeometry, pelvis_pos: np.ndarray, pelvis_rot: np.ndarray, left_pos: np.ndarray,
               left_rot: np.ndarray, right_pos: np.ndarray, right_rot: np.ndarray,
               label: np.ndarray | None = None, dt: float | None = None) -> np.ndarray:
    """Both legs' joint angles in :data:`LEG_JOINTS` order, (N, 12) [rad] (see :func:`solve_leg`)."""
    left = solve_leg(legs, "left", pelvis_pos, pelvis_rot, left_pos, left_rot, label, dt)
    right = solve_leg(legs, "right", pelvis_pos, pelvis_rot, right_pos, right_rot, label, dt)
    return np.concatenate([left, right], axis=1)


class PlannedLegs:
    """Both legs' IK at one sample of a plan whose CoM moves tick by tick (online planning).

    The sole poses and the pelvis orientation of every sample come from the plan;
    only the CoM is new each tick. The pelvis is ``c - R c_off``, so the hip-from-ankle
    vector of :func:`solve_leg` is affine in the CoM, ``r = R_footᵀ c + r₀(k)``: the
    constructor computes ``R_footᵀ``, ``r₀`` and the entries of ``R_pelvisᵀ R_foot`` for
    all samples at once, and :meth:`solve` does the rest for one sample on Python floats
    (a numpy call per operation would cost more than the arithmetic).

    Args:
        legs: leg dimensions.
        com_offset: CoM in the pelvis frame [m].
        pelvis_rot: pelvis orientation per sample, (N, 3, 3).
        feet: (position (N, 3) [m], orientation (N, 3, 3)) of the left, then the right sole.
        label: step index per sample, named in errors.
        dt: sample period [s], to name the time of a failing sample.
    """

    def __init__(self, legs: LegGeometry, com_offset: np.ndarray, pelvis_rot: np.ndarray,
                 feet: tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
                 label: np.ndarray | None = None, dt: float | None = None):
        self.legs, self.label, self.dt = legs, label, dt
        transposed, base, entries = [], [], []
        for side, (pos, rot) in zip(("left", "right"), feet):
            hip = pelvis_rot @ (_hip_offset(legs, side) - np.asarray(com_offset, dtype=float))  # hip from the CoM
            ankle = pos + rot[:, :, 2] * legs.ankle_z
            transposed.append(rot.transpose(0, 2, 1))
            base.append(np.matmul((hip - ankle)[:, None, :], rot)[:, 0])
            m = np.matmul(pelvis_rot.transpose(0, 2, 1), rot)
            entries.append(np.stack([m[:, i, j] for i, j in _M_ENTRIES], axis=1))
        self._transposed = np.stack(transposed, axis=1)  # (N, 2, 3, 3)
        self._base = np.stack(base, axis=1)  # (N, 2, 3)
        self._entries = np.stack(entries, axis=1)  # (N, 2, 7)

    def solve(self, k: int, com: np.ndarray) -> list[float]:
        """The twelve joint angles in :data:`LEG_JOINTS` order at sample ``k`` with the CoM at ``com`` [rad].

        Raises:
            UnreachableError: naming the sample, its step and the foot.
        """
        legs = self.legs
        vectors = (self._transposed[k] @ com + self._base[k]).tolist()
        out: list[float] = []
        for side, (r0, r1, r2), m in zip(("left", "right"), vectors, self._entries[k].tolist()):
            dist_sq = r0 * r0 + r1 * r1 + r2 * r2
            cos_knee = _cos_knee(legs, dist_sq)
            finite = math.isfinite(sum(m))
            if not (-1.0 <= cos_knee <= 1.0 + 1e-12 and r2 > 0.0 and finite):
                raise _unreachable(legs, side, k, math.sqrt(dist_sq) if finite else math.nan, r2, self.label, self.dt)
            out += _angles(_FLOAT_MATH, legs, r0, r1, r2, *m, min(cos_knee, 1.0))
        return out


#: Entries (row, column) of ``R_pelvisᵀ R_foot`` that :func:`_angles` uses.
_M_ENTRIES = ((0, 1), (0, 2), (1, 1), (1, 2), (2, 0), (2, 1), (2, 2))
#: The functions of :func:`_angles` on Python floats.
_FLOAT_MATH = SimpleNamespace(sqrt=math.sqrt, arccos=math.acos, arctan2=math.atan2)


def _hip_offset(legs: LegGeometry, side: str) -> np.ndarray:
    """The hip point in the pelvis frame [m]."""
    return np.array([0.0, (1.0 if side == "left" else -1.0) * legs.hip_y, -legs.hip_z])


def _cos_knee(legs: LegGeometry, dist_sq):
    """Eq. 3.45, law of cosines: ``cos θ₃ = (|r|² - l_up² - l_low²) / (2 l_up l_low)``."""
    up, low = legs.thigh, legs.shin
    return (dist_sq - up * up - low * low) / (2.0 * up * low)


def _angles(xp, legs: LegGeometry, r0, r1, r2, m01, m02, m11, m12, m20, m21, m22, cos_knee) -> tuple:
    """(HY, HR, HP, KN, AP, AR) from the hip-from-ankle vector ``r`` (foot frame, ``r2 > 0``), the
    entries :data:`_M_ENTRIES` of ``m = R_pelvisᵀ R_foot`` and ``cos θ₃`` in [-1, 1]; ``xp`` is
    numpy (arrays) or :data:`_FLOAT_MATH` (floats).

    The hip rotation ``R_e = m R_x(α) R_y(β)``, ``α = -θ₁``, ``β = -(θ₂ + θ₃)``, is needed
    in five entries only; the sines and cosines of ``α`` and ``β`` come from ``r`` and the
    knee triangle (whose hip-ankle side is ``|r|``), not from the angles.
    """
    up, low = legs.thigh, legs.shin
    across_sq = r1 * r1 + r2 * r2
    across, dist_sq = xp.sqrt(across_sq), r0 * r0 + across_sq
    sin_knee = xp.sqrt(1.0 - cos_knee * cos_knee)
    knee = xp.arccos(cos_knee)  # Eq. 3.45
    ankle_roll = xp.arctan2(r1, r2)  # Eq. 3.42
    vx, vz = -up * sin_knee, up * cos_knee + low  # hip from ankle in the shin frame, |v| = |r|
    # Eq. 3.47–3.49: the angle of v less the angle of r in the lateral plane, by one arctan2 of the difference
    cos_pitch, sin_pitch = (vz * across + vx * r0) / dist_sq, (vx * across - vz * r0) / dist_sq
    ankle_pitch = xp.arctan2(sin_pitch, cos_pitch)
    ca, sa = r2 / across, -r1 / across
    cb = cos_knee * cos_pitch - sin_knee * sin_pitch
    sb = -(sin_knee * cos_pitch + cos_knee * sin_pitch)
    e01, e11, e21 = m01 * ca + m02 * sa, m11 * ca + m12 * sa, m21 * ca + m22 * sa
    lean = m21 * sa - m22 * ca
    e20, e22 = m20 * cb + lean * sb, m20 * sb - lean * cb
    hip_yaw = xp.arctan2(-e01, e11)  # Eq. 3.50: R_z(θ₆) R_x(θ₄) R_y(θ₅)
    hip_roll = xp.arctan2(e21, xp.sqrt(e01 * e01 + e11 * e11))
    hip_pitch = xp.arctan2(-e20, e22)
    return hip_yaw, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll


def _as_rotations(rot: np.ndarray) -> np.ndarray:
    rot = np.asarray(rot, dtype=float)
    return rot[None] if rot.ndim == 2 else rot


def _unreachable(legs: LegGeometry, side: str, i: int, dist: float, rz: float, label: np.ndarray | None,
                 dt: float | None) -> UnreachableError:
    """The error for sample ``i``: hip-ankle distance ``dist`` (NaN: a non-finite target), hip height ``rz``."""
    where = f"sample {i}"
    if dt is not None:
        where += f" (t = {i * dt:.3f} s)"
    if label is not None:
        where += f", step {int(label[i])}"
    longest, shortest = legs.thigh + legs.shin, abs(legs.thigh - legs.shin)
    if not math.isfinite(dist):
        why = "the target is not finite"
    elif rz <= 0.0:
        why = "the hip is not above the ankle"
    elif dist > longest:
        why = f"hip-ankle distance {dist:.5f} m exceeds the stretched leg {longest:.5f} m"
    else:
        why = f"hip-ankle distance {dist:.5f} m is shorter than the folded leg {shortest:.5f} m"
    return UnreachableError(f"{side} foot unreachable at {where}: {why}")
