"""Leg joints of a double-support stance from pelvis and sole offsets (analytic IK, Eq. 3.42–3.50).

The thesis runs "real-time Inverse Kinematics … while such controllers are
working" (§6.5): the posture controllers move the pelvis and the soles, and
the legs follow. The nominal stance is the platform's home pose in the
support frame (x forward, y left, z up, origin at the sole midpoint): soles
flat at ``(0, ±hip_y, 0)``, pelvis upright at ``(0, 0, home_base_height)``.

Offsets come from state variables under one or more prefixes (``sources``),
summed component by component; a source need not provide every component:

- pelvis: ``<src>.dx``, ``.dy``, ``.dz`` [m], ``.roll``, ``.pitch``, ``.yaw`` [rad]
  (the pelvis orientation is ``Rz(yaw) Ry(pitch) Rx(roll)``);
- soles: ``<src>.lfoot.pitch``, ``.lfoot.roll`` [rad], ``.lfoot.dz`` [m], the same for ``rfoot``
  (a sole's orientation is ``Ry(pitch) Rx(roll)``, its height ``dz`` above the stance).

CRPC writes ``crpc.cmd.*``; a task that leans the body (the pushing posture)
writes its own prefix. An unreachable stance keeps the previous references
and is counted in :meth:`metrics`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from conductor.algorithm import Algorithm
from conductor.platform import Platform
from conductor.state import Schema, State
from conductor_algorithms.ik import LEG_JOINTS, UnreachableError, rot_x, rot_y, rpy, solve_legs

#: Offset components in the order of :attr:`StanceIk.offsets`.
COMPONENTS = ("dx", "dy", "dz", "roll", "pitch", "yaw",
              "lfoot.pitch", "lfoot.roll", "lfoot.dz", "rfoot.pitch", "rfoot.roll", "rfoot.dz")


class StanceIk(Algorithm):
    """Solve both legs for the nominal stance plus the summed offsets (see the module docstring).

    Args:
        platform: the robot.
        sources: prefixes whose ``<prefix>.<component>`` variables are summed.
        bias: constant offsets by component name (e.g. ``{"pitch": 0.05}``), added to every tick's sum:
            a stance that starts off the nominal one.
    """

    name = "stance_ik"
    writes = {"legs": tuple(f"joint.{j}.ref" for j in LEG_JOINTS)}

    def __init__(self, platform: Platform, sources: Sequence[str] = ("crpc.cmd",),
                 bias: Mapping[str, float] | None = None):
        super().__init__(platform)
        if not sources:
            raise ValueError("stance_ik: sources must name at least one prefix")
        unknown = sorted(set(bias or {}) - set(COMPONENTS))
        if unknown:
            raise ValueError(f"stance_ik: unknown bias components {unknown} (known: {', '.join(COMPONENTS)})")
        self.bias = np.array([float((bias or {}).get(c, 0.0)) for c in COMPONENTS])
        """Constant offsets added every tick, in :data:`COMPONENTS` order."""
        self.sources = tuple(sources)
        self.reads = tuple(f"{s}.*" for s in self.sources)
        self.offsets = np.zeros(len(COMPONENTS))
        """This tick's summed offsets, in :data:`COMPONENTS` order."""
        self.unreachable = 0
        """Ticks whose stance was out of the legs' reach."""
        self._terms: list[tuple[int, int]] = []

    def bind(self, schema: Schema) -> None:
        """Resolve the leg references and every offset variable the sources provide."""
        super().bind(schema)
        self._terms = [(k, schema.index(f"{s}.{c}")) for s in self.sources for k, c in enumerate(COMPONENTS)
                       if f"{s}.{c}" in schema]

    def pelvis_and_soles(self, offsets: np.ndarray) -> tuple[np.ndarray, ...]:
        """Pelvis (position, rotation) and (left, right) sole (position, rotation) for ``offsets``."""
        legs = self.platform.legs
        o = np.asarray(offsets, dtype=float)
        pelvis = np.array([o[0], o[1], self.platform.home_base_height + o[2]])
        pelvis_rot = rpy(o[3:4], o[4:5], o[5:6])[0]
        out = [pelvis, pelvis_rot]
        for sign, (pitch, roll, dz) in ((1.0, o[6:9]), (-1.0, o[9:12])):
            out += [np.array([0.0, sign * legs.hip_y, dz]), (rot_y(np.array([pitch])) @ rot_x(np.array([roll])))[0]]
        return tuple(out)

    def solve(self, offsets: np.ndarray) -> np.ndarray:
        """The twelve leg angles (:data:`LEG_JOINTS` order) of the stance with ``offsets`` [rad].

        Raises:
            UnreachableError: the stance is out of the legs' reach.
        """
        pelvis, pelvis_rot, lpos, lrot, rpos, rrot = self.pelvis_and_soles(offsets)
        return solve_legs(self.platform.legs, pelvis, pelvis_rot, lpos, lrot, rpos, rrot)[0]

    def step(self, state: State) -> None:
        """Sum the offsets and write the leg references."""
        self.offsets[:] = self.bias
        for k, i in self._terms:
            value = state.values[i]
            if np.isfinite(value):
                self.offsets[k] += value
        try:
            self.output("legs").write(state, self.solve(self.offsets))
        except UnreachableError:
            self.unreachable += 1

    def metrics(self) -> dict[str, Any]:
        """Ticks whose stance was out of reach."""
        return {"unreachable_ticks": self.unreachable}
