"""The robot in the recording: its URDF geometry posed every tick, with CoM, ZMP, forces and support in 3D.

:func:`attach_robot_view` (called by the runtime when ``record.rerun`` and
``record.robot`` are on) logs the platform's URDF visuals once and registers a
:class:`RobotView` with the recorder, whose writer thread calls it on every
flushed block. Entities, all under ``world/`` (z up, the estimator's world
frame, which a simulator spawning the robot at the origin shares):

- ``world/robot/<link>``: one ``Transform3D`` per tick, the link frame's pose by
  forward kinematics (pinocchio, :class:`~conductor.model.RobotModel`) of the
  recorded ``joint.*.pos`` on the base pose (:data:`BASE_SOURCES`: simulator
  truth where present, else the estimator's pelvis position and the IMU);
  ``world/robot/<link>/geometry``: the link's URDF boxes, cylinders and
  spheres, static, in the link frame;
- ``world/com``, ``world/zmp``, ``world/zmp_ref``: the measured CoM, the measured
  ZMP and the reference ZMP (when planned) as points, the ZMPs in the plane of
  the soles in contact;
- ``world/grf/<sensor>``: the ground-reaction force of each foot's F/T sensor as
  an arrow from the sensor origin, :attr:`RobotView.force_scale` metres per newton
  (the robot's weight is drawn as long as its leg);
- ``world/support``: the measured support polygon, the convex hull of the soles
  whose F/T normal force exceeds :data:`CONTACT_FRACTION` of the weight.

The control loop never pays for this: the recorder hands whole blocks to its
writer thread, and a block is computed in one pass (``docs/dashboards.md`` gives
the cost per block). Rows whose joints or base pose are not finite are left out,
so the viewer keeps the last good pose.
"""

from __future__ import annotations

import time
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
import rerun as rr
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from conductor.model import RobotModel
from conductor.palette import FORCE, LINK, MEASURED, PLANNED, SUPPORT, ZMP_POINT, Color
from conductor.platform import Platform
from conductor.recording import Recorder
from conductor.rotations import quat_multiply, yaw_of
from conductor.state import Schema

GRAVITY = 9.81
#: A foot supports the robot when its F/T normal force exceeds this share of the weight (as the estimator).
CONTACT_FRACTION = 0.1
#: Base pose sources, first match wins: (position variables, orientation variables, orientation kind).
BASE_SOURCES = (
    (("truth.base.x", "truth.base.y", "truth.base.z"), ("truth.base.roll", "truth.base.pitch", "truth.base.yaw"),
     "rpy"),
    (("est.base.x", "est.base.y", "est.base.z"), ("imu.{imu}.qw", "imu.{imu}.qx", "imu.{imu}.qy", "imu.{imu}.qz"),
     "imu"),
)
#: Moving points: entity, (x, y, z) variables (z None: in the support plane), color.
POINTS = (
    ("world/com", ("com.x", "com.y", "com.z"), MEASURED),
    ("world/zmp", ("zmp.x", "zmp.y", None), ZMP_POINT),
    ("world/zmp_ref", ("plan.zmp.x", "plan.zmp.y", None), PLANNED),
)


@dataclass(frozen=True)
class Visual:
    """One URDF ``<visual>`` shape in its link frame.

    Attributes:
        shape: ``"box"``, ``"cylinder"`` (axis along z) or ``"sphere"``.
        half_sizes: half extents along x, y, z [m].
        center: shape center in the link frame [m].
        quaternion: shape orientation in the link frame (x, y, z, w).
    """

    shape: str
    half_sizes: tuple[float, float, float]
    center: tuple[float, float, float]
    quaternion: tuple[float, float, float, float]


@dataclass
class UrdfVisuals:
    """The visuals of a URDF, by link.

    Attributes:
        links: link name → its shapes (links without visuals are absent).
        skipped: ``"<link>: <geometry>"`` for every visual that is not a box, cylinder or sphere (meshes).
    """

    links: dict[str, list[Visual]] = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)


def _floats(text: str | None, default: str) -> tuple[float, ...]:
    return tuple(float(v) for v in (text or default).split())


