"""The emulated boards' view of the shared joint backend: the whole robot's targets and enables.

The boards set a joint's target or enable one channel at a time; :class:`Joints`
keeps the robot's arrays (platform joint order) and hands them to the
:class:`~conductor_drivers.emulation.backend.JointBackend` (a physics world or
:class:`~conductor_drivers.emulation.backend.FirstOrderJoints`) that moves them.
Time is kept by the emulator (:mod:`.boards`), not here.
"""

from __future__ import annotations

import numpy as np

from conductor_drivers.emulation.backend import JointBackend


class Joints:
    """Joint targets and enables of the whole robot, applied to a backend."""

    def __init__(self, backend: JointBackend, n: int):
        self.backend = backend
        self.targets = np.array(backend.joint_state()[0], dtype=float)
        self.enabled = np.zeros(n, dtype=bool)
        backend.set_targets(self.targets)
        backend.set_torque_enabled(self.enabled)

    def set_target(self, index: int, rad: float) -> None:
        """Position target of joint ``index`` [rad]."""
        self.targets[index] = rad
        self.backend.set_targets(self.targets)

    def set_enabled(self, index: int, on: bool) -> None:
        """Torque enable of joint ``index``."""
        self.enabled[index] = on
        self.backend.set_torque_enabled(self.enabled)
