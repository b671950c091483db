"""Props: objects in the world beyond the terrain. A peg held rigidly in one hand (thesis §6.7).

The peg-in-hole task (``scripts/peg_in_hole.py``) needs a pipe the robot holds;
the hole itself is terrain (``world.terrain.boxes``). ``world.peg`` puts a
cylinder with a rounded tip in the ``<hand>_hand`` link, along the hand's long
axis (``-z`` of the hand frame), its upper end ``grip`` below the wrist point,
its axis ``offset`` off the hand's axis: a grasp the controller does not know
exactly, which the motion-capture stand-in measures. Simulators that support
it (MuJoCo) report the tip as ``truth.peg.tip.*``. The peg adds no mass (the
URDF's links carry explicit inertias, which MuJoCo keeps).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np


@dataclass
class HeldPeg:
    """A rigid peg fixed in a hand.

    Attributes:
        hand: ``left`` or ``right``.
        length: length from its upper end to its tip [m].
        radius: radius [m].
        grip: distance of the upper end below the wrist point, along the hand [m].
        offset_x: offset of the peg's axis along the hand frame's x [m].
        offset_y: offset of the peg's axis along the hand frame's y [m].
    """

    hand: Literal["left", "right"] = "right"
    length: float = field(default=0.15, metadata={"min": 0.01, "max": 1.0})
    radius: float = field(default=0.012, metadata={"min": 0.001, "max": 0.1})
    grip: float = field(default=0.1, metadata={"min": 0.0, "max": 0.5})
    offset_x: float = field(default=0.0, metadata={"min": -0.05, "max": 0.05})
    offset_y: float = field(default=0.0, metadata={"min": -0.05, "max": 0.05})

    def tip(self) -> np.ndarray:
        """The tip in the hand frame [m]."""
        return np.array([self.offset_x, self.offset_y, -(self.grip + self.length)])

    def top(self) -> np.ndarray:
        """The upper end in the hand frame [m]."""
        return np.array([self.offset_x, self.offset_y, -self.grip])

    def nominal_tip(self) -> np.ndarray:
        """Where a controller that knows only ``grip`` and ``length`` expects the tip, hand frame [m]."""
        return np.array([0.0, 0.0, -(self.grip + self.length)])
