"""The safety layer between algorithms and the driver.

Every tick, :meth:`Safety.apply` turns ``joint.*.ref`` into ``joint.*.cmd``:

1. rejects NaN/inf references (raises before anything is sent),
2. blends from the measured start pose to the references during the start-up ramp,
3. limits each joint's speed to its velocity limit,
4. clamps to the platform's position limits.

:meth:`Safety.check_fall` stops the run when the trunk tilts or the base drops.
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np

from conductor.config import SafetyConfig
from conductor.errors import FallDetected, SafetyError
from conductor.platform import Platform
from conductor.state import State


class Safety:
    """Limits and fall detection for one run.

    Args:
        platform: joint limits come from here.
        config: ramp time, velocity scale, fall thresholds.
        period: control period [s].
    """

    def __init__(self, platform: Platform, config: SafetyConfig, period: float):
        self.platform = platform
        self.config = config
        self.period = period
        self.lower = np.array([j.lower for j in platform.joints])
        self.upper = np.array([j.upper for j in platform.joints])
        self.max_step = np.array([j.velocity_limit for j in platform.joints]) * config.velocity_scale * period
        self.names = platform.joint_names
        self.clamped: Counter[str] = Counter()
        self.rate_limited: Counter[str] = Counter()
        self.max_tilt = 0.0
        self._start_pose: np.ndarray | None = None
        self._last_cmd: np.ndarray | None = None
        self._ticks = 0
        imus = platform.sensors_of("imu")
        self._imu = imus[0].name if imus else None

    def apply(self, state: State) -> None:
        """Compute ``joint.*.cmd`` from ``joint.*.ref``; raise :class:`SafetyError` on NaN/inf."""
        ref = state.view("joint.*.ref")
        bad = ~np.isfinite(ref)
        if bad.any():
            joints = [n for n, b in zip(self.names, bad) if b]
            raise SafetyError(f"non-finite reference for joint(s) {', '.join(joints)} at t={state['time']:.3f} s; "
                              "nothing was sent")
        if self._start_pose is None:
            measured = state.view("joint.*.pos")
            self._start_pose = np.where(np.isfinite(measured), measured, ref).copy()
            self._last_cmd = self._start_pose.copy()
        target = ref
        ramp_ticks = self.config.ramp_time / self.period
        if self._ticks < ramp_ticks:
            s = 0.5 - 0.5 * math.cos(math.pi * (self._ticks + 1) / ramp_ticks)
            target = self._start_pose + s * (ref - self._start_pose)
        step = target - self._last_cmd
        fast = np.abs(step) > self.max_step
        if fast.any():
            self.rate_limited.update(n for n, f in zip(self.names, fast) if f)
            step = np.clip(step, -self.max_step, self.max_step)
        cmd = self._last_cmd + step
        out = (cmd < self.lower) | (cmd > self.upper)
        if out.any():
            self.clamped.update(n for n, o in zip(self.names, out) if o)
            cmd = np.clip(cmd, self.lower, self.upper)
        state.assign("joint.*.cmd", cmd)
        self._last_cmd = cmd
        self._ticks += 1

    def check_fall(self, state: State, home_height: float) -> None:
        """Raise :class:`FallDetected` if the trunk tilt or base height is out of range."""
        if self._imu is not None:
            qx, qy = state[f"imu.{self._imu}.qx"], state[f"imu.{self._imu}.qy"]
            if math.isfinite(qx) and math.isfinite(qy):
                tilt = math.degrees(math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (qx * qx + qy * qy)))))
                self.max_tilt = max(self.max_tilt, tilt)
                if tilt > self.config.max_tilt_deg:
                    raise FallDetected(f"trunk tilt {tilt:.1f} deg exceeds {self.config.max_tilt_deg} deg "
                                       f"at t={state['time']:.3f} s")
        if "truth.base.z" in state.schema and home_height > 0:
            z = state["truth.base.z"]
            limit = self.config.min_base_height_ratio * home_height
            if math.isfinite(z) and z < limit:
                raise FallDetected(f"base height {z:.3f} m below {limit:.3f} m at t={state['time']:.3f} s")

    def metrics(self) -> dict:
        """Counts of clamped and rate-limited ticks per joint, and the largest tilt seen."""
        return {
            "clamped_ticks": dict(self.clamped),
            "rate_limited_ticks": dict(self.rate_limited),
            "max_tilt_deg": round(self.max_tilt, 3),
        }
