"""Bring-up by board kind: what a board must answer at configure, and what is only a warning.

A real board may not send everything the emulated ones do: hubo-ach never
checked the frame a board sent back to "initialize", and a board's firmware
may not answer current requests. The driver requires what it reads every cycle
(a motor board's encoders and status, a sensor board's data) and tolerates the
rest with a warning in ``driver_metrics.bringup_warnings`` (``drivers/hubo_can/bringup.py``).
"""

from __future__ import annotations

import numpy as np
import pytest
from hubo_can_fixtures import driven, running_emulator

from conductor.config import DriverConfig, LoopConfig, RecordConfig, RunConfig, SafetyConfig
from conductor.errors import DriverError
from conductor.runtime import run
from conductor_drivers.hubo_can.emulator.faults import parse_fault

TOLERATED = ["mute:JMC3:info", "mute:lfoot:info", "mute:pelvis:info", "mute:power:info", "mute:JMC5:current"]


def test_missing_info_and_current_replies_are_warnings_and_the_robot_runs():
    with driven("drc_hubo", activate=False, memory=True, bringup_timeout=0.05, lockstep_reply_timeout=0.05,
                faults=[parse_fault(text) for text in TOLERATED]) as (driver, state, robot):
        warnings = driver.bringup_warnings
        assert [w.split(":")[0] for w in warnings] == [
            "board JMC3 on bus 0", "ft board lfoot on bus 0", "imu board pelvis on bus 0", "power board on bus 1",
            "board JMC5 on bus 0"], warnings
        assert "no board-info reply to initialize" in warnings[0] and "no current reply" in warnings[-1]
        assert "joint.*.tau of LHP stays NaN" in warnings[-1]
        driver.activate()
        driver.read(state)
        state.assign("joint.*.cmd", state.view("joint.*.pos"))
        for _ in range(60):  # three rounds of current polls: JMC5 is never asked again
            driver.read(state)
            driver.write(state)
        tau = dict(zip(robot.platform.joint_names, state.view("joint.*.tau")))
        assert np.isnan(tau["LHP"]) and np.isfinite(tau["RHP"]) and np.isfinite(tau["LKN"])
        assert driver.metrics()["bringup_warnings"] == warnings and driver.metrics()["timeouts"] == 0


@pytest.mark.parametrize(("fault", "device", "missing"), [
    ("mute:JMC6:encoder", "board JMC6 on bus 0", "JMC6: no encoder"),
    ("mute:JMC6:status", "board JMC6 on bus 0", "JMC6: no status"),
    ("mute:rwrist:ft", "ft board rwrist on bus 1", "rwrist: no ft"),
])
def test_a_board_without_the_data_the_driver_reads_each_cycle_is_missing(fault, device, missing):
    with pytest.raises(DriverError) as info:
        with driven("drc_hubo", activate=False, memory=True, lockstep_reply_timeout=0.05,
                    faults=[parse_fault(fault)]):
            pass
    error = info.value
    assert (error.kind, error.device) == ("device_missing", device), error.fault
    assert missing in error.what and "conductor emulate hubo-can" in error.hint


IDLE = """
def build(ctx):
    ctx.add("noop")
    ctx.duration = 0.5
"""


def test_the_run_summary_lists_what_bring_up_tolerated(tmp_path):
    script = tmp_path / "idle.py"
    script.write_text(IDLE)
    with running_emulator("hubo2") as robot:
        robot.inject(parse_fault("mute:EJMC4:info"))
        robot.inject(parse_fault("mute:EJMC4:current"))
        config = RunConfig(platform="hubo2", driver=DriverConfig("hubo_can", {
                               "interface": "virtual", "channels": robot.channels, "bringup_timeout": 0.3}),
                           loop=LoopConfig(rate=200.0, clock="lockstep"),
                           safety=SafetyConfig(ramp_time=0.1, safe_mode="torque_off"),
                           record=RecordConfig(parquet=True, rerun=False))
        result = run(config, script, tmp_path / "out")
    assert result.ok, result.message
    warnings = result.summary["driver_metrics"]["bringup_warnings"]
    assert [w.split(":")[0] for w in warnings] == ["board EJMC4 on bus 1", "board EJMC4 on bus 1"]
