"""The four controllers of Cascade Robust Posture Control (thesis §6.5, Eq. 6.13–6.16).

Each is an algorithm plugin that reads the measurement the cascade
(:mod:`conductor_algorithms.crpc`) wrote this tick and, in the phases where
Fig. 6.10 runs it, moves one part of the stance that
:class:`~conductor_algorithms.stance_ik.StanceIk` turns into leg joints:

=======================  =========  ==============================  ============================
controller               equation   drives                          runs in phases
=======================  =========  ==============================  ============================
upper-body orientation   6.13       ``crpc.cmd.roll/pitch``         1–4
ZMP difference           6.14       ``crpc.cmd.<foot>.pitch/roll``  2–4, the leg not selected
mass distributor         6.15       ``crpc.cmd.<foot>.dz``          1, 3, 4 selected leg; 2 other
ZMP (CoM)                6.16       ``crpc.cmd.dx/dy``              3–4
=======================  =========  ==============================  ============================

The thesis writes each law as ``u = K_p · error`` with ``K_p < 10⁻³`` applied
every 5 ms tick to the current posture, i.e. an integrating controller. Here
the same law is written per second, ``u̇ = K · error``, so a gain does not
depend on the control rate: the thesis's ``K_p < 10⁻³`` per tick at 200 Hz is
``K < 0.2 /s`` in these units (times the unit conversions below). Every
output is clipped to a configured range.

Signs (support frame: x forward, y left, z up): a foot whose ZMP is ahead of
the other's gets its toe raised (negative pitch) and one whose ZMP is to the
left gets its left edge raised (positive roll), as the ankle compliance of
:mod:`conductor_algorithms.balance`; a foot carrying more than the other is
lifted (its leg shortened); the CoM moves toward the reference ZMP.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from conductor.algorithm import Algorithm
from conductor.platform import Platform
from conductor.state import State, Variable
from conductor_algorithms.crpc import COM, LEG, OTHER_LEG, ROBUST

#: (F/T name, +1 left / -1 right) of the two feet.
SIDES = (("lfoot", 1), ("rfoot", -1))


class _CascadeController(Algorithm):
    """Shared parts: the phase gate, the gain, the clip and the control period."""

    phases: ClassVar[tuple[int, ...]] = ()

    def __init__(self, platform: Platform, gain: float, limit: float, rate: float | None = None):
        super().__init__(platform)
        if not (gain >= 0.0 and limit >= 0.0):
            raise ValueError(f"{self.name}: gain {gain} and limit {limit} must be >= 0")
        self.gain = gain
        self.limit = limit
        self.dt = 1.0 / (rate or platform.control_rate)

    def active(self, state: State) -> bool:
        """Whether the cascade's current phase runs this controller."""
        return int(state["crpc.phase"]) in self.phases

    def integrate(self, value: np.ndarray, rate: np.ndarray) -> np.ndarray:
        """``value + dt · gain · rate``, clipped to ``±limit``; NaN rates (no contact) leave it."""
        rate = np.where(np.isfinite(rate), rate, 0.0)
        return np.clip(value + self.dt * self.gain * rate, -self.limit, self.limit)


class UpperBodyOrientation(_CascadeController):
    """Eq. 6.13: the commanded pelvis roll and pitch follow ``K (θ_ref - θ_act)`` of the IMU.

    Args:
        platform: the robot.
        gain: ``K`` [1/s].
        limit: largest commanded angle [rad].
        rate: control rate [Hz].
    """

    name = "crpc_orientation"
    reads = ("crpc.phase", "crpc.err.*")
    writes = {"cmd": ("crpc.cmd.roll", "crpc.cmd.pitch")}
    phases = (LEG, OTHER_LEG, COM, ROBUST)

    def __init__(self, platform: Platform, gain: float = 0.5, limit: float = 0.3, rate: float | None = None):
        super().__init__(platform, gain, limit, rate)
        self.command = np.zeros(2)
        """Commanded pelvis roll and pitch in the support frame [rad]."""

    def outputs(self) -> list[Variable]:
        """The commanded upper-body orientation."""
        return [Variable(f"crpc.cmd.{a}", "rad", "commanded pelvis orientation, support frame (Eq. 6.13)")
                for a in ("roll", "pitch")]

    def step(self, state: State) -> None:
        """Integrate the orientation error in the phases that run it."""
        if self.active(state):
            self.command = self.integrate(self.command, np.array(state.view("crpc.err.*")))
        self.output("cmd").write(state, self.command)