def urdf_visuals(urdf: Path | str) -> UrdfVisuals:
    """Parse the ``<visual>`` boxes, cylinders and spheres of every link of ``urdf``."""
    out = UrdfVisuals()
    for link in ET.parse(urdf).getroot().iter("link"):
        for visual in link.findall("visual"):
            origin = visual.find("origin")
            xyz = _floats(origin.get("xyz") if origin is not None else None, "0 0 0")
            rpy = _floats(origin.get("rpy") if origin is not None else None, "0 0 0")
            quat = tuple(Rotation.from_euler("xyz", rpy).as_quat())  # URDF rpy: Rz(y) Ry(p) Rx(r)
            geometry = visual.find("geometry")
            shape = geometry[0] if geometry is not None and len(geometry) else None
            if shape is None or shape.tag not in ("box", "cylinder", "sphere"):
                out.skipped.append(f"{link.get('name')}: {shape.tag if shape is not None else 'no geometry'}")
                continue
            if shape.tag == "box":
                half = tuple(0.5 * v for v in _floats(shape.get("size"), "0 0 0"))
            elif shape.tag == "cylinder":
                r, length = float(shape.get("radius")), float(shape.get("length"))
                half = (r, r, 0.5 * length)
            else:
                r = float(shape.get("radius"))
                half = (r, r, r)
            out.links.setdefault(link.get("name"), []).append(Visual(shape.tag, half, xyz, quat))
    return out


def geometry_archetypes(visuals: Sequence[Visual], color: Color = LINK) -> list[object]:
    """Rerun archetypes drawing ``visuals`` in their link frame: Boxes3D, Cylinders3D, Ellipsoids3D."""
    out = []
    for shape in ("box", "cylinder", "sphere"):
        items = [v for v in visuals if v.shape == shape]
        if not items:
            continue
        centers = [v.center for v in items]
        quats = [v.quaternion for v in items]
        if shape == "box":
            out.append(rr.Boxes3D(half_sizes=[v.half_sizes for v in items], centers=centers, quaternions=quats,
                                  colors=color, fill_mode="solid"))
        elif shape == "cylinder":
            out.append(rr.Cylinders3D(lengths=[2 * v.half_sizes[2] for v in items],
                                      radii=[v.half_sizes[0] for v in items], centers=centers,
                                      quaternions=quats, colors=color, fill_mode="solid"))
        else:
            out.append(rr.Ellipsoids3D(half_sizes=[v.half_sizes for v in items], centers=centers,
                                       quaternions=quats, colors=color, fill_mode="solid"))
    return out


#: Rotation axis of pinocchio's axis-aligned revolute joints.
_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}


