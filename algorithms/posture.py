"""Posture hold: the simplest algorithm, writing a fixed joint pose every tick."""

from __future__ import annotations

import numpy as np

from conductor.algorithm import Algorithm
from conductor.errors import ConfigError
from conductor.platform import Platform
from conductor.state import State


class Posture(Algorithm):
    """Hold a joint pose: ``"home"`` (the platform's standing pose), ``"zero"``, or a
    mapping of joint name → angle [rad] over the home pose.

    The safety layer's start-up ramp moves the robot there from its measured pose.
    """

    name = "posture"
    writes = ("joint.*.ref",)

    def __init__(self, platform: Platform, pose: str | dict[str, float] = "home"):
        super().__init__(platform)
        if pose == "zero":
            target = np.zeros(len(platform.joints))
        elif pose == "home" or isinstance(pose, dict):
            target = np.array(platform.home_pose())
            for joint, value in (pose if isinstance(pose, dict) else {}).items():
                try:
                    target[platform.joint_names.index(joint)] = float(value)
                except ValueError:
                    raise ConfigError(f"posture: platform {platform.name} has no joint {joint!r}") from None
        else:
            raise ConfigError(f"posture: pose must be 'home', 'zero' or a joint mapping, got {pose!r}")
        self.target = target

    def step(self, state: State) -> None:
        """Write the target pose to ``joint.*.ref`` (in the platform's joint order, the schema's)."""
        self.output("joint.*.ref").write(state, self.target)


class NoOp(Algorithm):
    """Reads every joint position and writes nothing: the loop benchmark's algorithm."""

    name = "noop"
    reads = ("joint.*.pos",)

    def step(self, state: State) -> None:
        """Touch the joint positions (a realistic read) and return."""
        state.view("joint.*.pos")
