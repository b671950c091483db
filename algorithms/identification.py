"""Second-order system identification from an impulse response (thesis §5.6, Eq. 5.18–5.23).

A standing robot pushed briefly (a short ``velocity_change`` push) sways as the
spring-damper inverted pendulum of Fig. 5.9: its CoM (or ZMP) displacement from rest is
the impulse response of ``G(s) = α ω_n² / (s² + 2 ζ ω_n s + ω_n²)`` (Eq. 5.18, Fig. 5.10).
Two successive peaks of the same sign, at ``T_p1`` and ``T_p2`` with values ``P_v1`` and
``P_v2``, give

    ω_d = 2π / (T_p2 − T_p1)                                         (Eq. 5.19)
    ln(P_v1 / P_v2) = 2π ζ / sqrt(1 − ζ²)                            (Eq. 5.20)
    ω_d = ω_n sqrt(1 − ζ²)                                           (Eq. 5.21)

and the pendulum's stiffness and damping follow from the mass and the CoM height
(Eq. 5.22–5.23, :class:`~conductor_algorithms.sway_model.SwayMode`). Each peak is the
largest sample of its lobe (robust to sensor noise), located between samples by a parabola
through it and its two neighbours, so a 200 Hz log times a 3 Hz sway to well under a sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Share of the first peak the response must cross back by to start a new lobe.
HYSTERESIS = 0.05


@dataclass(frozen=True)
class SecondOrderFit:
    """Natural frequency and damping ratio identified from two peaks (Eq. 5.19–5.21).

    Attributes:
        omega_n: natural frequency [rad/s].
        zeta: damping ratio.
        peak_times: the two peaks' times ``T_p1, T_p2`` [s].
        peak_values: their values ``P_v1, P_v2`` (the response's unit).
    """

    omega_n: float
    zeta: float
    peak_times: tuple[float, float]
    peak_values: tuple[float, float]

    @property
    def omega_d(self) -> float:
        """Damped natural frequency [rad/s] (Eq. 5.19)."""
        return self.omega_n * math.sqrt(1.0 - self.zeta**2)


def _refined(t: np.ndarray, y: np.ndarray, k: int) -> tuple[float, float]:
    """(time, value) of the peak at sample ``k``, refined by a parabola through its neighbours."""
    if k == 0 or k == len(y) - 1:
        return float(t[k]), float(y[k])
    a, b, c = y[k - 1], y[k], y[k + 1]
    curvature = a - 2.0 * b + c
    shift = 0.5 * (a - c) / curvature if curvature < 0 else 0.0
    return float(t[k] + shift * 0.5 * (t[k + 1] - t[k - 1])), float(b - 0.25 * (a - c) * shift)


def identify(t: np.ndarray, y: np.ndarray, rest: float = 0.0) -> SecondOrderFit:
    """Fit Eq. 5.18 to the impulse response ``y`` [any unit] sampled at ``t`` [s].

    The first peak is the largest local maximum of the displacement from ``rest`` (the
    log's first sample, the end of a push, is not one; the larger side sets which way the
    response is read); the second is the largest sample of the next lobe of that sign, a
    lobe starting when the response crosses :data:`HYSTERESIS` of the first peak back from
    the other side (so sensor noise near zero makes no peaks of its own).

    Raises:
        ValueError: no second lobe (log too short or overdamped), or a second peak not below
            the first (not a decaying oscillation).
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float) - rest
    if t.shape != y.shape or t.ndim != 1:
        raise ValueError(f"identify: t and y must be 1-D of one length, got {t.shape} and {y.shape}")
    sign = 1.0 if y.max() >= -y.min() else -1.0
    y = sign * y
    maxima = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:])) + 1
    if not len(maxima):
        raise ValueError("identify: no peak inside the log")
    first = int(maxima[np.argmax(y[maxima])])
    band = HYSTERESIS * y[first]
    below = np.flatnonzero(y[first:] < -band)
    if not len(below):
        raise ValueError("identify: the response never swings back (log too short or overdamped)")
    start = first + int(below[0])
    above = np.flatnonzero(y[start:] > band)
    if not len(above):
        raise ValueError("identify: no second peak (log too short or overdamped)")
    lobe = start + int(above[0])
    back = np.flatnonzero(y[lobe:] < -band)
    end = lobe + int(back[0]) if len(back) else len(y)
    second = lobe + int(np.argmax(y[lobe:end]))
    if second == len(y) - 1:
        raise ValueError("identify: the second peak is the log's last sample (log too short)")
    (t1, p1), (t2, p2) = _refined(t, y, first), _refined(t, y, second)
    if not 0.0 < p2 < p1:
        raise ValueError(f"identify: peaks {p1:.3g} then {p2:.3g} do not decay")
    omega_d = 2.0 * math.pi / (t2 - t1)
    decrement = math.log(p1 / p2)
    zeta = decrement / math.sqrt(4.0 * math.pi**2 + decrement**2)
    return SecondOrderFit(omega_d / math.sqrt(1.0 - zeta**2), zeta, (t1, t2), (sign * p1, sign * p2))


def identify_step(t: np.ndarray, y: np.ndarray, start: float, size: float,
                  settle: float = 0.5) -> tuple[SecondOrderFit, float]:
    """Fit Eq. 5.18 to the response ``y`` [m] to a step of ``size`` [m] at ``start`` [s] (the
    undamped response of Fig. 5.14): (the oscillation about the final value, the DC gain ``α``).

    The rest is the mean over ``settle`` [s] before the step, the final value the mean over the
    last ``settle`` of the log.
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    rest = float(np.mean(y[(t >= start - settle) & (t < start)]))
    final = float(np.mean(y[t >= t[-1] - settle]))
    after = t >= start
    return identify(t[after], y[after], final), (final - rest) / size


def pendulum_stiffness(fit: SecondOrderFit, mass: float, length: float, gravity: float = 9.81) -> tuple[float, float]:
    """(``K_p`` [N·m/rad], ``b`` [N·m·s/rad]) of the spring-damper inverted pendulum of mass
    ``mass`` [kg] with its CoM ``length`` [m] above the ankles (Eq. 5.22; Eq. 5.23 read as
    ``b = 2 ζ ω_n m l²``, the damping term of Eq. 5.17, where the thesis prints ``+``)."""
    inertia = mass * length**2
    return inertia * (fit.omega_n**2 + gravity / length), 2.0 * fit.zeta * fit.omega_n * inertia
