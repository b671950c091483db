"""Stand robustly: Cascade Robust Posture Control (thesis §6.5–6.6) on the world's surface.

    conductor run configs/hubo2_mujoco.yaml scripts/crpc_stand.py
    conductor run configs/hubo2_mujoco.yaml scripts/crpc_stand.py --set world.terrain.kind=slope \\
        --set world.terrain.slope_start_x=-1.0

The surface is the config's ``world:`` (``docs/posture.md`` lists the three
surfaces of Fig. 6.11 as overrides); ``start_*`` starts the stance off the
home pose as well. Algorithms, in tick order: the state estimator, the home
pose for the arms, the CRPC stack (:func:`conductor_algorithms.crpc_stack.crpc_algorithms`).
``summarize`` reports the §6.6 figures (:func:`~conductor_algorithms.crpc_stack.robust_figures`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from conductor.dashboard import recorded_names, style_series
from conductor_algorithms.crpc import CrpcParams
from conductor_algorithms.crpc_stack import CrpcGains, crpc_algorithms, robust_figures
from conductor_algorithms.posture_dashboard import crpc_blueprint, crpc_series


@dataclass
class Params:
    """CRPC stand parameters.

    Attributes:
        duration: run length [s].
        start_shift: pelvis offset forward at start, a disturbed posture [m].
        start_pitch: pelvis pitch at start [deg].
        start_roll: pelvis roll at start [deg].
        crpc: the cascade's sequencing, references and tolerances.
        gains: the controllers' gains.
    """

    duration: float = field(default=20.0, metadata={"min": 0.0, "max": 3600.0})
    start_shift: float = field(default=0.0, metadata={"min": -0.1, "max": 0.1})
    start_pitch: float = field(default=0.0, metadata={"min": -10.0, "max": 10.0})
    start_roll: float = field(default=0.0, metadata={"min": -10.0, "max": 10.0})
    crpc: CrpcParams = field(default_factory=CrpcParams)
    gains: CrpcGains = field(default_factory=CrpcGains)


def build(ctx):
    """Estimator, arms at home, CRPC."""
    params = ctx.params(Params)
    ctx.add("estimator")
    ctx.add("posture", pose="home")
    bias = {"dx": params.start_shift, "pitch": math.radians(params.start_pitch),
            "roll": math.radians(params.start_roll)}
    for algorithm in crpc_algorithms(ctx.platform, params.crpc, params.gains, 1.0 / ctx.period, bias=bias):
        ctx.add(algorithm)
    ctx.duration = params.duration
    style_series(ctx)
    crpc_series(ctx)


def blueprint(ctx):
    """Feet forces, moments, ZMP, orientation and the stance targets (docs/posture.md)."""
    return crpc_blueprint(ctx.platform, recorded_names(ctx))


def summarize(log, ctx):
    """The §6.6 figures over the last second and the time to the robust posture."""
    return robust_figures(log, ctx.params(Params).crpc.tolerances)
