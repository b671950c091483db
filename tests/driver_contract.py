"""The driver contract: one suite every driver must pass (simulators, Dynamixel, CAN).

A :class:`DriverCase` knows how to build one driver against its simulator or
emulated hardware; :mod:`tests.test_driver_contract` runs every check below on
every case. The checks use only the :class:`conductor.driver.Driver` API.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
import pytest

from conductor.driver import Driver
from conductor.errors import SafetyError
from conductor.state import Schema, State

G = 9.81


@dataclass
class DriverCase:
    """How to build one driver for the contract suite.

    Attributes:
        id: pytest id, e.g. ``"mujoco-mini_hubo"``.
        make: ``make(safe_mode) -> context manager yielding a constructed driver``
            (lockstep, control period 5 ms); the context tears down any emulator.
        probe_joint: a joint that can move 0.2 rad without upsetting balance.
        weight_tolerance: allowed relative error of the summed ankle F/T fz vs. m·g.
    """

    id: str
    make: Callable[[str], contextlib.AbstractContextManager[Driver]]
    probe_joint: str = "LSP"
    weight_tolerance: float = 0.15


@contextlib.contextmanager
def started(case: DriverCase, safe_mode: str = "hold") -> Iterator[tuple[Driver, State]]:
    """A configured, active driver and a state holding its first read."""
    with case.make(safe_mode) as driver:
        state = State(Schema.for_platform(driver.platform, driver.extra_variables()))
        state["time"] = 0.0
        try:
            driver.configure()
            driver.activate()
            driver.read(state)
            state.assign("joint.*.cmd", np.clip(state.view("joint.*.pos"), *limits(driver)))
            yield driver, state
        finally:
            driver.safe_state()
            driver.close()


def limits(driver: Driver) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper joint limits of the driver's platform."""
    return (np.array([j.lower for j in driver.platform.joints]), np.array([j.upper for j in driver.platform.joints]))


def hold(driver: Driver, state: State, seconds: float, cmd: np.ndarray | None = None) -> None:
    """Send ``cmd`` (default: the current command) for ``seconds`` of control ticks, reading back."""
    if cmd is not None:
        state.assign("joint.*.cmd", cmd)
    for _ in range(int(round(seconds / driver.context.period))):
        state["time"] += driver.context.period
        driver.write(state)
        driver.read(state)


def check_reads_fill_provided(case: DriverCase) -> None:
    with started(case) as (driver, state):
        hold(driver, state, 0.2)
        idx = state.schema.resolve(driver.provides())
        missing = [state.schema.names[i] for i in idx if not np.isfinite(state.values[i])]
        assert not missing, f"{driver.name} left unset: {missing[:5]}"


def check_units(case: DriverCase) -> None:
    with started(case) as (driver, state):
        hold(driver, state, 0.5)
        lower, upper = limits(driver)
        pos = state.view("joint.*.pos")
        assert np.all(pos > lower - 0.05) and np.all(pos < upper + 0.05), "joint positions are not radians in limits"
        assert np.all(np.abs(state.view("joint.*.vel")) < 1.0), "joints should be nearly still [rad/s]"
        fz = sum(state[f"ft.{f.ft_sensor}.fz"] for f in driver.platform.feet)
        weight = driver.platform.mass * G
        assert abs(fz - weight) < case.weight_tolerance * weight, f"ankle fz sum {fz:.1f} N vs weight {weight:.1f} N"
        imu = driver.platform.sensors_of("imu")[0].name
        q = np.array([state[f"imu.{imu}.q{a}"] for a in "wxyz"])
        assert abs(np.linalg.norm(q) - 1.0) < 1e-3, "IMU orientation must be a unit quaternion"
        acc = np.array([state[f"imu.{imu}.a{a}"] for a in "xyz"])
        assert abs(np.linalg.norm(acc) - G) < 0.15 * G, f"IMU acceleration {acc} is not ≈ g in m/s²"
        assert acc[2] > 0.8 * G, "at rest the IMU measures +g along its z axis"


def check_write_tracks(case: DriverCase) -> None:
    with started(case) as (driver, state):
        i = driver.platform.joint_names.index(case.probe_joint)
        cmd = state.view("joint.*.cmd").copy()
        cmd[i] = float(np.clip(cmd[i] + 0.2, *[lim[i] for lim in limits(driver)]))
        hold(driver, state, 1.0, cmd)
        assert state[f"joint.{case.probe_joint}.pos"] == pytest.approx(cmd[i], abs=0.05)


def check_rejects_bad_commands(case: DriverCase) -> None:
    with started(case) as (driver, state):
        hold(driver, state, 0.2)
        before = state[f"joint.{case.probe_joint}.pos"]
        upper = driver.platform.joint(case.probe_joint).upper
        for bad in (float("nan"), float("inf"), upper + 0.5):
            state[f"joint.{case.probe_joint}.cmd"] = bad
            with pytest.raises(SafetyError, match=case.probe_joint):
                driver.write(state)
        driver.read(state)
        assert state[f"joint.{case.probe_joint}.pos"] == pytest.approx(before, abs=0.02)


def check_estop_hold_latches(case: DriverCase) -> None:
    with started(case, "hold") as (driver, state):
        hold(driver, state, 0.3)
        held = state.view("joint.*.pos").copy()
        driver.safe_state()
        driver.safe_state()  # idempotent
        moved = held.copy()
        i = driver.platform.joint_names.index(case.probe_joint)
        moved[i] = float(np.clip(moved[i] - 0.3, *[lim[i] for lim in limits(driver)]))
        hold(driver, state, 0.5, moved)  # ignored: the e-stop latches
        assert state[f"joint.{case.probe_joint}.pos"] == pytest.approx(held[i], abs=0.05)


def check_estop_torque_off(case: DriverCase) -> None:
    with started(case, "torque_off") as (driver, state):
        hold(driver, state, 0.3)
        driver.safe_state()
        hold(driver, state, 0.1)
        tau = np.abs(state.view("joint.*.tau"))
        torque_limit = np.array([j.torque_limit for j in driver.platform.joints])
        assert np.all(tau <= 0.02 * torque_limit + 1e-6), "torque off must leave every actuator limp"


CHECKS = [check_reads_fill_provided, check_units, check_write_tracks, check_rejects_bad_commands,
          check_estop_hold_latches, check_estop_torque_off]
