"""Faults injected through the emulator: detected in the cycle that shows them, named by field, made safe.

Each case injects one fault between two control cycles (after ``write``, before
``read``), then counts the cycles until the driver raises. A bus-off shows in
the very next read; a missing reply, a garbled frame and an encoder jump when
the board's encoders are next read (every other cycle, the driver's default
``encoder_divider``). A status flag shows when the board's status is next
polled (round robin, one board per bus per cycle): within as many cycles as
the bus has boards, 9 on DRC-Hubo's bus 0, inside the 10 cycles (50 ms) asked. These
run on the in-memory bus pair and a fake clock (deterministic: the same cycle
every run). Afterwards ``safe_state`` must leave every reachable controller
off, and an end-to-end run on the threaded emulator must end ``driver_fault``
with its recording intact.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hubo_can_fixtures import driven, running_emulator, settle

from conductor.config import DriverConfig, LoopConfig, RecordConfig, RunConfig, SafetyConfig
from conductor.errors import DriverError
from conductor.runtime import run
from conductor_drivers.hubo_can.emulator.faults import parse_fault

CASES = {
    # fault text, (kind, device, joints named), text the message must hold, cycles allowed until detection
    "silent": ("silent:JMC6", ("no_reply", "board JMC6 on bus 0", ("LKN",)), "no reply within", 2),
    "garbled": ("garble:JMC9", ("corrupt_reply", "board JMC9 on bus 1 (memory1)", ("RSY", "REB")), "garbled frame", 2),
    "encoder_jump": ("encoder_jump:JMC3:1:200000", ("encoder_jump", "board JMC3 on bus 0", ("RAR",)),
                     "channel 1", 2),
    "jam": ("status:JMC7:0:jam", ("status", "board JMC7 on bus 0", ("LAP",)), "reports JAM on channel 0", 9),
    "big_error": ("status:EJMC1:1:big", ("status", "board EJMC1 on bus 1", ("LWP",)), "reports BIG on channel 1", 8),
    "bus_off": ("bus_off:1", ("bus_off", "bus 1 (memory1)", None), "is bus-off", 1),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_fault_is_detected_named_and_made_safe(case):
    text, (kind, device, joints), message, allowed = CASES[case]
    with driven("drc_hubo", safe_mode="torque_off", memory=True, lockstep_reply_timeout=0.2) as (driver, state, robot):
        for _ in range(10):
            driver.write(state)
            driver.read(state)
        driver.write(state)
        robot.inject(parse_fault(text))
        detected = None
        for cycle in range(1, 3 * allowed + 1):
            try:
                driver.read(state)
            except DriverError as exc:
                detected, error = cycle, exc
                break
            driver.write(state)
        assert detected is not None, f"{case} was not detected"
        print(f"{case}: detected in cycle {detected} after injection")
        assert detected <= allowed, f"{case} detected after {detected} cycles"
        assert (error.kind, error.device) == (kind, device), error.fault
        assert message in str(error) and error.hint, str(error)
        if joints is not None:
            assert error.joints == joints
        else:  # a bus-off names every joint of the bus
            assert {"RSP", "LSP"} <= set(error.joints)
        driver.safe_state()
        dead_bus = 1 if case == "bus_off" else None
        reachable = [b for b in robot.boards.motors.values() if b.board.bus != dead_bus]
        assert not any(b.running for b in reachable)


def test_hold_after_fault_keeps_pose():
    with driven("drc_hubo", safe_mode="hold", memory=True) as (driver, state, robot):
        for _ in range(5):
            driver.write(state)
            driver.read(state)
        held = state.view("joint.*.pos").copy()
        robot.inject(parse_fault("encoder_jump:JMC0:0:200000"))  # 1.26 rad, over 2 cycles' 0.35 rad each
        with pytest.raises(DriverError, match="RHY") as info:
            driver.read(state)  # JMC0's encoders are read every other cycle
            driver.write(state)
            driver.read(state)
        assert info.value.kind == "encoder_jump"
        driver.safe_state()
        cycles = robot.boards.cycles
        state.assign("joint.*.cmd", held + 0.2)
        driver.write(state)
        assert robot.boards.cycles > cycles  # the hold pose is still sent
        np.testing.assert_allclose(robot.boards.joints.targets, held, atol=1e-4)


IDLE = """
def build(ctx):
    ctx.add("noop")
    ctx.duration = 3.0
"""


def test_run_ends_in_driver_fault_with_recording_intact(tmp_path):
    script = tmp_path / "idle.py"
    script.write_text(IDLE)
    with running_emulator("drc_hubo") as robot:
        config = RunConfig(platform="drc_hubo",
                           driver=DriverConfig("hubo_can", {"interface": "virtual", "channels": robot.channels}),
                           loop=LoopConfig(rate=200.0, clock="lockstep"),
                           safety=SafetyConfig(ramp_time=0.1, safe_mode="torque_off"),
                           record=RecordConfig(parquet=True, rerun=False))

        robot.emulator.schedule(parse_fault("silent:JMC2"), 200)
        result = run(config, script, tmp_path / "out")
        assert result.outcome == "driver_fault", result.message
        assert "JMC2" in result.message and "RKN" in result.message
        settle(robot)
        assert not any(b.running for b in robot.emulator.boards.motors.values())
    rows = result.summary["rows_recorded"]
    assert 195 <= rows <= 210
    log = pd.read_parquet(tmp_path / "out" / "log")
    assert len(log) == rows and np.all(np.isfinite(log["joint.RKN.pos"]))
    assert result.summary["driver_metrics"]["buses"][0]["cycles"] >= 195
