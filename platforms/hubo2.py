"""Hubo2+ (KAIST/Drexel): 130 cm, 38 DOF, BLDC motors with harmonic drives, on CAN.

Leg lengths from Zucker's HuboKin, arm lengths and masses from openHubo's
``huboplus`` model, leg limits from HuboKin and arm limits from the HuboCan
``.dd`` files (see the hubo-models reference). openHubo's link masses sum to
38.5 kg with massless hands; hands and fingers are given *inferred* masses and
everything is scaled to the thesis total of 42 kg without battery. Torque
limits: openHubo (hip roll/pitch and knee 95 N·m, shoulder pitch 35, wrists 9);
others and all speed limits are *inferred*. See ``docs/platforms.md``.

The head camera's size, field of view and tilt are *chosen* (no source gives them):
640×480, 60° across, looking 30° down.

``hardware`` is empty: the CAN board table is wired in by the lead.
"""

from conductor.platform import CameraIntrinsics
from conductor_platforms.description import Limits
from conductor_platforms.hubo_can_boards import HUBO2
from conductor_platforms.humanoid import ArmSpec, HumanoidSpec, LegSpec, TorsoSpec, make_platform

SPEED = 4.0  # [rad/s], inferred for every joint but the fingers

SPEC = HumanoidSpec(
    name="hubo2",
    leg=LegSpec(
        hip_y=0.0885,
        hip_z=0.1675,
        thigh=0.2800,
        shin=0.2799,
        ankle_z=0.1059,
        foot_length=0.222,  # inferred in the reference
        foot_width=0.152,  # inferred in the reference
        foot_thickness=0.02,  # inferred
        ft_height=0.045,  # inferred
        width=0.10,  # inferred
        limits={  # HuboKin (right leg; roll and yaw mirrored for the left)
            "HY": Limits(-1.5708, 1.5708, SPEED, 45.0),  # torque inferred
            "HR": Limits(-0.4887, 0.4887, SPEED, 95.0),
            "HP": Limits(-1.4835, 1.6057, SPEED, 95.0),
            "KN": Limits(-0.0698, 2.6005, SPEED, 95.0),
            "AP": Limits(-1.2915, 1.6930, SPEED, 95.0),  # torque inferred
            "AR": Limits(-0.1920, 0.1920, SPEED, 95.0),  # torque inferred
        },
    ),
    arm=ArmSpec(
        joints=("SP", "SR", "SY", "EB", "WY", "WP"),
        shoulder_y=0.2145,
        shoulder_z=0.2013,  # inferred: openHubo's torso-origin height, taken as the shoulder height
        upper_arm=0.179,
        forearm=0.182,
        hand_length=0.12,  # inferred
        width=0.08,  # inferred
        limits={  # HuboCan .dd; SP and WY inferred (full turn), torques inferred except SP and wrists
            "SP": Limits(-3.14, 3.14, SPEED, 35.0),
            "SR": Limits(-0.262, 3.14, SPEED, 35.0),
            "SY": Limits(-2.0, 3.14, SPEED, 35.0),
            "EB": Limits(-2.65, 0.0, SPEED, 35.0),
            "WY": Limits(-3.14, 3.14, SPEED, 9.0),
            "WP": Limits(-1.57, 0.35, SPEED, 9.0),
            "F": Limits(-0.1, 1.1, 2.0, 2.0),  # DRC-Hubo URDF finger range; speed and torque inferred
        },
        fingers=5,
    ),
    torso=TorsoSpec(
        pelvis_depth=0.18,  # inferred
        waist_z=0.05,  # inferred
        torso_size=(0.20, 0.30, 0.28),  # inferred
        neck_z=0.30,  # inferred
        neck=("NKY", "NK1", "NK2"),
        head_size=(0.12, 0.12, 0.13),  # inferred; top of head ≈1.31 m above the sole
        camera=(0.06, 0.0, 0.07),  # inferred
        limits={  # WST and NKY as the DRC-Hubo URDF; NK1/NK2 inferred; torques inferred
            "WST": Limits(-1.57, 1.57, SPEED, 45.0),
            "NKY": Limits(-1.57, 1.57, SPEED, 5.0),
            "NK1": Limits(-0.5, 0.5, SPEED, 5.0),
            "NK2": Limits(-0.5, 0.5, SPEED, 5.0),
        },
    ),
    masses={  # openHubo huboplus; hand, finger, neck_pitch and camera inferred
        "pelvis": 3.42, "hip_yaw": 0.83, "hip_roll": 1.93, "thigh": 2.82, "shin": 1.81,
        "ankle_pitch": 1.64, "ankle_roll": 1.00, "foot": 0.20,
        "torso": 7.50, "shoulder_pitch": 0.65, "shoulder_roll": 0.41, "upper_arm": 1.16,
        "forearm": 0.44, "wrist_yaw": 0.54, "wrist_pitch": 0.10, "hand": 0.30, "finger": 0.02,
        "neck_yaw": 0.10, "neck_pitch": 0.05, "head": 0.27, "camera": 0.05,
    },
    total_mass=42.0,
)

#: The head camera (chosen).
CAMERA = CameraIntrinsics(width=640, height=480, hfov_deg=60.0, tilt_deg=30.0)

#: The Hubo2+ platform.
PLATFORM = make_platform(SPEC, "Hubo2+, 38 DOF on CAN, 42 kg", bend=0.3, wrist_ft=True, camera=CAMERA,
                         hardware={"hubo_can": HUBO2})
