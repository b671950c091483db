"""Realistic joint servos: stiffness, damping and limits from the servos' own settings.

``world.actuators.model: realistic`` replaces the ideal PD of :mod:`.gains` by a model of
the servo the platform's hardware table names for each joint (a voltage-driven DC motor
behind a gear, :class:`~conductor_drivers.sim.gains.JointGains`). Numbers and where they
come from (*inferred* where no datasheet gives them):

- **RX-28** (Mini-Hubo as built, protocol 1.0). The servo is a P controller on PWM with a
  dead band: torque is zero within the compliance margin and grows over the compliance slope
  to the full torque (ROBOTIS e-manual, RX-28 control table, factory margin 1 and slope 32
  units of 300/1024° = 0.293°). Stiffness ``kp = stall torque / (32 · 0.293°)``: 2.8 N·m / 0.164 rad
  = 17.1 N·m/rad (the ideal PD has 56). Stall torque 2.8 N·m (28.3 kg·cm,
  ``docs/platforms.md``; the e-manual gives 3.7 N·m at 18.5 V); no-load speed 85 rpm at
  18.5 V scaled to the same voltage, 85 · 2.8 / 3.7 = 64 rpm (inferred: a DC motor's stall
  torque and no-load speed both scale with the voltage). The punch (minimum torque at the
  margin, 32/1023 of the maximum) is left out. Backlash 0.33° (not on the RX-28 page:
  the MX-28's, same 193:1 gear train, inferred).
- **XM430-W350** (the Mini-Hubo ``xm430`` variant, protocol 2.0). Position PID on PWM with the
  factory gains P 800, I 0, D 0; ``KPP = P / 128`` PWM units per pulse, full PWM 885 (e-manual,
  X-series control table), 4096 pulses per turn: full torque at 885 / 6.25 = 142 pulses
  = 0.217 rad, ``kp`` = 4.1 N·m / 0.217 rad = 18.9 N·m/rad. Stall torque 4.1 N·m and no-load
  speed 46 rpm at 12 V (XM430-W350 e-manual). Backlash 0.25° (the XM540's listing, inferred).
- **Hubo joints** (Hubo2+, DRC-Hubo): a brushless motor on a stiff position loop in the
  motor board, driving the link through a harmonic drive (pulley × harmonic reduction in the
  CAN table). The compliance is the harmonic drive's torsion: it deflects about 0.01 rad
  (0.6°) at the joint's peak torque, the order of the torsional-stiffness curves in the
  harmonic-drive makers' catalogues for the sizes that carry such torques (inferred),
  ``kp = torque_limit / 0.01``: 9500 N·m/rad for a 95 N·m hip (the ideal PD has 1900).
  Damping: critical on the armature, as in the ideal rule. No backlash (a harmonic drive has
  none). No-load speed twice the joint's reference speed limit (inferred: no motor data in the
  reference facts).

Every model's motor damping is stall torque over no-load speed (the DC motor's torque–speed
line). No datasheet gives the joints' friction: ``world.actuators.coulomb`` (a share of the
stall torque) and ``viscous`` add it as the user sets it. The armature stays that of the ideal
rule (physical, the rotor's).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from conductor.disturbances import Actuators
from conductor.platform import Platform
from conductor_drivers.sim.gains import JointGains, default_gains

RPM = 2.0 * math.pi / 60.0
#: Harmonic-drive deflection at the joint's peak torque [rad] (inferred, module docstring).
HARMONIC_DEFLECTION = 0.01
#: Harmonic-drive joints: no-load speed as a multiple of the joint's reference speed limit (inferred).
HUBO_SPEED_MARGIN = 2.0


@dataclass(frozen=True)
class DynamixelServo:
    """One Dynamixel model's servo settings (module docstring for the sources).

    Attributes:
        stall_torque: stall torque [N·m]; ``None``: the platform joint's torque limit.
        full_torque_error: position error at which the controller reaches full output [rad].
        margin: compliance margin, error without torque [rad].
        no_load_speed: no-load speed [rad/s].
        backlash: gear backlash [rad].
    """

    stall_torque: float | None
    full_torque_error: float
    margin: float
    no_load_speed: float
    backlash: float


UNIT_RX = math.radians(300.0 / 1024.0)
PULSE_X = 2.0 * math.pi / 4096.0
DYNAMIXEL_SERVOS = {
    "RX-28": DynamixelServo(stall_torque=None, full_torque_error=32 * UNIT_RX, margin=1 * UNIT_RX,
                            no_load_speed=85.0 * 2.8 / 3.7 * RPM, backlash=math.radians(0.33)),
    "XM430-W350": DynamixelServo(stall_torque=4.1, full_torque_error=885.0 / (800.0 / 128.0) * PULSE_X, margin=0.0,
                                 no_load_speed=46.0 * RPM, backlash=math.radians(0.25)),
}


def actuator_gains(platform: Platform, actuators: Actuators, kp_scale: float = 1.0,
                   kd_scale: float = 1.0) -> JointGains:
    """The joint gains of ``actuators.model`` for ``platform``, stiffness and damping scaled by the factors.

    Raises:
        ValueError: a realistic model for a platform without a Dynamixel or Hubo CAN table,
            a servo model without data, or an unknown variant.
    """
    ideal = default_gains(platform, kp_scale, kd_scale)
    if actuators.model == "ideal":
        return ideal
    base = default_gains(platform)
    if "dynamixel" in platform.hardware:
        kp, kd, limit, damping, margin, backlash = _dynamixel(platform, actuators.variant)
    elif "hubo_can" in platform.hardware:
        kp, kd, limit, damping, margin, backlash = _harmonic(platform, base)
    else:
        raise ValueError(f"platform {platform.name}: no servo data for realistic actuators "
                         "(no dynamixel or hubo_can hardware table); use world.actuators.model=ideal")
    dead_band = margin + (backlash if actuators.backlash else 0.0)
    return JointGains(kp=kp * kp_scale, kd=kd * kd_scale, armature=base.armature, torque_limit=limit,
                      motor_damping=damping, dead_band=dead_band,
                      coulomb=actuators.coulomb * limit if actuators.coulomb > 0.0 else None,
                      viscous=np.full(len(limit), actuators.viscous) if actuators.viscous > 0.0 else None)


def _dynamixel(platform: Platform, variant: str):
    hardware = platform.hardware["dynamixel"]
    try:
        table = hardware.table(variant or None)
    except (KeyError, ValueError) as exc:
        raise ValueError(f"world.actuators.variant: {exc}") from None
    rows = []
    for joint in platform.joints:
        model = table.servo(joint.name).model
        if model not in DYNAMIXEL_SERVOS:
            raise ValueError(f"joint {joint.name}: no servo data for Dynamixel {model} "
                             f"(have {sorted(DYNAMIXEL_SERVOS)})")
        servo = DYNAMIXEL_SERVOS[model]
        stall = servo.stall_torque if servo.stall_torque is not None else joint.torque_limit
        rows.append((stall / servo.full_torque_error, 0.0, stall, stall / servo.no_load_speed, servo.margin,
                     servo.backlash))
    return tuple(np.array(column) for column in zip(*rows))


def _harmonic(platform: Platform, base: JointGains):
    limit = base.torque_limit
    kp = limit / HARMONIC_DEFLECTION
    kd = 2.0 * np.sqrt(kp * base.armature)
    speed = HUBO_SPEED_MARGIN * np.array([j.velocity_limit for j in platform.joints])
    zeros = np.zeros(len(limit))
    return kp, kd, limit.copy(), limit / speed, zeros, zeros
