"""Stand still in the platform's home pose, estimating ZMP and CoM.

    conductor run configs/mini_hubo_mujoco.yaml scripts/stand.py --set script.duration=10
"""

from dataclasses import dataclass, field

import numpy as np

from conductor.dashboard import recorded_names, standing_blueprint, style_series


@dataclass
class Params:
    """Stand parameters.

    Attributes:
        duration: how long to stand [s].
    """

    duration: float = field(default=10.0, metadata={"min": 0.0, "max": 3600.0})


def build(ctx):
    """Estimate state, hold the home pose."""
    params = ctx.params(Params)
    ctx.add("estimator")
    ctx.add("posture", pose="home")
    ctx.duration = params.duration
    style_series(ctx)


def blueprint(ctx):
    """ZMP, CoM and loop-timing views (docs/dashboards.md)."""
    return standing_blueprint(ctx.platform, recorded_names(ctx), robot=ctx.config.record.robot)


def summarize(log, ctx):
    """ZMP-from-F/T error against the simulator's contact ZMP, when the driver knows it."""
    out = {"final_time_s": float(log["time"].iloc[-1])}
    if "truth.zmp.x" in log:
        settled = log[log["time"] >= min(1.0, log["time"].iloc[-1] / 2)]
        err = np.hypot(settled["zmp.x"] - settled["truth.zmp.x"], settled["zmp.y"] - settled["truth.zmp.y"])
        out["zmp_error_max_m"] = float(err.max())
        out["zmp_error_rms_m"] = float(np.sqrt(np.mean(err**2)))
        out["base_height_min_m"] = float(log["truth.base.z"].min())
    return out
