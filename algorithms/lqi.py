"""LQI balance: ZMP tracking with integral action on the cart-table model (thesis §5.1, Eq. 5.1–5.2).

The controller is the preview controller of §3.4 without its preview term. Per
horizontal axis the cart-table model (Eq. 3.20–3.22: CoM position, velocity and
acceleration ``X``, jerk ``u``, ZMP ``p = C X``) is augmented with the ZMP error
``e = p − p_ref`` (Eq. 3.24–3.27) and the weights are the thesis's per-axis
``Q_x = diag(W₁, W₂, W₃)`` (Eq. 5.1) beside ``Q_e`` and ``R``. The DARE
(:func:`conductor_algorithms.lti.solve_dare`) gives ``G_i`` and ``G_x`` and the
control law is Eq. 5.2::

    u(k) = K_p (−G_i Σ_{i≤k} e(i) − G_x X(k))

On the robot (:class:`Lqi`) ``e`` is the *measured* ZMP (the estimator's, from the
ankle F/T) minus the reference (by default the stabilizer's desired ZMP of the previous
tick, :attr:`LqiParams.reference`), and ``X`` is the state of the CoM correction
the controller commands: the correction is added to the plan's CoM by the leg
solver (:class:`~conductor_algorithms.balance.Balance`, ``com_inputs``). If the
robot's ZMP answered the commanded CoM as the cart table does, the loop would be the
model's (:func:`step_response`); the servos' give, the feet's compliance and the
legs' mass make the robot's response slower (``docs/balance.md``, §5.1 table).
The forward and lateral weights act along and across the walking heading.

§5.1 reproduction (the thesis's DRC-Hubo parameters, 200 Hz): a 10 mm ZMP step
with ``z_c = 0.66 m``, ``Q_e = 1``, ``R = 1e-6``, ``W = [1e4, 10, 100]`` settles
(2 % band) in 2.68 s with an 11.2 % undershoot (thesis: 2.67 s, 11 %).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from conductor.algorithm import Algorithm
from conductor.platform import Platform
from conductor.state import State, Variable
from conductor_algorithms.footsteps import wrap_angle
from conductor_algorithms.lipm import GRAVITY, cart_table
from conductor_algorithms.lti import solve_dare
from conductor_algorithms.preview import PreviewGains, PreviewParams, augmented_system, preview_plan
from conductor_algorithms.ranges import check_ranges

#: Half-width of the band a step response settles in, as a share of the step.
SETTLING_BAND = 0.02
#: Where the tracked ZMP reference comes from (:attr:`LqiParams.reference`): its state variable prefix.
REFERENCES = {"plan": "plan.zmp", "stabilizer": "bal.zmp"}


@dataclass
class AxisWeights:
    """The state weights ``Q_x = diag(W₁, W₂, W₃)`` of one axis (Eq. 5.1).

    Attributes:
        position: ``W₁``, on the CoM position increment.
        velocity: ``W₂``, on the CoM velocity increment.
        acceleration: ``W₃``, on the CoM acceleration increment.
    """

    position: float = field(default=1e4, metadata={"min": 0.0, "max": 1e12})
    velocity: float = field(default=10.0, metadata={"min": 0.0, "max": 1e12})
    acceleration: float = field(default=100.0, metadata={"min": 0.0, "max": 1e12})

    def __post_init__(self) -> None:
        check_ranges(self)

    def diagonal(self) -> tuple[float, float, float]:
        """``(W₁, W₂, W₃)``."""
        return self.position, self.velocity, self.acceleration


@dataclass
class LqiParams:
    """Weights, gain and limits of the LQI balance controller (defaults: thesis §5.1).

    Attributes:
        qe: ``Q_e``, weight of the ZMP error.
        r: ``R``, weight of the jerk increment.
        forward: ``W`` along the walking heading (thesis: 1e4, 10, 100).
        lateral: ``W`` across it (thesis: 100, 10, 100).
        kp: ``K_p`` of Eq. 5.2, a tuning gain on the optimal law (1: the optimal gains). It moves
            mostly the loop's fast pole: the model's step response changes by less than 1 % of the
            step between 0.3 and 1 (the dominant pole, ≈ −1.6 /s, stays).
        max_shift: largest CoM correction, as a share of half the sole (its length
            forward, its width sideways); the integral stops growing at the limit.
        step_time: run time of a reference ZMP step [s] (the §5.1 step-response
            experiment); negative: no step.
        step: the step (forward, lateral) in the walking frame [m].
        reference: the ZMP the error is measured from: ``plan`` (``plan.zmp``) or ``stabilizer``
            (``bal.zmp``, the stabilizer's desired ZMP of the previous tick: the plan's plus its
            capture-point shift, so the LQI does not pull the ZMP back from where the stabilizer
            moved it to catch a push).
    """

    qe: float = field(default=1.0, metadata={"min": 1e-12, "max": 1e12})
    r: float = field(default=1e-6, metadata={"min": 1e-15, "max": 1e12})
    forward: AxisWeights = field(default_factory=lambda: AxisWeights(1e4, 10.0, 100.0))
    lateral: AxisWeights = field(default_factory=lambda: AxisWeights(100.0, 10.0, 100.0))
    kp: float = field(default=1.0, metadata={"min": 0.0, "max": 10.0})
    max_shift: float = field(default=0.6, metadata={"min": 0.0, "max": 2.0})
    step_time: float = field(default=-1.0, metadata={"min": -1.0, "max": 1e6})
    step: list[float] = field(default_factory=lambda: [0.0, 0.0])
    reference: Literal["plan", "stabilizer"] = field(default="stabilizer", metadata={"choices": REFERENCES})

    def __post_init__(self) -> None:
        for name in ("forward", "lateral"):
            if isinstance(getattr(self, name), dict):
                setattr(self, name, AxisWeights(**getattr(self, name)))
        check_ranges(self)
        if self.reference not in REFERENCES:
            raise ValueError(f"reference: expected one of {', '.join(REFERENCES)}, got {self.reference!r}")
        if len(self.step) != 2:
            raise ValueError(f"step: expected (forward, lateral) [m], got {self.step!r}")


def lqi_gains(dt: float, com_height: float, weights: AxisWeights, qe: float = 1.0, r: float = 1e-6,
              kp: float = 1.0, gravity: float = GRAVITY) -> PreviewGains:
    """``K_p G_i`` and ``K_p G_x`` of Eq. 5.2 for one axis, as preview gains with no preview.

    The DARE of the augmented system Eq. 3.24–3.27 with ``Q = diag(Q_e, W₁, W₂, W₃)``;
    ``K = (R + B̃ᵀPB̃)⁻¹ B̃ᵀPÃ = [G_i, G_x]``. With no preview term the preview plan
    of these gains (:func:`~conductor_algorithms.preview.preview_plan`) is the LQI's
    closed-loop response to a reference.
    """
    if dt <= 0 or com_height <= 0:
        raise ValueError(f"lqi_gains: dt {dt} and com_height {com_height} must be positive")
    a, b, c = cart_table(dt, com_height, gravity)
    at, bt, _, rr = augmented_system(a, b, c, PreviewParams(qe=qe, r=r))
    p = solve_dare(at, bt, np.diag([qe, *weights.diagonal()]), rr)
    k = np.linalg.solve(rr + bt.T @ p @ bt, bt.T @ p @ at).ravel()
    return PreviewGains(dt, com_height, a, b, c, float(kp * k[0]), kp * k[1:], np.empty(0))


def step_response(gains: PreviewGains, amplitude: float = 0.01, duration: float = 6.0) -> tuple[np.ndarray, np.ndarray]:
    """The model's ZMP after a reference step of ``amplitude`` [m] at ``t = 0``: (times [s], ZMP [m])."""
    n = int(round(duration / gains.dt)) + 1
    states = preview_plan(np.full(n, amplitude), gains, initial=np.zeros(3))
    return np.arange(n) * gains.dt, states @ gains.c


