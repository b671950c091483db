"""The emulated servos' view of a joint backend: goals in, present values out, in servo coordinates.

The emulator keeps register memory; the physics is a shared
:class:`~conductor_drivers.emulation.backend.JointBackend` (a MuJoCo or PyBullet
world, or :class:`~conductor_drivers.emulation.backend.FirstOrderJoints`).
Each emulated servo has a :class:`ServoState` in *servo coordinates*: angles
are measured from raw position 0 of the servo's own scale, torques are at the
output shaft. :class:`ServoJoints` maps them to the backend's joints through a
:class:`ServoMap` (the robot's :class:`~..joint_map.JointMap`, or one joint per
servo for a bare chain) and keeps the backend's time by one of three clocks:

- ``wall``: before each command or measurement the backend advances to the
  ``now`` it is given (the pty server's wall time, or an in-memory link's fake
  clock); the default of a bare chain on first-order joints;
- ``lockstep``: one control period per goal-position SYNC_WRITE (or
  BULK_WRITE), never otherwise;
- ``realtime``: a clock thread advances the backend with wall time in steps of
  ``real_time_step``, from the first torque enable on (until then the robot
  rests on its stand); the bus thread only samples and sets targets, so physics
  compute never delays a status reply. A host too slow to keep up makes the
  simulation lag wall time, never leap.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from conductor_drivers.emulation.backend import FirstOrderJoints, JointBackend, SpeedLimited

from ..joint_map import JointMap

#: Largest deficit the real-time clock makes up by stepping faster [s].
MAX_LAG = 0.05
#: First-order servo behaviour of a bare chain (RX-28 ≈ 6.3 rad/s no-load at 12 V, 2.8 N·m stall).
SERVO_LAG = {"time_constant": 0.02, "max_speed": 6.3, "stiffness": 20.0, "stall_torque": 2.8}

Clock = Literal["wall", "lockstep", "realtime"]


@dataclass
class ServoState:
    """One servo's commanded and measured quantities (servo coordinates, SI).

    Attributes:
        goal: goal angle [rad].
        torque_enabled: True when the servo drives its output (torque on and no
            alarm shutdown).
        speed_limit: commanded speed limit [rad/s]; 0 means the model's maximum.
        position: present angle [rad].
        velocity: present angular velocity [rad/s].
        torque: present output torque [N·m].
    """

    goal: float
    torque_enabled: bool = False
    speed_limit: float = 0.0
    position: float = 0.0
    velocity: float = 0.0
    torque: float = 0.0


@dataclass(frozen=True)
class ServoMap:
    """Where each servo and sensor node lives in the backend: ``angle = offset + direction · q``.

    Attributes:
        index: servo id → joint index in the backend's arrays.
        direction: per joint, +1 or -1.
        offset: per joint, the servo angle at joint angle 0 [rad].
        sensors: sensor node id → the backend's sensor name.
    """

    index: dict[int, int]
    direction: np.ndarray
    offset: np.ndarray
    sensors: dict[int, str]

    @classmethod
    def bare(cls, servo_ids: Sequence[int]) -> ServoMap:
        """One joint per servo, in id order, joint angle = servo angle (a chain without a robot)."""
        n = len(servo_ids)
        return cls({int(i): k for k, i in enumerate(servo_ids)}, np.ones(n), np.zeros(n), {})

    @classmethod
    def of_robot(cls, joints: JointMap) -> ServoMap:
        """The robot's servo table and calibration: platform joint order."""
        return cls({int(i): k for k, i in enumerate(joints.ids)}, joints.direction.copy(),
                   joints.scale * joints.zero, {n.id: n.sensor for n in joints.table.sensor_nodes})


