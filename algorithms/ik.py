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
    return rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)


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
    pelvis_rot, foot_rot = _as_rotations(pelvis_rot), _as_rotations(foot_rot)
    sign = 1.0 if side == "left" else -1.0
    hip = pelvis_pos + pelvis_rot @ np.array([0.0, sign * legs.hip_y, -legs.hip_z])
    ankle = foot_pos + foot_rot[:, :, 2] * legs.ankle_z
    r = np.einsum("nji,nj->ni", foot_rot, hip - ankle)  # hip from ankle, foot frame
    dist = np.linalg.norm(r, axis=1)
    up, low = legs.thigh, legs.shin
    cos_knee = (dist * dist - up * up - low * low) / (2.0 * up * low)
    bad = ~np.isfinite(cos_knee) | (cos_knee > 1.0 + 1e-12) | (cos_knee < -1.0) | (r[:, 2] <= 0.0)
    bad |= ~np.isfinite(pelvis_rot).all(axis=(1, 2)) | ~np.isfinite(foot_rot).all(axis=(1, 2))
    if bad.any():
        _raise_unreachable(side, int(np.flatnonzero(bad)[0]), dist, r, legs, label, dt)
    knee = np.arccos(np.clip(cos_knee, -1.0, 1.0))  # Eq. 3.45
    ankle_roll = np.arctan2(r[:, 1], r[:, 2])  # Eq. 3.42
    vx, vz = -up * np.sin(knee), up * np.cos(knee) + low  # hip from ankle in the shin frame
    ankle_pitch = np.arctan2(vx, vz) - np.arctan2(r[:, 0], np.hypot(r[:, 1], r[:, 2]))  # Eq. 3.47–3.49
    hip_rot = np.einsum("nji,njk->nik", pelvis_rot, foot_rot) @ rot_x(-ankle_roll) @ rot_y(-(knee + ankle_pitch))
    hip_yaw = np.arctan2(-hip_rot[:, 0, 1], hip_rot[:, 1, 1])  # Eq. 3.50: R_z(θ₆) R_x(θ₄) R_y(θ₅)
    hip_roll = np.arctan2(hip_rot[:, 2, 1], np.hypot(hip_rot[:, 0, 1], hip_rot[:, 1, 1]))
    hip_pitch = np.arctan2(-hip_rot[:, 2, 0], hip_rot[:, 2, 2])
    return np.stack([hip_yaw, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll], axis=1)


def solve_legs(legs: LegGeometry, pelvis_pos: np.ndarray, pelvis_rot: np.ndarray, left_pos: np.ndarray,
               left_rot: np.ndarray, right_pos: np.ndarray, right_rot: np.ndarray,
               label: np.ndarray | None = None, dt: float | None = None) -> np.ndarray:
    """Both legs' joint angles in :data:`LEG_JOINTS` order, (N, 12) [rad] (see :func:`solve_leg`)."""
    left = solve_leg(legs, "left", pelvis_pos, pelvis_rot, left_pos, left_rot, label, dt)
    right = solve_leg(legs, "right", pelvis_pos, pelvis_rot, right_pos, right_rot, label, dt)
    return np.concatenate([left, right], axis=1)


def _as_rotations(rot: np.ndarray) -> np.ndarray:
    rot = np.asarray(rot, dtype=float)
    return rot[None] if rot.ndim == 2 else rot


def _raise_unreachable(side: str, i: int, dist: np.ndarray, r: np.ndarray, legs: LegGeometry,
                       label: np.ndarray | None, dt: float | None) -> None:
    where = f"sample {i}"
    if dt is not None:
        where += f" (t = {i * dt:.3f} s)"
    if label is not None:
        where += f", step {int(label[i])}"
    longest, shortest = legs.thigh + legs.shin, abs(legs.thigh - legs.shin)
    d = dist[i]
    if not np.isfinite(d):
        why = "the target is not finite"
    elif r[i, 2] <= 0.0:
        why = "the hip is not above the ankle"
    elif d > longest:
        why = f"hip-ankle distance {d:.5f} m exceeds the stretched leg {longest:.5f} m"
    else:
        why = f"hip-ankle distance {d:.5f} m is shorter than the folded leg {shortest:.5f} m"
    raise UnreachableError(f"{side} foot unreachable at {where}: {why}")
