"""Arm inverse kinematics on the pinocchio model: a hand's tool point to a position, its axis to a direction.

The arm chain is the platform's own (``SP SR SY EB WY WP WR``, as many as it
has: 4 on Mini-Hubo, 6 on Hubo2+, 7 on DRC-Hubo); everything else, the
floating base included, stays where ``q`` and the base pose put it. Each
iteration is :func:`conductor_algorithms.diff_ik.bounded_step` on the frame
Jacobian of ``<side>_hand``, so no solution leaves the model's joint limits:
a target out of reach ends with the arm at its limit and the remaining error
reported, never with a limit crossed.
"""

from __future__ import annotations

import xml.etree.ElementTree as ElementTree
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from conductor.errors import ConfigError
from conductor.model import RobotModel
from conductor.platform import Platform
from conductor.world import World
from conductor_algorithms.diff_ik import axis_task, bounded_step, joint_limits, orientation_error, tool_point
from conductor_algorithms.ranges import check_ranges

#: Arm joint suffixes in chain order (hubo-ach); a platform has a prefix of them.
ARM_SUFFIXES = ("SP", "SR", "SY", "EB", "WY", "WP", "WR")
#: The hand's long axis in its own frame: the hand hangs along -z in the zero pose.
HAND_AXIS = np.array([0.0, 0.0, -1.0])


def require_no_self_collision(world: World, where: str, task: str) -> None:
    """Refuse an arm task in a world whose robot collides with itself (``world.self_collision``).

    The platforms' collision boxes of forearm and hand overlap once the wrist
    bends (they are two links apart, so self-collision does not exempt them),
    and the forearms touch the torso in the pushing posture: on Hubo2+ those
    contacts loaded each wrist F/T with -356 N before any push, and the wrist
    force is what the arm tasks measure.

    Raises:
        ConfigError: naming ``world.self_collision`` (``where``: the config's name).
    """
    if world.self_collision:
        raise ConfigError(f"{where}: world.self_collision: {task} needs it false (the URDFs' forearm and hand "
                          "collision boxes overlap when the wrist bends, and that contact passes through the "
                          "wrist F/T); set world.self_collision=false")


def hand_length(platform: Platform, side: str) -> float:
    """Wrist point to the far end of the ``<side>_hand`` collision box along :data:`HAND_AXIS` [m], from the URDF.

    Raises:
        ValueError: the URDF has no such link or it has no collision box.
    """
    link = ElementTree.parse(platform.urdf).getroot().find(f"link[@name='{side}_hand']")
    box = None if link is None else link.find("collision/geometry/box")
    if box is None:
        raise ValueError(f"platform {platform.name}: URDF {platform.urdf} has no collision box on link {side}_hand")
    origin = link.find("collision/origin")
    center = np.array(origin.get("xyz", "0 0 0").split(), dtype=float) if origin is not None else np.zeros(3)
    size = np.array(box.get("size").split(), dtype=float)
    return float(center @ HAND_AXIS + 0.5 * size[2])


@dataclass
class IkParams:
    """Iteration settings of the differential IK.

    Attributes:
        iterations: most steps per solve.
        tolerance: position error [m] (and axis error [rad] times ``axis_weight``) that ends a solve.
        damping: ``λ`` of the damped least squares [m/rad].
        max_step: largest joint change per step [rad].
        axis_weight: weight of the axis error against the position error [m/rad].
    """

    iterations: int = field(default=30, metadata={"min": 1, "max": 1000})
    tolerance: float = field(default=1e-4, metadata={"min": 1e-9, "max": 0.1})
    damping: float = field(default=1e-3, metadata={"min": 0.0, "max": 1.0})
    max_step: float = field(default=0.2, metadata={"min": 1e-4, "max": 3.2})
    axis_weight: float = field(default=0.2, metadata={"min": 0.0, "max": 10.0})

    def __post_init__(self) -> None:
        check_ranges(self)


@dataclass
class ArmSolution:
    """What :meth:`ArmIk.solve` returns.

    Attributes:
        q: every joint in platform order, the arm's solved [rad].
        position_error: distance of the tool point from its target [m].
        axis_error: angle of the hand from its target orientation, or of its axis from the target
            direction [rad] (0 without either).
        iterations: steps taken.
        at_limit: arm joints that ended at a joint limit.
    """

    q: np.ndarray
    position_error: float
    axis_error: float
    iterations: int
    at_limit: list[str]