def step_figures(t: np.ndarray, zmp: np.ndarray, amplitude: float, band: float = SETTLING_BAND) -> dict[str, float]:
    """Undershoot and overshoot [% of the step] and settling time [s] of a step response.

    The response starts at ``t[0]`` from 0 towards ``amplitude``; it has settled from the
    first sample after which it stays within ``band`` of the step (NaN: never).
    """
    z = np.asarray(zmp, dtype=float) / amplitude
    outside = np.flatnonzero(~(np.abs(z - 1.0) <= band))
    if len(outside) == 0:
        settling = 0.0
    elif outside[-1] + 1 < len(z):
        settling = float(t[outside[-1] + 1] - t[0])
    else:
        settling = math.nan
    return {"undershoot_pct": float(100.0 * max(0.0, -np.nanmin(z))),
            "overshoot_pct": float(100.0 * max(0.0, np.nanmax(z) - 1.0)), "settling_s": settling}


class Lqi(Algorithm):
    """LQI balance on the measured ZMP (Eq. 5.1–5.2; see the module docstring).

    Writes the CoM correction ``lqi.com.x/y`` for the leg solver to add to the plan's CoM,
    the reference it tracks and the measured error.

    Args:
        platform: the robot.
        com_height: ``z_c`` of the walk's plan [m].
        params: weights and limits.
        rate: control rate [Hz]; the platform's by default.
    """

    name = "lqi"
    reads = ("time", "zmp.x", "zmp.y", "plan.zmp.*", "plan.lfoot.yaw", "plan.rfoot.yaw")
    writes = {"lqi": "lqi.*"}

    def __init__(self, platform: Platform, com_height: float, params: LqiParams | None = None,
                 rate: float | None = None):
        super().__init__(platform)
        p = self.params = params or LqiParams()
        self.ref_names = tuple(f"{REFERENCES[p.reference]}.{a}" for a in "xy")
        self.reads = (*type(self).reads, *self.ref_names)
        dt = 1.0 / (rate or platform.control_rate)
        self.gains = [lqi_gains(dt, com_height, w, p.qe, p.r, p.kp) for w in (p.forward, p.lateral)]
        foot = platform.foot("left")
        self.limit = p.max_shift * 0.5 * np.array([foot.length, foot.width])
        self.state = np.zeros((2, 3))
        """CoM correction (position, velocity, acceleration) along and across the heading [m, m/s, m/s²]."""
        self.integral = np.zeros(2)
        """``Σ e`` along and across the heading [m]."""
        self.saturated = 0
        """Ticks with the correction at its limit on an axis."""

    def outputs(self) -> list[Variable]:
        """``lqi.com.x/y`` (CoM correction), ``lqi.zmp_ref.x/y`` (tracked reference), ``lqi.error.x/y``."""
        out = [Variable(f"lqi.com.{a}", "m", "CoM correction of the LQI balance, world frame") for a in "xy"]
        out += [Variable(f"lqi.zmp_ref.{a}", "m", "ZMP reference the LQI tracks, world frame") for a in "xy"]
        out += [Variable(f"lqi.error.{a}", "m", "measured minus reference ZMP, world frame") for a in "xy"]
        return out

    def step(self, state: State) -> None:
        """Integrate the measured ZMP error and advance the correction by one tick of Eq. 5.2."""
        p = self.params
        lyaw = state["plan.lfoot.yaw"]
        heading = lyaw + float(wrap_angle(state["plan.rfoot.yaw"] - lyaw)) / 2.0
        c, s = math.cos(heading), math.sin(heading)
        frame = np.array([[c, -s], [s, c]])  # walking frame (forward, lateral) → world
        ref = np.array([state[n] for n in self.ref_names])
        if p.step_time >= 0.0 and state["time"] >= p.step_time:
            ref = ref + frame @ np.asarray(p.step)
        error = np.array([state["zmp.x"], state["zmp.y"]]) - ref
        local = frame.T @ error
        for axis, gains in enumerate(self.gains):
            x = self.state[axis]
            if np.isfinite(local[axis]):  # no contact: hold
                pushing_out = abs(x[0]) >= self.limit[axis] and np.sign(-local[axis]) == np.sign(x[0])
                if not pushing_out:
                    self.integral[axis] += local[axis]
            u = -gains.gi * self.integral[axis] - gains.gx @ x
            x[:] = gains.a @ x + gains.b * u
            if abs(x[0]) > self.limit[axis]:
                x[0] = math.copysign(self.limit[axis], x[0])
                x[1:] = 0.0
                self.saturated += 1
        state["lqi.com.x"], state["lqi.com.y"] = frame @ self.state[:, 0]
        state["lqi.zmp_ref.x"], state["lqi.zmp_ref.y"] = ref
        state["lqi.error.x"], state["lqi.error.y"] = error

    def metrics(self) -> dict[str, Any]:
        """Ticks at the correction limit."""
        return {"saturated_ticks": self.saturated}
