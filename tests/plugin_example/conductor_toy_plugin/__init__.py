"""A tiny third-party plugin: a two-joint platform, an ideal kinematic driver, a sine wave.

It lives outside Conductor's source tree and registers only through entry points,
which is what the plugin test proves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from conductor.algorithm import Algorithm
from conductor.driver import Driver
from conductor.platform import Foot, Joint, LegGeometry, Platform, Sensor

PLATFORM = Platform(
    name="toy_arm",
    description="two-joint toy robot from a third-party package",
    joints=(Joint("J1", -1.0, 1.0, 2.0, 5.0), Joint("J2", -1.0, 1.0, 2.0, 5.0)),
    sensors=(Sensor("pelvis", "imu", "base"),),
    feet=(Foot("left", "base", 0.1, 0.05, "none", 0.0), Foot("right", "base", 0.1, 0.05, "none", 0.0)),
    legs=LegGeometry(0.0, 0.0, 0.1, 0.1, 0.0),
    urdf=Path("toy.urdf"),
    base_link="base",
    mass=1.0,
    home={"J1": 0.1},
)


@dataclass
class KinematicOptions:
    """Options of the ``toy_kinematic`` driver.

    Attributes:
        lag: first-order tracking factor per tick (1 = perfect).
    """

    lag: float = field(default=1.0, metadata={"min": 0.0, "max": 1.0})


class KinematicDriver(Driver[KinematicOptions]):
    """Ideal hardware: measured position equals the last command (the base class runs the lifecycle)."""

    name = "toy_kinematic"
    Options = KinematicOptions

    def _configure(self) -> None:
        self.q = np.array(self.platform.home_pose())
        self.v = np.zeros_like(self.q)
        self.enabled = False

    def _activate(self) -> None:
        self.enabled = True

    def _read(self, state) -> None:
        state.assign("joint.*.pos", self.q)
        state.assign("joint.*.vel", self.v)
        state.assign("joint.*.tau", np.zeros_like(self.q))
        state.assign("imu.pelvis.*", [1, 0, 0, 0, 0, 0, 0, 0, 0, 9.81])

    def _send_targets(self, cmd) -> None:
        if self.enabled:
            new = self.q + self.options.lag * (cmd - self.q)
            self.v = (new - self.q) / self.context.period
            self.q = new

    def _hold(self) -> None:
        self.v = np.zeros_like(self.q)

    def _limp(self) -> None:
        self.enabled = False
        self.v = np.zeros_like(self.q)

    def _close(self) -> None:
        self.enabled = False


class Wave(Algorithm):
    """Moves J1 along a sine wave."""

    name = "toy_wave"
    writes = ("joint.J1.ref",)

    def __init__(self, platform, amplitude: float = 0.3):
        super().__init__(platform)
        self.amplitude = amplitude

    def step(self, state) -> None:
        self.output("joint.J1.ref").write(state, self.amplitude * math.sin(2 * math.pi * state["time"]))
