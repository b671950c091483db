"""Periodic sine-cycloid CoM planning (Kim et al.), thesis section 3.5, Eq. 3.29–3.37.

Forward, the CoM follows a weighted cycloid over each step (Eq. 3.35, 3.37)::

    x(τ) = x_k + B_k (τ - sin(2πτ) / (2π W)),   τ = (t - t_k) / T

with ``B_k`` the step's advance of the middle of the feet, ``T = SSP + DSP`` and
``W`` the weight that sets how much the CoM accelerates in double support
(``W = 1``: the plain cycloid, at rest at every step boundary; a larger ``W``
keeps the cart-table ZMP of a tall robot on its feet). With ``W > 1`` the CoM
crosses a step boundary at ``a B f``, ``a = 1 - 1/W``; where consecutive steps
advance differently (start, stop, the closing step, turns) the boundary velocity
is the mean of the two steps' (zero at the start and the end), blended into the
step by raised-cosine terms that keep its advance ``B_k`` and zero acceleration at
its ends, so the CoM stays continuous in position, velocity and acceleration. Sideways it
sways as a sine (Eq. 3.29) whose amplitude puts the cart-table ZMP on the
support foot, ``A = Y_zmp / (1 + z_c w² / g)`` (Eq. 3.32–3.33), half a sine
period per step (``w = π / T``). Both components are taken in the walking
frame, so turns and side steps use the same formulas. The sine is periodic
(Eq. 3.29 has no start or stop), so the sway fades in over the step period
before the first step and out over the period after the last, under a
third-order envelope that keeps position, velocity and acceleration continuous.
"""

from __future__ import annotations

import math

import numpy as np

from conductor_algorithms.footsteps import StepTable
from conductor_algorithms.lipm import GRAVITY
from conductor_algorithms.phases import Timeline, smoothstep


def weighted_cycloid(s: np.ndarray, weight: float = 1.0) -> np.ndarray:
    """Normalized cycloid ``s - sin(2πs) / (2π W)`` on [0, 1] (Eq. 3.35 with the weight of Eq. 3.37)."""
    s = np.asarray(s, dtype=float)
    return s - np.sin(2.0 * math.pi * s) / (2.0 * math.pi * weight)


def cycloid_zmp(t: np.ndarray, advance: float, period: float, com_height: float, weight: float = 1.0,
                gravity: float = GRAVITY) -> np.ndarray:
    """Cart-table ZMP of the weighted cycloid, Eq. 3.37 (measured from the step's start).

    ``X_zmp = B/(2πW) (2πW f t - (1 + (z_c/g)(2πf)²) sin(2πf t))``, ``f = 1/T``.
    """
    w = 2.0 * math.pi / period
    t = np.asarray(t, dtype=float)
    return advance / (2.0 * math.pi * weight) * (weight * w * t - (1.0 + com_height / gravity * w * w) * np.sin(w * t))


def sway_amplitude(zmp_offset: np.ndarray | float, period: float, com_height: float,
                   gravity: float = GRAVITY) -> np.ndarray:
    """Amplitude of the lateral sine ``A = Y_zmp / (1 + z_c w² / g)`` with ``w = π / T``, Eq. 3.33."""
    w = math.pi / period
    return np.asarray(zmp_offset, dtype=float) / (1.0 + com_height / gravity * w * w)


