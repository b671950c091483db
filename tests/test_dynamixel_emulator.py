"""The emulator on its own: the CLI, lockstep physics ticks, reboot, torque and the servo lag."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from dynamixel_fixtures import TEST_LATENCY

from conductor_drivers.dynamixel.bus import DynamixelBus
from conductor_drivers.dynamixel.emulator.cli import parse_ids, parse_nodes
from conductor_drivers.dynamixel.emulator.physics_setup import physics_emulator
from conductor_drivers.dynamixel.link import SerialLink, open_serial
from conductor_drivers.dynamixel.models import RX28, XM430_W350
from conductor_drivers.dynamixel.timing import BusTiming


def start_cli(*args: str) -> tuple[subprocess.Popen, str]:
    code = "import sys; from conductor_drivers.dynamixel.emulator.cli import main; sys.exit(main(sys.argv[1:]))"
    proc = subprocess.Popen([sys.executable, "-c", code, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    port = proc.stdout.readline().strip()
    return proc, port


@pytest.mark.parametrize("args, protocol, model", [
    (("--protocol", "1", "--ids", "1-22", "--baud", "1000000", "--return-delay-us", "0"), 1, 28),
    (("--protocol", "2", "--ids", "1,5-6", "--sensor-nodes", "100:ft"), 2, 1020),
    (("--physics", "mujoco", "--platform", "mini_hubo", "--variant", "xm430"), 2, 1020),
])
def test_cli_prints_a_port_that_answers_and_stops_on_sigint(args, protocol, model):
    proc, port = start_cli(*args)
    try:
        assert port.startswith("/dev/pts/"), proc.stderr.read() if proc.poll() is not None else port
        ser = open_serial(port, 1_000_000)
        try:
            bus = DynamixelBus(SerialLink(ser), protocol, BusTiming(1_000_000, latency=TEST_LATENCY))
            assert bus.ping(1) == model
        finally:
            ser.close()
    finally:
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0


def test_cli_rejects_bad_arguments():
    proc = subprocess.run([sys.executable, "-c", "import sys; from conductor_drivers.dynamixel.emulator.cli import "
                           "main; sys.exit(main(['--ids', 'x-y']))"], capture_output=True, text=True)
    assert proc.returncode == 2 and "--ids" in proc.stderr
    assert parse_ids("1-3,7") == (1, 2, 3, 7) and parse_nodes("100:ft,102:imu") == {100: "ft", 102: "imu"}


def test_lockstep_physics_advances_one_period_per_goal_sync_write():
    emu = physics_emulator("mujoco", "mini_hubo", lockstep=True, rate=200.0, model_wire_time=False)
    with emu:
        ser = open_serial(emu.port, 1_000_000)
        # lockstep: the last read waits for 40 physics periods, however busy the machine (the driver's
        # lockstep_latency_ms)
        bus = DynamixelBus(SerialLink(ser), 1, BusTiming(1_000_000, latency=2.0))
        ids = list(range(1, 23))
        start = emu.backend.physics.time
        goal = RX28["goal_position"]
        held = bus.read_block(goal.address, 2, ids)
        bus.sync_write(RX28["torque_enable"].address, 1, ids, bytes([1] * 22))  # not a tick
        for _ in range(40):
            bus.sync_write(goal.address, 2, ids, held)
        bus.read(1, 36, 2)  # the emulator has served every write before answering
        ser.close()
        assert emu.backend.ticks == 40
        assert emu.backend.physics.time - start == pytest.approx(40 * 0.005, abs=1e-6)
        assert not emu.failures


@pytest.mark.parametrize("protocol", [1, 2])
def test_torque_off_is_limp_and_torque_on_tracks_with_rate_limit(chain_bus, protocol):
    table = {1: RX28, 2: XM430_W350}[protocol]
    bus = chain_bus(protocol=protocol, ids=(1,))
    servo, link = bus.link.chain.by_id[1].state, bus.link
    goal = table["goal_position"]
    start_angle = goal.to_si(goal.default)
    target = start_angle + 1.0
    bus.write(1, goal.address, goal.encode(goal.from_si(target)))
    link.sleep(0.1)
    bus.read(1, table["present_position"].address, 2)
    assert servo.position == pytest.approx(start_angle)  # torque off: stays
    start = link.now()
    bus.write(1, table["torque_enable"].address, b"\x01")
    link.sleep(0.05)
    bus.read(1, table["present_position"].address, 2)
    moved = servo.position - start_angle
    assert 0.9 * 6.3 * 0.05 < moved <= 6.3 * (link.now() - start) + 1e-9  # at the no-load speed, never faster
    link.sleep(0.4)
    bus.read(1, table["present_position"].address, 2)
    assert servo.position == pytest.approx(target, abs=goal.scale)


def test_reboot_clears_ram_and_keeps_eeprom(emulator, bus_for):
    emu = emulator(protocol=2, ids=(1,))
    bus = bus_for(emu)
    bus.write(1, XM430_W350["led"].address, b"\x01")
    bus.write(1, XM430_W350["return_delay_time"].address, b"\x05")
    bus._request("REBOOT", lambda _: bus.codec.encode(1, 0x08), [1], [0])
    assert bus.read(1, XM430_W350["led"].address, 1) == b"\x00"
    assert bus.read(1, XM430_W350["return_delay_time"].address, 1) == b"\x05"


def test_emulator_keeps_serving_after_the_client_closes(emulator, bus_for):
    emu = emulator(protocol=1, ids=(1,))
    first = bus_for(emu)
    assert first.ping(1) == 28
    first.link.close()
    assert bus_for(emu).ping(1) == 28
    assert os.path.exists(emu.port)
    assert np.isfinite(emu.device(1).state.position)


def test_a_client_that_never_reads_cannot_wedge_the_emulator(emulator, bus_for):
    emu = emulator(protocol=1, ids=(1,), model_wire_time=False)
    bus = bus_for(emu)
    frame = bus.codec.encode(1, 0x02, bytes((0, 40)))  # READ 40 bytes: ~46 bytes back each
    for _ in range(2000):  # ~90 KB of replies, far beyond the pty buffer
        bus.link.write(frame)
    deadline = time.monotonic() + 10
    while emu.packets < 2000 and time.monotonic() < deadline:
        time.sleep(0.05)
    bus.link.discard_input()
    assert emu.packets == 2000 and bus.ping(1) == 28
