"""The route to the boards fails: the remote hub dies, a bus goes bus-off unannounced. Named, made safe, reported.

- The remote hub's process is killed mid-run: the driver's receive threads see
  ``ConnectionResetError`` / ``WebsocketClosed``, its sends ``BrokenPipeError``.
  The run must end ``driver_fault`` (``transport_lost``) naming the bus, try the
  safe state and report that it could not reach the boards, close without
  raising, and write its summary (a real subprocess hub, killed by the script at
  a fixed tick; and the same on the in-memory pair, deterministically).
- A bus goes bus-off on a route that does not forward error frames: every
  board of the bus falls silent at once, which is reported as that bus being
  off (``bus_off``), not as a timeout of each of its boards; the e-stop's
  controller-off frames to it are reported as not delivered.
"""

from __future__ import annotations

import json

import pytest
from hubo_can_fixtures import driven, emulator_process

from conductor.config import DriverConfig, LoopConfig, RecordConfig, RunConfig, SafetyConfig
from conductor.driver import DriverContext
from conductor.errors import DriverError
from conductor.runtime import load_platform, run
from conductor.state import Schema, State
from conductor_drivers.hubo_can.driver import HuboCanDriver, HuboCanOptions
from conductor_drivers.hubo_can.emulator.faults import parse_fault


def cycles_until_fault(driver, state, limit: int = 5) -> tuple[int, DriverError]:
    for cycle in range(1, limit + 1):
        try:
            driver.read(state)
            driver.write(state)
        except DriverError as exc:
            return cycle, exc
    raise AssertionError(f"no fault within {limit} cycles")


@pytest.mark.parametrize("bus", [0, 1])
def test_transport_lost_is_named_and_the_e_stop_reports_it(bus):
    with driven("drc_hubo", safe_mode="torque_off", memory=True) as (driver, state, robot):
        for _ in range(5):
            driver.write(state)
            driver.read(state)
        robot.link.lose_transport(bus)
        cycle, error = cycles_until_fault(driver, state)
        assert cycle == 1
        assert (error.kind, error.device) == ("transport_lost", f"bus {bus} (memory{bus})"), error.fault
        assert "ConnectionResetError" in error.what and error.hint
        driver.safe_state()
        failed = driver.metrics()["safe_state_error"]
        assert failed is not None and f"bus {bus} (memory{bus})" in failed and "not sent" in failed
        other = [b for b in robot.boards.motors.values() if b.board.bus != bus]
        assert not any(b.running for b in other)  # the healthy bus's controllers are off
        down = driver.metrics()["buses_down"]
        assert list(down) == [str(bus)] and down[str(bus)].startswith("transport lost")
        driver.close()  # never raises
        assert driver.metrics()["cycles"] == 6


def test_bus_off_without_an_error_frame_is_reported_as_the_bus():
    with driven("drc_hubo", safe_mode="torque_off", memory=True, lockstep_reply_timeout=0.1) as (driver, state, robot):
        robot.link.forward_error_frames = False  # the route drops error frames: the bus only falls silent
        for _ in range(5):
            driver.write(state)
            driver.read(state)
        robot.inject(parse_fault("bus_off:0"))
        cycle, error = cycles_until_fault(driver, state)
        assert cycle == 1
        assert (error.kind, error.device) == ("bus_off", "bus 0 (memory0)"), error.fault
        assert "no frame from any of the" in error.what and "while bus 1 answered" in error.what
        assert {"RHY", "LAR", "WST"} <= set(error.joints)
        driver.safe_state()
        failed = driver.metrics()["safe_state_error"]
        assert failed is not None and failed.startswith("DriverError: bus 0 (memory0)") and "not sent" in failed
        assert not any(b.running for b in robot.boards.motors.values() if b.board.bus == 1)


def test_bus_off_with_its_error_frame_then_the_e_stop_reports_the_dead_bus():
    with driven("drc_hubo", safe_mode="torque_off", memory=True) as (driver, state, robot):
        driver.write(state)
        robot.inject(parse_fault("bus_off:1"))
        _, error = cycles_until_fault(driver, state)
        assert error.kind == "bus_off" and "error frame" in error.what
        driver.safe_state()
        assert "bus 1 (memory1)" in driver.metrics()["safe_state_error"]


KILL_HUB = """
import os
import signal

from conductor.algorithm import Algorithm


class KillHub(Algorithm):
    name = "kill_hub"

    def __init__(self, platform, pid, at):
        super().__init__(platform)
        self.pid, self.at, self.ticks = pid, at, 0

    def step(self, state):
        self.ticks += 1
        if self.ticks == self.at:
            os.kill(self.pid, signal.SIGKILL)


def build(ctx):
    ctx.add(KillHub(ctx.platform, int(os.environ["CONDUCTOR_TEST_HUB_PID"]), 100))
    ctx.duration = 30.0
"""


def test_killing_the_remote_hub_mid_run_ends_in_a_driver_fault_with_a_summary(tmp_path, monkeypatch):
    script = tmp_path / "kill_hub.py"
    script.write_text(KILL_HUB)
    with emulator_process("drc_hubo") as (urls, proc):
        monkeypatch.setenv("CONDUCTOR_TEST_HUB_PID", str(proc.pid))
        config = RunConfig(platform="drc_hubo", driver=DriverConfig("hubo_can", {"interface": "remote",
                                                                                 "channels": urls}),
                           loop=LoopConfig(rate=200.0, clock="lockstep"),
                           safety=SafetyConfig(ramp_time=0.1, safe_mode="torque_off"),
                           record=RecordConfig(parquet=True, rerun=False))
        result = run(config, script, tmp_path / "out")
        assert proc.wait(timeout=10) == -9  # the script killed it
    assert result.outcome == "driver_fault", result.message
    assert "transport failed" in result.message and "ws://127.0.0.1:" in result.message
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["outcome"] == "driver_fault"
    assert 99 <= summary["rows_recorded"] <= 101
    metrics = summary["driver_metrics"]
    assert metrics["safe_state_error"] is not None and "transport failed" in metrics["safe_state_error"]
    assert set(metrics["buses_down"]) <= {"0", "1"} and metrics["buses_down"]


def test_bus_off_over_the_remote_route_is_named_and_its_e_stop_frames_reported():
    with emulator_process("drc_hubo", "--fault", "bus_off:0@40") as (urls, _):
        platform = load_platform("drc_hubo")
        driver = HuboCanDriver(platform, HuboCanOptions(interface="remote", channels=urls),
                               DriverContext(0.005, True, safe_mode="torque_off"))
        state = State(Schema.for_platform(platform))
        state["time"] = 0.0
        try:
            driver.configure()
            driver.activate()
            driver.read(state)
            state.assign("joint.*.cmd", state.view("joint.*.pos"))
            _, error = cycles_until_fault(driver, state, limit=200)
            assert (error.kind, error.device) == ("bus_off", f"bus 0 ({urls[0]})"), error.fault
            driver.safe_state()
            assert f"bus 0 ({urls[0]})" in driver.metrics()["safe_state_error"]
        finally:
            driver.close()