class ServoJoints:
    """Emulated servos and sensor nodes on a :class:`JointBackend` (see the module docstring).

    Args:
        physics: what moves the joints.
        servo_map: servo ids and sensor nodes to backend joints and sensors.
        clock: ``wall``, ``lockstep`` or ``realtime``.
        period: control period one lockstep tick advances [s].
        real_time_step: simulated time the real-time clock thread advances at once [s].
    """

    def __init__(self, physics: JointBackend, servo_map: ServoMap, clock: Clock = "wall", period: float = 0.01,
                 real_time_step: float = 0.002):
        self.physics = physics
        self.map = servo_map
        self.clock = clock
        self.period = period
        self.real_time_step = real_time_step
        #: Lockstep ticks taken (goal-position group writes seen).
        self.ticks = 0
        q = physics.joint_state()[0]
        self._targets = np.array(q, dtype=float)
        self._enabled = np.zeros(len(q), dtype=bool)
        self._speeds = np.zeros(len(q))
        self._last: float | None = None  # backend time of the wall clock [s]
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        physics.set_targets(self._targets.copy())
        physics.set_torque_enabled(self._enabled.copy())

    @classmethod
    def held_in_the_air(cls, servo_ids: Sequence[int], angles: Sequence[float]) -> ServoJoints:
        """A bare chain on first-order servos (:data:`SERVO_LAG`) starting at ``angles`` [rad], no contact."""
        return cls(FirstOrderJoints(np.asarray(angles, dtype=float), **SERVO_LAG), ServoMap.bare(servo_ids))

    def command(self, servos: Mapping[int, ServoState], now: float, tick: bool) -> None:
        """Goals, speed limits or torque enables of ``servos`` changed at ``now``.

        ``tick`` is True for a SYNC_WRITE (or BULK_WRITE) of goal positions: the
        lockstep clock advances one control period on it.
        """
        with self._lock:
            self._catch_up(now)
            m = self.map
            for servo_id, state in servos.items():
                k = m.index.get(servo_id)
                if k is None:
                    continue
                self._targets[k] = m.direction[k] * (state.goal - m.offset[k])
                self._enabled[k] = state.torque_enabled
                self._speeds[k] = state.speed_limit
            self.physics.set_targets(self._targets.copy())
            self.physics.set_torque_enabled(self._enabled.copy())
            if isinstance(self.physics, SpeedLimited):
                self.physics.set_speed_limits(self._speeds.copy())
            if tick and self.clock == "lockstep":
                self.physics.advance(self.period)
                self.ticks += 1
        if self.clock == "realtime" and self._thread is None and self._enabled.any():
            self._thread = threading.Thread(target=self._run_clock, name="dynamixel physics clock", daemon=True)
            self._thread.start()

    def measure(self, servos: Mapping[int, ServoState], ids: Sequence[int], now: float) -> None:
        """Bring present position, velocity and torque of ``ids`` up to ``now``."""
        with self._lock:
            self._catch_up(now)
            q, qd, tau = self.physics.joint_state()
        m = self.map
        angles, velocities, torques = m.offset + m.direction * q, m.direction * qd, m.direction * tau
        for servo_id in ids:
            k = m.index.get(servo_id)
            if k is not None:
                state = servos[servo_id]
                state.position, state.velocity, state.torque = angles[k], velocities[k], torques[k]

    def sensor(self, node_id: int, kind: str, now: float) -> np.ndarray:
        """SI reading of sensor node ``node_id``: ``"ft"`` 6 values, ``"imu"`` 10 (quaternion, rate, acceleration)."""
        name = self.map.sensors.get(node_id, f"node {node_id}")
        with self._lock:
            self._catch_up(now)
            if kind == "ft":
                return np.asarray(self.physics.wrench(name), dtype=float)
            quat, gyro, accel = self.physics.imu(name)
        return np.concatenate([quat, gyro, accel]).astype(float)

    def close(self) -> None:
        """Stop the real-time clock and close the backend."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self.physics.close()

    def _catch_up(self, now: float) -> None:
        """``wall`` clock: advance the backend to ``now``."""
        if self.clock != "wall":
            return
        if self._last is not None and now > self._last:
            self.physics.advance(now - self._last)
        if self._last is None or now > self._last:
            self._last = now

    def _run_clock(self) -> None:
        """``realtime`` clock: keep the simulated time up with wall time."""
        start, sim_time = time.perf_counter(), 0.0
        while not self._stop.is_set():
            behind = (time.perf_counter() - start) - sim_time
            if behind > MAX_LAG:  # the host stalled: drop the deficit rather than fast-forward
                start += behind - self.real_time_step
                behind = self.real_time_step
            if behind < self.real_time_step:
                time.sleep(self.real_time_step - behind)
                continue
            with self._lock:
                self.physics.advance(self.real_time_step)
            sim_time += self.real_time_step
