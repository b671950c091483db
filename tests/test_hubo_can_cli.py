"""``conductor emulate hubo-can`` in its own process: scheduled faults, the physics backend, bad arguments."""

from __future__ import annotations

import numpy as np
import pytest
from hubo_can_fixtures import emulator_process

from conductor.driver import DriverContext
from conductor.errors import DriverError
from conductor.runtime import load_platform
from conductor.state import Schema, State
from conductor_drivers.hubo_can.driver import HuboCanDriver, HuboCanOptions
from conductor_drivers.hubo_can.emulator.cli import main


def start_driver(urls, platform_name="drc_hubo"):
    platform = load_platform(platform_name)
    driver = HuboCanDriver(platform, HuboCanOptions(interface="remote", channels=urls), DriverContext(0.005, True))
    state = State(Schema.for_platform(platform))
    state["time"] = 0.0
    driver.configure()
    driver.activate()
    driver.read(state)
    state.assign("joint.*.cmd", state.view("joint.*.pos"))
    return driver, state


def test_scheduled_fault_reaches_the_driver():
    with emulator_process("drc_hubo", "--fault", "status:JMC1:0:jam@30") as (urls, _):
        driver, state = start_driver(urls)
        try:
            with pytest.raises(DriverError, match="reports JAM") as info:
                for _ in range(100):
                    driver.write(state)
                    driver.read(state)
            fault = info.value
            assert (fault.kind, fault.device, fault.joints) == ("status", "board JMC1 on bus 0", ("RHP",))
            assert 30 <= driver.cycle <= 30 + 9 + 2
        finally:
            driver.safe_state()
            driver.close()


def test_physics_backend_carries_the_robot():
    with emulator_process("drc_hubo", "--physics", "mujoco") as (urls, _):
        driver, state = start_driver(urls)
        try:
            for _ in range(100):
                driver.write(state)
                driver.read(state)
            weight = driver.platform.mass * 9.81
            fz = state["ft.lfoot.fz"] + state["ft.rfoot.fz"]
            assert fz == pytest.approx(weight, rel=0.15)
            assert np.all(np.abs(state.view("joint.*.vel")) < 1.0)
            assert state["imu.pelvis.az"] > 0.9 * 9.81
        finally:
            driver.safe_state()
            driver.close()


def test_bad_arguments_exit_2(capsys):
    assert main(["--platform", "mini_hubo", "--interface", "virtual", "--duration", "0"]) == 2
    assert "no Hubo CAN board table" in capsys.readouterr().err
    assert main(["--platform", "drc_hubo", "--fault", "melt:JMC1", "--duration", "0"]) == 2
    assert "fault 'melt:JMC1'" in capsys.readouterr().err
