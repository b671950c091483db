"""The driver contract: one suite every driver must pass (simulators, Dynamixel, CAN).

A :class:`DriverCase` knows how to build one driver against its simulator or
emulated hardware, with a view of the device from the far side of the wire
(:class:`Rig`); :mod:`tests.test_driver_contract` runs every check below on
every case. The checks drive the robot only through the
:class:`conductor.driver.Driver` API and judge the safety path on the device
side: what the simulator's PD, the emulated servos' goal registers or the
emulated boards' references were last given.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
import pytest

from conductor.driver import Driver
from conductor.errors import DriverError, SafetyError
from conductor.state import Schema, State

G = 9.81


@dataclass
class Rig:
    """A constructed driver and its device seen from the far side of the wire.

    Attributes:
        driver: not yet configured.
        targets: the joint targets the device was last given [rad], platform
            joint order (simulator PD targets, servo goal registers, board
            references); valid once the driver is configured.
    """

    driver: Driver
    targets: Callable[[], np.ndarray]


@dataclass
class DriverCase:
    """How to build one driver for the contract suite.

    Attributes:
        id: pytest id, e.g. ``"mujoco-mini_hubo"``.
        make: ``make(safe_mode) -> context manager yielding a`` :class:`Rig`
            (lockstep, control period 5 ms); the context tears down any emulator.
        probe_joint: a joint that can move 0.2 rad without upsetting balance.
        weight_tolerance: allowed relative error of the summed ankle F/T fz vs. m·g.
    """

    id: str
    make: Callable[[str], contextlib.AbstractContextManager[Rig]]
    probe_joint: str = "LSP"
    weight_tolerance: float = 0.15


@contextlib.contextmanager
def started(case: DriverCase, safe_mode: str = "hold") -> Iterator[tuple[Driver, State]]:
    """A configured, active driver and a state holding its first read."""
    with started_rig(case, safe_mode) as (rig, state):
        yield rig.driver, state


@contextlib.contextmanager
def started_rig(case: DriverCase, safe_mode: str = "hold") -> Iterator[tuple[Rig, State]]:
    """:func:`started` with the device view."""
    with case.make(safe_mode) as rig:
        driver = rig.driver
        state = State(Schema.for_platform(driver.platform, driver.extra_variables()))
        state["time"] = 0.0
        try:
            driver.configure()
            driver.activate()
            driver.read(state)
            state.assign("joint.*.cmd", np.clip(state.view("joint.*.pos"), *limits(driver)))
            yield rig, state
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


def far_command(driver: Driver, state: State, distance: float = 0.3) -> np.ndarray:
    """Every joint ``distance`` rad from its measured position, toward the farther limit (within the limits)."""
    pos = state.view("joint.*.pos")
    lower, upper = limits(driver)
    toward = np.where(upper - pos >= pos - lower, 1.0, -1.0)
    return np.clip(pos + toward * distance, lower, upper)


def check_rejects_bad_commands(case: DriverCase) -> None:
    with started_rig(case) as (rig, state):
        driver = rig.driver
        hold(driver, state, 0.2)
        before = state[f"joint.{case.probe_joint}.pos"]
        sent = rig.targets()
        upper = driver.platform.joint(case.probe_joint).upper
        for bad in (float("nan"), float("inf"), upper + 0.5):
            state[f"joint.{case.probe_joint}.cmd"] = bad
            with pytest.raises(SafetyError, match=case.probe_joint):
                driver.write(state)
        driver.read(state)
        assert state[f"joint.{case.probe_joint}.pos"] == pytest.approx(before, abs=0.02)
        np.testing.assert_array_equal(rig.targets(), sent, err_msg="a refused command reached the device")


@contextlib.contextmanager
def latched_rig(case: DriverCase, safe_mode: str) -> Iterator[tuple[Rig, State]]:
    """:func:`started_rig` after 0.2 s of ticks, an e-stop in ``safe_mode`` and one read."""
    with started_rig(case, safe_mode) as (rig, state):
        hold(rig.driver, state, 0.2)
        rig.driver.safe_state()
        rig.driver.read(state)
        yield rig, state


def check_latched_hold_sends_no_new_targets(case: DriverCase) -> None:
    """After the latch: no command check raises (NaN, beyond the limits) and the device keeps the held targets."""
    with latched_rig(case, "hold") as (rig, state):
        driver = rig.driver
        held = rig.targets()
        cmd = far_command(driver, state)
        cmd[driver.platform.joint_names.index(case.probe_joint)] = float("nan")
        cmd[0] = driver.platform.joints[0].upper + 1.0
        hold(driver, state, 0.25, cmd)  # must not raise: the latched e-stop does not read the command
        np.testing.assert_allclose(rig.targets(), held, rtol=0, atol=1e-9,
                                   err_msg="new targets reached the device after the latch")


def check_latched_torque_off_sends_no_new_targets(case: DriverCase) -> None:
    """After a ``torque_off`` latch: no command check raises, and the device's targets do not follow commands."""
    with latched_rig(case, "torque_off") as (rig, state):
        driver = rig.driver
        cmd = far_command(driver, state)
        probe = driver.platform.joint_names.index(case.probe_joint)
        bad = (probe + 1) % len(cmd)
        cmd[bad] = float("nan")
        hold(driver, state, 0.25, cmd)  # must not raise
        targets = rig.targets()
        assert abs(targets[probe] - cmd[probe]) > 0.2, "the commanded target reached the device after the latch"
        assert np.isfinite(targets[bad]), "a NaN command reached the device after the latch"


def check_lifecycle_guard(case: DriverCase) -> None:
    """Out-of-order calls raise a ``lifecycle`` DriverError naming the driver; the e-stop and close never raise."""
    with case.make("hold") as rig:
        driver = rig.driver
        state = State(Schema.for_platform(driver.platform, driver.extra_variables()))
        calls = {"read": lambda: driver.read(state), "write": lambda: driver.write(state),
                 "activate": driver.activate}

        def refused(names, when):
            for name in names:
                with pytest.raises(DriverError, match=rf"{name}\(\) used {when}") as info:
                    calls[name]()
                assert info.value.kind == "lifecycle" and info.value.device == driver.name, info.value.fault

        state.assign("joint.*.cmd", driver.platform.home_pose())
        refused(["read", "write", "activate"], r"before configure\(\)")
        driver.safe_state()  # nothing to make safe, and no error
        assert driver.metrics()["safe_state_error"] is None
        try:
            driver.configure()
            refused(["write"], r"before activate\(\)")
            calls["configure"] = driver.configure
            refused(["configure"], "while configured")
        finally:
            driver.safe_state()
            driver.close()
        driver.close()  # idempotent
        refused(["read", "write", "activate", "configure"], r"after close\(\)")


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
          check_estop_hold_latches, check_estop_torque_off, check_latched_hold_sends_no_new_targets,
          check_latched_torque_off_sends_no_new_targets, check_lifecycle_guard]