def cycloid_com(timeline: Timeline, steps: StepTable, com_height: float, weight: float = 1.0,
                gravity: float = GRAVITY) -> np.ndarray:
    """Sine-cycloid CoM (x, y) per sample, (N, 2) [m] (Eq. 3.29–3.37).

    Needs at least one step period of standing before the first step and after the last
    for the sway to fade in and out.
    """
    mid = steps.midpoints()
    n_samples = len(timeline.t)
    if steps.n == 0:
        return np.repeat(mid[:1, :2], n_samples, axis=0)
    period = timeline.period
    k = timeline.step_index
    yaw = mid[:-1, 3] + 0.5 * np.angle(np.exp(1j * (mid[1:, 3] - mid[:-1, 3])))
    normal = np.stack([-np.sin(yaw), np.cos(yaw)], axis=1)  # walking-frame left axis per step
    center = (mid[:-1, :2] + mid[1:, :2]) / 2.0
    offset = np.einsum("ij,ij->i", steps.support[:, :2] - center, normal)
    amp = sway_amplitude(offset, period, com_height, gravity)
    advance = mid[1:, :2] - mid[:-1, :2]

    tau = timeline.in_step
    walking = (timeline.step >= 0) & (timeline.step < steps.n)
    forward = mid[k, :2] + _blended_cycloid(advance, weight, k, tau)
    sway = np.where(walking, amp[k] * np.sin(math.pi * tau), 0.0)

    t = timeline.t
    start, end = timeline.stand_before, timeline.walk_end
    before = (t < start) & (t >= start - period)
    fade_in = smoothstep((t - (start - period)) / period) * amp[0] * np.sin(math.pi * (t - start) / period)
    sway = np.where(before, fade_in, sway)
    after = (t >= end) & (t < end + period)
    fade_out = (1.0 - smoothstep((t - end) / period)) * -amp[-1] * np.sin(math.pi * (t - end) / period)
    sway = np.where(after, fade_out, sway)
    after_last = np.where((timeline.step >= steps.n)[:, None], normal[-1], normal[k])
    n_axis = np.where((timeline.step < 0)[:, None], normal[0], after_last)
    com = np.where(walking[:, None], forward, np.where((timeline.step < 0)[:, None], mid[0, :2], mid[-1, :2]))
    return com + sway[:, None] * n_axis


def _blended_cycloid(advance: np.ndarray, weight: float, k: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Displacement within step ``k`` at progress ``tau``: Eq. 3.37's cycloid with matched boundary velocities.

    ``B(τ - sin 2πτ / 2πW) + (v₀ - aB) G(τ) + (v₁ - aB) H(τ) + (2aB - v₀ - v₁)(τ/2 - sin 2πτ / 4π)``
    with ``v₀, v₁`` the boundary velocities over ``f``, ``G = τ/2 + sin πτ / 2π`` and ``H = τ/2 - sin πτ / 2π``
    (the integrals of the raised cosines that fade from 1 to 0 and from 0 to 1).
    """
    a = 1.0 - 1.0 / weight
    zero = np.zeros((1, 2))
    v = a * (np.concatenate([zero, advance]) + np.concatenate([advance, zero])) / 2.0  # (n + 1, 2)
    v[0] = v[-1] = 0.0
    b, v0, v1 = advance[k], v[k], v[k + 1]
    t = tau[:, None]
    s2 = np.sin(2.0 * math.pi * t)
    s1 = np.sin(math.pi * t)
    g, h = t / 2.0 + s1 / (2.0 * math.pi), t / 2.0 - s1 / (2.0 * math.pi)
    return (b * (t - s2 / (2.0 * math.pi * weight)) + (v0 - a * b) * g + (v1 - a * b) * h
            + (2.0 * a * b - v0 - v1) * (t / 2.0 - s2 / (4.0 * math.pi)))


def combine(forward_com: np.ndarray, lateral_com: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """Combined planner of section 4.1: the forward CoM of one plan and the lateral CoM of another.

    ``c = h hᵀ c_forward + n nᵀ c_lateral`` with ``h`` the walking heading and ``n`` its left normal.

    Args:
        forward_com: CoM (x, y) whose component along the heading is kept (the cycloid), (N, 2).
        lateral_com: CoM (x, y) whose sideways component is kept (preview control), (N, 2).
        heading: walking heading per sample, (N,) [rad].
    """
    h = np.stack([np.cos(heading), np.sin(heading)], axis=1)
    n = np.stack([-h[:, 1], h[:, 0]], axis=1)
    along = np.einsum("ij,ij->i", forward_com, h)[:, None]
    across = np.einsum("ij,ij->i", lateral_com, n)[:, None]
    return along * h + across * n