class BlockKinematics:
    """Forward kinematics of many configurations at once, in numpy, on a pinocchio model's tree.

    Pinocchio poses one configuration per call, and reading its frame placements
    back costs a Python call per frame; a flushed block has ~100 rows of ~30 links.
    Here each joint is one batched matrix product over all rows: world pose of
    joint i = pose of its parent · joint placement · rotation about the joint axis.
    The test compares the result with :meth:`RobotModel.frame_pose <conductor.model.RobotModel.frame_pose>`.

    Args:
        model: the platform's model (free-flyer base, then revolute joints).
        frames: pinocchio frame ids to pose.

    Raises:
        ValueError: a joint is neither the free flyer nor revolute (the message names it).
    """

    def __init__(self, model: RobotModel, frames: Sequence[int]):
        pm = model.model
        column = {pm.getJointId(name): k for k, name in enumerate(model.joint_names)}
        self._joints: list[tuple[int, np.ndarray, np.ndarray, int]] = []  # (parent, placement, axis, row column)
        for i in range(2, pm.njoints):
            kind = pm.joints[i].shortname()
            if kind in _AXES:
                axis = np.array(_AXES[kind])
            elif kind == "JointModelRevoluteUnaligned":
                axis = np.asarray(pm.joints[i].extract().axis, dtype=float)
            else:
                raise ValueError(f"joint {pm.names[i]} is a {kind}; the 3D view poses revolute joints only")
            self._joints.append((pm.parents[i], pm.jointPlacements[i].homogeneous, axis, column[i]))
        self._base_placement = pm.jointPlacements[1].homogeneous
        self._frames = [(pm.frames[f].parentJoint, pm.frames[f].placement.homogeneous) for f in frames]

    def poses(self, q: np.ndarray, position: np.ndarray, quat: np.ndarray) -> np.ndarray:
        """Homogeneous world poses (n, frames, 4, 4) of joint positions ``q`` (n, joints, platform order)
        on base positions (n, 3) [m] and orientations (n, 4) (w, x, y, z)."""
        n = len(q)
        joint = np.empty((len(self._joints) + 2, n, 4, 4))
        joint[0] = np.eye(4)  # the universe
        base = np.zeros((n, 4, 4))
        base[:, :3, :3] = Rotation.from_quat(quat[:, [1, 2, 3, 0]]).as_matrix() if n else np.zeros((0, 3, 3))
        base[:, :3, 3] = position
        base[:, 3, 3] = 1.0
        joint[1] = self._base_placement @ base
        for i, (parent, placement, axis, col) in enumerate(self._joints, start=2):
            angle = q[:, col]
            k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
            rot = np.zeros((n, 4, 4))
            rot[:, :3, :3] = (np.eye(3) + np.sin(angle)[:, None, None] * k
                              + (1.0 - np.cos(angle))[:, None, None] * (k @ k))  # Rodrigues
            rot[:, 3, 3] = 1.0
            joint[i] = joint[parent] @ placement @ rot
        return np.stack([joint[parent] @ placement for parent, placement in self._frames], axis=1)


