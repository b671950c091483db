"""Joint PD gains and actuator inertia of the simulated robots.

One rule sizes every platform from its own joint declarations, so a new
platform stands without a gain table:

- stiffness: the PD reaches a joint's torque limit at :data:`SATURATION_ERROR`
  of position error, ``kp = torque_limit / SATURATION_ERROR``;
- actuator (rotor) inertia: geared servos reflect a rotor inertia that dwarfs
  the light links they drive. We give each joint the armature that puts the
  joint, unloaded, at :data:`SERVO_FREQUENCY`: ``armature = kp / ω²``. For a
  Mini-Hubo RX-28 (2.8 N·m) this is 3.5e-3 kg·m², the order of its reflected
  rotor (≈8e-8 kg·m² through a 193:1 gear); for a 95 N·m Hubo joint
  0.12 kg·m², the order of a 100 W motor through a 100:1 harmonic drive;
- damping: critical for that unloaded joint, ``kd = 2 sqrt(kp · armature)``.

With ``ω·dt ≈ 0.13`` at 1 kHz (0.63 at the 200 Hz minimum) the explicit PD on
the armature stays inside its stability region, even for the lightest link (a
finger, a head). Resulting gains: Mini-Hubo kp = 56 N·m/rad, kd = 0.89
N·m·s/rad on every joint; Hubo2+/DRC-Hubo hip, knee and ankle kp = 1900,
kd = 30, armature 0.12.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from conductor.platform import Platform

#: Position error at which the PD reaches the torque limit [rad].
SATURATION_ERROR = 0.05
#: Natural frequency of an unloaded joint (armature only) [Hz].
SERVO_FREQUENCY = 20.0
#: Bound on ``(ω dt)² + 2 (kd / armature) dt``; the semi-implicit Euler step of
#: the PD (and Bullet's motor update, the same recursion) diverges above 4.
STABILITY_BOUND = 3.0
#: Speed below which Coulomb friction ramps in (``tanh(v / FRICTION_SPEED)``) [rad/s].
FRICTION_SPEED = 0.01


@dataclass(frozen=True)
class JointGains:
    """Per-joint PD gains and armature, in platform joint order.

    The ideal servo is ``clip(kp e - kd v, ±torque_limit)``. A realistic one
    (``motor_damping`` set, :mod:`.actuators`) is a voltage-driven DC motor behind a
    gear: its controller's output ``u = clip(kp e' - kd v, ±torque_limit)`` is the
    torque at stall, the back-EMF takes ``motor_damping · v`` off it (so the torque
    falls to zero at the no-load speed: the torque–speed limit), Coulomb friction
    ``coulomb · tanh(v / FRICTION_SPEED)`` opposes the motion, and the error
    ``e' = sign(e) max(|e| − dead_band, 0)`` has the compliance margin and backlash taken off.

    Attributes:
        kp: proportional gains [N·m/rad].
        kd: derivative gains of the controller [N·m·s/rad].
        armature: reflected actuator inertia added to each joint [kg·m²].
        torque_limit: torque clip of each joint (the stall torque of a realistic servo) [N·m].
        motor_damping: back-EMF damping, stall torque over no-load speed [N·m·s/rad];
            ``None`` for the ideal servo.
        dead_band: position error without torque (compliance margin, backlash) [rad].
        coulomb: Coulomb friction torque [N·m].
        viscous: viscous joint friction [N·m·s/rad].
    """

    kp: np.ndarray
    kd: np.ndarray
    armature: np.ndarray
    torque_limit: np.ndarray
    motor_damping: np.ndarray | None = None
    dead_band: np.ndarray | None = None
    coulomb: np.ndarray | None = None
    viscous: np.ndarray | None = None

    @property
    def realistic(self) -> bool:
        """Whether these are a realistic servo's gains (a DC motor model, not the ideal PD)."""
        return self.motor_damping is not None

    def drive_error(self, error: np.ndarray) -> np.ndarray:
        """The position error the controller acts on, dead band taken off [rad]."""
        if self.dead_band is None:
            return error
        return np.sign(error) * np.maximum(np.abs(error) - self.dead_band, 0.0)

    def losses(self, v: np.ndarray) -> np.ndarray:
        """Back-EMF and friction torque opposing the joint velocity ``v`` [N·m] (positive against +v)."""
        out = self.motor_damping * v if self.motor_damping is not None else np.zeros_like(v)
        if self.viscous is not None:
            out = out + self.viscous * v
        if self.coulomb is not None:
            out = out + self.coulomb * np.tanh(v / FRICTION_SPEED)
        return out


