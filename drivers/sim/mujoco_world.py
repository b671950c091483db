"""MuJoCo physics world: a platform's URDF standing in a terrain, PD-driven at physics rate.

Model edits made with :class:`mujoco.MjSpec` before compiling:

- a free joint on the root link (``platform.base_link``), spawned in the home pose
  (:meth:`~conductor_drivers.sim.base_world.SimWorld.spawn_pose`);
- per joint: a motor actuator (the PD torque is computed in Python each physics
  step, :class:`~conductor_drivers.sim.gains.PdController`), the armature of
  :mod:`~conductor_drivers.sim.gains` and the platform's torque limit;
- sites at every sensor link and sole; force/torque sensors at F/T sites,
  framequat/gyro/accelerometer at IMU sites, a camera at camera links;
- the ground plane and the boxes of :func:`~conductor_drivers.sim.terrain.terrain_solids`
  (geom group 2, with contact priority so the terrain's friction and contact
  dimension apply);
- the held peg of ``world.peg`` (:mod:`~conductor_drivers.sim.props`).

Fixed URDF links stay bodies (``fusestatic`` off), so an F/T site measures the
wrench transmitted by the joint just above its link (for a foot: the weld of
the sole plate to the ankle roll link), as a real sensor in that place would.
The robot collides with itself only with ``world.self_collision`` (robot geoms
then also carry the contact bit :data:`SELF_BIT`; MuJoCo never collides a body
with its parent). A payload is a child body of its link with the box's mass and
inertia and a geom that collides with nothing. Pushes are ``xfrc_applied`` at the
pushed body's centre of mass, set every physics step (:class:`~.pushes.PushPlayer`).
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering; must precede the import

import mujoco
import numpy as np

from conductor.platform import Platform, Sensor, SensorKind
from conductor.rotations import rpy_from_quat
from conductor.world import World
from conductor_drivers.sim.base_world import SimWorld, center_of_pressure
from conductor_drivers.sim.gains import JointGains
from conductor_drivers.sim.props import add_peg, peg_tip
from conductor_drivers.sim.terrain import terrain_solids
from conductor_drivers.sim.world import Truth

#: Geom group of the terrain (rendered, and the only group rays see).
TERRAIN_GROUP = 2
#: Largest camera image [px]; MuJoCo sizes its offscreen buffer at compile time.
MAX_IMAGE_SIZE = (1280, 960)
#: Height a ground ray starts from [m].
RAY_TOP = 50.0
#: Contact bit of robot geoms that collide with each other (``world.self_collision``).
SELF_BIT = 2


class MujocoWorld(SimWorld):
    """A :class:`~conductor_drivers.sim.world.PhysicsWorld` simulated by MuJoCo.

    Args:
        platform: the robot (its URDF, joints, sensors, home pose).
        world: terrain and gravity; ``None`` means flat ground.
        physics_rate: physics steps per simulated second [Hz].
        gains: joint PD gains; ``None`` takes the module rule of :mod:`.gains`.
    """

    def __init__(
        self,
        platform: Platform,
        world: World | None = None,
        physics_rate: float = 1000.0,
        gains: JointGains | None = None,
    ):
        super().__init__(platform, world, physics_rate, gains)
        self.model = self._build().compile()
        self.data = mujoco.MjData(self.model)
        self._index()
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}
        self.mass = float(self.model.body_subtreemass[self._root])
        self.data.qpos[self._qadr] = self.pd.targets  # the free joint starts at the spawn pose
        mujoco.mj_forward(self.model, self.data)

    # -- model --------------------------------------------------------------

    def _build(self) -> mujoco.MjSpec:
        platform, terrain = self.platform, self.world.terrain
        spec = mujoco.MjSpec.from_file(str(platform.urdf))
        spec.compiler.fusestatic = False
        spec.compiler.discardvisual = False  # would drop the floor's material (URDF visuals are parsed already)
        spec.option.timestep = self.timestep
        spec.option.gravity = [0.0, 0.0, -self.world.gravity]
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        spec.visual.global_.offwidth, spec.visual.global_.offheight = MAX_IMAGE_SIZE
        root = self._body(spec, platform.base_link)
        root.add_freejoint()
        root.pos, root.quat = self.spawn_pose()
        self_bits = SELF_BIT if self.world.self_collision else 0
        for geom in spec.geoms:  # robot geoms touch the terrain, and each other with self-collision
            if geom.contype or geom.conaffinity:
                geom.contype, geom.conaffinity = 1 | self_bits, self_bits
        # A realistic servo brakes beyond its stall torque (back-EMF): the actuator's range allows it.
        force_range = (2.0 if self.gains.realistic else 1.0) * self.gains.torque_limit
        for joint, armature, limit in zip(platform.joints, self.gains.armature, force_range):
            spec_joint = spec.joint(joint.name)
            if spec_joint is None:
                raise ValueError(f"URDF {platform.urdf} has no joint {joint.name!r} of platform {platform.name}")
            spec_joint.armature = armature
            spec_joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
            spec_joint.actfrcrange = [-limit, limit]
            spec.add_actuator(name=joint.name, target=joint.name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        for sensor in platform.sensors:
            self._add_sensor(spec, sensor)
        for foot in self.feet:
            self._body(spec, foot.link).add_site(name=f"sole_{foot.name}")
        for i, payload in enumerate(self.world.payloads):
            body = self._body(spec, payload.body).add_body(
                name=f"payload_{i}", pos=payload.offset, ipos=[0.0, 0.0, 0.0], mass=payload.mass,
                inertia=payload.inertia(), explicitinertial=True,
            )
            body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.5 * v for v in payload.size], contype=0,
                          conaffinity=0, mass=0.0, rgba=[0.8, 0.2, 0.1, 1.0])
        self._add_terrain(spec, terrain.friction)
        if self.world.peg is not None:
            add_peg(spec, self.world.peg)
        return spec

    def _body(self, spec: mujoco.MjSpec, link: str):
        body = spec.body(link)
        if body is None:
            raise ValueError(f"URDF {self.platform.urdf} has no link {link!r} (platform {self.platform.name})")
        return body

    def _add_sensor(self, spec: mujoco.MjSpec, sensor: Sensor) -> None:
        kind, name = sensor.kind, sensor.name
        body = self._body(spec, sensor.link)
        if kind == "camera":
            # A MuJoCo camera looks along its -z with +y up: the optical frame (x right, y down,
            # z forward) with y and z flipped.
            right, down, forward = (np.array(a) for a in sensor.camera.optical_axes())
            quat = np.zeros(4)
            mujoco.mju_mat2Quat(quat, np.column_stack([right, -down, -forward]).ravel())
            body.add_camera(name=name, quat=quat, fovy=sensor.camera.vfov_deg)
            return
        body.add_site(name=name, pos=self.sensor_origin(sensor))
        site = mujoco.mjtObj.mjOBJ_SITE
        types = {
            "ft": (("force", mujoco.mjtSensor.mjSENS_FORCE), ("torque", mujoco.mjtSensor.mjSENS_TORQUE)),
            "imu": (
                ("quat", mujoco.mjtSensor.mjSENS_FRAMEQUAT),
                ("gyro", mujoco.mjtSensor.mjSENS_GYRO),
                ("acc", mujoco.mjtSensor.mjSENS_ACCELEROMETER),
            ),
        }[kind]
        for suffix, sensor_type in types:
            spec.add_sensor(name=f"{name}_{suffix}", type=sensor_type, objtype=site, objname=name)

    def _add_terrain(self, spec: mujoco.MjSpec, friction: float) -> None:
        spec.add_texture(
            name="floor", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
            rgb1=[0.75, 0.75, 0.72], rgb2=[0.35, 0.38, 0.42], width=256, height=256,
        )
        material = spec.add_material(name="floor", texrepeat=[4.0, 4.0], texuniform=True)
        textures = list(material.textures)
        textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "floor"
        material.textures = textures
        # A zero-friction pyramid is degenerate: frictionless ground gets normal-only contacts.
        condim = 3 if friction > 0.0 else 1
        common = dict(
            group=TERRAIN_GROUP, contype=0, conaffinity=1, priority=1, condim=condim, friction=[friction, 0.005, 0.0001]
        )
        world = spec.worldbody
        world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.25], material="floor", **common)
        for i, solid in enumerate(terrain_solids(self.world.terrain)):
            world.add_geom(
                name=f"terrain_{i}", type=mujoco.mjtGeom.mjGEOM_BOX, size=solid.half_size, pos=solid.center,
                quat=solid.quaternion_wxyz(), rgba=list(solid.rgba), **common,
            )
        sun = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
        world.add_light(name="sun", type=sun, dir=[0.3, 0.2, -1.0], pos=[0, 0, 5], castshadow=False)

    def _index(self) -> None:
        m = self.model
        joint_ids = [m.joint(j.name).id for j in self.platform.joints]
        self._qadr = m.jnt_qposadr[joint_ids]
        self._dadr = m.jnt_dofadr[joint_ids]
        self._root = m.body(self.platform.base_link).id
        self._sensor_adr = {m.sensor(i).name: (m.sensor_adr[i], m.sensor_dim[i]) for i in range(m.nsensor)}
        self._reading_slices: dict[tuple[str, str], list[slice]] = {}
        # Bodies of each foot: the subtree of the body carrying the foot's F/T site.
        self._foot_of_body = np.full(m.nbody, -1)
        for k, foot in enumerate(self.feet):
            top = m.site_bodyid[m.site(foot.ft_sensor).id]
            for b in range(m.nbody):
                chain = b
                while chain > 0 and chain != top:
                    chain = m.body_parentid[chain]
                if chain == top:
                    self._foot_of_body[b] = k
        self._soles = [m.site(f"sole_{foot.name}").id for foot in self.feet]
        self._pushed = {name: m.body(name).id for name in self.pushes.bodies}

    # -- PhysicsWorld --------------------------------------------------------

    def _step(self, steps: int) -> None:
        m, d, pd = self.model, self.data, self.pd
        for k in range(steps):
            if self._pushed:
                self._apply_pushes(self.time + k * self.timestep)
            d.ctrl[:] = pd.torque(d.qpos[self._qadr], d.qvel[self._dadr])
            mujoco.mj_step(m, d)
        # mj_step leaves sensors and contacts at the state before its integration:
        # recompute them so every reading describes the same (current) state.
        mujoco.mj_forward(m, d)

    def _apply_pushes(self, time: float) -> None:
        """Push forces of the physics step from ``time`` [s], at each pushed body's centre of mass."""
        forces = self.pushes.forces(time, self.timestep, self.mass)
        for name, body in self._pushed.items():
            self.data.xfrc_applied[body, :3] = forces.get(name, 0.0)

    def joint_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Measured (positions [rad], velocities [rad/s], actuator torques [N·m])."""
        d = self.data
        return d.qpos[self._qadr].copy(), d.qvel[self._dadr].copy(), d.actuator_force.copy()

    def _readings(self, sensor: str, kind: SensorKind, suffixes: tuple[str, ...]) -> list[slice]:
        """Where ``sensor``'s readings sit in ``sensordata`` (checked and found once, then cached)."""
        key = (sensor, kind)
        found = self._reading_slices.get(key)
        if found is None:
            self.sensor(sensor, kind)
            spans = [self._sensor_adr[f"{sensor}_{s}"] for s in suffixes]
            found = self._reading_slices[key] = [slice(adr, adr + dim) for adr, dim in spans]
        return found

    def wrench(self, sensor: str) -> np.ndarray:
        """Ground-reaction wrench (fx, fy, fz, mx, my, mz) at F/T ``sensor``, in its frame."""
        force, torque = self._readings(sensor, "ft", ("force", "torque"))
        data = self.data.sensordata
        # MuJoCo reports what the child exerts on the parent; the foot side feels the opposite.
        return -np.concatenate([data[force], data[torque]])

    def imu(self, sensor: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(quaternion w,x,y,z, body angular rate [rad/s], body proper acceleration [m/s²])."""
        data = self.data.sensordata
        return tuple(data[span].copy() for span in self._readings(sensor, "imu", ("quat", "gyro", "acc")))

    def truth(self) -> Truth:
        """Base pose, CoM, contact ZMP and per-foot contact force of the current step.

        The contacts are read from MuJoCo's contact arrays at once (a ``d.contact[i]`` struct per
        contact cost more than the physics); only the force of a robot-terrain contact is computed.
        """
        m, d = self.model, self.data
        contacts = d.contact
        bodies = m.geom_bodyid[contacts.geom]  # (ncon, 2)
        robot = np.flatnonzero((bodies[:, 0] == 0) != (bodies[:, 1] == 0))  # robot-terrain contacts only
        bodies = bodies[robot]
        forces = np.zeros((len(robot), 6))
        for row, i in zip(forces, robot.tolist()):
            mujoco.mj_contactForce(m, d, i, row)
        # The normal points from geom 1 to geom 2; the force pushes geom 2 along it.
        terrain_first = bodies[:, 0] == 0
        frames_t = contacts.frame[robot].reshape(-1, 3, 3).transpose(0, 2, 1)
        lift = (frames_t @ forces[:, :3, None])[:, 2, 0] * np.where(terrain_first, 1.0, -1.0)
        foot = self._foot_of_body[np.where(terrain_first, bodies[:, 1], bodies[:, 0])]
        vertical = np.zeros(2)
        np.add.at(vertical, foot[foot >= 0], lift[foot >= 0])  # in contact order, as a loop would add
        zmp = center_of_pressure(contacts.pos[robot], np.ascontiguousarray(forces[:, 0]))
        mujoco.mj_subtreeVel(m, d)
        return Truth(
            base_position=d.xpos[self._root].copy(),
            base_rpy=rpy_from_quat(d.xquat[self._root]),
            com=d.subtree_com[self._root].copy(),
            zmp=zmp,
            foot_contact=(float(vertical[0]), float(vertical[1])),
            foot_positions=d.site_xpos[self._soles].copy(),
            foot_rotations=d.site_xmat[self._soles].reshape(2, 3, 3).copy(),
            com_velocity=d.subtree_linvel[self._root].copy(),
            angular_momentum=d.subtree_angmom[self._root].copy(),
            push_force=self.pushes.force.copy(),
            push_impulse=self.pushes.impulse,
        )

    def peg_tip(self) -> np.ndarray:
        """The held peg's tip in the world [m] (``world.peg`` must be set)."""
        return peg_tip(self.model, self.data)

    def ground_height(self, x: float, y: float) -> float:
        """Terrain height [m] under (x, y) from a downward ray that sees terrain geoms only."""
        groups = np.zeros(mujoco.mjNGROUP, dtype=np.uint8)
        groups[TERRAIN_GROUP] = 1
        hit = np.zeros(1, dtype=np.int32)
        distance = mujoco.mj_ray(
            self.model, self.data, np.array([x, y, RAY_TOP]), np.array([0.0, 0.0, -1.0]), groups, 1, -1, hit
        )
        return RAY_TOP - distance if distance >= 0.0 else float("nan")

    def camera_image(self, sensor: str) -> np.ndarray:
        """RGB uint8 image (height, width, 3) from camera ``sensor`` at its declared size, rendered offscreen."""
        _, camera = self.camera(sensor)
        width, height = camera.width, camera.height
        if width > MAX_IMAGE_SIZE[0] or height > MAX_IMAGE_SIZE[1]:
            raise ValueError(f"camera {sensor!r} image {width}x{height} exceeds the MuJoCo limit {MAX_IMAGE_SIZE}")
        renderer = self._renderers.get((width, height))
        if renderer is None:
            try:
                renderer = mujoco.Renderer(self.model, height=height, width=width)
            except Exception as exc:  # the GL backend names itself in the message
                raise RuntimeError(
                    f"MuJoCo headless rendering failed (MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}): {exc}; "
                    "set MUJOCO_GL=egl or osmesa before importing mujoco"
                ) from exc
            self._renderers[(width, height)] = renderer
        renderer.update_scene(self.data, camera=sensor)
        return renderer.render()

    def close(self) -> None:
        """Free the renderers (the model and data are freed with the object)."""
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()
