"""The compliance part of a walking script's chapter-5 controllers, and their tick order.

:class:`ComplianceControllers` holds one field per controller, each with ``enabled`` and
its parameters (off by default). :func:`add_compliance_controllers` adds the enabled ones
after the stabilizer (``balance``, or after the walking planner when the stabilizer is
off), in this tick order; each reads the twelve leg references the algorithm before it
wrote and moves what the legs reach (:class:`~conductor_algorithms.leg_targets.LegTargets`),
so each adds its correction to the ones before it:

1. ``compliance`` (:mod:`.compliance`, §5.4–5.5): raises and tilts each sole target
   (``comp.<foot>.z/pitch/roll``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from conductor.script import ScriptContext
from conductor_algorithms.compliance import Compliance, ComplianceParams
from conductor_algorithms.walking import Walking


@dataclass
class ComplianceControl(ComplianceParams):
    """Lower-body compliance with landing detection and the stiffness map (§5.4–5.5), off by default.

    Attributes:
        enabled: run it.
    """

    enabled: bool = False


@dataclass
class ComplianceControllers:
    """The compliance controllers of chapter 5 a walking script switches on.

    Attributes:
        landing: lower-body compliance (§5.4–5.5, :mod:`~conductor_algorithms.compliance`).
    """

    landing: ComplianceControl = field(default_factory=ComplianceControl)


def add_compliance_controllers(ctx: ScriptContext, controllers: ComplianceControllers, walking: Walking,
                               rate: float) -> None:
    """Add the enabled controllers to ``ctx``, after the stabilizer (module docstring for the order)."""
    walk = walking.params
    if controllers.landing.enabled:
        ctx.add(Compliance(ctx.platform, walk.ssp, walk.dsp, params=controllers.landing, rate=rate))
