"""Three-dimensional linear inverted pendulum (3D-LIPM), thesis section 3.2.

The robot is a point mass at constant height ``z_c`` above the ground on a
massless leg. Linearizing the pendulum (Eq. 3.14–3.15) gives the cart-table
relation between the CoM and the ZMP (Eq. 3.16–3.17) that every CoM planner in
this package is built on, and its discrete state-space form (Eq. 3.20–3.22)
used by the preview controller.
"""

from __future__ import annotations

import math

import numpy as np

#: Standard gravity [m/s²].
GRAVITY = 9.81


def zmp_from_com(com: np.ndarray, dt: float, com_height: float | np.ndarray, gravity: float = GRAVITY) -> np.ndarray:
    """ZMP of a sampled CoM trajectory by the cart-table relation, Eq. 3.16–3.17.

    ``p = c - (z_c / g) c̈`` per horizontal axis; ``c̈`` is the second central
    difference (the end samples reuse their neighbour's).

    Args:
        com: CoM positions, shape (N,) or (N, d), sampled every ``dt`` [m].
        dt: sampling period [s].
        com_height: ``z_c``, scalar or shape (N,) [m].
        gravity: ``g`` [m/s²].

    Returns:
        ZMP positions, same shape as ``com`` [m].
    """
    com = np.asarray(com, dtype=float)
    if len(com) < 3:
        raise ValueError(f"zmp_from_com: need at least 3 samples, got {len(com)}")
    acc = np.empty_like(com)
    acc[1:-1] = (com[2:] - 2.0 * com[1:-1] + com[:-2]) / (dt * dt)
    acc[0], acc[-1] = acc[1], acc[-2]
    zc = np.asarray(com_height, dtype=float)
    if zc.ndim == 1 and com.ndim == 2:
        zc = zc[:, None]
    return com - zc / gravity * acc


def natural_frequency(com_height: float, gravity: float = GRAVITY) -> float:
    """Natural frequency of the pendulum ``f = sqrt(g / z_c) / 2π`` [Hz], Eq. 3.34."""
    return math.sqrt(gravity / com_height) / (2.0 * math.pi)


def free_motion(x0: float, v0: float, zmp: float, t: np.ndarray, com_height: float,
                gravity: float = GRAVITY) -> np.ndarray:
    """Closed-form CoM motion of Eq. 3.15 with the ZMP held at ``zmp``.

    ``x(t) = p + (x0 - p) cosh(t / T_c) + T_c v0 sinh(t / T_c)`` with ``T_c = sqrt(z_c / g)``.
    """
    tc = math.sqrt(com_height / gravity)
    t = np.asarray(t, dtype=float)
    return zmp + (x0 - zmp) * np.cosh(t / tc) + tc * v0 * np.sinh(t / tc)


def pivot_torque(com: np.ndarray, com_acc: np.ndarray, zmp: np.ndarray, mass: float, com_height: float,
                 gravity: float = GRAVITY) -> np.ndarray:
    """Torque about the ZMP ``τ = m g (c - p) - m z_c c̈`` [N·m], Eq. 3.18.

    Zero when ``p`` is the cart-table ZMP of the CoM (Eq. 3.16–3.17).
    """
    return mass * gravity * (np.asarray(com) - zmp) - mass * com_height * np.asarray(com_acc)


def cart_table(dt: float, com_height: float, gravity: float = GRAVITY) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Discrete cart-table model ``x(k+1) = A x(k) + B u(k)``, ``p(k) = C x(k)``, Eq. 3.20–3.22.

    The state is (position, velocity, acceleration) of the CoM along one axis and
    the input ``u`` its jerk (Eq. 3.19), held constant over each period ``dt``.

    Returns:
        ``A`` (3, 3), ``B`` (3,), ``C`` (3,).
    """
    a = np.array([[1.0, dt, dt * dt / 2.0], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    b = np.array([dt**3 / 6.0, dt * dt / 2.0, dt])
    c = np.array([1.0, 0.0, -com_height / gravity])
    return a, b, c
