"""A ZMP step response measured on a run's log (the §5.1 experiment, ``configs/drc_hubo_lqi_step.yaml``).

Three measurements of the same ZMP, each relative to its mean over the second before
the step: the estimator's (``zmp.*``, from the ankle F/T), the contact centre of pressure
on simulator truth (``truth.zmp.*``) and the multibody ZMP of the true motion
(:func:`~conductor_algorithms.walk_metrics.multibody_zmp`, Newton–Euler on the true
momentum). Each gets the figures of :func:`~conductor_algorithms.lqi.step_figures`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from conductor.model import RobotModel
from conductor.platform import Platform
from conductor_algorithms.lqi import SETTLING_BAND, step_figures
from conductor_algorithms.walk_metrics import multibody_zmp, true_soles

#: Seconds before the step the baseline is averaged over.
BASELINE = 1.0
#: Seconds at the end the final value is averaged over.
FINAL = 0.5


def measured_zmp(log, platform: Platform, axis: str = "x") -> dict[str, np.ndarray]:
    """The ZMP along ``axis`` per sample [m]: ``ft`` (estimator), ``cop`` and ``multibody`` (truth, when logged)."""
    out = {"ft": log[f"zmp.{axis}"].to_numpy()}
    if "truth.zmp.x" in log:
        out["cop"] = log[f"truth.zmp.{axis}"].to_numpy()
        mb = multibody_zmp(log, RobotModel(platform).total_mass, true_soles(log, platform))
        out["multibody"] = mb[:, "xy".index(axis)]
    return out


def step_response_figures(log, platform: Platform, step_time: float, amplitude: float, axis: str = "x",
                          band: float = SETTLING_BAND) -> dict[str, dict[str, Any]]:
    """Per measurement: undershoot, overshoot [%], settling time [s] and the final value [m], after a
    reference step of ``amplitude`` [m] along ``axis`` at run time ``step_time`` [s]."""
    t = log["time"].to_numpy()
    before = (t >= step_time - BASELINE) & (t < step_time)
    after = t >= step_time
    end = t >= t[-1] - FINAL
    out = {}
    for name, zmp in measured_zmp(log, platform, axis).items():
        response = zmp - np.nanmean(zmp[before])
        figures = step_figures(t[after], response[after], amplitude, band)
        out[name] = {**figures, "final_m": float(np.nanmean(response[end]))}
    return out
