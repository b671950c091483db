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
from conductor.errors import DriverError
from conductor.platform import Foot, Joint, LegGeometry, Platform, Sensor

PLATFORM = Platform(
    name="toy_arm",
    description="two-joint toy robot from a third-party package",
    joints=(Joint("J1", -1.0, 1.0, 2.0, 5.0), Joint("J2", -1.0, 1.0, 2.0, 5.0)),
    sensors=(Sensor("pelvis", "imu", "base"),),
    feet=(Foot("left", "base", 0.1, 0.05, "none", 0.0), Foot("right", "base", 0.1, 0.05, "none", 0.0)),
    legs=LegGeometry(0.0, 0.0, 0.1, 0.1, 0.0),
    urdf=Path(__file__).with_name("toy.urdf"),
    base_link="base",
    mass=1.0,
    home={"J1": 0.1},
)


@dataclass
class KinematicOptions:
    """Options of the ``toy_kinematic`` driver.

    Attributes:
        lag: first-order tracking factor per tick (1 = perfect).
        journal: file that each lifecycle call is appended to, one name a line ("" for none),
            so a test can see what a run in another process told the driver.
        fail_at: read() raises a DriverError once run time reaches this [s]; negative never.
    """

    lag: float = field(default=1.0, metadata={"min": 0.0, "max": 1.0})
    journal: str = ""
    fail_at: float = -1.0


class KinematicDriver(Driver[KinematicOptions]):
    """Ideal hardware: measured position equals the last command (the base class runs the lifecycle)."""

    name = "toy_kinematic"
    Options = KinematicOptions

    def _log(self, call: str) -> None:
        if self.options.journal:
            with open(self.options.journal, "a") as f:
                f.write(call + "\n")

    def _configure(self) -> None:
        self._log("configure")
        self.q = np.array(self.platform.home_pose())
        self.v = np.zeros_like(self.q)
        self.enabled = False

    def _activate(self) -> None:
        self._log("activate")
        self.enabled = True

    def _read(self, state) -> None:
        if 0.0 <= self.options.fail_at <= state["time"]:
            raise DriverError("toy_kinematic: joint J2 encoder stopped answering", kind="no_reply",
                              device="toy encoder 2", ids=(2,), joints=("J2",), hint="check the toy's cable")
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
        self._log("safe_state")
        self.v = np.zeros_like(self.q)

    def _limp(self) -> None:
        self._log("safe_state")
        self.enabled = False
        self.v = np.zeros_like(self.q)

    def _close(self) -> None:
        self._log("close")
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
