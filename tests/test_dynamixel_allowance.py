"""The reply allowance: a lockstep run survives a busy machine; a missing reply says what it was allowed and measured.

On a shared machine the emulator's thread is sometimes not scheduled for tens
of milliseconds, which on the wall clock looks like a late reply (a lockstep
walk once ended on "no reply from servo 13 after 3 attempts"). In lockstep
nothing is late in simulated time, so the driver allows ``lockstep_latency_ms``
per transaction. The emulator's stalls are modeled on the fake clock: the
backend advances it while it "computes", which delays that instruction's replies.
"""

from __future__ import annotations

import numpy as np
import pytest

from conductor.driver import DriverContext
from conductor.errors import DriverError
from conductor.runtime import load_platform
from conductor.state import Schema, State
from conductor_drivers.dynamixel.driver import DynamixelDriver, DynamixelOptions
from conductor_drivers.dynamixel.emulator.chain import EmulatorConfig, ServoChain
from conductor_drivers.dynamixel.emulator.link import ChainLink
from conductor_platforms.dynamixel_tables import hardware_of

PLATFORM = load_platform("mini_hubo")
STALL = 0.040  # [s] an emulator thread descheduled for 40 ms, as seen at load 10 on 2 cores


def stalling_driver(lockstep: bool, stall, **options):
    """A driver on the in-memory chain whose emulator stalls ``stall(n)`` seconds on its ``n``-th servo reading."""
    table = hardware_of(PLATFORM).table("rx28")
    config = EmulatorConfig(protocol=1, ids=tuple(s.id for s in table.servos), model="RX-28",
                            sensor_nodes={100: "ft", 101: "ft", 102: "imu"})
    chain = ServoChain.from_config(config)
    link = ChainLink(chain)
    measure, calls = chain.backend.measure, [0]

    def busy_measure(servos, ids, now):
        calls[0] += 1
        link.clock.sleep(stall(calls[0]))
        measure(servos, ids, now)

    chain.backend.measure = busy_measure
    driver = DynamixelDriver(PLATFORM, DynamixelOptions(port="memory", variant="rx28", **options),
                             DriverContext(0.01, lockstep))
    driver._open_link = lambda: link
    return driver


def run_ticks(driver, n: int) -> State:
    state = State(Schema.for_platform(PLATFORM))
    driver.configure()
    driver.activate()
    driver.read(state)
    state.assign("joint.*.cmd", np.clip(state.view("joint.*.pos"), driver.lower, driver.upper))
    for _ in range(n):
        driver.write(state)
        driver.read(state)
    return state


def test_lockstep_run_rides_out_emulator_stalls():
    driver = stalling_driver(True, lambda n: STALL if n % 50 == 0 else 0.0)
    try:
        run_ticks(driver, 60)  # 22 servo readings per tick: a 40 ms stall every 2–3 ticks
        assert driver.metrics()["timeouts"] == 0
        assert driver.metrics()["reply_lateness_ms"]["max"] >= STALL * 1e3 * 0.99  # the stalls were measured
    finally:
        driver.close()


def test_wall_clock_timeout_names_its_allowance_and_the_lateness_measured():
    # a slow emulator (every reply 3 ms late), then one that hangs 40 ms on every reply
    driver = stalling_driver(False, lambda n: 0.003 if n < 2000 else STALL)
    try:
        with pytest.raises(DriverError) as info:
            run_ticks(driver, 200)
    finally:
        driver.close()
    fault = info.value
    assert fault.kind == "no_reply", fault.fault
    # the allowance followed the 3 ms lateness (twice its p99, doubled per retry), short of the 40 ms hang
    assert "(3 attempts, allowed 5.9, 11.8, 23.5 ms (with the lateness measured, at most 100 ms) past its 0.20 ms " \
           "of wire time; replies so far came up to 2.92 ms late, 99 % within 2.92 ms (last 1024 transactions))" \
           in fault.what, fault.what


@pytest.mark.parametrize(("max_latency_ms", "survives"), [(100.0, True), (0.0, False)])
def test_wall_clock_allowance_follows_a_machine_that_got_busy(max_latency_ms, survives):
    # from the 30th tick on every reply is 12 ms late (an emulator starved of CPU), beyond latency_ms 5
    driver = stalling_driver(False, lambda n: 0.012 if n > 30 * 22 else 0.0, max_latency_ms=max_latency_ms)
    try:
        if not survives:  # a fixed 5 ms allowance: every attempt times out
            with pytest.raises(DriverError, match="each allowed 5.1 ms"):
                run_ticks(driver, 60)
            return
        state = run_ticks(driver, 45)
        adapted = driver.metrics()["timeouts"]
        for _ in range(30):
            driver.write(state)
            driver.read(state)
        metrics = driver.metrics()
        assert metrics["reply_lateness_ms"]["max"] >= 11.5
        assert 0 < adapted < 22 * 15  # timeouts of the first late READs (their retries answered), fewer each tick
        assert metrics["timeouts"] == adapted, metrics  # then the allowance has followed: none
    finally:
        driver.close()
