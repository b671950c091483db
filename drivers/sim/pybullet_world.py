"""PyBullet physics world: a platform's URDF standing in a terrain, one DIRECT client per world.

Joint servos. PyBullet has no rotor inertia (armature), and an explicit PD on
its lightest links (a head, a foot in the air) is unstable at 1 kHz. Each joint
is therefore driven by Bullet's implicit motor constraint (``POSITION_CONTROL``,
force = the joint's torque limit) whose per-step update
``v⁺ = kp'·(target − q)/dt + (1 − kd')·v`` is given
``kp' = kp·dt²/I`` and ``kd' = kd·dt/I``, with ``I`` the joint's inertia at the
home pose plus the armature of :mod:`~conductor_drivers.sim.gains`. Moving
freely, a joint then follows MuJoCo's armature-loaded PD step for step.

Servo compliance. The constraint alone would hold its target exactly under any load
below the torque limit, while the PD settles at ``q = target − τ/kp``. Rigid
legs make a foot's pressure a matter of millimetres of pose error: in double
support the load split is set by the closed chain, not by the stabilizer; a
landing foot, not lowered by the stance leg's give, touches down late and hard;
a loaded stance foot rocks onto a sole edge (DRC-Hubo on stairs: ZMP inside 97.3 %,
and 7.8 % with 200 solver iterations, which stiffen the servos further). Every
physics step therefore moves each motor's target by ``−τ̂/kp``, ``τ̂`` the
motor's torque low-passed with the time constant of the unloaded servo
(``1/ω``, ω = 2π·SERVO_FREQUENCY): at rest a joint sags by load / kp as the PD does
(the motor's torque then also accelerates the link, so a swinging joint lags by
its own inertia once more than the PD).

Contacts. The terrain is soft, as MuJoCo's contact is (:mod:`.pybullet_terrain`).

F/T sensors read the reaction of the joint just above the sensor link (for a
foot: the weld of the sole plate to the ankle roll link) with
``enableJointForceTorqueSensor``, moved to the sensor origin and negated into
the ground-reaction convention. The IMU differentiates the
sensor link's velocity over the last physics step of each :meth:`advance`. The robot collides
with itself only with ``world.self_collision`` (``URDF_USE_SELF_COLLISION``, a link never with its
parent). Links without ``<inertial>`` get zero mass (PyBullet would give
them 1 kg).

World features. A payload is a box body of its own, fixed to its link by a constraint and
filtered out of every collision. A push is ``applyExternalForce`` at the pushed link's centre
of mass before every physics step it covers. Realistic servos (:mod:`.actuators`) keep the
motor constraint: the back-EMF damping joins the velocity gain (so the constraint's force
bound, the stall torque, limits drive and braking alike, where the motor model's
``u − b v`` lets braking exceed it), and the dead band and Coulomb friction move the motor
target like the sag: toward the measured angle by the dead band, by ``−friction/kp``.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pybullet as p

from conductor.platform import Platform
from conductor.rotations import quat_to_matrix, rpy_from_quat, wxyz_from_xyzw
from conductor.world import World
from conductor_drivers.sim.base_world import SimWorld, center_of_pressure
from conductor_drivers.sim.gains import FRICTION_SPEED, SERVO_FREQUENCY, JointGains
from conductor_drivers.sim.props import reject_peg
from conductor_drivers.sim.pybullet_bodies import PybulletBodies
from conductor_drivers.sim.pybullet_terrain import PybulletTerrain
from conductor_drivers.sim.world import Truth

#: Joint reaction wrenches in world axes, about the joint origin. Bullet keeps this
#: flag process-wide, so every world sets the same value.
JOINT_FEEDBACK_MODE = p.JOINT_FEEDBACK_IN_WORLD_SPACE | p.JOINT_FEEDBACK_IN_JOINT_FRAME
#: Camera clipping planes [m].
CAMERA_NEAR, CAMERA_FAR = 0.01, 30.0
#: Time constant of the low-pass on the motor torques that sets the servos' sag [s].
SAG_TIME_CONSTANT = 1.0 / (2.0 * math.pi * SERVO_FREQUENCY)


class PybulletWorld(PybulletBodies, PybulletTerrain, SimWorld):
    """A :class:`~conductor_drivers.sim.world.PhysicsWorld` simulated by PyBullet.

    Args:
        platform: the robot (its URDF, joints, sensors, home pose).
        world: terrain and gravity; ``None`` means flat ground.
        physics_rate: physics steps per simulated second [Hz].
        gains: joint PD gains; ``None`` takes the module rule of :mod:`.gains`.
        solver_iterations: iterations of Bullet's constraint solver per step (its
            default, 50). The joint servos are constraints too: fewer iterations
            run faster (hubo2: 730 µs/step at 50, 455 at 20) but servo softer.
    """

    def __init__(
        self,
        platform: Platform,
        world: World | None = None,
        physics_rate: float = 1000.0,
        gains: JointGains | None = None,
        solver_iterations: int = 50,
    ):
        super().__init__(platform, world, physics_rate, gains)
        reject_peg(self.world, "pybullet")
        self.solver_iterations = solver_iterations
        self.client = p.connect(p.DIRECT)
        try:
            self._build()
        except Exception:
            p.disconnect(self.client)
            raise
        # IMU link → (velocity now, velocity one physics step earlier) [m/s], world frame.
        self._velocity = {link: (self._link_velocity(link)[0], None) for link in self._imu_links}

    # -- model --------------------------------------------------------------

    def _call(self, fn, *args, **kwargs):
        return fn(*args, physicsClientId=self.client, **kwargs)

    def _build(self) -> None:
        platform = self.platform
        self._call(p.setGravity, 0.0, 0.0, -self.world.gravity)
        self._call(p.setTimeStep, self.timestep)
        self._call(
            p.setPhysicsEngineParameter,
            jointFeedbackMode=JOINT_FEEDBACK_MODE,
            numSolverIterations=self.solver_iterations,
        )
        self._load_terrain()
        position, (w, x, y, z) = self.spawn_pose()
        flags = p.URDF_USE_INERTIA_FROM_FILE
        if self.world.self_collision:
            flags |= p.URDF_USE_SELF_COLLISION | p.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT
        self.robot = self._call(p.loadURDF, str(platform.urdf), position.tolist(), [x, y, z, w], flags=flags)
        self._map_links()
        for link in [-1] + list(range(self._call(p.getNumJoints, self.robot))):
            # Contact friction is the product of both sides' coefficients: the terrain's rules.
            self._call(p.changeDynamics, self.robot, link, lateralFriction=1.0, linearDamping=0.0, angularDamping=0.0)
        for link in self._massless_links():
            self._call(p.changeDynamics, self.robot, link, mass=0.0, localInertiaDiagonal=[0.0, 0.0, 0.0])
        for joint, q in zip(self._joints, self.pd.targets):
            self._call(p.resetJointState, self.robot, joint, q)
        for sensor in platform.sensors_of("ft"):
            self._call(p.enableJointForceTorqueSensor, self.robot, self._sensor_joint(sensor.link), True)
        self._sag_torque = np.zeros(len(self._joints))  # low-passed motor torques τ̂ [N·m]
        self._sag_alpha = 1.0 - math.exp(-self.timestep / SAG_TIME_CONSTANT)
        self._masses = np.array([self._call(p.getDynamicsInfo, self.robot, i)[0] for i in [-1] + self._all_links])
        self._inertias = np.array([self._call(p.getDynamicsInfo, self.robot, i)[2] for i in [-1] + self._all_links])
        self._payloads = [self._add_payload(payload) for payload in self.world.payloads]
        self._payload_masses = np.array([payload.mass for payload in self.world.payloads])
        self.mass = float(self._masses.sum() + self._payload_masses.sum())
        self._pushed = {name: self._link_index(name) for name in self.pushes.bodies}
        self._step_time = 0.0  # start of the next physics step [s]
        self._q, self._v = (np.array(v) for v in zip(*[s[:2] for s in self._call(p.getJointStates, self.robot,
                                                                                         self._joints)]))
        self._soften_terrain()
        self._set_servo_gains()
        self._apply_servos()

    def _map_links(self) -> None:
        """Name lookups: joint indices in platform order, link indices by URDF link name."""
        base = self._call(p.getBodyInfo, self.robot)[0].decode()
        if base != self.platform.base_link:
            raise ValueError(
                f"URDF {self.platform.urdf} root link is {base!r}, platform says {self.platform.base_link!r}"
            )
        self._link = {base: -1}
        self._parent: dict[int, int] = {}
        self._fixed: set[int] = set()
        joint_index = {}
        for i in range(self._call(p.getNumJoints, self.robot)):
            info = self._call(p.getJointInfo, self.robot, i)
            self._link[info[12].decode()] = i
            self._parent[i] = info[16]
            joint_index[info[1].decode()] = i
            if info[2] == p.JOINT_FIXED:
                self._fixed.add(i)
        self._all_links = list(self._parent)
        missing = [j for j in self.platform.joint_names if j not in joint_index]
        if missing:
            raise ValueError(f"URDF {self.platform.urdf} lacks joints {missing} of platform {self.platform.name}")
        self._joints = [joint_index[j] for j in self.platform.joint_names]
        self._movable = [i for i in self._all_links if i not in self._fixed]
        self._imu_links = [self._link_index(s.link) for s in self.platform.sensors_of("imu")]
        self._soles = [self._link_index(f.link) for f in self.feet]
        # Links of each foot: the subtree below its F/T sensor.
        self._foot_of_link = {}
        for k, foot in enumerate(self.feet):
            top = self._sensor_joint(self.sensor(foot.ft_sensor, "ft").link)
            for link in self._all_links:
                chain = link
                while chain >= 0 and chain != top:
                    chain = self._parent[chain]
                if chain == top:
                    self._foot_of_link[link] = k

    def _link_index(self, name: str) -> int:
        if name not in self._link:
            raise ValueError(f"URDF {self.platform.urdf} has no link {name!r} (platform {self.platform.name})")
        return self._link[name]

    def _sensor_joint(self, link_name: str) -> int:
        """The joint just above ``link_name`` (PyBullet's joint i carries link i)."""
        link = self._link_index(link_name)
        if link < 0:
            raise ValueError(f"F/T sensor on the root link {link_name!r} of {self.platform.urdf}: no joint to sense")
        return link

    def _massless_links(self) -> list[int]:
        root = ET.parse(self.platform.urdf).getroot()
        bare = {link.get("name") for link in root.iter("link") if link.find("inertial") is None}
        return [self._link[name] for name in bare if name in self._link]

    def _set_servo_gains(self) -> None:
        """Motor-constraint gains reproducing the armature-loaded PD (see the module docstring)."""
        home = [self._call(p.getJointState, self.robot, i)[0] for i in self._movable]
        mass_matrix = np.array(self._call(p.calculateMassMatrix, self.robot, home))
        diagonal = np.diag(mass_matrix)[6:]
        inertia = np.array([diagonal[self._movable.index(j)] for j in self._joints]) + self.gains.armature
        dt = self.timestep
        g = self.gains
        damping = g.kd + (g.motor_damping if g.realistic else 0.0) + (g.viscous if g.viscous is not None else 0.0)
        self._position_gains = (g.kp * dt * dt / inertia).tolist()
        self._velocity_gains = (damping * dt / inertia).tolist()

    def _apply_servos(self) -> None:
        """Motor targets moved by the sag ``−τ̂/kp``; a disabled joint gets zero force and no sag."""
        g = self.gains
        forces = np.where(self.pd.enabled, g.torque_limit, 0.0)
        self._sag_torque[~self.pd.enabled] = 0.0
        targets = self.pd.targets - self._sag_torque / g.kp
        if g.realistic:
            targets = self._q + g.drive_error(targets - self._q)
            if g.coulomb is not None:
                targets -= g.coulomb * np.tanh(self._v / FRICTION_SPEED) / g.kp
        self._call(
            p.setJointMotorControlArray, self.robot, self._joints, p.POSITION_CONTROL,
            targetPositions=targets.tolist(), targetVelocities=[0.0] * len(self._joints),
            forces=forces.tolist(), positionGains=self._position_gains, velocityGains=self._velocity_gains,
        )

    # -- kinematics ---------------------------------------------------------

    def _link_frame(self, link: int) -> tuple[np.ndarray, np.ndarray]:
        """World position and (w, x, y, z) orientation of a URDF link frame."""
        if link < 0:
            com, orn = self._call(p.getBasePositionAndOrientation, self.robot)
            local_pos, local_orn = self._call(p.getDynamicsInfo, self.robot, -1)[3:5]
            inv_pos, inv_orn = p.invertTransform(local_pos, local_orn)
            pos, orn = p.multiplyTransforms(com, orn, inv_pos, inv_orn)
        else:
            pos, orn = self._call(p.getLinkState, self.robot, link, computeForwardKinematics=True)[4:6]
        return np.array(pos), wxyz_from_xyzw(orn)

    def _link_velocity(self, link: int) -> tuple[np.ndarray, np.ndarray]:
        """World (linear velocity of the link frame origin, angular velocity) of a link."""
        if link < 0:
            com = np.array(self._call(p.getBasePositionAndOrientation, self.robot)[0])
            linear, angular = (np.array(v) for v in self._call(p.getBaseVelocity, self.robot))
        else:
            state = self._call(
                p.getLinkState, self.robot, link, computeLinkVelocity=True, computeForwardKinematics=True
            )
            com, linear, angular = np.array(state[0]), np.array(state[6]), np.array(state[7])
        origin, _ = self._link_frame(link)
        return linear + np.cross(angular, origin - com), angular

    # -- PhysicsWorld --------------------------------------------------------

    def set_targets(self, positions: np.ndarray) -> None:
        """Joint position targets of the servos [rad]."""
        super().set_targets(positions)
        self._apply_servos()

    def set_torque_enabled(self, enabled: np.ndarray) -> None:
        """Per-joint torque enable; a disabled joint's motor gets zero force (limp)."""
        super().set_torque_enabled(enabled)
        self._apply_servos()

    def _step(self, steps: int) -> None:
        self._step_time = self.time
        for _ in range(steps - 1):
            self._physics_step()
        if steps:
            previous = {link: self._link_velocity(link)[0] for link in self._imu_links}
            self._physics_step()
            self._velocity = {link: (self._link_velocity(link)[0], v) for link, v in previous.items()}

    def _physics_step(self) -> None:
        """Pushes, one Bullet step, then the servos' sag from the motor torques it produced."""
        if self._pushed:
            forces = self.pushes.forces(self._step_time, self.timestep, self.mass)
            for name, force in forces.items():
                link = self._pushed[name]
                com = (self._call(p.getBasePositionAndOrientation, self.robot)[0] if link < 0
                       else self._call(p.getLinkState, self.robot, link, computeForwardKinematics=True)[0])
                self._call(p.applyExternalForce, self.robot, link, force.tolist(), com, p.WORLD_FRAME)
        self._call(p.stepSimulation)
        self._step_time += self.timestep
        states = self._call(p.getJointStates, self.robot, self._joints)
        torque = np.array([s[3] for s in states])
        if self.gains.realistic:
            self._q, self._v = np.array([s[0] for s in states]), np.array([s[1] for s in states])
        self._sag_torque += self._sag_alpha * (torque - self._sag_torque)
        self._apply_servos()

    def joint_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Measured (positions [rad], velocities [rad/s], motor torques [N·m])."""
        states = self._call(p.getJointStates, self.robot, self._joints)
        q, v, tau = (np.array([s[k] for s in states]) for k in (0, 1, 3))
        tau[~self.pd.enabled] = 0.0  # a zero-force motor is not solved: Bullet keeps its last torque
        return q, v, tau

    def wrench(self, sensor: str) -> np.ndarray:
        """Ground-reaction wrench (fx, fy, fz, mx, my, mz) at F/T ``sensor``, in its frame."""
        spec = self.sensor(sensor, "ft")
        joint = self._sensor_joint(spec.link)
        _, _, reaction, motor = self._call(p.getJointState, self.robot, joint)
        # With JOINT_FEEDBACK_MODE Bullet reports the wrench the parent applies to
        # the child, at the joint origin, in world axes, without the motor's torque
        # (its axis is given in the link's inertial frame).
        link_pos, link_quat = self._link_frame(joint)
        inertial_quat = self._call(p.getLinkState, self.robot, joint)[1]
        axis = np.array(p.rotateVector(inertial_quat, self._call(p.getJointInfo, self.robot, joint)[13]))
        rot = quat_to_matrix(link_quat)
        origin = link_pos + rot @ self.sensor_origin(spec)
        force = -np.array(reaction[:3])
        torque = -(np.array(reaction[3:]) + motor * axis) + np.cross(link_pos - origin, force)
        return np.concatenate([rot.T @ force, rot.T @ torque])

    def imu(self, sensor: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(quaternion w,x,y,z, body angular rate [rad/s], body proper acceleration [m/s²])."""
        link = self._link_index(self.sensor(sensor, "imu").link)
        _, quat = self._link_frame(link)
        rot = quat_to_matrix(quat)
        _, angular = self._link_velocity(link)
        now, before = self._velocity[link]
        accel = (now - before) / self.timestep if before is not None else np.zeros(3)
        proper = accel + np.array([0.0, 0.0, self.world.gravity])
        return quat, rot.T @ angular, rot.T @ proper

    def truth(self) -> Truth:
        """Base pose, CoM, contact ZMP and per-foot contact force of the current step."""
        points, normals, vertical = [], [], np.zeros(2)
        for c in self._call(p.getContactPoints, bodyA=self.robot):
            if c[2] not in self._terrain:
                continue
            normal_on_robot = np.array(c[7])  # points from the terrain (B) to the robot (A)
            # Bullet's friction directions are those of the force on the terrain (B).
            force = c[9] * normal_on_robot - c[10] * np.array(c[11]) - c[12] * np.array(c[13])
            points.append(c[6])
            normals.append(c[9])
            foot = self._foot_of_link.get(c[3], -1)
            if foot >= 0:
                vertical[foot] += force[2]
        base_pos, base_quat = self._link_frame(-1)
        soles = [self._link_frame(link) for link in self._soles]
        return Truth(
            base_position=base_pos,
            base_rpy=rpy_from_quat(base_quat),
            com=self._com(),
            zmp=center_of_pressure(np.reshape(points, (-1, 3)), np.asarray(normals)),
            foot_contact=(float(vertical[0]), float(vertical[1])),
            foot_positions=np.array([frame[0] for frame in soles]),
            foot_rotations=np.array([quat_to_matrix(frame[1]) for frame in soles]),
            **self._momentum(),
            push_force=self.pushes.force.copy(),
            push_impulse=self.pushes.impulse,
        )

    def camera_image(self, sensor: str) -> np.ndarray:
        """RGB uint8 image (height, width, 3) from camera ``sensor`` at its declared size and tilt (TinyRenderer)."""
        spec, camera = self.camera(sensor)
        pos, quat = self._link_frame(self._link_index(spec.link))
        rot = quat_to_matrix(quat)
        _, down, forward = (rot @ np.array(a) for a in camera.optical_axes())
        view = p.computeViewMatrix(pos.tolist(), (pos + forward).tolist(), (-down).tolist())
        projection = p.computeProjectionMatrixFOV(camera.vfov_deg, camera.width / camera.height,
                                                  CAMERA_NEAR, CAMERA_FAR)
        _, _, rgba, _, _ = self._call(
            p.getCameraImage, camera.width, camera.height, view, projection, renderer=p.ER_TINY_RENDERER
        )
        return np.reshape(np.asarray(rgba, dtype=np.uint8), (camera.height, camera.width, 4))[:, :, :3].copy()

    def close(self) -> None:
        """Disconnect this world's PyBullet client."""
        if self.client >= 0 and p.isConnected(self.client):
            p.disconnect(self.client)
        self.client = -1
