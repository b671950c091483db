"""Figures of a wall-pushing run (Fig. 6.5): the ZMP against the pushing force, fitted to a line.

:func:`line_fit` is an ordinary least-squares line with its R². :func:`push_figures`
reads a recorded log of ``scripts/push_wall.py``: during the force ramp
(``push.phase`` 2) it fits the estimator's ZMP (``zmp.x``, from the ankle F/T)
against the wrist-measured force (``push.force``) and compares the slope with
Eq. 6.6's (``-height / (m g)``, from the algorithm's metrics). Where the ankle
sensors measure horizontal force (six-axis, in simulation) the same fit
against the feet's horizontal reaction is a second, independent force measure.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from conductor_algorithms.wall_push import PUSH


def line_fit(x: np.ndarray, y: np.ndarray) -> dict[str, float]:
    """``y ≈ slope · x + intercept`` by least squares: ``slope``, ``intercept``, ``r2``, ``samples``."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    keep = np.isfinite(x) & np.isfinite(y)
    x, y = x[keep], y[keep]
    if len(x) < 3 or np.ptp(x) == 0.0:
        return {"slope": float("nan"), "intercept": float("nan"), "r2": float("nan"), "samples": len(x)}
    slope, intercept = np.polyfit(x, y, 1)
    residual = y - (slope * x + intercept)
    total = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(np.sum(residual**2)) / total if total > 0.0 else float("nan")
    return {"slope": float(slope), "intercept": float(intercept), "r2": r2, "samples": len(x)}


def push_figures(log: pd.DataFrame, model_slope: float) -> dict[str, Any]:
    """ZMP-force line of the ramp against Eq. 6.6's ``model_slope`` [m/N] (negative: the ZMP moves back)."""
    ramp = log[log["push.phase"] == PUSH]
    wrist = line_fit(ramp["push.force"], ramp["zmp.x"])
    out: dict[str, Any] = {
        "model_slope_m_per_N": model_slope,
        "slope_m_per_N": wrist["slope"],
        "slope_ratio": wrist["slope"] / model_slope,
        "r2": wrist["r2"],
        "zmp_at_zero_force_m": wrist["intercept"],
        "samples": wrist["samples"],
        "force_max_N": float(log["push.force"].max()),
        "zmp_shift_m": float(ramp["zmp.x"].iloc[-1] - ramp["zmp.x"].iloc[0]) if len(ramp) else float("nan"),
        "completed": bool((log["push.phase"] >= 4).any()),
    }
    feet = ramp["ft.lfoot.fx"] + ramp["ft.rfoot.fx"] if "ft.lfoot.fx" in ramp else None  # ground pushes forward
    if feet is not None and np.ptp(feet.to_numpy()) > 1.0:  # three-axis sensors report fx = 0
        fit = line_fit(feet, ramp["zmp.x"])
        out["feet_force_slope_m_per_N"] = fit["slope"]
        out["feet_force_slope_ratio"] = fit["slope"] / model_slope
        out["wrist_over_feet_force"] = float(np.polyfit(feet, ramp["push.force"], 1)[0])
    return out
