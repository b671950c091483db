"""Push a wall with both hands; the ZMP against the wrist-measured force (thesis §6.1–6.3, Fig. 6.4–6.5).

    conductor run configs/hubo2_mujoco.yaml scripts/push_wall.py --set world.terrain.kind=boxes \\
        --set "world.terrain.boxes=[{x: 0.457, length: 0.2, width: 1.2, height: 1.5}]" --set world.self_collision=false

The wall is a box of the config's ``world.terrain`` (``docs/posture.md`` gives one per robot). Algorithms,
in tick order: the state estimator, the home pose for the joints the task leaves alone, the pushing
experiment (:class:`conductor_algorithms.wall_push.WallPush`: posture, approach, force ramp, hold) and the
stance IK that puts the legs in its posture. The run ends when the hold is over. ``summarize`` fits the
ZMP against the force (:func:`conductor_algorithms.push_figures.push_figures`).
"""

from __future__ import annotations

from conductor.dashboard import recorded_names, style_series
from conductor.errors import ConfigError
from conductor_algorithms.arm_ik import require_no_self_collision
from conductor_algorithms.posture_dashboard import crpc_series, push_blueprint
from conductor_algorithms.push_figures import push_figures
from conductor_algorithms.stance_ik import StanceIk
from conductor_algorithms.wall_push import HANDS, PushParams, WallPush

#: The experiment's parameters are the script's (``script.lean``, ``script.trunk``, ...).
Params = PushParams


def build(ctx):
    """Estimator, home pose, the pushing experiment, the stance IK."""
    params = ctx.params(Params)
    sensors = {s.name for s in ctx.platform.sensors_of("ft")}
    missing = [sensor for _, sensor in HANDS if sensor not in sensors]
    if missing:
        raise ConfigError(f"{ctx.config_name}: platform {ctx.platform.name} has no wrist F/T sensor {missing}: "
                          "the pushing experiment measures its force there")
    require_no_self_collision(ctx.config.world, ctx.config_name, "the pushing experiment")
    ctx.add("estimator")
    ctx.add("posture", pose="home")
    ctx.add(WallPush(ctx.platform, ctx.config.world.terrain, params, 1.0 / ctx.period))
    ctx.add(StanceIk(ctx.platform, sources=("push.cmd",)))
    style_series(ctx)
    crpc_series(ctx)


def blueprint(ctx):
    """Force, ZMP against Eq. 6.6, hand targets and forces, posture targets (docs/posture.md)."""
    return push_blueprint(ctx.platform, recorded_names(ctx))


def summarize(log, ctx):
    """The ZMP-force line of the ramp beside Eq. 6.6."""
    push = next(a for a in ctx.algorithms if isinstance(a, WallPush))
    return push_figures(log, -push.slope)