class RobotView:
    """Computes and logs the 3D entities of one run from flushed blocks of recorded rows.

    Args:
        platform: the robot (URDF, feet, sensors).
        schema: the run's variables (column order of the rows).

    Raises:
        StateError: the schema has no ``joint.*.pos`` or no ``time`` (the message names it).
    """

    def __init__(self, platform: Platform, schema: Schema):
        self.platform = platform
        self.schema = schema
        self.model = RobotModel(platform)
        self.visuals = urdf_visuals(platform.urdf)
        pm = self.model.model
        self.links = [f.name for f in pm.frames if f.type == pin.FrameType.BODY]
        """URDF links posed every tick, in model order."""
        self._frame_ids = [pm.getFrameId(n) for n in self.links]
        self.kinematics = BlockKinematics(self.model, self._frame_ids)
        self._joints = schema.resolve([f"joint.{j}.pos" for j in platform.joint_names])
        self._time = schema.index("time")
        imu = next((s.name for s in platform.sensors_of("imu") if s.link == platform.base_link), None)
        self.base_source = "home"
        """Which variables pose the base: ``truth``, ``est`` or ``home`` (at the origin, home height, upright)."""
        self._base: tuple[np.ndarray, np.ndarray, str] | None = None
        for position, orientation, kind in BASE_SOURCES:
            names = [*position, *(o.format(imu=imu) for o in orientation)]
            if (kind != "imu" or imu is not None) and all(n in schema for n in names):
                self._base = (schema.resolve(list(position)), schema.resolve(names[3:]), kind)
                self.base_source = position[0].split(".")[0]
                break
        self._unyaw: np.ndarray | None = None  # removes the IMU's start heading, as the estimator does
        weight = self.model.total_mass * GRAVITY
        self.contact_threshold = CONTACT_FRACTION * weight
        """Normal force above which a sole counts in the support polygon [N]."""
        legs = platform.legs
        self.force_scale = (legs.thigh + legs.shin) / weight
        """Arrow length per newton of ground-reaction force [m/N]."""
        self._feet = [(foot, schema.resolve([f"ft.{foot.ft_sensor}.f{a}" for a in "xyz"]),
                       pm.getFrameId(foot.link)) for foot in platform.feet if f"ft.{foot.ft_sensor}.fz" in schema]
        self._points = [(entity, [schema.index(v) if v else None for v in names], color)
                        for entity, names, color in POINTS if all(v is None or v in schema for v in names)]
        self.error: str | None = None
        """The error that stopped the 3D view, if any."""
        self.block_seconds: list[float] = []
        """CPU time of the writer thread on each logged block [s] (FK, hulls and rerun encoding):
        its own cost, whatever else the machine runs."""

    # -- static --------------------------------------------------------------------------------

    def static_entities(self) -> list[tuple[str, object]]:
        """(entity, archetype) pairs to log once: link geometry, point and arrow styles."""
        out = [(f"world/robot/{link}/geometry", a) for link, visuals in self.visuals.links.items()
               for a in geometry_archetypes(visuals)]
        radius = self.platform.foot("left").width / 8
        out += [(entity, rr.Points3D.from_fields(colors=[color], radii=[radius])) for entity, _, color in self._points]
        out += [(f"world/grf/{foot.ft_sensor}", rr.Arrows3D.from_fields(colors=[FORCE], radii=[radius / 3]))
                for foot, _, _ in self._feet]
        if self._feet:
            out.append(("world/support", rr.LineStrips3D.from_fields(colors=[SUPPORT], radii=[radius / 4])))
        return out

    # -- per block ---------------------------------------------------------------------------------

    def _base_pose(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Base positions (n, 3) [m] and orientations (n, 4) (w, x, y, z) of ``rows``."""
        n = len(rows)
        if self._base is None:
            position = np.tile([0.0, 0.0, self.platform.home_base_height], (n, 1))
            return position, np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        pos_idx, rot_idx, kind = self._base
        position = rows[:, pos_idx]
        if kind == "rpy":
            xyzw = Rotation.from_euler("xyz", np.nan_to_num(rows[:, rot_idx])).as_quat()  # Rz Ry Rx
            quat = np.column_stack([xyzw[:, 3], xyzw[:, :3]])
            quat[~np.all(np.isfinite(rows[:, rot_idx]), axis=1)] = np.nan
            return position, quat
        quat = rows[:, rot_idx]
        if self._unyaw is None:
            first = next((q for q in quat if np.all(np.isfinite(q)) and np.linalg.norm(q) > 0.5), None)
            if first is not None:
                half = 0.5 * yaw_of(Rotation.from_quat(np.r_[first[1:], first[0]]).as_matrix())
                self._unyaw = np.array([np.cos(half), 0.0, 0.0, -np.sin(half)])
        unyaw = self._unyaw if self._unyaw is not None else np.array([1.0, 0.0, 0.0, 0.0])
        return position, np.array([quat_multiply(unyaw, q) for q in quat])

    def poses(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World poses of every link for the rows whose inputs are finite.

        Returns:
            (mask (n,) of the rows posed, homogeneous transforms (m, links, 4, 4)).
        """
        q = rows[:, self._joints]
        position, quat = self._base_pose(rows)
        unit = np.linalg.norm(np.nan_to_num(quat), axis=1) > 0.5
        ok = np.all(np.isfinite(q), axis=1) & np.all(np.isfinite(position), axis=1) & np.all(np.isfinite(quat), axis=1)
        ok &= unit
        return ok, self.kinematics.poses(q[ok], position[ok], quat[ok])

    def __call__(self, rows: np.ndarray, index: Sequence[rr.TimeColumn], recording: rr.RecordingStream) -> None:
        """Log one flushed block (the recorder's column-logger hook).

        The 3D view is derived from the recorded rows, so a failure here must not cost the
        run its log: the first error is kept in :attr:`error`, warned about, and later
        blocks are skipped.
        """
        if self.error is not None:
            return
        start = time.thread_time()
        try:
            ok, poses = self.poses(rows)
            if ok.any():
                times = [rr.TimeColumn("sim_time", duration=rows[ok, self._time])]
                self._log_links(poses, times, recording)
                self._log_contacts(rows[ok], poses, recording)
        except Exception as exc:  # reported below; the rest of the recording goes on
            self.error = f"{type(exc).__name__}: {exc}"
            warnings.warn(f"record.robot: the 3D robot stops at t = {rows[0, self._time]:.3f} s: {self.error}",
                          RuntimeWarning, stacklevel=2)
        self.block_seconds.append(time.thread_time() - start)

    def _log_links(self, poses: np.ndarray, times: list[rr.TimeColumn], recording: rr.RecordingStream) -> None:
        n, links = poses.shape[:2]
        quats = Rotation.from_matrix(poses[:, :, :3, :3].reshape(-1, 3, 3)).as_quat().reshape(n, links, 4)
        for j, link in enumerate(self.links):
            columns = rr.Transform3D.columns(translation=poses[:, j, :3, 3], quaternion=quats[:, j])
            rr.send_columns(f"world/robot/{link}", indexes=times, columns=columns, recording=recording)

    def _log_contacts(self, rows: np.ndarray, poses: np.ndarray, recording: rr.RecordingStream) -> None:
        """Force arrows, support polygons and the CoM/ZMP points of the posed rows."""
        times = [rr.TimeColumn("sim_time", duration=rows[:, self._time])]
        link_index = {f: j for j, f in enumerate(self._frame_ids)}
        soles, pressing = [], []
        for foot, force_idx, frame in self._feet:
            pose = poses[:, link_index[frame]]
            rot, sole = pose[:, :3, :3], pose[:, :3, 3]
            force = np.einsum("nij,nj->ni", rot, np.nan_to_num(rows[:, force_idx]))
            origin = sole + foot.ft_height * rot[:, :, 2]
            arrows = rr.Arrows3D.columns(origins=origin, vectors=force * self.force_scale)
            rr.send_columns(f"world/grf/{foot.ft_sensor}", indexes=times, columns=arrows, recording=recording)
            half = 0.5 * np.array([foot.length, foot.width])
            local = np.array([[1, 1, 0], [-1, 1, 0], [-1, -1, 0], [1, -1, 0]]) * np.r_[half, 0.0]
            soles.append(np.einsum("nij,kj->nki", rot, local) + sole[:, None, :])
            pressing.append(force[:, 2] > self.contact_threshold)
        strips, lengths, plane = [], [], np.full(len(rows), np.nan)
        for i in range(len(rows)):
            corners = [s[i] for s, p in zip(soles, pressing) if p[i]]
            lengths.append(int(bool(corners)))
            if corners:  # one sole is its own polygon (corners counter-clockwise); two need the hull
                points = np.vstack(corners)
                hull = points if len(corners) == 1 else points[ConvexHull(points[:, :2]).vertices]
                strips.append(np.vstack([hull, hull[:1]]))
                plane[i] = points[:, 2].mean()
        if self._feet:
            support = rr.LineStrips3D.columns(strips=strips).partition(lengths=lengths)
            rr.send_columns("world/support", indexes=times, columns=support, recording=recording)
        for entity, idx, _ in self._points:  # rows without a value (no contact: no ZMP) are left out
            xyz = np.column_stack([rows[:, i] if i is not None else plane for i in idx])
            shown = np.all(np.isfinite(xyz), axis=1)
            if shown.any():
                rr.send_columns(entity, indexes=[rr.TimeColumn("sim_time", duration=rows[shown, self._time])],
                                columns=rr.Points3D.columns(positions=xyz[shown]), recording=recording)


def attach_robot_view(recorder: Recorder, platform: Platform, schema: Schema) -> RobotView | None:
    """Log the robot's static geometry to ``recorder`` and pose it on every flushed block.

    A platform whose URDF cannot be loaded still runs: the recording then has no 3D
    robot, and a warning says why (naming the platform and the file).
    """
    try:
        view = RobotView(platform, schema)
    except (OSError, ValueError, ET.ParseError) as exc:
        warnings.warn(f"record.robot: no 3D robot in the recording of platform {platform.name} "
                      f"({platform.urdf}): {exc}", RuntimeWarning, stacklevel=2)
        return None
    for entity, archetype in view.static_entities():
        recorder.log_static(entity, archetype)
    recorder.add_column_logger(view)
    return view