class ZmpDifference(_CascadeController):
    """Eq. 6.14: the foot not selected in phase 1 tilts until its ZMP equals the selected foot's.

    Args:
        platform: the robot.
        gain: ``K``, tilt rate per metre of ZMP difference [rad/(m·s)].
        limit: largest foot tilt [rad].
        rate: control rate [Hz].
    """

    name = "crpc_zmp_difference"
    reads = ("crpc.phase", "crpc.leg", "crpc.dzmp.x", "crpc.dzmp.y")
    writes = {f: (f"crpc.cmd.{f}.pitch", f"crpc.cmd.{f}.roll") for f, _ in SIDES}
    phases = (OTHER_LEG, COM, ROBUST)

    def __init__(self, platform: Platform, gain: float = 1.0, limit: float = 0.15, rate: float | None = None):
        super().__init__(platform, gain, limit, rate)
        self.tilts = np.zeros((2, 2))
        """(pitch, roll) of the (left, right) foot targets [rad]."""

    def outputs(self) -> list[Variable]:
        """Each foot's commanded tilt."""
        return [Variable(f"crpc.cmd.{f}.{a}", "rad", "commanded sole tilt, support frame (Eq. 6.14)")
                for f, _ in SIDES for a in ("pitch", "roll")]

    def step(self, state: State) -> None:
        """Tilt the other leg's foot against its ZMP difference to the selected foot."""
        if self.active(state):
            other = -int(state["crpc.leg"])
            i = 0 if other == 1 else 1
            error = other * np.array([state["crpc.dzmp.x"], state["crpc.dzmp.y"]])  # this foot minus the other
            self.tilts[i] = self.integrate(self.tilts[i], np.array([-error[0], error[1]]))
        for i, (f, _) in enumerate(SIDES):
            self.output(f).write(state, self.tilts[i])


class MassDistributor(_CascadeController):
    """Eq. 6.15: one leg at a time shortens while its foot carries more than the other.

    Args:
        platform: the robot.
        gain: ``K``, shortening rate in leg lengths per second per weight of
            force difference [1/s].
        limit: largest leg-length change [m].
        rate: control rate [Hz].
    """

    name = "crpc_mass_distributor"
    reads = ("crpc.phase", "crpc.leg", "crpc.df")
    writes = {"lift": ("crpc.cmd.lfoot.dz", "crpc.cmd.rfoot.dz")}
    phases = (LEG, OTHER_LEG, COM, ROBUST)

    def __init__(self, platform: Platform, gain: float = 0.2, limit: float = 0.03, rate: float | None = None):
        super().__init__(platform, gain, limit, rate)
        legs = platform.legs
        self.scale = (legs.thigh + legs.shin) / (platform.mass * 9.81)
        self.lift = np.zeros(2)
        """Height of the (left, right) foot targets above the stance [m] (leg shortening)."""

    def outputs(self) -> list[Variable]:
        """Each foot's commanded lift."""
        return [Variable(f"crpc.cmd.{f}.dz", "m", "commanded sole lift (leg shortening, Eq. 6.15)") for f, _ in SIDES]

    def step(self, state: State) -> None:
        """Lift this phase's leg by the force difference."""
        if self.active(state):
            leg = int(state["crpc.leg"]) * (-1 if int(state["crpc.phase"]) == OTHER_LEG else 1)
            i = 0 if leg == 1 else 1
            excess = leg * state["crpc.df"]  # this foot's F_z minus the other's
            self.lift[i] = self.integrate(self.lift[i], np.array(self.scale * excess))
        self.output("lift").write(state, self.lift)


class ZmpController(_CascadeController):
    """Eq. 6.16: the CoM moves by ``K (ZMP_ref - ZMP_act)``, the reference being the support center.

    Args:
        platform: the robot.
        gain: ``K`` [1/s].
        limit: largest CoM shift [m].
        rate: control rate [Hz].
    """

    name = "crpc_zmp"
    reads = ("crpc.phase", "crpc.zmp.x", "crpc.zmp.y")
    writes = {"shift": ("crpc.cmd.dx", "crpc.cmd.dy")}
    phases = (COM, ROBUST)

    def __init__(self, platform: Platform, gain: float = 0.3, limit: float = 0.1, rate: float | None = None):
        super().__init__(platform, gain, limit, rate)
        self.shift = np.zeros(2)
        """CoM (pelvis) shift in the support frame [m]."""

    def outputs(self) -> list[Variable]:
        """The commanded CoM shift."""
        return [Variable(f"crpc.cmd.d{a}", "m", "commanded CoM shift, support frame (Eq. 6.16)") for a in "xy"]

    def step(self, state: State) -> None:
        """Move the CoM toward the support center's ZMP."""
        if self.active(state):
            self.shift = self.integrate(self.shift, -np.array([state["crpc.zmp.x"], state["crpc.zmp.y"]]))
        self.output("shift").write(state, self.shift)
