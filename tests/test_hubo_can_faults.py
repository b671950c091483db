"""Faults injected through the emulator: detected in the cycle that shows them, named, made safe.

Each case injects one fault between two control cycles (after ``write``, before
``read``), then counts the cycles until the driver raises. A missing reply, a
garbled frame, an encoder jump and a bus-off show in the very next read. A
status flag shows when the board's status is next polled (round robin, one
board per bus per cycle): within as many cycles as the bus has boards.
Afterwards ``safe_state`` must leave every reachable controller off, and an
end-to-end run must end ``driver_fault`` with its recording intact.
"""

from __future__ import annotations

import re
import threading
import time

import numpy as np
import pandas as pd
import pytest
from hubo_can_fixtures import running_emulator, settle
from test_hubo_can_driver import driven

from conductor.config import DriverConfig, LoopConfig, RecordConfig, RunConfig, SafetyConfig
from conductor.errors import DriverError
from conductor.runtime import run
from conductor_drivers.hubo_can.faults import parse_fault

CASES = {
    # fault text, what the message must name, cycles allowed until detection
    "silent": ("silent:JMC6", r"JMC6 \(bus 0, joints LKN\): no .*reply", 1),
    "garbled": ("garble:JMC9", r"garbled frame on bus 1 .* from JMC9 \(joints RSY REB\)", 1),
    "encoder_jump": ("encoder_jump:JMC3:1:200000", r"encoder jump .* JMC3 \(bus 0\) channel 1, joint RAR", 1),
    "jam": ("status:JMC7:0:jam", r"JMC7 \(bus 0\) channel 0 reports JAM: joint LAP \(board joints LAP LAR\)", 9),
    "big_error": ("status:EJMC1:1:big", r"EJMC1 \(bus 1\) channel 1 reports BIG: joint LWP", 8),
    "bus_off": ("bus_off:1", r"bus 1 .* is bus-off .* boards .*JMC8.* joints .*RSP", 1),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_fault_is_detected_named_and_made_safe(case):
    text, message, allowed = CASES[case]
    with driven("drc_hubo", safe_mode="torque_off", lockstep_reply_timeout=0.2) as (driver, state, robot):
        for _ in range(10):
            driver.write(state)
            driver.read(state)
        driver.write(state)
        robot.emulator.inject(parse_fault(text))
        detected = None
        for cycle in range(1, 3 * allowed + 1):
            try:
                driver.read(state)
            except DriverError as exc:
                detected, error = cycle, str(exc)
                break
            driver.write(state)
        assert detected is not None, f"{case} was not detected"
        print(f"{case}: detected in cycle {detected} after injection")
        assert detected <= allowed, f"{case} detected after {detected} cycles"
        assert re.search(message, error), error
        driver.safe_state()
        dead_bus = 1 if case == "bus_off" else None
        settle(robot, tuple(b for b in (0, 1) if b != dead_bus))
        reachable = [b for b in robot.emulator.boards.values() if b.board.bus != dead_bus]
        assert not any(b.running for b in reachable)


def test_hold_after_fault_keeps_pose():
    with driven("drc_hubo", safe_mode="hold") as (driver, state, robot):
        for _ in range(5):
            driver.write(state)
            driver.read(state)
        held = state.view("joint.*.pos").copy()
        robot.emulator.inject(parse_fault("encoder_jump:JMC0:0:90000"))
        with pytest.raises(DriverError, match="RHY"):
            driver.read(state)
        driver.safe_state()
        cycles = robot.emulator.cycles
        state.assign("joint.*.cmd", held + 0.2)
        driver.write(state)
        settle(robot)
        assert robot.emulator.cycles > cycles  # the hold pose is still sent
        np.testing.assert_allclose(robot.emulator.joints.targets, held, atol=1e-4)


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

        def inject_later():
            while robot.emulator.cycles < 200:
                time.sleep(0.001)
            robot.emulator.inject(parse_fault("silent:JMC2"))

        injector = threading.Thread(target=inject_later, daemon=True)
        injector.start()
        result = run(config, script, tmp_path / "out")
        injector.join(timeout=5)
        assert result.outcome == "driver_fault", result.message
        assert "JMC2" in result.message and "RKN" in result.message
        settle(robot)
        assert not any(b.running for b in robot.emulator.boards.values())
    rows = result.summary["rows_recorded"]
    assert 195 <= rows <= 210
    log = pd.read_parquet(tmp_path / "out" / "log")
    assert len(log) == rows and np.all(np.isfinite(log["joint.RKN.pos"]))
    assert result.summary["driver_metrics"]["buses"][0]["cycles"] >= 195
