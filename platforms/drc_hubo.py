"""DRC-Hubo: 1.2 m without head, 48 kg without battery, 7-DOF arms, fixed head, on CAN.

Lengths and the shoulder/neck positions from the ``ehuang3/drchubo`` URDF, leg
and elbow limits from the same URDF, the other limits from the HuboCan ``.dd``
files. That URDF's masses sum to 29.5 kg with a 1.08 kg torso, so the mass
distribution is Hubo2+'s (openHubo) plus the DRC wrist roll, scaled to the
published 48 kg. Torque limits follow Hubo2+ (openHubo, partly *inferred*);
speed limits are *inferred*. See ``docs/platforms.md``.

The head camera's size, field of view and tilt are *chosen* (no source gives them):
640×480, 60° across, looking 30° down.

``hardware`` is empty: the CAN board table is wired in by the lead.
"""

from conductor.platform import CameraIntrinsics
from conductor_platforms.description import Limits
from conductor_platforms.hubo_can_boards import DRC_HUBO
from conductor_platforms.humanoid import ArmSpec, HumanoidSpec, LegSpec, TorsoSpec, make_platform

SPEED = 4.0  # [rad/s], inferred

SPEC = HumanoidSpec(
    name="drc_hubo",
    leg=LegSpec(
        hip_y=0.0885,
        hip_z=0.1645,
        thigh=0.3301,
        shin=0.3300,
        ankle_z=0.1191,
        foot_length=0.222,  # inferred (Hubo2+ sole)
        foot_width=0.152,  # inferred (Hubo2+ sole)
        foot_thickness=0.02,  # inferred
        ft_height=0.05,  # inferred
        width=0.11,  # inferred
        limits={  # HY, HR: HuboCan .dd; HP, KN, AP, AR: DRC-Hubo URDF; torques as Hubo2+
            "HY": Limits(-1.92, 1.92, SPEED, 45.0),  # torque inferred
            "HR": Limits(-0.52, 0.52, SPEED, 95.0),
            "HP": Limits(-1.87, 1.61, SPEED, 95.0),
            "KN": Limits(-0.07, 2.61, SPEED, 95.0),
            "AP": Limits(-1.64, 1.69, SPEED, 95.0),  # torque inferred
            "AR": Limits(-0.44, 0.44, SPEED, 95.0),  # torque inferred
        },
    ),
    arm=ArmSpec(
        joints=("SP", "SR", "SY", "EB", "WY", "WP", "WR"),
        shoulder_y=0.2085,
        shoulder_z=0.1971,  # DRC-Hubo URDF: shoulder pitch axis above the waist axis
        upper_arm=0.300,
        forearm=0.300,
        hand_length=0.15,  # inferred
        width=0.09,  # inferred
        limits={  # SR, SY: HuboCan .dd; SP, EB, WY, WP, WR: DRC-Hubo URDF; torques inferred but SP and wrists
            "SP": Limits(-3.14, 3.14, SPEED, 35.0),
            "SR": Limits(-0.262, 3.14, SPEED, 35.0),
            "SY": Limits(-2.0, 3.14, SPEED, 35.0),
            "EB": Limits(-2.96, 0.0, SPEED, 35.0),
            "WY": Limits(-3.14, 3.14, SPEED, 9.0),
            "WP": Limits(-3.14, 3.14, SPEED, 9.0),
            "WR": Limits(-3.14, 3.14, SPEED, 9.0),
        },
    ),
    torso=TorsoSpec(
        pelvis_depth=0.20,  # inferred
        waist_z=0.0,  # DRC-Hubo URDF: the waist axis passes through the pelvis origin
        torso_size=(0.22, 0.30, 0.25),  # inferred
        neck_z=0.2561,  # DRC-Hubo URDF neck point: 1.2 m above the sole
        neck=(),
        head_size=(0.15, 0.15, 0.15),  # inferred
        camera=(0.08, 0.0, 0.08),  # inferred
        limits={"WST": Limits(-1.57, 1.57, SPEED, 45.0)},  # DRC-Hubo URDF; torque inferred
    ),
    masses={  # openHubo huboplus distribution; wrist_roll from the DRC-Hubo URDF; hand, camera inferred
        "pelvis": 3.42, "hip_yaw": 0.83, "hip_roll": 1.93, "thigh": 2.82, "shin": 1.81,
        "ankle_pitch": 1.64, "ankle_roll": 1.00, "foot": 0.20,
        "torso": 7.50, "shoulder_pitch": 0.65, "shoulder_roll": 0.41, "upper_arm": 1.16,
        "forearm": 0.44, "wrist_yaw": 0.54, "wrist_pitch": 0.10, "wrist_roll": 0.17, "hand": 0.50,
        "head": 0.37, "camera": 0.05,
    },
    total_mass=48.0,
)

#: The head camera (chosen).
CAMERA = CameraIntrinsics(width=640, height=480, hfov_deg=60.0, tilt_deg=30.0)

#: The DRC-Hubo platform.
PLATFORM = make_platform(SPEC, "DRC-Hubo, 27 DOF on CAN, 48 kg", bend=0.3, wrist_ft=True, camera=CAMERA,
                         hardware={"hubo_can": DRC_HUBO})
