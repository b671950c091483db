"""Pushes played at physics rate: which forces act on which body at a physics time.

:class:`PushPlayer` turns the world's push schedule (``World.push_schedule``) into the
force on each pushed body for one physics step, and keeps the running figures the
simulators report as ``truth.push.*``: the force of the last step and the impulse
applied so far. A push from ``time`` for ``duration`` acts on every physics step that
starts in ``[time, time + duration)`` (to half a step), so its impulse is
``|force| · duration`` to a step's rounding.
"""

from __future__ import annotations

import numpy as np

from conductor.disturbances import Push


class PushPlayer:
    """The pushes of one run.

    Args:
        pushes: the schedule, any order.
        base_link: body of a push that names none.
    """

    def __init__(self, pushes: list[Push], base_link: str):
        self.pushes = sorted(pushes, key=lambda p: p.time)
        self.base_link = base_link
        #: Sum of the forces of the last physics step [N], world frame.
        self.force = np.zeros(3)
        #: Impulse applied so far, the sum over pushes of |force| · time [N·s].
        self.impulse = 0.0

    @property
    def bodies(self) -> list[str]:
        """Every body a push acts on."""
        return sorted({p.body or self.base_link for p in self.pushes})

    def forces(self, time: float, dt: float, mass: float) -> dict[str, np.ndarray]:
        """Force on each pushed body [N] during the physics step from ``time`` [s] lasting ``dt`` [s],
        for a robot of ``mass`` [kg]; bodies without an active push are absent. Updates the figures."""
        out: dict[str, np.ndarray] = {}
        self.force = np.zeros(3)
        for push in self.pushes:
            if push.time - 0.5 * dt > time:
                break
            if time < push.time + push.duration - 0.5 * dt:
                force = push.force_on(mass)
                body = push.body or self.base_link
                out[body] = out.get(body, 0.0) + force
                self.force = self.force + force
                self.impulse += float(np.linalg.norm(force)) * dt
        return out
