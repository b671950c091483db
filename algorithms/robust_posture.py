"""The robust posture conditions of section 6.4 and the measurements CRPC acts on (Eq. 6.11, 6.14, 6.15).

A posture is robust for manipulation when (thesis §6.4): (1) the ZMP lies at
the projection of the CoM, inside the support polygon (CRPC puts it at the
polygon's center); (2) the weight is shared equally by the feet; (3) no moment
acts on either foot. Everything here comes from the two ankle F/T sensors
and the pelvis IMU, as on the robot:

- each foot's ZMP as the thesis writes it in Eq. 6.14, the sensor moment over
  the normal force: ``p = (-M_y / F_z, M_x / F_z)`` in the foot frame (a 3-axis
  F/T gives exactly this; it leaves out the ``d f_x`` term of
  :func:`conductor_algorithms.zmp.foot_zmp`, which vanishes when no
  horizontal force acts, so "no moment" and "ZMP at the sensor" coincide);
- the ZMP difference ``p_l - p_r`` (Eq. 6.14) and the force difference
  ``F_l - F_r`` (Eq. 6.15);
- the total ZMP (Eq. 6.11), ``Σ F_i (c_i + p_i) / Σ F_i``, relative to the
  center of the support, in the support frame: the sole centers ``c_i`` are
  the stance's, ``(0, ±hip_y)``, which the feet keep while CRPC works;
- the upper-body orientation error ``ref - act`` (Eq. 6.13), roll and pitch of
  the pelvis IMU.

:class:`Tolerances` holds the thesis's tolerances (§6.6): ±2 N vertical force,
±0.2 N·m ankle moments, ±2 mm ZMP, ±0.1° orientation.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from conductor.platform import Platform
from conductor_algorithms.ranges import check_ranges

#: F/T sensor names of the (left, right) feet, the order of every per-foot array here.
FEET = ("lfoot", "rfoot")


@dataclass
class Tolerances:
    """When a robust-posture condition counts as met (thesis §6.6).

    Attributes:
        force: largest ``|F_l - F_r|`` [N].
        moment: largest ``|M_x|``, ``|M_y|`` on either foot [N·m].
        zmp: largest ``|ZMP_x|``, ``|ZMP_y|`` from the center of the support [m].
        orientation: largest upper-body roll and pitch error [deg].
        foot_zmp: largest difference of the two feet's ZMPs (phase 2's goal) [m].
    """

    force: float = field(default=2.0, metadata={"min": 0.0, "max": 1e4})
    moment: float = field(default=0.2, metadata={"min": 0.0, "max": 1e3})
    zmp: float = field(default=0.002, metadata={"min": 0.0, "max": 1.0})
    orientation: float = field(default=0.1, metadata={"min": 0.0, "max": 90.0})
    foot_zmp: float = field(default=0.001, metadata={"min": 0.0, "max": 1.0})

    def __post_init__(self) -> None:
        check_ranges(self)


@dataclass(frozen=True)
class PostureMeasurement:
    """One tick's robust-posture quantities (see the module docstring).

    Attributes:
        fz: normal force on the (left, right) foot [N], shape (2,).
        moments: (M_x, M_y) at each foot's sensor [N·m], shape (2, 2).
        foot_zmp: each foot's ZMP (x, y) in its frame [m], shape (2, 2); NaN without contact.
        zmp: total ZMP (x, y) from the center of the support [m], shape (2,).
        tilt_error: upper-body orientation error (roll, pitch), ref - act [rad], shape (2,).
    """

    fz: np.ndarray
    moments: np.ndarray
    foot_zmp: np.ndarray
    zmp: np.ndarray
    tilt_error: np.ndarray

    @property
    def force_difference(self) -> float:
        """``F_l - F_r`` [N]."""
        return float(self.fz[0] - self.fz[1])

    @property
    def zmp_difference(self) -> np.ndarray:
        """Left foot's ZMP minus the right foot's [m], shape (2,)."""
        return self.foot_zmp[0] - self.foot_zmp[1]

    def met(self, tol: Tolerances) -> dict[str, bool]:
        """Which conditions hold: ``force``, ``moment``, ``zmp``, ``orientation``, ``foot_zmp``."""
        tilt = float(np.max(np.abs(np.degrees(self.tilt_error))))
        return {
            "force": abs(self.force_difference) <= tol.force,
            "moment": bool(np.max(np.abs(self.moments)) <= tol.moment),
            "zmp": bool(np.max(np.abs(self.zmp)) <= tol.zmp),
            "orientation": tilt <= tol.orientation,
            "foot_zmp": bool(np.max(np.abs(self.zmp_difference)) <= tol.foot_zmp),
        }


def moment_zmp(wrench: np.ndarray) -> np.ndarray:
    """A foot's ZMP as Eq. 6.14 writes it, ``(-M_y / F_z, M_x / F_z)`` [m]; NaN when ``F_z <= 0``."""
    fz, mx, my = wrench[2], wrench[3], wrench[4]
    if not fz > 0.0:
        return np.full(2, np.nan)
    return np.array([-my / fz, mx / fz])


def measure(platform: Platform, wrenches: np.ndarray, tilt: np.ndarray, reference: np.ndarray) -> PostureMeasurement:
    """The robust-posture quantities of two foot wrenches and the upper-body orientation.

    Args:
        platform: the robot (the stance width ``hip_y``).
        wrenches: (left, right) F/T wrenches (fx, fy, fz, mx, my, mz), shape (2, 6).
        tilt: measured upper-body roll and pitch [rad].
        reference: reference roll and pitch [rad].
    """
    wrenches = np.asarray(wrenches, dtype=float)
    fz = wrenches[:, 2].copy()
    foot = np.array([moment_zmp(w) for w in wrenches])
    centers = np.array([[0.0, platform.legs.hip_y], [0.0, -platform.legs.hip_y]])
    loaded = fz > 0.0
    if loaded.any():
        zmp = (fz[loaded, None] * (centers[loaded] + foot[loaded])).sum(axis=0) / fz[loaded].sum()
    else:
        zmp = np.full(2, np.nan)
    error = np.asarray(reference, dtype=float) - np.asarray(tilt, dtype=float)
    return PostureMeasurement(fz, wrenches[:, 3:5].copy(), foot, zmp, error)
