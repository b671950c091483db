"""What moves the emulated servos: the :class:`ServoBackend` protocol and a default.

The emulator keeps register memory; a backend supplies the physics. Each
emulated servo has a :class:`ServoState` in *servo coordinates*: angles are
measured from raw position 0 of the servo's own scale, torques are at the
output shaft. The emulator writes goals and torque enables into the states
and calls :meth:`ServoBackend.command`; before answering a read it calls
:meth:`ServoBackend.measure`, and for sensor nodes :meth:`ServoBackend.sensor`.
All calls come from the emulator thread, with wall time ``now``
(``time.perf_counter``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np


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


class ServoBackend(Protocol):
    """Physics behind an emulated servo chain."""

    def command(self, servos: Mapping[int, ServoState], now: float, tick: bool) -> None:
        """Goals, speed limits or torque enables of ``servos`` changed at ``now``.

        ``tick`` is True for a SYNC_WRITE (or BULK_WRITE) of goal positions:
        a lockstep backend advances one control period on it.
        """

    def measure(self, servos: Mapping[int, ServoState], ids: Sequence[int], now: float) -> None:
        """Bring present position, velocity and torque of ``ids`` up to ``now``."""

    def sensor(self, node_id: int, kind: str, now: float) -> np.ndarray:
        """SI reading of sensor node ``node_id`` (``"ft"``: 6 values, ``"imu"``: 10)."""

    def close(self) -> None:
        """Free what the backend holds (a simulator); called when the emulator stops."""


@dataclass
class FirstOrderBackend:
    """Each servo follows its goal as a rate-limited first-order lag (no physics).

    Attributes:
        time_constant: lag time constant [s].
        max_speed: no-load speed [rad/s] (RX-28 ≈ 6.3 rad/s at 12 V).
        stiffness: torque per radian of tracking error [N·m/rad], saturated at
            ``stall_torque``: the "load" a servo reports while catching up.
        stall_torque: largest reported torque [N·m].
    """

    time_constant: float = 0.02
    max_speed: float = 6.3
    stiffness: float = 20.0
    stall_torque: float = 2.8

    def __post_init__(self) -> None:
        self._last: dict[int, float] = {}
        self._applied: dict[int, tuple[float, bool, float]] = {}  # goal, torque, speed in force

    def command(self, servos: Mapping[int, ServoState], now: float, tick: bool) -> None:
        """Integrate up to ``now`` under the commands in force, then take the new ones."""
        self.measure(servos, list(servos), now)
        for servo_id, state in servos.items():
            self._applied[servo_id] = (state.goal, state.torque_enabled, state.speed_limit)

    def measure(self, servos: Mapping[int, ServoState], ids: Sequence[int], now: float) -> None:
        """Advance the lag of each servo in ``ids`` from its last update to ``now``."""
        for servo_id in ids:
            state = servos[servo_id]
            dt = now - self._last.get(servo_id, now)
            self._last[servo_id] = now
            goal, enabled, speed_limit = self._applied.get(servo_id, (state.goal, False, 0.0))
            if dt <= 0.0:
                continue
            if not enabled:
                state.velocity = state.torque = 0.0
                continue
            error = goal - state.position
            step = error * (1.0 - math.exp(-dt / self.time_constant))
            speed = min(speed_limit or self.max_speed, self.max_speed)
            step = max(-speed * dt, min(speed * dt, step))
            state.position += step
            state.velocity = step / dt
            state.torque = max(-self.stall_torque, min(self.stall_torque, self.stiffness * (goal - state.position)))

    def sensor(self, node_id: int, kind: str, now: float) -> np.ndarray:
        """A robot held in the air: no contact wrench; the IMU level and at rest."""
        if kind == "ft":
            return np.zeros(6)
        return np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 9.81])

    def close(self) -> None:
        """Nothing to free."""
