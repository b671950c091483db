"""Teleoperated walking: stand, and walk each gait command an operator sends over Zenoh (thesis ch. 7).

    conductor run configs/mini_hubo_mujoco.yaml scripts/teleop_walk.py --set loop.clock=wall \
        --set script.duration=120 --set 'script.teleop.listen=[tcp/127.0.0.1:7448]'

The operator publishes signed JSON such as ``{"steps": 4, "stride": 0.04}``,
``{"stop": true}`` or ``{"estop": true}`` on ``conductor/<platform>/teleop/command``
and reads statuses on ``conductor/<platform>/teleop/status``
(``docs/teleop-and-streaming.md``); ``conductor console`` is a web page that does both.
The gait (SSP, DSP, foot lift) is the walking script's, sized from the
platform (``conductor_algorithms.walk_setup``); the CoM height is fixed for the whole run, fitted
so that ``max_stride`` is within the legs' reach and joint limits. Every
commanded plan is checked against the joint limits as the walking script's is.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from conductor.dashboard import recorded_names, setup_top_view, style_series, walking_blueprint
from conductor.errors import ConfigError
from conductor_algorithms.balance import Balance
from conductor_algorithms.teleop import TeleopLink, TeleopWalking
from conductor_algorithms.walk_params import WalkingRobot
from conductor_algorithms.walk_setup import (
    StabilizedGait,
    WalkSettings,
    check_limits,
    com_offset,
    fit_com_height,
    walk_params,
)

#: Steps of the walk the CoM height is fitted with.
FIT_STEPS = 4


@dataclass
class Params(StabilizedGait):
    """Teleoperation parameters (the config's ``script:`` section): the gait and stabilizer of
    :class:`StabilizedGait` (``planner`` for commands that name none, ``com_height`` fitted to
    ``max_stride``) and:

    Attributes:
        duration: run length [s].
        max_stride: largest forward stride the CoM height is fitted for [m]; default the walking
            script's stride.
        teleop: command and status keys, endpoints, queue length.
    """

    duration: float = field(default=60.0, metadata={"min": 0.0, "max": 86400.0})
    max_stride: float | None = field(default=None, metadata={"min": 0.0, "max": 2.0})
    teleop: TeleopLink = field(default_factory=TeleopLink)


def build(ctx):
    """Estimator, arms held at home, teleoperated walking, the stabilizer; the stance is planned here."""
    params = ctx.params(Params)
    rate = 1.0 / ctx.period
    terrain = ctx.config.world.terrain
    try:
        sized = WalkSettings(planner=params.planner, steps=FIT_STEPS, stride=params.max_stride, ssp=params.ssp,
                            dsp=params.dsp, foot_lift=params.foot_lift, com_height=params.com_height)
        gait = walk_params(sized, ctx.platform)  # no ramp: a command starts with the robot standing
        offset = tuple(com_offset(ctx.platform))
        if params.com_height is None:
            robot = WalkingRobot.from_platform(ctx.platform, offset, rate)
            gait = fit_com_height(gait, robot, ctx.platform, terrain)
        ctx.add("estimator")
        ctx.add("posture", pose="home")
        teleop = ctx.add(TeleopWalking(ctx.platform, gait, params.teleop, terrain, offset, rate,
                                       ready_after=ctx.config.safety.ramp_time,
                                       check_plan=lambda plan: check_limits(plan, ctx.platform),
                                       stop=ctx.stop))
        if params.stabilize:
            ctx.add(Balance(ctx.platform, teleop.walk.plan.com_height, offset, params=params.balance, rate=rate))
    except (ConfigError, ValueError) as exc:
        text = str(exc)
        if text.startswith("stride:"):  # the gait's stride is max_stride
            text = "max_" + text
        raise ConfigError(f"{ctx.config_name}: script.{text}") from None
    ctx.duration = params.duration
    style_series(ctx)
    setup_top_view(ctx)


def blueprint(ctx):
    """The walking dashboard (docs/dashboards.md)."""
    return walking_blueprint(ctx.platform, recorded_names(ctx), robot=ctx.config.record.robot)


def summarize(log, ctx):
    """Walks and rejections, and how far the pelvis went (simulator truth when the driver has it)."""
    base = "truth.base" if "truth.base.x" in log else "est.base"
    moved = log[[f"{base}.x", f"{base}.y"]].iloc[-1].to_numpy() - log[[f"{base}.x", f"{base}.y"]].iloc[0].to_numpy()
    return {"walks": int(log["teleop.walks"].iloc[-1]), "rejected": int(log["teleop.rejected"].iloc[-1]),
            "distance_source": base, "displacement_m": [float(v) for v in moved],
            "distance_m": float(np.hypot(*moved))}
