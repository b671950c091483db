"""Faults from the command line: ``conductor emulate dynamixel --fault SPEC[@CYCLE]``, as the Hubo emulator has.

The text form (``drivers/dynamixel/emulator/faults.py``) parses to a fault the
chain checks against its devices; each kind then reaches the driver as the
fault kind it is (in memory, deterministic), and a fault scheduled for a cycle
on the command line reaches a driver through the pty at that cycle.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from conductor.driver import DriverContext
from conductor.errors import DriverError
from conductor.runtime import load_platform
from conductor.state import Schema, State
from conductor_drivers.dynamixel.driver import DynamixelDriver, DynamixelOptions
from conductor_drivers.dynamixel.emulator.chain import EmulatorConfig, ServoChain
from conductor_drivers.dynamixel.emulator.cli import main
from conductor_drivers.dynamixel.emulator.faults import Fault, parse_fault, parse_scheduled
from conductor_drivers.dynamixel.emulator.link import ChainLink
from conductor_platforms.dynamixel_tables import hardware_of

PLATFORM = load_platform("mini_hubo")


def test_text_form():
    assert parse_scheduled("silent:6@500") == (500, Fault("silent", 6))
    assert parse_fault("checksum:3:0.01") == Fault("checksum", 3, rate=0.01)
    assert parse_fault("drop:3") == Fault("drop", 3, rate=1.0)
    assert parse_fault("alarm:9:overload+overheating") == Fault("alarm", 9, names=("overload", "overheating"))
    assert parse_fault("error:2:CHECKSUM") == Fault("error", 2, names=("checksum",))
    assert parse_fault("encoder_jump:4:-300") == Fault("encoder_jump", 4, counts=-300)
    assert parse_scheduled("bus_off@10") == (10, Fault("bus_off"))
    for bad, says in [("silent", "expected silent:ID"), ("alarm:9:melting", "known: electrical_shock"),
                      ("checksum:3:1.5", "rate must be in (0, 1]"), ("silent:6@soon", "cycle 'soon'"),
                      ("bus_off:1", "expected")]:
        with pytest.raises(ValueError, match=says.replace("(", r"\(").replace(")", r"\)").replace("]", r"\]")):
            parse_scheduled(bad)


def on_chain(variant: str):
    table = hardware_of(PLATFORM).table(variant)
    config = EmulatorConfig(protocol=table.protocol, ids=tuple(s.id for s in table.servos),
                            model=table.servos[0].model, sensor_nodes={100: "ft", 101: "ft", 102: "imu"})
    link = ChainLink(ServoChain.from_config(config))
    driver = DynamixelDriver(PLATFORM, DynamixelOptions(port="memory", variant=variant, retries=1),
                             DriverContext(0.01, True))
    driver._open_link = lambda: link
    return driver, link.chain


@pytest.mark.parametrize(("variant", "text", "kind", "names"), [
    ("rx28", "silent:6", "no_reply", "servo 6"),
    ("rx28", "checksum:6:1", "corrupt_reply", "servo 6"),
    ("rx28", "error:6:angle_limit", "status", "reports ANGLE_LIMIT"),
    ("rx28", "alarm:6:input_voltage", "status", "reports INPUT_VOLTAGE"),
    ("rx28", "encoder_jump:6:200", "encoder_jump", "larger than 0.300 rad in 10.0 ms (30 rad/s): servo 6 -1.023 rad"),
    ("rx28", "bus_off", "no_reply", "servos 7, 8, 9, 10, 11, 12, 6, 5, 4, 3, 2, 1, 13, 18, 19, 20, 21, 22, 17, 16,"),
    ("xm430", "alarm:6:electrical_shock", "status", "hardware error ELECTRICAL_SHOCK"),
    ("xm430", "error:6:data_limit", "status", "reports DATA_LIMIT"),
])
def test_each_kind_reaches_the_driver_as_what_it_is(variant, text, kind, names):
    driver, chain = on_chain(variant)
    state = State(Schema.for_platform(PLATFORM))
    driver.configure()
    driver.activate()
    driver.read(state)
    state.assign("joint.*.cmd", np.clip(state.view("joint.*.pos"), driver.lower, driver.upper))
    chain.inject(parse_fault(text))
    with pytest.raises(DriverError) as info:
        driver.write(state)
        driver.read(state)
    driver.close()
    assert info.value.kind == kind and names in str(info.value), info.value.fault


def test_the_chain_refuses_a_fault_that_does_not_fit_it():
    _, chain = on_chain("rx28")
    with pytest.raises(ValueError, match="RX-28 .* reports only input_voltage, overheating, overload"):
        chain.inject(parse_fault("alarm:6:motor_hall"))
    with pytest.raises(ValueError, match="no device 40"):
        chain.inject(parse_fault("silent:40"))
    with pytest.raises(ValueError, match="protocol 1.0 flags are"):
        chain.inject(parse_fault("error:6:crc"))


def test_a_bad_fault_on_the_command_line_exits_2_naming_it(capsys):
    assert main(["--protocol", "1", "--ids", "1-3", "--fault", "silent:9"]) == 2
    assert "no device 9 on the chain ([1, 2, 3])" in capsys.readouterr().err


def test_a_scheduled_fault_reaches_a_driver_through_the_pty_at_its_cycle(tmp_path):
    code = "import sys; from conductor_drivers.dynamixel.emulator.cli import main; sys.exit(main(sys.argv[1:]))"
    cmd = [sys.executable, "-c", code, "--physics", "mujoco", "--platform", "mini_hubo", "--variant", "rx28",
           "--rate", "100", "--fault", "alarm:9:overheating@40"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        port = proc.stdout.readline().strip()
        assert port.startswith("/dev/pts/"), proc.stderr.read()
        driver = DynamixelDriver(PLATFORM, DynamixelOptions(port=port, variant="rx28"), DriverContext(0.01, True))
        state = State(Schema.for_platform(PLATFORM))
        try:
            driver.configure()
            driver.activate()
            driver.read(state)
            state.assign("joint.*.cmd", np.clip(state.view("joint.*.pos"), driver.lower, driver.upper))
            tick = 0
            with pytest.raises(DriverError) as info:
                while tick < 100:
                    tick += 1
                    driver.write(state)  # the chain's cycle `tick` (activate wrote cycle 0's goals)
                    driver.read(state)
        finally:
            driver.close()
        assert (info.value.kind, info.value.ids, info.value.joints) == ("status", (9,), ("LHP",))
        assert "OVERHEATING" in info.value.what and tick == 39, (tick, str(info.value))
    finally:
        proc.terminate()
        proc.wait(timeout=10)
