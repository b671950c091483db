"""Move the sole targets of leg joint references: how the chapter-5 controllers compose on the legs.

The walking planner writes the twelve leg references, the stabilizer
(:mod:`~conductor_algorithms.balance`) re-solves them from corrected targets, and each
chapter-5 controller that comes after it changes what the legs reach, not the joint
angles directly: :class:`LegTargets` finds the sole poses the references reach in the
pelvis frame (pinocchio forward kinematics), moves them (a sole raised along the pelvis
z axis, tilted about its own pitch and roll axes, or both soles moved horizontally
against a pelvis shift) and solves the legs again with the analytic IK (Eq. 3.42–3.50).
So every controller adds to what the one before it wrote, in a stated order, and none
overwrites another's correction.

The pelvis frame's z axis is the vertical when the torso is planned upright (the
walking planner's default ``torso_roll = torso_pitch = 0``).
"""

from __future__ import annotations

import numpy as np

from conductor.model import RobotModel
from conductor.platform import Platform
from conductor_algorithms.ik import LEG_JOINTS, rot_x, rot_y, solve_legs

SIDES = ("left", "right")


class LegTargets:
    """Forward and inverse kinematics of both legs in the pelvis frame.

    Args:
        platform: the robot.
    """

    def __init__(self, platform: Platform):
        self.platform = platform
        self.model = RobotModel(platform)
        self._q = np.zeros(len(platform.joints))
        self._legs = np.array([platform.joint_names.index(j) for j in LEG_JOINTS])

    def soles(self, legs: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """(rotation (3, 3), sole centre (3,) [m]) of the left and right sole in the pelvis frame
        for leg references ``legs`` (12,) in :data:`~conductor_algorithms.ik.LEG_JOINTS` order [rad]."""
        self._q[self._legs] = legs
        return [self.model.foot_pose(side, self._q) for side in SIDES]

    def moved(self, legs: np.ndarray, raise_by: np.ndarray | None = None, tilts: np.ndarray | None = None,
              shift: np.ndarray | None = None) -> np.ndarray:
        """The leg references that reach the soles of ``legs`` moved (12,) [rad].

        Args:
            legs: leg references, :data:`~conductor_algorithms.ik.LEG_JOINTS` order [rad].
            raise_by: (left, right) raise of each sole along the pelvis z axis [m].
            tilts: (left, right) × (pitch, roll) added about each sole's own axes [rad]
                (``R_sole · R_y(pitch) · R_x(roll)``, as the stabilizer tilts).
            shift: horizontal (x, y) shift of the pelvis against both soles [m].

        Raises:
            UnreachableError: a moved sole is out of the leg's reach (the message names the foot).
        """
        targets = []
        for i, (rot, pos) in enumerate(self.soles(legs)):
            pos = pos.copy()
            if raise_by is not None:
                pos[2] += raise_by[i]
            if shift is not None:
                pos[:2] -= shift
            if tilts is not None:
                rot = rot @ rot_y(np.array([tilts[i][0]]))[0] @ rot_x(np.array([tilts[i][1]]))[0]
            targets += [pos[None], rot]
        return solve_legs(self.platform.legs, np.zeros((1, 3)), np.eye(3)[None], *targets)[0]
