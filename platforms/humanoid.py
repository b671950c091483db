"""Parametric Hubo-style humanoid: dimensions and masses in, robot description out.

Conventions (every platform): x forward, y left, z up; in the zero pose the legs
are straight and the arms hang. The root link ``pelvis`` carries the IMU. Each
leg is hip yaw (z), hip roll (x), hip pitch (y) intersecting at the hip point,
knee (y), ankle pitch (y) and ankle roll (x) intersecting at the ankle point,
then a fixed ``<side>_foot`` link whose frame is the sole center. The torso
sits on the waist yaw ``WST``; arms hang from the torso; the head carries a
fixed ``camera`` link looking along +x. Joint names follow hubo-ach.

Masses are given per body role (``"thigh"``, ``"hand"``...) and scaled
uniformly so that the robot sums to the declared total.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from conductor.platform import CameraIntrinsics, Foot, Joint, LegGeometry, Platform, Sensor
from conductor_platforms.description import Box, JointSpec, Limits, Link, Robot

SIDES = (("L", "left", 1.0), ("R", "right", -1.0))
X, Y, Z = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)

#: Leg joints in chain order: (suffix, child link role, axis).
LEG_CHAIN = (
    ("HY", "hip_yaw", Z), ("HR", "hip_roll", X), ("HP", "thigh", Y),
    ("KN", "shin", Y), ("AP", "ankle_pitch", Y), ("AR", "ankle_roll", X),
)
#: Arm joints in chain order: (suffix, child link role, axis).
ARM_CHAIN = (
    ("SP", "shoulder_pitch", Y), ("SR", "shoulder_roll", X), ("SY", "upper_arm", Z),
    ("EB", "forearm", Y), ("WY", "wrist_yaw", Z), ("WP", "wrist_pitch", Y), ("WR", "wrist_roll", X),
)
#: Neck joints in chain order: (name, axis); the last one moves the head.
NECK_CHAIN = (("NKY", Z), ("NK1", Y), ("NK2", X))
NECK_ROLES = {"NKY": "neck_yaw", "NK1": "neck_pitch"}


@dataclass(frozen=True)
class LegSpec:
    """Leg dimensions [m] and left-leg joint limits (the right leg is mirrored).

    Attributes:
        hip_y: lateral offset of each hip point from the pelvis origin.
        hip_z: pelvis origin height above the hip point.
        thigh: hip point to knee axis.
        shin: knee axis to ankle point.
        ankle_z: ankle point to sole.
        foot_length: sole length along x.
        foot_width: sole width along y.
        foot_thickness: foot plate thickness (the sole collision box height).
        ft_height: ankle F/T sensor origin above the sole.
        width: square cross-section of the thigh and shin boxes.
        limits: ``HY HR HP KN AP AR`` limits of the left leg.
    """

    hip_y: float
    hip_z: float
    thigh: float
    shin: float
    ankle_z: float
    foot_length: float
    foot_width: float
    foot_thickness: float
    ft_height: float
    width: float
    limits: dict[str, Limits]


@dataclass(frozen=True)
class ArmSpec:
    """Arm dimensions [m], joints and left-arm limits (the right arm is mirrored).

    Attributes:
        joints: arm joint suffixes in chain order, a prefix of ``SP SR SY EB WY WP WR``.
        shoulder_y: lateral offset of the shoulder point from the torso frame.
        shoulder_z: shoulder point height above the torso frame (the waist axis).
        upper_arm: shoulder point to elbow axis.
        forearm: elbow axis to wrist point (where the wrist joints and the hand frame sit).
        hand_length: wrist point to fingertips.
        width: square cross-section of the arm boxes.
        limits: limits of the left arm joints and fingers (``F``).
        fingers: number of finger joints per hand (``LF1``...), 0 for none.
    """

    joints: tuple[str, ...]
    shoulder_y: float
    shoulder_z: float
    upper_arm: float
    forearm: float
    hand_length: float
    width: float
    limits: dict[str, Limits]
    fingers: int = 0


@dataclass(frozen=True)
class TorsoSpec:
    """Pelvis, torso and head dimensions [m], neck joints and limits.

    Attributes:
        pelvis_depth: pelvis box size along x.
        waist_z: ``WST`` axis point above the pelvis origin (the torso frame).
        torso_size: torso box (x, y, z); it rises from the torso frame.
        neck_z: neck point above the torso frame.
        neck: neck joint names in chain order (``()`` fixes the head).
        head_size: head box (x, y, z); it rises from the neck point.
        camera: camera frame position in the head frame.
        limits: limits of ``WST`` and the neck joints.
    """

    pelvis_depth: float
    waist_z: float
    torso_size: tuple[float, float, float]
    neck_z: float
    neck: tuple[str, ...]
    head_size: tuple[float, float, float]
    camera: tuple[float, float, float]
    limits: dict[str, Limits]


@dataclass(frozen=True)
class HumanoidSpec:
    """Everything that defines one humanoid model.

    Attributes:
        name: robot name (the URDF file stem).
        leg: leg dimensions and limits.
        arm: arm dimensions and limits.
        torso: pelvis, torso, head.
        masses: mass per body role before scaling [kg]; per-side roles count once per side.
        total_mass: the robot's total mass after scaling [kg].
    """

    name: str
    leg: LegSpec
    arm: ArmSpec
    torso: TorsoSpec
    masses: dict[str, float]
    total_mass: float


def _limits(table: dict[str, Limits], suffix: str, sign: float, axis: tuple[float, ...], where: str) -> Limits:
    try:
        lim = table[suffix]
    except KeyError:
        raise ValueError(f"{where}: no limits for joint {suffix!r}") from None
    return lim if sign > 0 or axis == Y else lim.mirrored()


class _Builder:
    """Accumulates links and joints in depth-first order."""

    def __init__(self, spec: HumanoidSpec, roles: dict[str, int]):
        self.spec = spec
        self.scale = spec.total_mass / sum(spec.masses[r] * n for r, n in roles.items())
        self.links: list[Link] = []
        self.joints: list[JointSpec] = []

    def link(self, name: str, role: str, body: Box, collide: bool = False, collision: Box | None = None) -> None:
        """A link whose inertia and visual are ``body``; it collides as ``collision`` (default ``body``) if
        ``collide``."""
        mass = self.spec.masses[role] * self.scale
        self.links.append(Link(name, mass, body, ((collision or body),) if collide else (), (body,)))

    def joint(self, name, parent, child, origin, axis=Z, limits=None) -> None:
        self.joints.append(JointSpec(name, parent, child, origin, axis, limits))


def _roles(spec: HumanoidSpec) -> dict[str, int]:
    """Body role → number of links with that role."""
    roles = {"pelvis": 1, "torso": 1, "head": 1, "camera": 1, "foot": 2, "hand": 2}
    roles |= {role: 2 for _, role, _ in LEG_CHAIN}
    roles |= {role: 2 for s, role, _ in ARM_CHAIN if s in spec.arm.joints}
    roles |= {NECK_ROLES[n]: 1 for n in spec.torso.neck[:-1]}
    if spec.arm.fingers:
        roles["finger"] = 2 * spec.arm.fingers
    missing = sorted(set(roles) - set(spec.masses))
    extra = sorted(set(spec.masses) - set(roles))
    if missing or extra:
        raise ValueError(f"humanoid {spec.name}: masses missing roles {missing}, unused roles {extra}")
    return roles


def _leg(b: _Builder, prefix: str, side: str, sign: float) -> None:
    leg = b.spec.leg
    w = leg.width
    ankle = leg.ankle_z - leg.foot_thickness  # ankle point to the top of the foot plate
    if not ankle > 0.0:
        raise ValueError(f"humanoid {b.spec.name}: foot_thickness must be below ankle_z")
    bodies = {
        "hip_yaw": Box((w, w, 0.5 * w), (0.0, 0.0, 0.25 * w)),
        "hip_roll": Box((w, w, w)),
        "thigh": Box((w, w, leg.thigh), (0.0, 0.0, -0.5 * leg.thigh)),
        "shin": Box((w, w, leg.shin), (0.0, 0.0, -0.5 * leg.shin)),
        "ankle_pitch": Box((w, w, 0.5 * w)),
        "ankle_roll": Box((w, w, ankle), (0.0, 0.0, -0.5 * ankle)),
    }
    origins = {"HY": (0.0, sign * leg.hip_y, -leg.hip_z), "KN": (0.0, 0.0, -leg.thigh), "AP": (0.0, 0.0, -leg.shin)}
    parent = "pelvis"
    for suffix, role, axis in LEG_CHAIN:
        child = f"{side}_{role}"
        lim = _limits(leg.limits, suffix, sign, axis, f"humanoid {b.spec.name} leg")
        b.joint(prefix + suffix, parent, child, origins.get(suffix, (0.0, 0.0, 0.0)), axis, lim)
        b.link(child, role, bodies[role], collide=role in ("thigh", "shin"))
        parent = child
    sole = Box((leg.foot_length, leg.foot_width, leg.foot_thickness), (0.0, 0.0, 0.5 * leg.foot_thickness))
    b.joint(f"{prefix}FOOT", parent, f"{side}_foot", (0.0, 0.0, -leg.ankle_z))
    b.link(f"{side}_foot", "foot", sole, collide=True)


def _arm(b: _Builder, prefix: str, side: str, sign: float) -> None:
    arm = b.spec.arm
    w = arm.width
    lengths = {"upper_arm": arm.upper_arm, "forearm": arm.forearm}
    parent = "torso"
    for suffix, role, axis in ARM_CHAIN:
        if suffix not in arm.joints:
            break
        if suffix == "SP":
            origin = (0.0, sign * arm.shoulder_y, arm.shoulder_z)
        elif suffix == "EB":
            origin = (0.0, 0.0, -arm.upper_arm)
        elif suffix == "WY":
            origin = (0.0, 0.0, -arm.forearm)
        else:
            origin = (0.0, 0.0, 0.0)
        child = f"{side}_{role}"
        lim = _limits(arm.limits, suffix, sign, axis, f"humanoid {b.spec.name} arm")
        b.joint(prefix + suffix, parent, child, origin, axis, lim)
        length = lengths.get(role)
        body = Box((w, w, length), (0.0, 0.0, -0.5 * length)) if length else Box((w, w, w))
        b.link(child, role, body, collide=length is not None)
        parent = child
    wrist = (0.0, 0.0, -arm.forearm) if parent.endswith("forearm") else (0.0, 0.0, 0.0)
    hand = f"{side}_hand"
    b.joint(f"{prefix}HAND", parent, hand, wrist)
    b.link(hand, "hand", Box((0.5 * w, w, arm.hand_length), (0.0, 0.0, -0.5 * arm.hand_length)), collide=True)
    finger = 0.4 * arm.hand_length
    for i in range(1, arm.fingers + 1):
        x = (i - 0.5 * (arm.fingers + 1)) * w / arm.fingers
        lim = _limits(arm.limits, "F", sign, X, f"humanoid {b.spec.name} hand")
        b.joint(f"{prefix}F{i}", hand, f"{side}_finger{i}", (x, 0.0, -(arm.hand_length - finger)), X, lim)
        b.link(f"{side}_finger{i}", "finger", Box((0.15 * w, 0.15 * w, finger), (0.0, 0.0, -0.5 * finger)))


def _head(b: _Builder) -> None:
    torso = b.spec.torso
    parent, origin = "torso", (0.0, 0.0, torso.neck_z)
    for name, axis in NECK_CHAIN:
        if name not in torso.neck:
            break
        child = "head" if name == torso.neck[-1] else NECK_ROLES[name]
        lim = _limits(torso.limits, name, 1.0, axis, f"humanoid {b.spec.name} neck")
        b.joint(name, parent, child, origin, axis, lim)
        if child != "head":
            b.link(child, child, Box((0.03, 0.03, 0.03)))
        parent, origin = child, (0.0, 0.0, 0.0)
    if not torso.neck:
        b.joint("NECK", parent, "head", origin)
    b.link("head", "head", Box(torso.head_size, (0.0, 0.0, 0.5 * torso.head_size[2])), collide=True)
    b.joint("CAMERA", "head", "camera", torso.camera)
    b.link("camera", "camera", Box((0.02, 0.02, 0.02)))


def build_robot(spec: HumanoidSpec) -> Robot:
    """The robot description of ``spec`` in depth-first order: legs, torso, left arm, head, right arm.

    Raises:
        ValueError: a mass role or a joint limit is missing, naming it.
    """
    b = _Builder(spec, _roles(spec))
    leg, torso = spec.leg, spec.torso
    pelvis = Box((torso.pelvis_depth, 2 * leg.hip_y + leg.width, leg.hip_z), (0.0, 0.0, -0.5 * leg.hip_z))
    # The pelvis collides only from w/√2 above the hip points (w the leg width): a thigh's top
    # corners are w/√2 from its hip point, and rise up to there under any hip rotation (pitch and
    # roll together: Mini-Hubo's stairs reach -1.3 and 0.35 rad). The hip yaw and roll links do not
    # collide; the pelvis's inertia and visual keep the whole box.
    top = leg.hip_z - leg.width / math.sqrt(2.0)
    if not top > 0.0:
        raise ValueError(f"humanoid {spec.name}: hip_z must exceed the leg width / sqrt(2)")
    b.link("pelvis", "pelvis", pelvis, collide=True,
           collision=Box((torso.pelvis_depth, 2 * leg.hip_y + leg.width, top), (0.0, 0.0, -0.5 * top)))
    for prefix, side, sign in SIDES:
        _leg(b, prefix, side, sign)
    waist = _limits(torso.limits, "WST", 1.0, Z, f"humanoid {spec.name}")
    b.joint("WST", "pelvis", "torso", (0.0, 0.0, torso.waist_z), Z, waist)
    b.link("torso", "torso", Box(torso.torso_size, (0.0, 0.0, 0.5 * torso.torso_size[2])), collide=True)
    # Torso children in joint-name order (LSP, NKY/NECK, RSP): urdfdom, hence
    # pinocchio, orders siblings by joint name, MuJoCo and PyBullet by file order.
    _arm(b, *SIDES[0])
    _head(b)
    _arm(b, *SIDES[1])
    return Robot(spec.name, tuple(b.links), tuple(b.joints))


def leg_geometry(spec: HumanoidSpec) -> LegGeometry:
    """The leg geometry the analytic IK uses, identical to the URDF."""
    leg = spec.leg
    return LegGeometry(leg.hip_y, leg.hip_z, leg.thigh, leg.shin, leg.ankle_z)


def feet(spec: HumanoidSpec) -> tuple[Foot, Foot]:
    """Left and right soles; the ``<side>_foot`` link frame is the sole center."""
    leg = spec.leg
    return tuple(
        Foot(side, f"{side}_foot", leg.foot_length, leg.foot_width, f"{side[0]}foot", leg.ft_height)
        for _, side, _ in SIDES
    )  # type: ignore[return-value]


def urdf_path(spec: HumanoidSpec) -> Path:
    """Where the committed URDF of ``spec`` lives."""
    return Path(__file__).parent / "urdf" / f"{spec.name}.urdf"


def home_pose(spec: HumanoidSpec, bend: float) -> tuple[dict[str, float], float]:
    """Bent-knee stance with flat feet and the pelvis height that puts the soles at z = 0.

    Hip pitch ``-bend``, knee ``2 bend``, ankle pitch ``-bend`` on both legs keeps
    the foot parallel to the pelvis and the ankle right below the hip.

    Returns:
        (joint positions [rad], pelvis height above the ground [m]).
    """
    home = {}
    for prefix, _, _ in SIDES:
        home |= {f"{prefix}HP": -bend, f"{prefix}KN": 2.0 * bend, f"{prefix}AP": -bend}
    leg = spec.leg
    return home, leg.hip_z + (leg.thigh + leg.shin) * math.cos(bend) + leg.ankle_z


def make_platform(spec: HumanoidSpec, description: str, bend: float, wrist_ft: bool, camera: CameraIntrinsics,
                  hardware: dict | None = None) -> Platform:
    """The :class:`Platform` of ``spec``: joints and limits read off the robot description.

    Args:
        spec: the humanoid model.
        description: one line for ``conductor platforms``.
        bend: home-pose hip pitch magnitude [rad] (see :func:`home_pose`).
        wrist_ft: whether the hands carry F/T sensors ``lwrist``/``rwrist``.
        camera: intrinsics and tilt of the head camera ``head`` on the ``camera`` link.
        hardware: tier tables (``"dynamixel"``, ``"hubo_can"``) for ``Platform.hardware``.
    """
    robot = build_robot(spec)
    joints = tuple(
        Joint(j.name, j.limits.lower, j.limits.upper, j.limits.velocity, j.limits.effort) for j in robot.actuated
    )
    sensors = [Sensor("lfoot", "ft", "left_foot"), Sensor("rfoot", "ft", "right_foot")]
    if wrist_ft:
        sensors += [Sensor("lwrist", "ft", "left_hand"), Sensor("rwrist", "ft", "right_hand")]
    sensors += [Sensor("pelvis", "imu", "pelvis"), Sensor("head", "camera", "camera", camera)]
    home, height = home_pose(spec, bend)
    return Platform(
        name=spec.name,
        description=description,
        joints=joints,
        sensors=tuple(sensors),
        feet=feet(spec),
        legs=leg_geometry(spec),
        urdf=urdf_path(spec),
        base_link="pelvis",
        mass=robot.mass,
        home=home,
        home_base_height=height,
        hardware=dict(hardware or {}),
    )
