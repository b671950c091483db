"""Observer-based damping control: a real-time ZMP compensator (thesis §5.6, Eq. 5.24–5.29, Fig. 5.11).

The spring-damper inverted pendulum (Eq. 5.17, Fig. 5.9) as identified
(:mod:`.identification`): natural frequency ``ω_n``, damping ratio ``ζ`` and DC gain ``α``
(Eq. 5.18), input the CoM displacement command ``u = ΔCoM_d`` [m], state ``(θ_c, θ̇_c)``:

    A = [[0, 1], [−ω_n², −2 ζ ω_n]],  B = [0, α ω_n² / l]ᵀ.

With ``α = K_p / (K_p − m g l)`` this is Eq. 5.17 (``ω_n² = (K_p − m g l)/(m l²)``,
``2 ζ ω_n = b/(m l²)``, Eq. 5.22–5.23); ``α`` is left free because the simulated robot's
static gain is not its dynamic one (its legs are not one ankle spring; docs/balance.md).
The output is the measured ZMP, the ankle torque over the weight (Eq. 5.24) with the
damping torque in it, which is the cart-table ZMP of the pendulum's CoM, ``y = l θ_c −
(z/g) l θ̈_c`` (``z`` the CoM height above the soles):

    C = [l (1 + z ω_n²/g), 2 ζ ω_n l z/g],  D = −z α ω_n²/g.

The regulator ``u = −K x̂ + N r`` places the closed-loop poles at the damping ratio and
natural frequency of the specified overshoot and peak time (Eq. 5.28–5.29); ``N`` makes the
CoM (``l θ_c``) follow a step of ``r`` without a steady error. The observer

    x̂' = A x̂ + B u + L (y − C x̂ − D u)                               (Eq. 5.27)

has its poles ``observer_factor`` times faster (the thesis: 4 to 10). Both are designed in
continuous time (Ackermann's formula) and run at the control rate, discretized exactly
(zero-order hold; the poles map by ``z = exp(s dt)``).

The command moves the pelvis against both soles (:meth:`LegTargets.moved
<conductor_algorithms.leg_targets.LegTargets.moved>`, ``shift``) by ``u / com_per_pelvis``
(the CoM moves less than the pelvis: the legs' mass). It comes last in the tick and adds to
the leg references written before it. The ZMP measured is the estimator's ``zmp.*``,
relative to where it was when the compensator started (``start``: the pendulum's rest).

``feedback: false`` applies the reference directly (``u = r``): the undamped response of
Fig. 5.14 the compensator is compared with. ``step`` is the test input of Fig. 5.14: a
CoM reference step of that size [m] at ``step_time``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.linalg import expm

from conductor.algorithm import Algorithm
from conductor.platform import Platform
from conductor.state import State, Variable
from conductor_algorithms.ik import LEG_JOINTS, UnreachableError
from conductor_algorithms.leg_targets import LegTargets
from conductor_algorithms.lipm import GRAVITY
from conductor_algorithms.ranges import check_ranges
from conductor_algorithms.sway_model import StandingRobot

AXES = ("x", "y")


def specification(overshoot: float, peak_time: float) -> tuple[float, float]:
    """(damping ratio, natural frequency [rad/s]) of a second-order step response with
    ``overshoot`` (a share, 0.02 for 2 %) and ``peak_time`` [s] (Eq. 5.28–5.29)."""
    log_os = math.log(overshoot)
    zeta = -log_os / math.sqrt(math.pi**2 + log_os**2)
    return zeta, math.pi / (peak_time * math.sqrt(1.0 - zeta**2))


def pendulum_matrices(omega_n: float, zeta: float, dc_gain: float, length: float, height: float):
    """(A, B, C, D) of the pendulum (module docstring) for ``ω_n`` [rad/s], ``ζ``, ``α``, the CoM
    ``length`` above the ankles and ``height`` above the soles [m]."""
    a = np.array([[0.0, 1.0], [-omega_n**2, -2.0 * zeta * omega_n]])
    b = np.array([[0.0], [dc_gain * omega_n**2 / length]])
    c = np.array([[length * (1.0 + height * omega_n**2 / GRAVITY), 2.0 * zeta * omega_n * length * height / GRAVITY]])
    d = np.array([[-height * dc_gain * omega_n**2 / GRAVITY]])
    return a, b, c, d


def place(a: np.ndarray, b: np.ndarray, zeta: float, omega: float) -> np.ndarray:
    """State feedback ``K`` (1, 2) putting the poles of ``A − B K`` at ``s² + 2 ζ ω s + ω²``
    (Ackermann's formula)."""
    ctrb = np.hstack([b, a @ b])
    phi = a @ a + 2.0 * zeta * omega * a + omega**2 * np.eye(2)
    return np.array([[0.0, 1.0]]) @ np.linalg.solve(ctrb, phi)


@dataclass
class DampingParams:
    """The identified pendulum and the response specified (module docstring).

    Attributes:
        omega_n: identified natural frequency per plane (sagittal, lateral) [rad/s] (Eq. 5.19–5.21);
            the defaults of ``omega_n`` and ``zeta`` are Mini-Hubo's on ideal servos in MuJoCo
            (docs/balance.md), identify them for any other robot or servo.
        zeta: identified damping ratio per plane (Eq. 5.20).
        dc_gain: identified DC gain ``α`` per plane; unset: Eq. 5.17's ``1 + g / (l ω_n²)``.
        length: CoM height above the ankles ``l`` [m]; unset: the model's in the home pose
            (:meth:`StandingRobot.length <conductor_algorithms.sway_model.StandingRobot.length>`).
        com_per_pelvis: CoM displacement per pelvis displacement with the soles fixed; unset: the model's.
        overshoot: step-response overshoot specified, a share (thesis: below 2 %).
        peak_time: step-response peak time specified [s] (thesis: 0.6 s).
        observer_factor: the observer's poles this many times faster than the regulator's.
        feedback: run the compensator; off applies the reference directly (the undamped response).
        step: CoM reference step [m] per plane (sagittal, lateral).
        start: the compensator starts at this time [s] (after the start-up ramp and a settle),
            taking the ZMP measured then as the pendulum's rest; before it the legs are untouched.
        step_time: time of the step [s].
        max_shift: largest pelvis shift [m].
    """

    omega_n: list[float] = field(default_factory=lambda: [16.8, 24.4])
    zeta: list[float] = field(default_factory=lambda: [0.17, 0.25])
    dc_gain: list[float] | None = None
    length: float | None = field(default=None, metadata={"min": 0.01, "max": 5.0})
    com_per_pelvis: float | None = field(default=None, metadata={"min": 0.1, "max": 2.0})
    overshoot: float = field(default=0.02, metadata={"min": 1e-4, "max": 0.9})
    peak_time: float = field(default=0.6, metadata={"min": 0.01, "max": 10.0})
    observer_factor: float = field(default=5.0, metadata={"min": 1.0, "max": 50.0})
    feedback: bool = True
    step: list[float] = field(default_factory=lambda: [0.0, 0.0])
    start: float = field(default=0.8, metadata={"min": 0.0, "max": 3600.0})
    step_time: float = field(default=1.5, metadata={"min": 0.0, "max": 3600.0})
    max_shift: float = field(default=0.05, metadata={"min": 0.0, "max": 1.0})

    def __post_init__(self) -> None:
        check_ranges(self)
        for name in ("omega_n", "zeta", "dc_gain", "step"):
            if getattr(self, name) is not None and len(getattr(self, name)) != 2:
                raise ValueError(f"{name}: expected (sagittal, lateral), got {getattr(self, name)}")
        if min(self.omega_n) <= 0.0 or not all(0.0 <= z < 1.0 for z in self.zeta):
            raise ValueError(f"omega_n {self.omega_n} must be positive and zeta {self.zeta} in [0, 1)")
        if self.dc_gain is not None and min(self.dc_gain) <= 0.0:
            raise ValueError(f"dc_gain {self.dc_gain} must be positive")


class Compensator:
    """The observer-controller of one plane, discretized at ``dt`` [s] (module docstring).

    Args:
        omega_n, zeta, dc_gain, length, height: the pendulum (:func:`pendulum_matrices`).
        params: the specification.
        dt: control period [s].
    """

    def __init__(self, omega_n: float, zeta: float, dc_gain: float, length: float, height: float,
                 params: DampingParams, dt: float):
        a, b, c, d = pendulum_matrices(omega_n, zeta, dc_gain, length, height)
        zeta_d, omega_d = specification(params.overshoot, params.peak_time)
        self.gain = place(a, b, zeta_d, omega_d)
        """Regulator gain ``K`` (1, 2)."""
        self.observer = place(a.T, c.T, zeta_d, params.observer_factor * omega_d).T
        """Observer gain ``L`` (2, 1)."""
        closed = a - b @ self.gain
        self.reference_gain = float(-1.0 / (length * np.linalg.solve(closed, b)[0, 0]))
        """``N``: the CoM ``l θ_c`` follows a reference step without steady error."""
        inputs = np.hstack([b - self.observer @ d, self.observer])  # x̂' = (A − L C) x̂ + (B − L D) u + L y
        block = expm(np.block([[a - self.observer @ c, inputs], [np.zeros((2, 4))]]) * dt)
        self._ad, self._bd = block[:2, :2], block[:2, 2:]
        self.x = np.zeros(2)
        """Estimated state ``(θ_c, θ̇_c)`` [rad, rad/s]."""

    def command(self, reference: float) -> float:
        """``u = −K x̂ + N r`` [m]."""
        return float(-self.gain[0] @ self.x + self.reference_gain * reference)

    def update(self, command: float, zmp: float) -> None:
        """Advance the observer (Eq. 5.27) one period with the command applied [m] and the ZMP measured [m],
        both held over the period (exact zero-order hold)."""
        self.x = self._ad @ self.x + self._bd @ np.array([command, zmp])


class Damping(Algorithm):
    """The real-time ZMP compensator of Fig. 5.11 in both planes, moving the pelvis (module docstring).

    Args:
        platform: the robot.
        params: the identified pendulum and the specification.
        rate: control rate [Hz]; the platform's by default.
    """

    name = "damping"
    reads = ("time", "zmp.x", "zmp.y", *(f"joint.{j}.ref" for j in LEG_JOINTS))
    writes = {"legs": tuple(f"joint.{j}.ref" for j in LEG_JOINTS), "damp": "damp.*"}

    def __init__(self, platform: Platform, params: DampingParams | None = None, rate: float | None = None):
        super().__init__(platform)
        p = self.params = params or DampingParams()
        dt = 1.0 / (rate or platform.control_rate)
        robot = StandingRobot(platform)
        self.length = p.length if p.length is not None else robot.length()
        """``l`` [m]."""
        self.com_per_pelvis = p.com_per_pelvis if p.com_per_pelvis is not None else robot.com_per_pelvis(0)
        """CoM per pelvis displacement."""
        height = float(robot.com(robot.home())[2] - robot.soles[0][1][2])
        gains = p.dc_gain or [1.0 + GRAVITY / (self.length * w**2) for w in p.omega_n]
        self.planes = [Compensator(p.omega_n[i], p.zeta[i], gains[i], self.length, height, p, dt) for i in range(2)]
        """Sagittal and lateral compensators."""
        self._targets = LegTargets(platform)
        self._rest: np.ndarray | None = None
        self.unreachable = 0
        """Ticks whose shifted soles were out of reach (the references before it were kept)."""
        self.saturated = 0
        """Ticks whose command was clipped to ``max_shift``."""

    def outputs(self) -> list[Variable]:
        """Per axis: reference, command, estimated angle and rate (``damp.<axis>.*``)."""
        out = []
        for axis in AXES:
            out += [Variable(f"damp.{axis}.ref", "m", "CoM reference displacement"),
                    Variable(f"damp.{axis}.u", "m", "CoM displacement command ΔCoM_d"),
                    Variable(f"damp.{axis}.theta", "rad", "estimated CoM angle θ_c"),
                    Variable(f"damp.{axis}.rate", "rad/s", "estimated CoM angular rate")]
        return out

    def step(self, state: State) -> None:
        """Observe, command and shift the pelvis against both soles."""
        p = self.params
        zmp = np.array([state["zmp.x"], state["zmp.y"]])
        if state["time"] < p.start:
            return
        if self._rest is None:
            if not np.all(np.isfinite(zmp)):
                return
            self._rest = zmp
        stepped = state["time"] >= p.step_time
        commands = np.zeros(2)
        for i, (axis, plane) in enumerate(zip(AXES, self.planes)):
            reference = p.step[i] if stepped else 0.0
            u = plane.command(reference) if p.feedback else reference
            limit = p.max_shift * self.com_per_pelvis
            if abs(u) > limit:
                self.saturated += 1
                u = math.copysign(limit, u)
            if np.isfinite(zmp[i]):
                plane.update(u, zmp[i] - self._rest[i])
            commands[i] = u
            state[f"damp.{axis}.ref"], state[f"damp.{axis}.u"] = reference, u
            state[f"damp.{axis}.theta"], state[f"damp.{axis}.rate"] = plane.x
        legs = np.array([state[f"joint.{j}.ref"] for j in LEG_JOINTS])
        try:
            self.output("legs").write(state, self._targets.moved(legs, shift=commands / self.com_per_pelvis))
        except UnreachableError:
            self.unreachable += 1

    def metrics(self) -> dict[str, Any]:
        """Ticks out of reach and saturated."""
        return {"unreachable_ticks": self.unreachable, "saturated_ticks": self.saturated}
