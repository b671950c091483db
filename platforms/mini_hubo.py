"""Mini-Hubo: the 22-DOF, ≈0.5 m Dynamixel RX-28 miniature of Hubo (thesis appendix A).

Lengths from the hubo-models reference (mini-hubo-ach, Webots world); values
marked *inferred* were chosen to fit the RX-28 servo (35.6 × 50.6 × 35.5 mm)
and the ≈0.5 m height. Link masses are servo-count estimates (RX-28: 72 g,
plus brackets and the battery in the torso) scaled to the thesis total of
3.0 kg with battery. Every joint has the RX-28 stall torque (≈2.8 N·m) and a
5.0 rad/s speed limit (*inferred*: below the RX-28 no-load speed at 12 V,
0.167 s/60° ≈ 6.3 rad/s). Position limits are *inferred* ranges inside the
RX-28's 300° travel. See ``docs/platforms.md``.

The head camera is the thesis's 320×240 CMOS camera (appendix A); its field of
view and tilt are *chosen* (the thesis gives neither): 60° across, looking 35°
down so that the floor from 0.29 m to 2.1 m ahead of the pelvis fills the image.

``hardware["dynamixel"]`` is the servo table of ``mini_hubo_servos.py``.
"""

from conductor.platform import CameraIntrinsics
from conductor_platforms.description import Limits
from conductor_platforms.humanoid import ArmSpec, HumanoidSpec, LegSpec, TorsoSpec, make_platform
from conductor_platforms.mini_hubo_servos import DYNAMIXEL

STALL = 2.8  # RX-28 stall torque [N·m]
SPEED = 5.0  # [rad/s], inferred


def _lim(lower: float, upper: float) -> Limits:
    return Limits(lower, upper, SPEED, STALL)


SPEC = HumanoidSpec(
    name="mini_hubo",
    leg=LegSpec(
        hip_y=0.0379,
        hip_z=0.035,  # pelvis origin placed at the hip-yaw servo, 35 mm above the hip point
        thigh=0.088,
        shin=0.0875,
        ankle_z=0.032,  # inferred: one RX-28 height below the ankle axis
        foot_length=0.110,
        foot_width=0.064,
        foot_thickness=0.006,  # inferred
        ft_height=0.015,  # inferred
        width=0.035,  # RX-28 cross-section
        limits={  # inferred, inside the RX-28 travel
            "HY": _lim(-1.57, 1.57), "HR": _lim(-0.6, 0.6), "HP": _lim(-1.57, 1.57),
            "KN": _lim(0.0, 2.3), "AP": _lim(-1.3, 1.3), "AR": _lim(-0.6, 0.6),
        },
    ),
    arm=ArmSpec(
        joints=("SP", "SR", "SY", "EB"),
        shoulder_y=0.082,  # inferred
        shoulder_z=0.11,  # inferred
        upper_arm=0.065,  # inferred
        forearm=0.075,  # inferred
        hand_length=0.03,  # inferred
        width=0.03,
        limits={  # inferred
            "SP": _lim(-2.6, 2.6), "SR": _lim(-0.26, 2.6), "SY": _lim(-2.6, 2.6), "EB": _lim(-2.3, 0.0),
        },
    ),
    torso=TorsoSpec(
        pelvis_depth=0.06,  # inferred
        waist_z=0.02,  # inferred
        torso_size=(0.07, 0.12, 0.13),  # inferred
        neck_z=0.135,  # inferred
        neck=("NKY",),
        head_size=(0.05, 0.05, 0.07),  # inferred; top of head ≈0.47 m above the sole
        camera=(0.03, 0.0, 0.035),
        limits={"WST": _lim(-1.57, 1.57), "NKY": _lim(-1.57, 1.57)},  # inferred
    ),
    masses={  # inferred: servos carried by each link + brackets; battery in the torso
        "pelvis": 0.32, "hip_yaw": 0.09, "hip_roll": 0.09, "thigh": 0.11, "shin": 0.10,
        "ankle_pitch": 0.09, "ankle_roll": 0.02, "foot": 0.05,
        "torso": 0.70, "shoulder_pitch": 0.085, "shoulder_roll": 0.085, "upper_arm": 0.085,
        "forearm": 0.04, "hand": 0.01, "head": 0.09, "camera": 0.01,
    },
    total_mass=3.0,
)

#: The head camera: thesis image size, chosen field of view and tilt.
CAMERA = CameraIntrinsics(width=320, height=240, hfov_deg=60.0, tilt_deg=35.0)

#: The Mini-Hubo platform.
PLATFORM = make_platform(
    SPEC, "Mini-Hubo, 22 Dynamixel RX-28 servos, 3.0 kg", bend=0.35, wrist_ft=False, camera=CAMERA,
    hardware={"dynamixel": DYNAMIXEL},
)
