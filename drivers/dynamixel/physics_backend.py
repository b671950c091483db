"""A :class:`~.backends.ServoBackend` that drives a physics simulation.

Goal positions written to the emulated servos become PD targets of a
:class:`~conductor_drivers.sim.world.PhysicsWorld` (through the robot's
:class:`~.joint_map.JointMap`, so ids, directions and zero offsets are those of
the real robot); present positions, velocities and loads, and the sensor
nodes' F/T and IMU data, come back from the simulation. Two clocks:

- lockstep: the world advances one control period per goal-position
  SYNC_WRITE (or BULK_WRITE) and never otherwise;
- real time: a clock thread advances the world with wall time in steps of
  ``real_time_step``, from the first torque enable on (until then the robot
  rests on its stand); the bus thread only samples and sets targets, so
  physics compute never delays a status reply. A host too slow to keep up
  makes the simulation lag wall time, never leap.

The moving-speed registers are not modeled: the world's PD tracks the goal.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Mapping, Sequence

import numpy as np

from conductor_drivers.sim.world import PhysicsWorld

from .backends import ServoState
from .joint_map import JointMap

#: Largest deficit the real-time clock makes up by stepping faster [s].
MAX_LAG = 0.05


class PhysicsBackend:
    """Emulated servos and sensor nodes backed by a physics world.

    Args:
        world: the simulated robot (joint arrays in platform joint order).
        joints: the robot's joint map (its calibration is the emulated robot's).
        period: control period one lockstep tick advances [s].
        lockstep: True for lockstep, False for real time.
        real_time_step: how much simulated time the real-time clock thread advances at once [s].
    """

    def __init__(
        self, world: PhysicsWorld, joints: JointMap, period: float, lockstep: bool, real_time_step: float = 0.002
    ):
        self.world = world
        self.joints = joints
        self.period = period
        self.lockstep = lockstep
        self.real_time_step = real_time_step
        #: Lockstep ticks taken (goal-position group writes seen).
        self.ticks = 0
        self._index = {int(i): k for k, i in enumerate(joints.ids)}
        self._sensors = {node.id: node.sensor for node in joints.table.sensor_nodes}
        self._targets = np.array(joints.platform.home_pose())
        self._enabled = np.zeros(len(self._targets), dtype=bool)
        self._lock = threading.Lock()
        self._clock: threading.Thread | None = None
        self._stop = threading.Event()
        world.set_targets(self._targets)
        world.set_torque_enabled(self._enabled)

    def _run_clock(self) -> None:
        """Real-time mode: keep the simulated time up with wall time."""
        start, sim_start = time.perf_counter(), self.world.time
        while not self._stop.is_set():
            behind = (time.perf_counter() - start) - (self.world.time - sim_start)
            if behind > MAX_LAG:  # the host stalled: drop the deficit rather than fast-forward
                start += behind - self.real_time_step
                behind = self.real_time_step
            if behind < self.real_time_step:
                time.sleep(self.real_time_step - behind)
                continue
            with self._lock:
                self.world.advance(self.real_time_step)

    def command(self, servos: Mapping[int, ServoState], now: float, tick: bool) -> None:
        """New goals and torque enables become PD targets; a lockstep tick advances one period."""
        with self._lock:
            self._command(servos, tick)
        if self._clock is None and not self.lockstep and self._enabled.any():
            self._clock = threading.Thread(target=self._run_clock, name="dynamixel physics clock", daemon=True)
            self._clock.start()

    def _command(self, servos: Mapping[int, ServoState], tick: bool) -> None:
        joints = self.joints
        for servo_id, state in servos.items():
            k = self._index.get(servo_id)
            if k is None:
                continue
            self._targets[k] = joints.direction[k] * (state.goal - joints.scale * joints.zero[k])
            self._enabled[k] = state.torque_enabled
        self.world.set_targets(self._targets.copy())
        self.world.set_torque_enabled(self._enabled.copy())
        if tick and self.lockstep:
            self.world.advance(self.period)
            self.ticks += 1

    def measure(self, servos: Mapping[int, ServoState], ids: Sequence[int], now: float) -> None:
        """Present position, velocity and torque of ``ids`` from the world's joint state."""
        with self._lock:
            q, qd, tau = self.world.joint_state()
        joints = self.joints
        angles, velocities, torques = joints.servo_angles(q), joints.direction * qd, joints.direction * tau
        for servo_id in ids:
            k = self._index.get(servo_id)
            if k is not None:
                state = servos[servo_id]
                state.position, state.velocity, state.torque = angles[k], velocities[k], torques[k]

    def sensor(self, node_id: int, kind: str, now: float) -> np.ndarray:
        """The world's F/T wrench or IMU reading of the node's platform sensor."""
        name = self._sensors.get(node_id)
        if name is None:
            raise KeyError(f"sensor node {node_id} is not in the servo table")
        with self._lock:
            if kind == "ft":
                return np.asarray(self.world.wrench(name), dtype=float)
            quat, gyro, accel = self.world.imu(name)
        return np.concatenate([quat, gyro, accel]).astype(float)

    def close(self) -> None:
        """Stop the real-time clock and close the world."""
        self._stop.set()
        if self._clock is not None:
            self._clock.join(timeout=5.0)
        self.world.close()
