"""Sway: stand in the home pose, be pushed or step the CoM reference, with the damping compensator.

    conductor run configs/mini_hubo_mujoco.yaml scripts/sway.py \\
        --set 'world.pushes=[{time: 1.5, body: pelvis, velocity_change: [0.05, 0, 0], duration: 0.01}]'
    conductor run configs/mini_hubo_mujoco.yaml scripts/sway.py --set script.damping.enabled=true \\
        --set script.damping.feedback=false --set script.damping.step=[0.005,0]
    conductor run configs/mini_hubo_mujoco.yaml scripts/sway.py --set script.damping.enabled=true \\
        --set script.damping.omega_n=[16.8,24] --set script.damping.zeta=[0.16,0.25] \\
        --set script.damping.dc_gain=[1.08,1.1] --set script.damping.step=[0.005,0]

Algorithms, in tick order: the state estimator, the home pose held, the observer-based
damping compensator (``conductor_algorithms.damping``, thesis §5.6) when enabled.
``summarize`` identifies the spring-damper inverted pendulum from the true CoM's response to
the world's last push, and measures the step response of a CoM reference step
(``conductor_algorithms.sway_metrics``). ``damping.feedback: false`` gives the undamped
response to the same step.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from conductor.dashboard import recorded_names, standing_blueprint, style_series
from conductor.errors import ConfigError
from conductor_algorithms.damping import Damping, DampingParams
from conductor_algorithms.sway_metrics import sway_figures
from conductor_algorithms.sway_model import StandingRobot


@dataclass
class DampingControl(DampingParams):
    """The damping compensator (§5.6), off by default.

    Attributes:
        enabled: run it.
    """

    enabled: bool = False


@dataclass
class Params:
    """Sway parameters.

    Attributes:
        duration: how long to stand [s].
        damping: the observer-based damping compensator and its step input.
    """

    duration: float = field(default=4.0, metadata={"min": 0.0, "max": 3600.0})
    damping: DampingControl = field(default_factory=DampingControl)


def build(ctx):
    """Estimator, home pose, the compensator."""
    params = ctx.params(Params)
    ctx.add("estimator")
    ctx.add("posture", pose="home")
    if params.damping.enabled:
        try:
            ctx.add(Damping(ctx.platform, params.damping, rate=1.0 / ctx.period))
        except ValueError as exc:
            raise ConfigError(f"{ctx.config_name}: script.damping.{exc}") from None
    ctx.duration = params.duration
    style_series(ctx)


def blueprint(ctx):
    """ZMP, CoM and loop-timing views (docs/dashboards.md)."""
    return standing_blueprint(ctx.platform, recorded_names(ctx), robot=ctx.config.record.robot)


def summarize(log, ctx):
    """Identified pendulum after the last push, step response figures (``sway_metrics``)."""
    params = ctx.params(Params)
    pushes = ctx.config.world.pushes
    push_end = max(p.time + p.duration for p in pushes) if pushes else None
    damping = next((a for a in ctx.algorithms if a.name == "damping"), None)
    stepped = damping is not None and any(params.damping.step)
    length = damping.length if damping is not None else StandingRobot(ctx.platform).length()
    return sway_figures(log, ctx.platform.mass, length, push_end, params.damping.step_time if stepped else None,
                        tuple(params.damping.step), fit_step=not params.damping.feedback)