class ArmIk:
    """Differential IK of one arm (see the module docstring).

    Args:
        platform: the robot.
        side: ``"left"`` or ``"right"``.
        tool: the controlled point in the hand frame [m] (e.g. a peg tip); the wrist by default.
        params: iteration settings.
        model: a :class:`RobotModel` to share; one is built otherwise.
    """

    def __init__(self, platform: Platform, side: str, tool: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 params: IkParams | None = None, model: RobotModel | None = None):
        if side not in ("left", "right"):
            raise ValueError(f"arm IK: side must be 'left' or 'right', got {side!r}")
        self.model = model or RobotModel(platform)
        self.params = params or IkParams()
        self.frame = f"{side}_hand"
        self.model.frame_id(self.frame)  # raises naming the platform when absent
        prefix = side[0].upper()
        self.joints = [prefix + s for s in ARM_SUFFIXES if prefix + s in platform.joint_names]
        """Arm joints solved, in chain order."""
        if not self.joints:
            raise ValueError(f"platform {platform.name} has no {side} arm joints")
        self.index = np.array([platform.joint_names.index(j) for j in self.joints])
        lower, upper = joint_limits(self.model)
        self.lower, self.upper = lower[self.index], upper[self.index]
        self.tool = np.asarray(tool, dtype=float)

    def tool_pose(self, q: np.ndarray, base_position=(0.0, 0.0, 0.0),
                  base_quat=(1.0, 0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
        """(hand rotation (3, 3), tool point (3,) [m]) in the world for joints ``q``."""
        rot, point, _ = tool_point(self.model, self.frame, self.tool, q, base_position, base_quat)
        return rot, point

    def _task(self, q: np.ndarray, target: np.ndarray, axis: np.ndarray | None, rotation: np.ndarray | None,
              base_position, base_quat) -> tuple[np.ndarray, np.ndarray, float, float]:
        """Stacked rows and error of the position and orientation tasks, and their two error norms."""
        rot, point, jac = tool_point(self.model, self.frame, self.tool, q, base_position, base_quat)
        jac = jac[:, 6 + self.index]
        rows, error = [jac[:3]], [target - point]
        if rotation is not None:
            turn_rows, turn = jac[3:], orientation_error(rot, rotation)
        elif axis is not None:
            turn_rows, turn = axis_task(rot, jac[3:], HAND_AXIS, axis)
        else:
            return rows[0], error[0], float(np.linalg.norm(error[0])), 0.0
        w = self.params.axis_weight
        return (np.vstack([rows[0], w * turn_rows]), np.concatenate([error[0], w * turn]),
                float(np.linalg.norm(error[0])), float(np.linalg.norm(turn)))

    def candidates(self, q: np.ndarray, target: np.ndarray, seeds: Sequence[Mapping[str, float]],
                   axis: np.ndarray | None = None, rotation: np.ndarray | None = None,
                   base_position=(0.0, 0.0, 0.0), base_quat=(1.0, 0.0, 0.0, 0.0)) -> list[ArmSolution]:
        """:meth:`solve` from ``q`` and from ``q`` with each seed's joints set (e.g. ``{"RWY": pi}``).

        A local solver started at the home pose can stall against a joint limit
        when the solution lies across the joint's range (Hubo2+'s wrist pitch
        bends up to 0.35 rad one way: a hand pointing down past a forward
        forearm needs the wrist yaw turned half a turn first); and one target
        has several arm configurations, which a caller may choose among.
        """
        out = []
        for seed in [{}, *seeds]:
            start = np.array(q, dtype=float)
            for name, value in seed.items():
                if name not in self.joints:
                    raise ValueError(f"arm IK: seed joint {name!r} is not in the arm {self.joints}")
                start[self.index[self.joints.index(name)]] = value
            out.append(self.solve(start, target, axis, rotation, base_position, base_quat))
        return out

    def solve_seeded(self, q: np.ndarray, target: np.ndarray, seeds: Sequence[Mapping[str, float]],
                     axis: np.ndarray | None = None, rotation: np.ndarray | None = None,
                     base_position=(0.0, 0.0, 0.0), base_quat=(1.0, 0.0, 0.0, 0.0)) -> ArmSolution:
        """The best of :meth:`candidates` (least position error plus weighted orientation error)."""
        found = self.candidates(q, target, seeds, axis, rotation, base_position, base_quat)
        return min(found, key=lambda sol: sol.position_error + self.params.axis_weight * sol.axis_error)

    def solve(self, q: np.ndarray, target: np.ndarray, axis: np.ndarray | None = None,
              rotation: np.ndarray | None = None, base_position=(0.0, 0.0, 0.0),
              base_quat=(1.0, 0.0, 0.0, 0.0), iterations: int | None = None) -> ArmSolution:
        """Move the tool point to ``target`` [m] (world) and orient the hand.

        Orientation, optional: ``rotation`` (3, 3) fixes the whole hand frame (an
        arm of 6 or more joints); else ``axis`` turns the hand's long axis
        (:data:`HAND_AXIS`) along that world direction, its spin left free. Starts
        from ``q`` (platform order; the arm's entries clipped into their limits)
        and returns the whole vector with the arm's entries solved.
        ``iterations`` caps the steps of this call (a loop re-solving every tick
        from the last solution needs few).
        """
        p = self.params
        cap = p.iterations if iterations is None else iterations
        q = np.array(q, dtype=float)
        q[self.index] = np.clip(q[self.index], self.lower, self.upper)
        target = np.asarray(target, dtype=float)
        axis = None if axis is None else np.asarray(axis, dtype=float)
        rotation = None if rotation is None else np.asarray(rotation, dtype=float)
        for it in range(cap + 1):
            rows, error, pos_err, turn_err = self._task(q, target, axis, rotation, base_position, base_quat)
            if max(pos_err, p.axis_weight * turn_err) <= p.tolerance or it == cap:
                break
            arm = q[self.index]
            step = bounded_step(rows, error, np.maximum(self.lower - arm, -p.max_step),
                                np.minimum(self.upper - arm, p.max_step), p.damping)
            q[self.index] = np.clip(arm + step, self.lower, self.upper)
        arm = q[self.index]
        at_limit = [j for j, a, lo, hi in zip(self.joints, arm, self.lower, self.upper)
                    if a <= lo + 1e-9 or a >= hi - 1e-9]
        return ArmSolution(q, pos_err, turn_err, it, at_limit)
