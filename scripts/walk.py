"""Walk: plan a walk from the script parameters and play it through the stabilizer.

    conductor run configs/mini_hubo_mujoco.yaml scripts/walk.py --set script.steps=20
    conductor run configs/drc_hubo_pybullet.yaml scripts/walk.py --set script.steps=6 --set script.turn=15

Algorithms, in tick order: the state estimator, the arms held in the home pose, the walking
planner (``conductor_algorithms.walking``), the chapter-5 controllers enabled in
``script.controllers`` and the stabilizer (``conductor_algorithms.walk_controllers``).
Lengths and durations left unset come from the platform's legs
(``conductor_algorithms.walk_setup``); bad parameters, and plans the legs cannot reach within
their joint limits, are rejected in ``build``, before the driver is opened, naming
``script.<parameter>``. ``summarize`` reports the figures of ``docs/walking.md``
(``conductor_algorithms.walk_metrics``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from conductor.dashboard import recorded_names, setup_top_view, style_series, walking_blueprint
from conductor.errors import ConfigError
from conductor.world import Terrain
from conductor_algorithms.balance import BalanceParams
from conductor_algorithms.landing_metrics import landing_figures
from conductor_algorithms.walk_controllers import Controllers, add_controllers, plan_adjustment
from conductor_algorithms.walk_metrics import walk_figures
from conductor_algorithms.walk_setup import WalkSettings, check_limits, plan_for


@dataclass
class Params(WalkSettings):
    """Walk parameters (the config's ``script:`` section): the :class:`WalkSettings` and the stabilizer.

    Attributes:
        stabilize: run the stabilizer (``conductor_algorithms.balance``); off plays the plan open loop.
        balance: the stabilizer's gains.
        controllers: the chapter-5 controllers (``conductor_algorithms.walk_controllers``), all off by default.
        plan_terrain: the ground the planner plans on; unset: the world's terrain. A plate in
            the world and none here is a step the planner does not know about.
    """

    stabilize: bool = True
    balance: BalanceParams = field(default_factory=BalanceParams)
    controllers: Controllers = field(default_factory=Controllers)
    plan_terrain: Terrain | None = None


def build(ctx):
    """Estimator, arms held at home, the walking planner; the plan is made (and checked) here."""
    params = ctx.params(Params)
    rate = 1.0 / ctx.period
    terrain = params.plan_terrain if params.plan_terrain is not None else ctx.config.world.terrain
    try:
        walk, offset = plan_for(params, ctx.platform, terrain, rate, ctx.config.safety.ramp_time)
        ctx.add("estimator")
        ctx.add("posture", pose="home")
        walking = ctx.add("walking", params=walk, terrain=terrain, online=params.online, com_offset=offset, rate=rate,
                          zmp_adjust=plan_adjustment(params.controllers))
        check_limits(walking.plan, ctx.platform)
        add_controllers(ctx, params.controllers, walking, rate, params.balance if params.stabilize else None)
    except (ConfigError, ValueError) as exc:
        raise ConfigError(f"{ctx.config_name}: script.{exc}") from None
    style_series(ctx)
    setup_top_view(ctx, walking.plan.footholds)


def blueprint(ctx):
    """The walking dashboard (docs/dashboards.md)."""
    return walking_blueprint(ctx.platform, recorded_names(ctx), robot=ctx.config.record.robot)


def summarize(log, ctx):
    """Fall, ZMP margins, CoM tracking (estimated and true), steps, distance, heading, pushes (docs/walking.md);
    landings on simulator truth (``conductor_algorithms.landing_metrics``)."""
    walking = next(a for a in ctx.algorithms if a.name == "walking")
    figures = walk_figures(log, walking.plan, ctx.platform, ctx.config.safety, ctx.config.world)
    if "truth.lfoot.fz" in log:
        figures.update(landing_figures(log, ctx.platform, walking.plan.params.ssp))
    return figures
