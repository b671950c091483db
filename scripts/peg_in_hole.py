"""Peg-in-hole while standing: motion capture guides the arm, CRPC holds the stance (thesis §6.7).

    conductor run configs/hubo2_peg.yaml scripts/peg_in_hole.py --set script.feed.seed=3

The world must hold the peg (``world.peg``) and the hole's block (``world.terrain.boxes`` equal to
``script.hole``'s :meth:`~conductor_algorithms.hole.Hole.boxes`; ``configs/hubo2_peg.yaml`` has both).
Algorithms, in tick order: the estimator, the home pose, the motion-capture stand-in (peg tip from the
simulator, the hole's opening as a fixed marker), the CRPC stack with the task's stance feed-forward, and
the task (:class:`~conductor_algorithms.peg_in_hole.PegInHole`). The run ends when the peg is in or the
task times out. ``summarize`` checks the insertion on simulator truth.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from conductor.dashboard import recorded_names, style_series
from conductor.errors import ConfigError
from conductor_algorithms.arm_ik import require_no_self_collision
from conductor_algorithms.crpc import CrpcParams
from conductor_algorithms.crpc_stack import CrpcGains, crpc_algorithms, robust_figures
from conductor_algorithms.hole import Hole
from conductor_algorithms.peg_in_hole import DONE, PegInHole, PegTaskParams
from conductor_algorithms.pose_feed import PoseFeed, PoseFeedParams
from conductor_algorithms.posture_dashboard import crpc_series, peg_blueprint


@dataclass
class Params:
    """Peg-in-hole parameters.

    Attributes:
        hole: where the hole is (the world's boxes must match it).
        feed: the motion-capture stand-in's noise, latency, rate and seed.
        task: the task's timing and gains.
        crpc: the cascade's sequencing and tolerances.
        gains: the CRPC controllers' gains.
    """

    hole: Hole = field(default_factory=Hole)
    feed: PoseFeedParams = field(default_factory=PoseFeedParams)
    task: PegTaskParams = field(default_factory=PegTaskParams)
    crpc: CrpcParams = field(default_factory=CrpcParams)
    gains: CrpcGains = field(default_factory=CrpcGains)


def build(ctx):
    """Estimator, home pose, motion capture, CRPC, the task."""
    params = ctx.params(Params)
    peg = ctx.config.world.peg
    if peg is None:
        raise ConfigError(f"{ctx.config_name}: world.peg: the peg-in-hole task needs a peg in a hand")
    require_no_self_collision(ctx.config.world, ctx.config_name, "the peg-in-hole task")
    missing = params.hole.missing_from(ctx.config.world.terrain.obstacles())
    if missing:
        raise ConfigError(f"{ctx.config_name}: world.terrain.boxes lacks the block of script.hole "
                          f"(first missing: {missing[0]}); put Hole.boxes() of the same hole in the world")
    rate = 1.0 / ctx.period
    ctx.add("estimator")
    ctx.add("posture", pose="home")
    ctx.add(PoseFeed(ctx.platform, {"peg": "truth.peg.tip", "hole": params.hole.opening()}, params.feed, rate))
    stack = crpc_algorithms(ctx.platform, params.crpc, params.gains, rate, stance_sources=("crpc.cmd", "peg.cmd"))
    for algorithm in stack[:-1]:
        ctx.add(algorithm)
    ctx.add(PegInHole(ctx.platform, peg.hand, peg.nominal_tip(), params.hole, params.task, rate))
    ctx.add(stack[-1])  # the stance IK, after the task's feed-forward
    style_series(ctx)
    crpc_series(ctx)


def blueprint(ctx):
    """Motion-capture error, tip target against truth, the stance (docs/posture.md)."""
    return peg_blueprint(ctx.platform, recorded_names(ctx))


def summarize(log, ctx):
    """Inserted on simulator truth: the tip below the rim and inside the opening; the stance's figures."""
    params = ctx.params(Params)
    hole = params.hole
    tip = log[["truth.peg.tip.x", "truth.peg.tip.y", "truth.peg.tip.z"]].to_numpy()[-1]
    phase = log["peg.phase"].to_numpy()
    done = np.flatnonzero(phase == DONE)
    stance = robust_figures(log, params.crpc.tolerances)
    return {
        "inserted": hole.inserted(tip, params.task.insert_depth / 2),
        "task_done": bool(len(done)),
        "tip_depth_below_rim_m": float(hole.rim - tip[2]),
        "tip_off_axis_m": float(np.hypot(tip[0] - hole.x, tip[1] - hole.y)),
        "hole_half_width_m": hole.half_width,
        "time_to_insert_s": float(log["time"].iloc[done[0]]) if len(done) else None,
        "stance_zmp_max_m": stance["zmp_m_max"],
        "stance_force_difference_max_N": stance["force_difference_N_max"],
    }
