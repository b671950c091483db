"""Cascade Robust Posture Control: the sequence of Fig. 6.10 (thesis §6.5).

The four controllers of :mod:`conductor_algorithms.crpc_controllers` need more
inputs than there are sensors and are coupled through the body, so they run
in phases, each until its goal holds:

0. *settle*: nothing runs until ``start_time`` (the safety ramp, the first contact).
1. *Leg*: the foot with the larger ``F_z`` is selected (``crpc.leg``); the
   upper-body orientation controller (Eq. 6.13) and the mass distributor
   (Eq. 6.15) on the selected leg run until the orientation is at its reference
   and ``F_z`` is shared equally.
2. *Other leg*: the ZMP difference controller (Eq. 6.14) turns the other foot
   until its ZMP equals the selected foot's; the mass distributor now works on
   that leg; the orientation is kept.
3. *CoM*: the ZMP controller (Eq. 6.16) moves the CoM until the total ZMP is at
   the center of the support, with the mass distributor on the selected leg
   (the ZMP difference and orientation loops keep their goals).
4. *robust*: every tolerance of §6.6 held for ``settle`` seconds; the phase-3
   loops keep running, so the posture is held while the arms work.

Eq. 6.13 lists yaw too; it is left out here: the CAN tier's IMU does not
measure it, and holding it against the planted feet makes them creep in the
simulator (measured on the rough plate: the commanded yaw ran to 0.054 rad in
23 s while the error stayed at 0.004 rad).

Each tick this algorithm measures (:func:`conductor_algorithms.robust_posture.measure`,
on low-passed F/T) and writes the measurements the controllers act on, so
each is computed once: ``crpc.df``, ``crpc.dzmp.*``, ``crpc.zmp.*``,
``crpc.err.*``, the feet's ZMPs ``crpc.lzmp.*``/``crpc.rzmp.*``, then
``crpc.phase``, ``crpc.leg`` and ``crpc.converged`` (1 while every tolerance is met).
It must run before the controllers and after the driver's read.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from conductor.algorithm import Algorithm
from conductor.platform import Platform
from conductor.rotations import rpy_from_quat
from conductor.state import State, Variable
from conductor.typed import from_data
from conductor_algorithms.ranges import check_ranges
from conductor_algorithms.robust_posture import FEET, PostureMeasurement, Tolerances, measure

#: Phase numbers written to ``crpc.phase``.
SETTLE, LEG, OTHER_LEG, COM, ROBUST = 0, 1, 2, 3, 4
#: Goals of each phase: the conditions of :meth:`PostureMeasurement.met` that end it.
PHASE_GOALS = {
    LEG: ("force", "orientation"),
    OTHER_LEG: ("foot_zmp", "force", "orientation"),
    COM: ("zmp", "moment", "force", "orientation"),
}
#: The robust-posture conditions of §6.6 (``crpc.converged``).
ROBUST_GOALS = ("force", "moment", "zmp", "orientation")


@dataclass
class CrpcParams:
    """Sequencing of the cascade.

    Attributes:
        start_time: run time at which phase 1 starts [s].
        settle: how long a phase's goals must hold before the next phase [s].
        filter: time constant of the low-pass on the F/T readings [s].
        roll: upper-body roll reference [deg].
        pitch: upper-body pitch reference [deg].
        tolerances: when a condition counts as met.
    """

    start_time: float = field(default=1.5, metadata={"min": 0.0, "max": 600.0})
    settle: float = field(default=0.25, metadata={"min": 0.0, "max": 60.0})
    filter: float = field(default=0.1, metadata={"min": 0.0, "max": 10.0})
    roll: float = field(default=0.0, metadata={"min": -30.0, "max": 30.0})
    pitch: float = field(default=0.0, metadata={"min": -30.0, "max": 30.0})
    tolerances: Tolerances = field(default_factory=Tolerances)

    def __post_init__(self) -> None:
        check_ranges(self)


class CascadeRobustPosture(Algorithm):
    """The CRPC sequence of Fig. 6.10 (see the module docstring).

    Args:
        platform: the robot (two foot F/T sensors and a pelvis IMU).
        params: sequencing, references and tolerances (a mapping is accepted).
        rate: control rate [Hz]; the platform's by default.
    """

    name = "crpc"
    reads = ("time", "ft.lfoot.*", "ft.rfoot.*", "imu.pelvis.q[wxyz]")
    writes = {"status": ("crpc.phase", "crpc.leg", "crpc.converged"), "df": "crpc.df",
              "dzmp": ("crpc.dzmp.x", "crpc.dzmp.y"), "zmp": ("crpc.zmp.x", "crpc.zmp.y"),
              "err": ("crpc.err.roll", "crpc.err.pitch"), "lzmp": ("crpc.lzmp.x", "crpc.lzmp.y"),
              "rzmp": ("crpc.rzmp.x", "crpc.rzmp.y")}

    def __init__(self, platform: Platform, params: CrpcParams | dict | None = None, rate: float | None = None):
        super().__init__(platform)
        if isinstance(params, dict):
            params = from_data(CrpcParams, params, "crpc")
        self.params = params or CrpcParams()
        self.dt = 1.0 / (rate or platform.control_rate)
        self.phase = SETTLE
        """Current phase (0–4)."""
        self.leg = 0
        """Leg selected in phase 1: +1 left, -1 right (0 before)."""
        self.reached: dict[int, float] = {}
        """Run time at which each phase began [s]."""
        self.last: PostureMeasurement | None = None
        """The latest measurement."""
        self._held = 0.0
        self._wrenches: np.ndarray | None = None
        self._reference = np.radians([self.params.roll, self.params.pitch])

    def outputs(self) -> list[Variable]:
        """Phase, selected leg, convergence and the measurements the controllers act on."""
        out = [Variable("crpc.phase", "1", "CRPC phase: 0 settle, 1 leg, 2 other leg, 3 CoM, 4 robust"),
               Variable("crpc.leg", "1", "leg selected in phase 1: +1 left, -1 right"),
               Variable("crpc.converged", "1", "1 while every robust-posture tolerance is met"),
               Variable("crpc.df", "N", "F_z left minus right (Eq. 6.15)")]
        out += [Variable(f"crpc.dzmp.{a}", "m", "left foot ZMP minus right foot ZMP (Eq. 6.14)") for a in "xy"]
        out += [Variable(f"crpc.zmp.{a}", "m", "ZMP from the support center, support frame (Eq. 6.11)") for a in "xy"]
        out += [Variable(f"crpc.err.{a}", "rad", "upper-body orientation error ref - act (Eq. 6.13)")
                for a in ("roll", "pitch")]
        for key in ("lzmp", "rzmp"):
            out += [Variable(f"crpc.{key}.{a}", "m", "foot ZMP M/F at the sensor, foot frame") for a in "xy"]
        return out

    def _tilt(self, state: State) -> np.ndarray:
        quat = np.asarray(state.view("imu.pelvis.q[wxyz]"), dtype=float)
        return rpy_from_quat(quat / np.linalg.norm(quat))[:2]

    def _filtered(self, state: State) -> np.ndarray:
        raw = np.array([state.view(f"ft.{f}.*") for f in FEET], dtype=float)
        if self._wrenches is None or self.params.filter <= 0.0:
            self._wrenches = raw
        else:
            self._wrenches = self._wrenches + (1.0 - math.exp(-self.dt / self.params.filter)) * (raw - self._wrenches)
        return self._wrenches

    def _advance(self, now: float, met: dict[str, bool], fz: np.ndarray) -> None:
        p = self.params
        if self.phase == SETTLE:
            if now + 1e-9 >= p.start_time:
                self.leg = 1 if fz[0] >= fz[1] else -1
                self._enter(LEG, now)
            return
        goals = PHASE_GOALS.get(self.phase, ROBUST_GOALS)
        self._held = self._held + self.dt if all(met[g] for g in goals) else 0.0
        if self.phase < ROBUST and self._held >= p.settle - 1e-9:
            self._enter(self.phase + 1, now)

    def _enter(self, phase: int, now: float) -> None:
        self.phase = phase
        self.reached[phase] = now
        self._held = 0.0

    def step(self, state: State) -> None:
        """Measure, advance the phase, write the ``crpc.*`` measurements."""
        m = measure(self.platform, self._filtered(state), self._tilt(state), self._reference)
        met = m.met(self.params.tolerances)
        self._advance(state["time"], met, m.fz)
        self.last = m
        self.output("status").write(state, (self.phase, self.leg, float(all(met[g] for g in ROBUST_GOALS))))
        self.output("df").write(state, float(m.force_difference))
        self.output("dzmp").write(state, m.zmp_difference)
        self.output("zmp").write(state, m.zmp)
        self.output("err").write(state, m.tilt_error)
        self.output("lzmp").write(state, m.foot_zmp[0])
        self.output("rzmp").write(state, m.foot_zmp[1])

    def metrics(self) -> dict[str, Any]:
        """Phase start times, the time to the robust posture and the last measurement."""
        out: dict[str, Any] = {"phase": self.phase, "leg": {1: "left", -1: "right"}.get(self.leg),
                               "phase_start_s": {str(k): v for k, v in self.reached.items()}}
        if ROBUST in self.reached:
            out["time_to_robust_s"] = self.reached[ROBUST] - self.reached[LEG]
        return out