def default_gains(platform: Platform, kp_scale: float = 1.0, kd_scale: float = 1.0) -> JointGains:
    """The gains of the module rule for ``platform``, scaled by the user's factors.

    The armature is physical and follows the unscaled gains, so scaling the
    gains changes the servo, not the robot.
    """
    limit = np.array([j.torque_limit for j in platform.joints], dtype=float)
    if np.any(limit <= 0.0):
        bad = [j.name for j in platform.joints if j.torque_limit <= 0.0]
        raise ValueError(f"platform {platform.name}: joints {bad} have no positive torque_limit")
    kp = limit / SATURATION_ERROR
    armature = kp / (2.0 * math.pi * SERVO_FREQUENCY) ** 2
    kd = 2.0 * np.sqrt(kp * armature)
    return JointGains(kp=kp * kp_scale, kd=kd * kd_scale, armature=armature, torque_limit=limit)


def check_stable(gains: JointGains, timestep: float, joint_names: list[str]) -> None:
    """Reject gains whose discrete PD on the armature would diverge at ``timestep`` [s].

    Raises:
        ValueError: naming the stiffest joint and the physics rate it needs.
    """
    stiffness = gains.kp / gains.armature * timestep**2
    kd = gains.kd + (gains.motor_damping if gains.realistic else 0.0)
    if gains.viscous is not None:
        kd = kd + gains.viscous
    damping = 2.0 * kd / gains.armature * timestep
    worst = int(np.argmax(stiffness + damping))
    value = stiffness[worst] + damping[worst]
    if value > STABILITY_BOUND:
        # Both terms shrink with the step: stiffness as dt², damping as dt.
        a, b = stiffness[worst] / timestep**2, damping[worst] / timestep
        needed = 2 * a / (-b + math.sqrt(b * b + 4 * a * STABILITY_BOUND))
        raise ValueError(
            f"joint {joint_names[worst]}: gains too stiff for a {1 / timestep:.0f} Hz physics rate "
            f"(needs at least {needed:.0f} Hz); raise physics_rate or lower kp_scale/kd_scale"
        )


class PdController:
    """Joint PD with torque clipping and per-joint enable, run at physics rate.

    ``tau = clip(kp (target - q) - kd v, ±torque_limit)``; a disabled joint gets
    zero torque (limp).
    """

    def __init__(self, gains: JointGains, targets: np.ndarray):
        self.gains = gains
        self.targets = np.array(targets, dtype=float)
        self.enabled = np.ones(len(self.targets), dtype=bool)

    def set_targets(self, positions: np.ndarray) -> None:
        """Replace the position targets [rad]; rejects a wrong length or a non-finite value."""
        positions = np.asarray(positions, dtype=float)
        if positions.shape != self.targets.shape:
            raise ValueError(f"expected {self.targets.size} joint targets, got shape {positions.shape}")
        if not np.all(np.isfinite(positions)):
            raise ValueError(f"non-finite joint targets at indices {np.flatnonzero(~np.isfinite(positions)).tolist()}")
        self.targets[:] = positions

    def set_enabled(self, enabled: np.ndarray) -> None:
        """Per-joint torque enable."""
        enabled = np.asarray(enabled, dtype=bool)
        if enabled.shape != self.enabled.shape:
            raise ValueError(f"expected {self.enabled.size} enable flags, got shape {enabled.shape}")
        self.enabled[:] = enabled

    def torque(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Clipped PD torque for measured positions ``q`` [rad] and velocities ``v`` [rad/s]."""
        g = self.gains
        if g.realistic:
            tau = np.clip(g.kp * g.drive_error(self.targets - q) - g.kd * v, -g.torque_limit, g.torque_limit)
            tau -= g.losses(v)
            tau[~self.enabled] = 0.0
            return tau
        tau = g.kp * (self.targets - q) - g.kd * v
        np.clip(tau, -g.torque_limit, g.torque_limit, out=tau)
        tau[~self.enabled] = 0.0
        return tau
