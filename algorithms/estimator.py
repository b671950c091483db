"""State estimator: base and foot positions by leg odometry, CoM and ZMP in the world.

World frame: at start, its origin is the midpoint of the two soles and its x
axis the pelvis heading (the IMU yaw at start); z is up. A simulator that
spawns the pelvis upright at ``(0, 0, home_base_height)`` in the home pose
therefore shares this world frame.

Each tick the pelvis orientation comes from the IMU (minus the start yaw) and
the foot poses relative to the pelvis from forward kinematics. A foot pressing
the ground (``f_z`` above the contact threshold) stays where it is in the
world; the pelvis position is the force-weighted mean of what each such foot
implies; feet in the air follow the pelvis. The CoM is placed with that base
pose, and the ZMP combines both ankle F/T wrenches (Eq. 3.7 per foot, Eq. 6.11
for both). ``est.support`` is +1 on the left foot, -1 on the right, 0 on both
and NaN when no foot is in contact (then ZMP is NaN and the pelvis holds its
last position).
"""

from __future__ import annotations

import numpy as np

from conductor.algorithm import Algorithm
from conductor.errors import StateError
from conductor.model import RobotModel
from conductor.platform import Platform
from conductor.rotations import quat_multiply, quat_to_matrix, yaw_of
from conductor.state import State, Variable
from conductor_algorithms.zmp import combined_zmp

GRAVITY = 9.81
SIDES = ("left", "right")


class StateEstimator(Algorithm):
    """Leg-odometry state estimator; writes ``com.*``, ``zmp.*`` and ``est.*``.

    Args:
        platform: the robot.
        contact_fraction: a foot is in firm contact when its normal force
            exceeds this fraction of the robot's weight.
    """

    name = "estimator"
    reads = ("joint.*.pos", "ft.lfoot.*", "ft.rfoot.*", "imu.pelvis.*")
    writes = {
        "zmp": ("zmp.x", "zmp.y"),
        "com": ("com.x", "com.y", "com.z"),
        "est.base": ("est.base.x", "est.base.y", "est.base.z"),
        "est.lfoot": ("est.lfoot.x", "est.lfoot.y", "est.lfoot.z"),
        "est.rfoot": ("est.rfoot.x", "est.rfoot.y", "est.rfoot.z"),
        "est.fz": ("est.lfoot.fz", "est.rfoot.fz"),
        "est.support": "est.support",
    }

    def __init__(self, platform: Platform, contact_fraction: float = 0.1):
        super().__init__(platform)
        if not 0.0 < contact_fraction < 1.0:
            raise ValueError(f"estimator: contact_fraction must be in (0, 1), got {contact_fraction}")
        self.model = RobotModel(platform)
        self.contact_threshold = contact_fraction * self.model.total_mass * GRAVITY
        """Normal force above which a foot is in firm contact [N]."""
        self.feet = [platform.foot(side) for side in SIDES]
        self._unyaw = np.array([1.0, 0.0, 0.0, 0.0])  # removes the start yaw of the IMU
        self.base_position = np.zeros(3)
        """Estimated pelvis position in the world [m]."""
        self.foot_positions = np.zeros((2, 3))
        """Estimated (left, right) sole centers in the world [m]."""

    def outputs(self) -> list[Variable]:
        """The ``est.*`` variables: base and sole positions, normal forces, support phase."""
        out = [Variable(f"est.base.{a}", "m", "pelvis position, world frame") for a in "xyz"]
        for s in ("lfoot", "rfoot"):
            out += [Variable(f"est.{s}.{a}", "m", "sole center, world frame") for a in "xyz"]
        out += [Variable(f"est.{s}.fz", "N", "vertical ground reaction, world frame") for s in ("lfoot", "rfoot")]
        out.append(Variable("est.support", "1", "support: +1 left, 0 double, -1 right, NaN airborne"))
        return out

    @staticmethod
    def _imu_quat(state: State) -> np.ndarray:
        quat = np.asarray(state.view("imu.pelvis.q[wxyz]"), dtype=float)
        norm = np.linalg.norm(quat)
        if not np.all(np.isfinite(quat)) or norm < 0.5:
            raise StateError(f"estimator: imu.pelvis orientation {quat.tolist()} is not a unit quaternion")
        return quat / norm

    def _base_rotation(self, state: State) -> tuple[np.ndarray, np.ndarray]:
        """Pelvis orientation in the world: (matrix, quaternion w, x, y, z)."""
        quat = quat_multiply(self._unyaw, self._imu_quat(state))
        return quat_to_matrix(quat), quat

    def _relative_feet(self, q: np.ndarray, quat: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Sole poses relative to the pelvis origin, with world axes."""
        return [self.model.foot_pose(side, q, (0.0, 0.0, 0.0), quat) for side in SIDES]

    def _wrenches(self, state: State) -> list[np.ndarray]:
        return [np.asarray(state.view(f"ft.{f.ft_sensor}.*"), dtype=float) for f in self.feet]

    def start(self, state: State) -> None:
        """Fix the world frame: sole midpoint at the origin, x along the pelvis heading."""
        half = 0.5 * yaw_of(quat_to_matrix(self._imu_quat(state)))
        self._unyaw = np.array([np.cos(half), 0.0, 0.0, -np.sin(half)])
        _, quat = self._base_rotation(state)
        q = np.asarray(state.view("joint.*.pos"), dtype=float)
        rel = np.array([p for _, p in self._relative_feet(q, quat)])
        self.base_position = -rel.mean(axis=0)
        self.foot_positions = self.base_position + rel
        self.step(state)

    def step(self, state: State) -> None:
        """Update the leg odometry, then write CoM, ZMP and the ``est.*`` variables."""
        rot, quat = self._base_rotation(state)
        q = np.asarray(state.view("joint.*.pos"), dtype=float)
        rel = self._relative_feet(q, quat)
        wrenches = self._wrenches(state)
        fz = np.array([(r @ w[:3])[2] for (r, _), w in zip(rel, wrenches)])
        weight = np.maximum(fz - self.contact_threshold, 0.0)
        if weight.sum() > 0.0:
            implied = self.foot_positions - np.array([p for _, p in rel])
            self.base_position = weight @ implied / weight.sum()
        for i, (_, p) in enumerate(rel):
            if weight[i] == 0.0:
                self.foot_positions[i] = self.base_position + p
        poses = [(r, self.base_position + p) for r, p in rel]
        zmp = combined_zmp(wrenches, poses, [f.ft_height for f in self.feet], self.contact_threshold)
        com = self.model.com(q, (0.0, 0.0, 0.0), quat) + self.base_position  # same FK pass as the feet
        contact = fz > self.contact_threshold
        support = float("nan") if not contact.any() else 0.0 if contact.all() else (1.0 if contact[0] else -1.0)
        self.output("zmp").write(state, zmp)
        self.output("com").write(state, com)
        self.output("est.base").write(state, self.base_position)
        self.output("est.lfoot").write(state, self.foot_positions[0])
        self.output("est.rfoot").write(state, self.foot_positions[1])
        self.output("est.fz").write(state, fz)
        self.output("est.support").write(state, support)
