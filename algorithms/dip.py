"""Double inverted pendulum model of a pushing posture (thesis §6.1–6.3, Eq. 6.1–6.10).

Fig. 6.1: the origin is the ankle of the rear leg, x points at the pushed
object, z up. The lower body is a link of length ``l1`` from the ankle to the
hip carrying the point mass ``m1`` at the hip; the upper body a link of length
``l2`` from the hip to the chest carrying ``m2``. Angles are from the vertical,
positive toward the object: ``θ1`` of the lower link, ``θ2`` of the upper link
relative to the lower. The object pushes back horizontally at the tip of the
upper link with the force ``F``.

- Eq. 6.2 (static): ``τ1 = -(m1+m2) l1 g sin θ1 - m2 l2 g sin(θ1+θ2)``, ``τ2 = -m2 l2 g sin(θ1+θ2)``.
- Eq. 6.4: ``ZMP_x = l1 sin θ1 + m2 / (m1+m2) · l2 sin(θ1+θ2)`` (``-τ1 / F_z``, Eq. 6.3).
- Eq. 6.5–6.6: with the push, ``τ1`` gains ``F (l1 cos θ1 + l2 cos(θ1+θ2))``, so
  ``ΔZMP = -a ΔF`` with ``a = (l1 cos θ1 + l2 cos(θ1+θ2)) / ((m1+m2) g)``: the ZMP
  moves back toward the rear foot linearly with the force (the thesis writes
  ``(1/a) ΔZMP = ΔF`` for magnitudes). ``a`` is the contact height over the weight.
- Eq. 6.7: the largest force, where the ZMP reaches the rear ankle (``τ1 = 0``).
- Eq. 6.8–6.10: the postures whose contact point stays at the same height, and
  the one of largest ``F_max`` among them.

Eq. 6.8 is printed with ``sin``; the height of the tip of the upper link is
``l1 cos θ1 + l2 cos(θ1+θ2)`` in the angles of Eq. 6.2–6.7, and the postures the
thesis reports (posture 2: 24.63°, −15.21°; posture 3: 25.81°, −25.60°, both at
the height of posture 1: 20°, 0°) satisfy the cosine form, with ``l1/l2 = 1.53``,
and not the sine form. This module uses the height.

The lever of Eq. 6.5 is measured from the ankle, where the model's origin is;
the ZMP lies on the ground ``ankle_height`` below it, so about the ground the
lever of a force at a contact height ``h`` above the ankle is
``ankle_height + h`` (:meth:`DoubleInvertedPendulum.ground_slope`).

:meth:`DoubleInvertedPendulum.from_model` takes every mass and length from the
platform's pinocchio model: ``m2`` is the subtree of the waist joint (torso,
arms, head), ``m1`` the rest; ``l1`` the ankle-to-hip distance and ``l2`` the
distance from the hips' midpoint to the CoM of the upper body, in a given pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.optimize import brentq, minimize_scalar

from conductor.model import RobotModel
from conductor.platform import Platform

GRAVITY = 9.81
#: Joint whose subtree is the upper body (hubo-ach waist yaw).
WAIST = "WST"


@dataclass(frozen=True)
class DoubleInvertedPendulum:
    """The model of Fig. 6.1 (see the module docstring). Angles [rad], lengths [m], masses [kg], forces [N].

    Attributes:
        m1: lower-body mass, at the hip.
        m2: upper-body mass, at the chest.
        l1: ankle to hip.
        l2: hip to chest (the upper body's CoM).
        ankle_height: ankle above the sole, the ZMP's plane.
        gravity: gravitational acceleration [m/s²].
    """

    m1: float
    m2: float
    l1: float
    l2: float
    ankle_height: float = 0.0
    gravity: float = GRAVITY

    @classmethod
    def from_model(cls, platform: Platform, q: np.ndarray | None = None,
                   model: RobotModel | None = None) -> DoubleInvertedPendulum:
        """Masses and lengths of ``platform``'s model in the pose ``q`` (the home pose by default)."""
        model = model or RobotModel(platform)
        q = np.asarray(platform.home_pose() if q is None else q, dtype=float)
        pm = model.model
        waist = pm.getJointId(WAIST)
        if waist >= pm.njoints:
            raise ValueError(f"platform {platform.name} has no waist joint {WAIST!r} to split the body at")
        data = pm.createData()  # its own: the model's data is cached by configuration
        pin.centerOfMass(pm, data, model.configuration(q), True)  # data.com[i], data.mass[i]: subtree of joint i
        m2 = float(data.mass[waist])
        hips = np.mean([model.frame_pose(f"{s}HP", q)[1] for s in "LR"], axis=0)
        ankles = np.mean([model.frame_pose(f"{s}AP", q)[1] for s in "LR"], axis=0)
        sole = model.foot_pose("left", q)[1][2]
        return cls(m1=model.total_mass - m2, m2=m2, l1=float(np.linalg.norm(hips - ankles)),
                   l2=float(np.linalg.norm(data.com[waist] - hips)), ankle_height=float(ankles[2] - sole))

    @property
    def mass(self) -> float:
        """``m1 + m2`` [kg]."""
        return self.m1 + self.m2

    def gravity_torques(self, t1, t2) -> tuple[np.ndarray, np.ndarray]:
        """Eq. 6.2: static ankle and hip torques ``(τ1, τ2)`` [N·m]."""
        t1, t2 = np.asarray(t1, dtype=float), np.asarray(t2, dtype=float)
        upper = self.m2 * self.l2 * self.gravity * np.sin(t1 + t2)
        return -self.mass * self.l1 * self.gravity * np.sin(t1) - upper, -upper

    def zmp(self, t1, t2) -> np.ndarray:
        """Eq. 6.4: ZMP ahead of the rear ankle without a push [m]."""
        t1, t2 = np.asarray(t1, dtype=float), np.asarray(t2, dtype=float)
        return self.l1 * np.sin(t1) + self.m2 / self.mass * self.l2 * np.sin(t1 + t2)

    def contact_height(self, t1, t2) -> np.ndarray:
        """Eq. 6.8 (as a height, see the module docstring): the upper link's tip above the ankle [m]."""
        t1, t2 = np.asarray(t1, dtype=float), np.asarray(t2, dtype=float)
        return self.l1 * np.cos(t1) + self.l2 * np.cos(t1 + t2)

    def slope(self, t1, t2) -> np.ndarray:
        """Eq. 6.6: ``a``, the ZMP's move back per newton of push [m/N], lever from the ankle."""
        return self.contact_height(t1, t2) / (self.mass * self.gravity)

    def ground_slope(self, height) -> np.ndarray:
        """Eq. 6.6 about the ground: ``(ankle_height + height) / ((m1+m2) g)`` for a push ``height`` above
        the ankle [m/N]."""
        return (self.ankle_height + np.asarray(height, dtype=float)) / (self.mass * self.gravity)

    def zmp_with_force(self, t1, t2, force) -> np.ndarray:
        """Eq. 6.3 with 6.5: the ZMP while the object pushes back with ``force`` [m]."""
        return self.zmp(t1, t2) - self.slope(t1, t2) * np.asarray(force, dtype=float)

    def max_force(self, t1, t2) -> np.ndarray:
        """Eq. 6.7: the push at which the ZMP reaches the rear ankle (``τ1 = 0``) [N]."""
        return self.zmp(t1, t2) / self.slope(t1, t2)

    def lower_angle_at_height(self, height: float, t2: float) -> float:
        """Eq. 6.9: the lower-body angle ``θ1'`` that puts the contact at ``height`` for upper angle ``t2``.

        Of the solutions in (-π/2, π/2) the one leaning most toward the object.

        Raises:
            ValueError: no lower-body angle reaches that height.
        """
        def gap(t1: float) -> float:
            return float(self.contact_height(t1, t2)) - height

        grid = np.linspace(-math.pi / 2, math.pi / 2, 721)
        values = np.array([gap(t) for t in grid])
        crossings = np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) <= 0.0)
        if not len(crossings):
            raise ValueError(f"no lower-body angle puts the contact at {height:.4f} m with θ2 = {t2:.4f} rad")
        k = crossings[-1]
        return float(brentq(gap, grid[k], grid[k + 1], xtol=1e-12))

    def max_force_posture(self, height: float, t2_range: tuple[float, float]) -> tuple[float, float, float]:
        """Eq. 6.10: ``(θ1, θ2, F_max)`` of the largest force among the postures at ``height``.

        Searches ``θ2`` in ``t2_range`` [rad], with ``θ1`` from Eq. 6.9.
        """
        def negative(t2: float) -> float:
            return -float(self.max_force(self.lower_angle_at_height(height, t2), t2))

        best = minimize_scalar(negative, bounds=t2_range, method="bounded", options={"xatol": 1e-10})
        t2 = float(best.x)
        return self.lower_angle_at_height(height, t2), t2, -float(best.fun)

    def upright_posture(self, height: float) -> tuple[float, float]:
        """The posture at ``height`` with the upper body upright (``θ1 + θ2 = 0``): ``(θ1, θ2)``."""
        t1 = math.acos(max(-1.0, min(1.0, (height - self.l2) / self.l1)))
        return t1, -t1

    def posture_sweep(self, initial: tuple[float, float], count: int = 31) -> dict[str, np.ndarray]:
        """Postures 1 to ``count`` at the initial posture's contact height (Fig. 6.3).

        Posture 1 is ``initial``; the last is the upright posture at the same height;
        ``θ2`` steps evenly between them and ``θ1`` follows from Eq. 6.9. Returns the
        arrays ``t1``, ``t2`` [rad], ``zmp`` [m] (Eq. 6.4) and ``max_force`` [N] (Eq. 6.7).
        """
        height = float(self.contact_height(*initial))
        t2 = np.linspace(initial[1], self.upright_posture(height)[1], count)
        t1 = np.array([self.lower_angle_at_height(height, a) for a in t2])
        return {"t1": t1, "t2": t2, "zmp": self.zmp(t1, t2), "max_force": self.max_force(t1, t2)}
