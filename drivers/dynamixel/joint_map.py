"""Joint angles ↔ servo units for one robot, vectorized over the platform's joints.

For joint *j* with servo direction ``d``, zero offset ``z`` (table value plus
the robot's calibration trim) and position scale ``s`` [rad/unit]:
``q = d · s · (raw − z)`` and ``raw = z + d · q / s``. Velocities and torques
carry the direction only. A joint limit beyond the servo's travel cannot be
reached, so the usable limits are the intersection of the two.
"""

from __future__ import annotations

import numpy as np

from conductor.errors import ConfigError
from conductor.platform import Platform
from conductor_platforms.dynamixel_tables import ServoTable

from .calibration import Calibration
from .control_table import ControlTable
from .models import servo_model


class JointMap:
    """Per-joint servo ids, directions, zeros and conversions, in platform joint order.

    Args:
        platform: the robot.
        table: its servo table (one model for every joint: SYNC_WRITE needs one layout).
        calibration: the robot's zero trims, or None.
    """

    def __init__(self, platform: Platform, table: ServoTable, calibration: Calibration | None = None):
        names = platform.joint_names
        try:
            specs = [table.servo(j) for j in names]
        except KeyError as exc:
            raise ConfigError(f"platform {platform.name}: {exc.args[0]}") from None
        extra = sorted({s.joint for s in table.servos} - set(names))
        if extra:
            raise ConfigError(f"platform {platform.name}: servo table names unknown joints {extra}")
        models = {s.model for s in specs}
        if len(models) != 1:
            raise ConfigError(f"platform {platform.name}: servo table mixes models {sorted(models)}")
        trims = dict(calibration.zero_trim) if calibration else {}
        unknown = sorted(set(trims) - set(names))
        if unknown:
            raise ConfigError(f"calibration for {platform.name}: zero_trim names unknown joints {unknown}")
        self.platform = platform
        self.table = table
        #: The servo model's control table.
        self.model: ControlTable = servo_model(models.pop())
        self.names = names
        self.ids = np.array([s.id for s in specs])
        self.direction = np.array([s.direction for s in specs], dtype=float)
        self.zero = np.array([s.zero + trims.get(s.joint, 0) for s in specs], dtype=float)
        goal = self.model["goal_position"]
        #: Radians per position unit.
        self.scale = goal.scale
        self._goal, self._velocity = goal, self.model["present_velocity"]
        self._effort = self.model[self.model.effort_register]
        travel = self._travel()
        ends = np.sort(self.direction[:, None] * self.scale * (travel[None, :] - self.zero[:, None]), axis=1)
        requested = np.array([[j.lower, j.upper] for j in platform.joints])
        #: Usable joint limits [rad]: platform limits within the servo travel, shape (N, 2).
        self.limits = np.column_stack(
            [np.maximum(requested[:, 0], ends[:, 0]), np.minimum(requested[:, 1], ends[:, 1])]
        )
        empty = [n for n, (lo, hi) in zip(names, self.limits) if lo >= hi]
        if empty:
            raise ConfigError(f"platform {platform.name}: joints {empty} have no range inside their servo's travel")
        #: Joints whose platform limits exceed the servo travel.
        self.narrowed = [n for n, r, u in zip(names, requested, self.limits) if not np.allclose(r, u)]

    def _travel(self) -> np.ndarray:
        """Raw goal range in position mode: RX angle limits, X position limits (factory values)."""
        model = self.model
        if "cw_angle_limit" in model:
            return np.array([model["cw_angle_limit"].default, model["ccw_angle_limit"].default], dtype=float)
        return np.array([model["min_position_limit"].default, model["max_position_limit"].default], dtype=float)

    def names_of(self, ids) -> tuple[str, ...]:
        """The joints driven by servo ``ids`` (ids of sensor nodes name none)."""
        where = {int(i): k for k, i in enumerate(self.ids)}
        return tuple(self.names[where[int(i)]] for i in ids if int(i) in where)

    def goals(self, q: np.ndarray) -> np.ndarray:
        """Raw goal positions for joint angles ``q`` [rad], clipped to :attr:`limits`."""
        q = np.clip(q, self.limits[:, 0], self.limits[:, 1])
        return np.rint(self.zero + self.direction * q / self.scale).astype(np.int64)

    def positions(self, raw: np.ndarray) -> np.ndarray:
        """Joint angles [rad] of raw present positions."""
        return self.direction * self.scale * (raw - self.zero)

    def velocities(self, raw: np.ndarray) -> np.ndarray:
        """Joint velocities [rad/s] of raw present velocities."""
        return self.direction * self._velocity.to_si(raw)

    def torques(self, raw: np.ndarray) -> np.ndarray:
        """Joint torques [N·m] of raw present load or current."""
        return self.direction * self._effort.to_si(raw) * self.model.torque_per_effort

    def servo_angles(self, q: np.ndarray) -> np.ndarray:
        """Servo angles (from raw 0) [rad] of joint angles (for the physics-backed emulator)."""
        return self.scale * self.zero + self.direction * q
