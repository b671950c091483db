"""CRPC as one stack of plugins: the cascade, its four controllers and the stance IK, plus its log figures.

:func:`crpc_algorithms` returns, in tick order, the algorithms a script adds
to hold a robust posture (they run after the estimator and any posture that
sets the arms): :class:`~conductor_algorithms.crpc.CascadeRobustPosture`,
the four controllers of :mod:`~conductor_algorithms.crpc_controllers` and
:class:`~conductor_algorithms.stance_ik.StanceIk`. :func:`robust_figures`
reads the recorded log back: the final values of the §6.6 quantities, their
spread over the last second, and whether each is inside its tolerance.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from conductor.algorithm import Algorithm
from conductor.platform import Platform
from conductor_algorithms.crpc import ROBUST, CascadeRobustPosture, CrpcParams
from conductor_algorithms.crpc_controllers import MassDistributor, UpperBodyOrientation, ZmpController, ZmpDifference
from conductor_algorithms.ranges import check_ranges
from conductor_algorithms.robust_posture import Tolerances
from conductor_algorithms.stance_ik import StanceIk


@dataclass
class CrpcGains:
    """Gains and output ranges of the four controllers (units in :mod:`~conductor_algorithms.crpc_controllers`).

    Attributes:
        orientation: upper-body orientation ``K`` (Eq. 6.13) [1/s].
        zmp_difference: ZMP difference ``K`` (Eq. 6.14) [rad/(m·s)].
        mass: mass distributor ``K`` (Eq. 6.15) [1/s].
        zmp: ZMP controller ``K`` (Eq. 6.16) [1/s].
        max_orientation: largest commanded pelvis angle [rad].
        max_tilt: largest commanded sole tilt [rad].
        max_lift: largest leg-length change [m].
        max_shift: largest CoM shift [m].
    """

    orientation: float = field(default=0.5, metadata={"min": 0.0, "max": 100.0})
    zmp_difference: float = field(default=1.0, metadata={"min": 0.0, "max": 100.0})
    mass: float = field(default=0.2, metadata={"min": 0.0, "max": 100.0})
    zmp: float = field(default=0.3, metadata={"min": 0.0, "max": 100.0})
    max_orientation: float = field(default=0.3, metadata={"min": 0.0, "max": 1.0})
    max_tilt: float = field(default=0.15, metadata={"min": 0.0, "max": 1.0})
    max_lift: float = field(default=0.03, metadata={"min": 0.0, "max": 0.5})
    max_shift: float = field(default=0.1, metadata={"min": 0.0, "max": 0.5})

    def __post_init__(self) -> None:
        check_ranges(self)


def crpc_algorithms(platform: Platform, params: CrpcParams, gains: CrpcGains, rate: float | None = None,
                    stance_sources: Sequence[str] = ("crpc.cmd",),
                    bias: Mapping[str, float] | None = None) -> list[Algorithm]:
    """The CRPC plugins in tick order; ``stance_sources`` and ``bias`` go to the stance IK."""
    return [
        CascadeRobustPosture(platform, params, rate),
        UpperBodyOrientation(platform, gains.orientation, gains.max_orientation, rate),
        ZmpDifference(platform, gains.zmp_difference, gains.max_tilt, rate),
        MassDistributor(platform, gains.mass, gains.max_lift, rate),
        ZmpController(platform, gains.zmp, gains.max_shift, rate),
        StanceIk(platform, stance_sources, bias),
    ]


#: (figure name, log columns whose largest magnitude it is, tolerance field, unit scale to the tolerance's unit).
FIGURES = (
    ("force_difference_N", ("crpc.df",), "force", 1.0),
    ("moment_Nm", ("ft.lfoot.mx", "ft.lfoot.my", "ft.rfoot.mx", "ft.rfoot.my"), "moment", 1.0),
    ("zmp_m", ("crpc.zmp.x", "crpc.zmp.y"), "zmp", 1.0),
    ("orientation_deg", ("crpc.err.roll", "crpc.err.pitch"), "orientation", float(np.degrees(1.0))),
)


def robust_figures(log: pd.DataFrame, tolerances: Tolerances, window: float = 1.0) -> dict[str, Any]:
    """The §6.6 quantities over the last ``window`` seconds of a CRPC run.

    For each quantity: ``<name>_final`` (largest magnitude of the window's mean
    over its columns), ``<name>_max`` (largest magnitude in the window, raw
    samples) and ``<name>_ok`` (the window's largest magnitude within the
    tolerance). ``robust`` is True when every one is; ``time_to_robust_s`` is
    from the start of phase 1 to phase 4 (None if never reached).
    """
    t = log["time"]
    last = log[t >= t.iloc[-1] - window + 1e-9]
    out: dict[str, Any] = {}
    ok = True
    for name, columns, tol_field, scale in FIGURES:
        values = last[list(columns)].to_numpy() * scale
        final = float(np.max(np.abs(values.mean(axis=0))))
        worst = float(np.max(np.abs(values)))
        out[f"{name}_final"], out[f"{name}_max"] = final, worst
        out[f"{name}_ok"] = worst <= getattr(tolerances, tol_field)
        ok = ok and out[f"{name}_ok"]
    out["robust"] = ok
    phase = log["crpc.phase"].to_numpy()
    start, robust = np.flatnonzero(phase >= 1), np.flatnonzero(phase >= ROBUST)
    out["time_to_robust_s"] = float(t.iloc[robust[0]] - t.iloc[start[0]]) if len(robust) and len(start) else None
    out["final_phase"] = int(phase[-1])
    return out
