"""Landing figures of a recorded walk on simulator truth: when each foot touched down, and how hard.

A planned landing is a tick where ``plan.support`` goes from one foot to both. Its
touchdown is the first tick, from half an SSP before it, at which the landing foot's true
contact force (``truth.<foot>.fz``) exceeds the contact threshold (walk_metrics'
:data:`~conductor_algorithms.walk_metrics.CONTACT_FRACTION` of the weight). The landing
force is taken over the *landing window*, from the touchdown to the planned landing (or
:data:`SUSTAIN` after a late touchdown), in weights ``W_t``:

- ``peak``: the largest sample. In a lockstep log (one sample per control tick) it is
  mostly the first contact sample, the impact of the foot's mass at the speed the plan
  lowers it with: what no controller that acts on the measured force can change.
- ``sustained``: the largest mean over :data:`SUSTAIN`: the force the leg keeps pushing
  into the ground while the plan still lowers the foot (an early landing), which the
  landing compliance (§5.4) removes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from conductor.platform import Platform
from conductor_algorithms.walk_metrics import CONTACT_FRACTION, GRAVITY

#: Length of the moving mean of the sustained landing force [s].
SUSTAIN = 0.025
DOUBLE, LEFT, RIGHT = 0, 1, 2


@dataclass(frozen=True)
class Landing:
    """One planned landing.

    Attributes:
        foot: ``lfoot`` or ``rfoot``.
        planned: planned landing time [s].
        touchdown: true touchdown time [s] (NaN: none found).
        peak: largest true contact force over the landing window [W_t].
        sustained: largest mean over :data:`SUSTAIN` of it [W_t].
    """

    foot: str
    planned: float
    touchdown: float
    peak: float
    sustained: float

    @property
    def early(self) -> float:
        """How much earlier than planned the foot touched down [s] (negative: later)."""
        return self.planned - self.touchdown


def landings(log, platform: Platform, ssp: float) -> list[Landing]:
    """Every planned landing of the walk in ``log`` with its touchdown and forces (module docstring)."""
    weight = platform.mass * GRAVITY
    t = log["time"].to_numpy()
    dt = float(np.median(np.diff(t)))
    window = max(1, int(round(SUSTAIN / dt)))
    support = log["plan.support"].to_numpy()
    out = []
    for k in np.flatnonzero((support[1:] == DOUBLE) & (support[:-1] != DOUBLE)) + 1:
        foot = "rfoot" if support[k - 1] == LEFT else "lfoot"
        force = log[f"truth.{foot}.fz"].to_numpy() / weight
        start = max(0, k - int(round(0.5 * ssp / dt)))
        touching = np.flatnonzero(force[start:] > CONTACT_FRACTION)
        if not len(touching):
            out.append(Landing(foot, float(t[k]), float("nan"), float("nan"), float("nan")))
            continue
        touch = start + int(touching[0])
        end = min(len(t), max(k, touch + window) + 1)
        segment = force[touch:end]
        means = np.convolve(segment, np.ones(window) / window, mode="valid") if len(segment) >= window else segment
        out.append(Landing(foot, float(t[k]), float(t[touch]), float(segment.max()), float(means.max())))
    return out


def landing_figures(log, platform: Platform, ssp: float) -> dict[str, Any]:
    """``landing_*`` figures for ``summary.json``: counts, how early, and the forces' mean and largest [W_t]."""
    found = [landing for landing in landings(log, platform, ssp) if np.isfinite(landing.touchdown)]
    if not found:
        return {"landings": 0}
    early = np.array([landing.early for landing in found])
    peaks = np.array([landing.peak for landing in found])
    sustained = np.array([landing.sustained for landing in found])
    dt = float(np.median(np.diff(log["time"].to_numpy())))
    return {"landings": len(found), "landings_early": int(np.sum(early > 0.5 * dt)),
            "landings_late": int(np.sum(early < -0.5 * dt)), "landing_early_mean_s": float(early.mean()),
            "landing_force_peak_mean_w": float(peaks.mean()), "landing_force_peak_max_w": float(peaks.max()),
            "landing_force_sustained_mean_w": float(sustained.mean()),
            "landing_force_sustained_max_w": float(sustained.max())}
