"""Sensor models of the simulator drivers: noise, bias, quantisation and latency per sensor kind.

``driver.options.sensors`` (:class:`SensorModels`) sets, for the IMU, the F/T sensors and the
joint encoders, each channel's white noise (Gaussian, seeded), constant bias and quantisation
step, and the kind's latency in control ticks. The defaults are ideal, and an ideal model
passes readings through untouched (no random draw), so today's figures do not move.

Order per reading: the ideal value is delayed by ``latency_ticks`` reads (a reading ``n``
ticks old; before ``n`` reads the first one is repeated), then ``bias`` and noise are added,
then it is rounded to the ``resolution``. The IMU orientation is perturbed by a rotation
whose axis-angle vector has the tilt channel's bias and noise on each axis.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from conductor.rotations import quat_multiply


@dataclass
class Channel:
    """One measured quantity's errors (units of the quantity).

    Attributes:
        noise_std: standard deviation of the white noise added to every sample.
        bias: constant offset added to every axis.
        resolution: quantisation step (0: none).
    """

    noise_std: float = field(default=0.0, metadata={"min": 0.0, "max": 1e4})
    bias: float = field(default=0.0, metadata={"min": -1e4, "max": 1e4})
    resolution: float = field(default=0.0, metadata={"min": 0.0, "max": 1e3})

    @property
    def ideal(self) -> bool:
        """No noise, bias or quantisation."""
        return self.noise_std == 0.0 and self.bias == 0.0 and self.resolution == 0.0


@dataclass
class ImuModel:
    """IMU errors.

    Attributes:
        tilt: orientation error as a rotation vector [rad].
        gyro: angular rate [rad/s].
        accel: proper acceleration [m/s²].
        latency_ticks: age of the reading [control ticks].
    """

    tilt: Channel = field(default_factory=Channel)
    gyro: Channel = field(default_factory=Channel)
    accel: Channel = field(default_factory=Channel)
    latency_ticks: int = field(default=0, metadata={"min": 0, "max": 1000})


@dataclass
class FtModel:
    """Force/torque sensor errors.

    Attributes:
        force: forces [N].
        torque: moments [N·m].
        latency_ticks: age of the reading [control ticks].
    """

    force: Channel = field(default_factory=Channel)
    torque: Channel = field(default_factory=Channel)
    latency_ticks: int = field(default=0, metadata={"min": 0, "max": 1000})


@dataclass
class EncoderModel:
    """Joint encoder errors (``joint.*.pos/vel/tau``; the torque is the servo's own estimate).

    Attributes:
        position: joint angles [rad] (an RX-28 resolves 0.29° = 0.00506 rad).
        velocity: joint speeds [rad/s].
        torque: joint torques [N·m].
        latency_ticks: age of the reading [control ticks].
    """

    position: Channel = field(default_factory=Channel)
    velocity: Channel = field(default_factory=Channel)
    torque: Channel = field(default_factory=Channel)
    latency_ticks: int = field(default=0, metadata={"min": 0, "max": 1000})


@dataclass
class SensorModels:
    """``driver.options.sensors`` of the simulator drivers.

    Attributes:
        seed: seed of every noise draw.
        imu: every IMU.
        ft: every F/T sensor.
        encoders: every joint.
    """

    seed: int = field(default=0, metadata={"min": 0, "max": 2**31 - 1})
    imu: ImuModel = field(default_factory=ImuModel)
    ft: FtModel = field(default_factory=FtModel)
    encoders: EncoderModel = field(default_factory=EncoderModel)


class SensorPipeline:
    """Applies :class:`SensorModels` to the readings of one driver, one :meth:`apply` per reading and tick."""

    def __init__(self, models: SensorModels):
        self.models = models
        self.rng = np.random.default_rng(models.seed)
        self._history: dict[str, deque] = {}

    def _delayed(self, key: str, value: np.ndarray, ticks: int) -> np.ndarray:
        if ticks == 0:
            return value
        history = self._history.get(key)
        if history is None:
            history = self._history[key] = deque([value] * ticks, maxlen=ticks + 1)
        history.append(value)
        return history[0]

    def _channel(self, value: np.ndarray, channel: Channel) -> np.ndarray:
        if channel.ideal:
            return value
        out = value + channel.bias
        if channel.noise_std > 0.0:
            out = out + self.rng.normal(0.0, channel.noise_std, size=np.shape(value))
        if channel.resolution > 0.0:
            out = np.round(out / channel.resolution) * channel.resolution
        return out

    def encoders(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint positions [rad], velocities [rad/s] and torques [N·m] as the encoders report them."""
        m = self.models.encoders
        q, v, tau = self._delayed("encoders", (q, v, tau), m.latency_ticks)
        return self._channel(q, m.position), self._channel(v, m.velocity), self._channel(tau, m.torque)

    def wrench(self, sensor: str, wrench: np.ndarray) -> np.ndarray:
        """F/T ``sensor``'s (fx, fy, fz [N], mx, my, mz [N·m]) as it reports it."""
        m = self.models.ft
        wrench = self._delayed(f"ft.{sensor}", wrench, m.latency_ticks)
        return np.concatenate([self._channel(wrench[:3], m.force), self._channel(wrench[3:], m.torque)])

    def imu(self, sensor: str, quat: np.ndarray, gyro: np.ndarray, accel: np.ndarray) -> np.ndarray:
        """IMU ``sensor``'s (qw, qx, qy, qz, gx, gy, gz [rad/s], ax, ay, az [m/s²]) as it reports it."""
        m = self.models.imu
        quat, gyro, accel = self._delayed(f"imu.{sensor}", (quat, gyro, accel), m.latency_ticks)
        if not m.tilt.ideal:
            rotvec = self._channel(np.zeros(3), m.tilt)
            angle = float(np.linalg.norm(rotvec))
            axis = rotvec / angle if angle > 0.0 else np.zeros(3)
            quat = quat_multiply(quat, np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis]))
        return np.concatenate([quat, self._channel(gyro, m.gyro), self._channel(accel, m.accel)])
