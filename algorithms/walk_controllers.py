"""The chapter-5 controllers a walking script switches on by config, and their tick order.

:class:`Controllers` is the ``controllers`` section of the walking script's
parameters (``script.controllers``): one field per controller, each with
``enabled`` and its parameters. :func:`add_controllers` adds the enabled ones and
the stabilizer to a script context, in this tick order (each after the estimator,
the arm posture and the walking planner the script added):

0. ``zmp_adjust`` (:mod:`.zmp_adjust`, §5.2) is not a tick: it adjusts the plan the
   walking planner is built with (:func:`plan_adjustment`); the adjusted planner also
   writes ``plan.pelvis_shift.x/y/z``.
1. ``lqi`` (:mod:`.lqi`, §5.1): reads the measured ZMP and the stabilizer's desired
   ZMP of the previous tick (``bal.zmp.x/y``; ``reference: plan`` for ``plan.zmp``),
   writes ``lqi.com.x/y``, a CoM correction.
2. ``balance`` (:mod:`.balance`), the stabilizer: the only writer of the leg joint
   references after the planner. It adds ``lqi.com.x/y`` to the planned CoM before
   its own loops and its IK, and ``plan.pelvis_shift`` to the pelvis it places.

3. ``compliance`` (:mod:`.walk_controllers_compliance`, §5.4–5.5): after the
   stabilizer (or after the planner when it is off), it reads the twelve leg
   references written before it and moves what the legs reach (raises and tilts the
   sole targets, ``comp.<foot>.*``), so its correction adds to the stabilizer's.

No controller writes another's output: ``lqi`` writes its own ``lqi.*`` variables,
which the stabilizer composes; ``compliance`` is the one controller that rewrites the
leg references, and it starts from the stabilizer's. A controller whose output only
the stabilizer applies is rejected when the stabilizer is off.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from conductor.errors import ConfigError
from conductor.script import ScriptContext
from conductor_algorithms.balance import Balance, BalanceParams
from conductor_algorithms.lqi import Lqi, LqiParams
from conductor_algorithms.walk_controllers_compliance import ComplianceControllers, add_compliance_controllers
from conductor_algorithms.walking import Walking
from conductor_algorithms.zmp_adjust import ZmpAdjustParams


@dataclass
class LqiControl(LqiParams):
    """The LQI balance of §5.1 (:class:`~conductor_algorithms.lqi.LqiParams`), off by default.

    Attributes:
        enabled: run it (needs the stabilizer, which applies its CoM correction).
    """

    enabled: bool = False


@dataclass
class ZmpAdjustControl(ZmpAdjustParams):
    """The §5.2 adjustment of the plan for the legs' mass (:class:`~conductor_algorithms.zmp_adjust.ZmpAdjustParams`),
    off by default.

    Attributes:
        enabled: adjust the plan (costs one multibody ZMP of the plan and one more plan per
            iteration, ``docs/balance.md``).
    """

    enabled: bool = False


@dataclass
class Controllers:
    """The ``controllers`` section of a walking script: which chapter-5 controllers run.

    Attributes:
        lqi: LQI balance (§5.1).
        zmp_adjust: ZMP reference adjustment of the plan (§5.2).
        compliance: lower-body compliance (§5.4–5.5), after the stabilizer.
    """

    lqi: LqiControl = field(default_factory=LqiControl)
    zmp_adjust: ZmpAdjustControl = field(default_factory=ZmpAdjustControl)
    compliance: ComplianceControllers = field(default_factory=ComplianceControllers)


def plan_adjustment(controllers: Controllers) -> ZmpAdjustParams | None:
    """The walking planner's ``zmp_adjust`` option: the §5.2 parameters when enabled, else ``None``."""
    return controllers.zmp_adjust if controllers.zmp_adjust.enabled else None


def add_controllers(ctx: ScriptContext, controllers: Controllers, walking: Walking, rate: float,
                    balance: BalanceParams | None) -> None:
    """Add the enabled controllers and the stabilizer (``balance``; ``None``: off) after ``walking``.

    Raises:
        ConfigError: ``controllers.<name>: ...`` for a controller that needs the stabilizer when it is off.
    """
    plan = walking.plan
    com_inputs = []
    if controllers.lqi.enabled:
        if balance is None:
            raise ConfigError("controllers.lqi: needs the stabilizer (stabilize: true), which applies its "
                              "CoM correction")
        ctx.add(Lqi(ctx.platform, plan.com_height, controllers.lqi, rate=rate))
        com_inputs.append("lqi.com")
    if balance is not None:
        pelvis_inputs = ("plan.pelvis_shift",) if plan.body_com is not None else ()
        ctx.add(Balance(ctx.platform, plan.com_height, walking.robot.com_offset, params=balance, rate=rate,
                        com_inputs=com_inputs, pelvis_inputs=pelvis_inputs))
    add_compliance_controllers(ctx, controllers.compliance, walking, rate)
