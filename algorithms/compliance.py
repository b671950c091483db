"""Lower-body compliance: a virtual suspension in each leg (thesis §5.4–5.5, Eq. 5.11–5.15).

Each leg carries a virtual mass-spring-damper (Fig. 5.6) driven by the ankle F/T:

    m ẍ + b ẋ + k x = F_meas − F_ref                                  (Eq. 5.11)

``x`` raises the sole target (the leg shortens when the foot is loaded more than its
reference). The **moment compliance** is the same law with ``x = θ``, the ankle pitch
and roll, driven by the moment about the sole centre with ``M_ref = 0`` (the sole flat on
the ground, §5.4); it is faster than the force compliance (its natural frequency is
validated to be higher), since force and moments are sensed together.

Force references and stiffness per phase (the stiffness map, :mod:`.stiffness_map`):
the supporting leg ``F_ref = W_t`` with ``k_ssp``; in double support the references of
the normalized reference ZMP (Eq. 5.12–5.13) and the variable stiffness ``k(w)``
(Eq. 5.14–5.15). Eq. 5.14 is written with the full deflection, ``m ẍ + b ẋ + k(w) x =
F_meas``; at the reference load that deflection is ``F_ref / k(w) = W_t / k_ssp``, the same
for both legs all through the DSP, and only lowers the pelvis. Measured from it, Eq. 5.14
is Eq. 5.11 with ``k = k(w)``, which is what is integrated, so the models join without a
jump at the phase changes.

**Landing** (Fig. 5.7): in the second half of the swing the leg runs Eq. 5.11 with
``F_ref = 0`` and the soft ``k_land``. A contact before the planned landing
(``F_meas > threshold``, an *early landing*) bends the leg and absorbs the impact while
the plan keeps lowering the foot; below the threshold the foot is taken as in the air
(input 0). When the plan lands the foot and the F/T reads no contact (a *late landing*),
a negative force ``-F_late`` drives the leg, without a spring, to extend at
``F_late / b`` until contact, at most ``max_extension``. The moment compliance acts on the
landing foot from its contact until it carries half of the weight. In the first half of
the swing both are removed (time constant ``lift_return``), so the swing foot follows
its trajectory.

Parameters are stated per robot size: ``k_ssp = W_t / (deflection · leg)``, ``m =
k_ssp / (2π frequency)²``, ``b = 2 ζ sqrt(k_ssp m)``; ``k_land`` and ``k_dsp`` are shares of
``k_ssp``. The ankle: ``k_θ = W_t · l_sole/2 / moment_deflection`` (the tilt the moment of the
whole weight at the sole's toe would make), inertia and damping from its frequency and
damping ratio. Each model is integrated by backward Euler (stable at any rate).

It comes after the stabilizer in the tick: it reads the twelve leg references written
before it and moves their sole targets (:class:`~conductor_algorithms.leg_targets.LegTargets`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from conductor.algorithm import Algorithm
from conductor.platform import Platform
from conductor.state import State, Variable
from conductor_algorithms.ik import LEG_JOINTS, UnreachableError
from conductor_algorithms.leg_targets import LegTargets
from conductor_algorithms.lipm import GRAVITY
from conductor_algorithms.ranges import check_ranges
from conductor_algorithms.stiffness_map import LegPhase, force_references, normalized_zmp, stiffness

#: (plan and F/T name, foot side) of the two feet.
FEET = (("lfoot", "left"), ("rfoot", "right"))
#: ``plan.support`` codes.
DOUBLE, LEFT, RIGHT = 0, 1, 2


@dataclass
class ComplianceParams:
    """Virtual suspension of the legs (module docstring for the laws).

    Attributes:
        deflection: leg shortening under the whole weight in single support, in leg
            lengths (thigh + shin): ``k_ssp = W_t / (deflection · leg)``.
        frequency: natural frequency of the single-support model ``sqrt(k_ssp / m)`` [Hz].
        damping_ratio: ``ζ = b / (2 sqrt(k_ssp m))``.
        landing_deflection: the same for the landing model, ``k_land = W_t / (landing_deflection · leg)``;
            also the floor of ``k(w)`` in the DSP.
        ready_deflection: the same for the walk-ready model ``k_dsp`` (both feet down, not
            walking; and the DSP when ``dsp_model`` is ``constant``).
        dsp_model: double support: ``variable`` (Eq. 5.14–5.15), ``constant`` (``k_dsp``,
            the impedance of Fig. 5.7) or ``none`` (no force compliance in the DSP; not ``off``,
            which YAML reads as false).
        late_force: ``F_late`` pushing a late leg down, a share of ``W_t``.
        max_extension: largest extension of a late leg, in leg lengths.
        max_retraction: largest shortening, in leg lengths.
        lift_return: time constant removing the displacements in the first half of the swing [s].
        threshold: contact threshold on the F/T's normal force, a share of ``W_t``.
        moment: run the moment compliance.
        moment_deflection: ankle tilt under the moment of the whole weight at the toe [rad].
        moment_frequency: natural frequency of the moment compliance [Hz] (above ``frequency``).
        moment_damping_ratio: its damping ratio.
        max_tilt: largest tilt of the moment compliance [rad].
    """

    deflection: float = field(default=0.02, metadata={"min": 1e-4, "max": 1.0})
    frequency: float = field(default=4.0, metadata={"min": 0.1, "max": 50.0})
    damping_ratio: float = field(default=1.0, metadata={"min": 0.05, "max": 10.0})
    landing_deflection: float = field(default=0.2, metadata={"min": 1e-4, "max": 10.0})
    ready_deflection: float = field(default=0.04, metadata={"min": 1e-4, "max": 10.0})
    dsp_model: Literal["variable", "constant", "none"] = "variable"
    late_force: float = field(default=0.1, metadata={"min": 0.0, "max": 2.0})
    max_extension: float = field(default=0.06, metadata={"min": 0.0, "max": 0.5})
    max_retraction: float = field(default=0.08, metadata={"min": 0.0, "max": 0.5})
    lift_return: float = field(default=0.04, metadata={"min": 0.001, "max": 10.0})
    threshold: float = field(default=0.05, metadata={"min": 0.0, "max": 1.0})
    moment: bool = True
    moment_deflection: float = field(default=0.3, metadata={"min": 1e-3, "max": 10.0})
    moment_frequency: float = field(default=10.0, metadata={"min": 0.1, "max": 100.0})
    moment_damping_ratio: float = field(default=1.0, metadata={"min": 0.05, "max": 10.0})
    max_tilt: float = field(default=0.15, metadata={"min": 0.0, "max": 1.0})

    def __post_init__(self) -> None:
        check_ranges(self)
        if self.moment and self.moment_frequency <= self.frequency:
            raise ValueError(f"moment_frequency: {self.moment_frequency} Hz must be above the force "
                             f"compliance's frequency {self.frequency} Hz (§5.4: the moment compliance is faster)")


@dataclass
class Suspension:
    """A mass-spring-damper ``m ẍ + b ẋ + k x = u`` per axis, stepped by backward Euler.

    The mass and damping of each step come from the stiffness, the natural frequency and
    the damping ratio (``m = k / ω²``, ``b = 2 ζ sqrt(k m)``), so the models of the
    stiffness map (Fig. 5.8) are equally fast whatever their stiffness.

    Attributes:
        omega: natural frequency ``ω`` [rad/s].
        zeta: damping ratio ``ζ``.
        x: displacement [m or rad].
        v: rate [m/s or rad/s].
    """

    omega: float
    zeta: float
    x: np.ndarray
    v: np.ndarray

    def step(self, force: np.ndarray | float, stiffness: float, dt: float, spring: bool = True) -> None:
        """Advance by ``dt`` [s] under ``force`` [N or N·m] with the model of ``stiffness``
        [N/m or N·m/rad]; ``spring=False`` keeps its mass and damping without the spring."""
        mass = stiffness / self.omega**2
        damping = 2.0 * self.zeta * stiffness / self.omega
        k = stiffness if spring else 0.0
        self.v = (mass * self.v + dt * (force - k * self.x)) / (mass + dt * damping + dt * dt * k)
        self.x = self.x + dt * self.v

    def relax(self, dt: float, tau: float) -> None:
        """Remove the displacement with time constant ``tau`` [s], the rate with it."""
        self.v = -self.x / tau
        self.x = self.x * math.exp(-dt / tau)


class Compliance(Algorithm):
    """Force and moment compliance of both legs with landing detection (Eq. 5.11–5.15).

    Args:
        platform: the robot.
        ssp: the walk's single-support duration [s] (the landing half starts at ``ssp / 2``).
        dsp: its double-support duration [s] (both feet down for longer: walk-ready).
        params: the suspension.
        rate: control rate [Hz]; the platform's by default.
    """

    name = "compliance"
    reads = ("time", "plan.*", "ft.lfoot.*", "ft.rfoot.*", *(f"joint.{j}.ref" for j in LEG_JOINTS))
    writes = {"legs": tuple(f"joint.{j}.ref" for j in LEG_JOINTS), "comp": "comp.*"}

    def __init__(self, platform: Platform, ssp: float, dsp: float, params: ComplianceParams | None = None,
                 rate: float | None = None):
        super().__init__(platform)
        p = self.params = params or ComplianceParams()
        self.ssp, self.dsp = ssp, dsp
        self.dt = 1.0 / (rate or platform.control_rate)
        self.weight = platform.mass * GRAVITY
        self.leg = platform.legs.thigh + platform.legs.shin
        self.k_ssp = self.weight / (p.deflection * self.leg)
        """Single-support stiffness [N/m]."""
        self.k_land = self.weight / (p.landing_deflection * self.leg)
        """Landing stiffness [N/m]."""
        self.k_dsp = self.weight / (p.ready_deflection * self.leg)
        """Walk-ready stiffness [N/m]."""
        self.force = [Suspension(2.0 * math.pi * p.frequency, p.damping_ratio, np.zeros(()), np.zeros(()))
                      for _ in FEET]
        """The force compliance of the left and right leg (``x`` raises the sole) [m]."""
        feet = [platform.foot(side) for _, side in FEET]
        self.k_tilt = self.weight * 0.5 * feet[0].length / p.moment_deflection
        """Moment compliance stiffness [N·m/rad]."""
        self.tilt = [Suspension(2.0 * math.pi * p.moment_frequency, p.moment_damping_ratio, np.zeros(2),
                                np.zeros(2)) for _ in FEET]
        """The moment compliance of the left and right ankle, (pitch, roll) [rad]."""
        self.ft_height = [f.ft_height for f in feet]
        self.phase = [LegPhase.READY, LegPhase.READY]
        self.early_landings = 0
        """Landings whose contact came before the planned landing."""
        self.late_landings = 0
        """Landings with no contact at the planned landing."""
        self.unreachable = 0
        """Ticks whose moved soles were out of reach (the references before it were kept)."""
        self._targets = LegTargets(platform)
        self._single_since: float | None = None
        self._single_end: float | None = None
        self._last_support = DOUBLE
        self._landed = [False, False]

    def outputs(self) -> list[Variable]:
        """Per foot: displacement, tilts, stiffness, force reference and phase (``comp.<foot>.*``)."""
        out = []
        for key, _ in FEET:
            out += [Variable(f"comp.{key}.z", "m", "sole raised by the force compliance"),
                    Variable(f"comp.{key}.pitch", "rad", "sole pitch of the moment compliance"),
                    Variable(f"comp.{key}.roll", "rad", "sole roll of the moment compliance"),
                    Variable(f"comp.{key}.k", "N/m", "force compliance stiffness (stiffness map)"),
                    Variable(f"comp.{key}.fref", "N", "force reference"),
                    Variable(f"comp.{key}.phase", "1", "0 ready, 1 support, 2 DSP, 3 lift, 4 landing, 5 late")]
        return out

    def _phases(self, state: State, fz: np.ndarray) -> list[LegPhase]:
        """Each leg's phase from the plan's support and the F/T (late landings)."""
        t, support = state["time"], int(state["plan.support"])
        if support != DOUBLE and self._last_support == DOUBLE:
            self._single_since = t
        if support == DOUBLE and self._last_support != DOUBLE:
            self._single_end = t
        self._last_support = support
        contact = fz > self.params.threshold * self.weight
        if support == DOUBLE:
            standing = self._single_end is None or t - self._single_end > self.dsp + 0.5 * self.dt
            phases = []
            for i in range(2):
                late = self.phase[i] in (LegPhase.LANDING, LegPhase.LATE) and not (contact[i] or self._landed[i])
                phases.append(LegPhase.LATE if late else LegPhase.READY if standing else LegPhase.DSP)
                if late and self.phase[i] == LegPhase.LANDING:
                    self.late_landings += 1
            return phases
        swing = 1 if support == LEFT else 0
        landing = t - self._single_since >= 0.5 * self.ssp
        phases = [LegPhase.SUPPORT, LegPhase.SUPPORT]
        phases[swing] = LegPhase.LANDING if landing else LegPhase.LIFT
        return phases

    def _force_refs(self, state: State, phases: list[LegPhase]) -> np.ndarray:
        """Each foot's force reference [N] (Eq. 5.12–5.13 with both feet down)."""
        if LegPhase.SUPPORT in phases:
            return np.array([self.weight if p == LegPhase.SUPPORT else 0.0 for p in phases])
        share = normalized_zmp(np.array([state["plan.lfoot.x"], state["plan.lfoot.y"]]),
                               np.array([state["plan.rfoot.x"], state["plan.rfoot.y"]]),
                               np.array([state["plan.zmp.x"], state["plan.zmp.y"]]))
        refs = np.array(force_references(share, self.weight))
        return np.where([p == LegPhase.LATE for p in phases], 0.0, refs)

    def _step_force(self, i: int, phase: LegPhase, fz: float, fref: float, contact: bool) -> float:
        """One leg's force compliance; returns its stiffness [N/m]."""
        p, leg = self.params, self.force[i]
        if phase == LegPhase.LIFT or (phase == LegPhase.DSP and p.dsp_model == "none"):
            leg.relax(self.dt, p.lift_return)
            return 0.0
        if phase == LegPhase.LATE:
            leg.step(-p.late_force * self.weight, self.k_land, self.dt, spring=False)
            k = 0.0
        else:
            k = stiffness(phase, fref, self.weight, self.k_ssp, self.k_dsp, self.k_land, p.dsp_model == "variable")
            measured = fz if contact or phase != LegPhase.LANDING else 0.0
            leg.step(measured - fref, k, self.dt)
        leg.x = np.clip(leg.x, -p.max_extension * self.leg, p.max_retraction * self.leg)
        return k

    def _step_moment(self, i: int, phase: LegPhase, wrench: np.ndarray, fref: float, contact: bool) -> None:
        """One ankle's moment compliance towards a zero moment about the sole centre."""
        p, ankle = self.params, self.tilt[i]
        if not p.moment or phase == LegPhase.LIFT:
            ankle.relax(self.dt, p.lift_return)
            return
        landing = phase in (LegPhase.LANDING, LegPhase.LATE) or (phase == LegPhase.DSP and fref < 0.5 * self.weight
                                                                 and self._landed[i])
        moment = np.zeros(2)
        if landing and contact and np.all(np.isfinite(wrench)):
            d = self.ft_height[i]
            moment = np.array([wrench[4] + d * wrench[0], wrench[3] - d * wrench[1]])  # (pitch, roll) at the sole
        ankle.step(moment, self.k_tilt, self.dt)
        ankle.x = np.clip(ankle.x, -p.max_tilt, p.max_tilt)

    def step(self, state: State) -> None:
        """Advance both legs' suspensions and move the sole targets of the leg references."""
        wrenches = [np.asarray(state.view(f"ft.{key}.*"), dtype=float) for key, _ in FEET]
        fz = np.array([w[2] for w in wrenches])
        contact = fz > self.params.threshold * self.weight
        phases = self._phases(state, fz)
        refs = self._force_refs(state, phases)
        stiffnesses = []
        for i, phase in enumerate(phases):
            if phase == LegPhase.LANDING and contact[i] and not self._landed[i]:
                self.early_landings += 1
            if phase in (LegPhase.LANDING, LegPhase.LATE):
                self._landed[i] = self._landed[i] or bool(contact[i])
            elif phase in (LegPhase.SUPPORT, LegPhase.LIFT, LegPhase.READY):
                self._landed[i] = False
            stiffnesses.append(self._step_force(i, phase, fz[i], refs[i], bool(contact[i])))
            self._step_moment(i, phase, wrenches[i], refs[i], bool(contact[i]))
        self.phase = phases
        legs = np.array([state[f"joint.{j}.ref"] for j in LEG_JOINTS])
        raise_by = np.array([float(leg.x) for leg in self.force])
        tilts = np.array([ankle.x for ankle in self.tilt])
        try:
            self.output("legs").write(state, self._targets.moved(legs, raise_by, tilts))
        except UnreachableError:
            self.unreachable += 1
        for i, (key, _) in enumerate(FEET):
            state[f"comp.{key}.z"] = raise_by[i]
            state[f"comp.{key}.pitch"], state[f"comp.{key}.roll"] = tilts[i]
            state[f"comp.{key}.k"] = stiffnesses[i]
            state[f"comp.{key}.fref"] = refs[i]
            state[f"comp.{key}.phase"] = float(phases[i])

    def metrics(self) -> dict[str, Any]:
        """Early and late landings detected; ticks out of reach."""
        return {"early_landings": self.early_landings, "late_landings": self.late_landings,
                "unreachable_ticks": self.unreachable}
