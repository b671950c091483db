"""The stiffness map of the lower-body compliance (thesis §5.5, Eq. 5.12–5.15, Fig. 5.8).

Each leg's force compliance (Eq. 5.11, :mod:`~conductor_algorithms.compliance`) switches
between four models at the phase transitions of the walk (Fig. 5.8):

- **walk-ready** (:attr:`LegPhase.READY`, both feet down before the first step and after
  the last): a constant ``k_dsp``;
- **single support** (:attr:`LegPhase.SUPPORT`): ``k_ssp``, stiff enough to carry the whole
  weight on one leg;
- **double support** (:attr:`LegPhase.DSP`): the variable stiffness ``k(w)`` of Eq. 5.15,
  ``k(w) = k_ssp F_ref / W_t``, the force reference ``F_ref`` of each foot from the normalized
  reference ZMP (Eq. 5.12–5.13), never below the landing stiffness (at the start of the DSP
  the landing foot carries nothing, ``k(w) = 0`` would be no spring at all);
- **landing** (:attr:`LegPhase.LANDING`, the second half of the swing, and
  :attr:`LegPhase.LATE`, after the planned landing until contact): a soft ``k_land``.

In the first half of the swing (:attr:`LegPhase.LIFT`) the compliance is off: its
displacement is removed so the swing foot follows the planned trajectory (§5.5).

Eq. 5.12–5.13 normalize the ZMP to 0 at the left sole centre and 100 at the right one;
read with the ZMP as a percentage, ``F_ref^RF = ZMP_normalized / 100 · W_t`` (the thesis
writes the product without the 1/100).
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class LegPhase(IntEnum):
    """Phase of one leg in the stiffness map (Fig. 5.8)."""

    READY = 0
    """Both feet down, not walking (walk-ready pose)."""
    SUPPORT = 1
    """The leg carries the robot alone (SSP)."""
    DSP = 2
    """Both feet down during the walk."""
    LIFT = 3
    """First half of the swing: no compliance."""
    LANDING = 4
    """Second half of the swing: ready to land (Eq. 5.11 with ``F_ref = 0``)."""
    LATE = 5
    """After the planned landing, not yet in contact: the leg extends."""


def normalized_zmp(left: np.ndarray, right: np.ndarray, zmp: np.ndarray) -> float:
    """The ZMP's position from the left sole centre (0) to the right one (100), along the
    segment between them, clipped to [0, 100] (§5.5; ``left``, ``right``, ``zmp`` are world xy [m])."""
    axis = right - left
    return float(100.0 * np.clip((zmp - left) @ axis / max(float(axis @ axis), 1e-12), 0.0, 1.0))


def force_references(zmp_normalized: float, weight: float) -> tuple[float, float]:
    """(left, right) force references [N] of Eq. 5.13 and 5.12 for the normalized ZMP [0–100]
    and the total weight ``W_t`` [N]."""
    right = zmp_normalized / 100.0 * weight
    return weight - right, right


def stiffness(phase: LegPhase, force_ref: float, weight: float, k_ssp: float, k_dsp: float,
              k_land: float, variable: bool = True) -> float:
    """One leg's stiffness [N/m] in ``phase`` (Fig. 5.8); ``force_ref`` is its reference [N].

    In :attr:`LegPhase.DSP`, ``variable`` gives Eq. 5.15 (floored at ``k_land``); otherwise
    the constant ``k_dsp``. :attr:`LegPhase.LIFT` has no compliance: 0.
    """
    if phase == LegPhase.SUPPORT:
        return k_ssp
    if phase == LegPhase.READY:
        return k_dsp
    if phase == LegPhase.DSP:
        return max(k_ssp * force_ref / weight, k_land) if variable else k_dsp
    if phase in (LegPhase.LANDING, LegPhase.LATE):
        return k_land
    return 0.0
