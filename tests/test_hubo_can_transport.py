"""The three routes to the emulated boards: in-process virtual, SocketCAN, and a second process."""

from __future__ import annotations

import json
import signal
import time

import can
import pytest
from hubo_can_fixtures import EmulatedRobot, RawClient, emulator_process, running_emulator

from conductor.runtime import load_platform
from conductor_drivers.hubo_can import commands
from conductor_drivers.hubo_can.decoder import ReplyDecoder
from conductor_drivers.hubo_can.emulator.server import HuboCanEmulator
from conductor_drivers.hubo_can.frame import Frame
from conductor_drivers.hubo_can.tables import board_table
from conductor_drivers.hubo_can.transport import open_bus, open_buses, socketcan_available
from conductor_platforms.hubo_can_boards import DRC_HUBO

SOCKETCAN, SOCKETCAN_REASON = socketcan_available("vcan0")


def test_virtual_route():
    with running_emulator("hubo2") as robot:
        client = RawClient.to(robot)
        try:
            assert client.ask(0, commands.encoder_request(0x23)).source == "EJMC3"
            assert client.ask(1, commands.encoder_request(0x22)).source == "EJMC2"
        finally:
            client.close()


def test_remote_address_must_be_loopback():
    with pytest.raises(ValueError, match="loopback"):
        open_bus("remote", "ws://192.168.1.10:54701/")
    with pytest.raises(ValueError, match="unknown CAN interface"):
        open_bus("udp_multicast", "x")


@pytest.mark.socketcan
@pytest.mark.skipif(not SOCKETCAN, reason=f"needs SocketCAN vcan0/vcan1: {SOCKETCAN_REASON}")
def test_socketcan_route():
    platform = load_platform("drc_hubo")
    buses = open_buses("socketcan", ["vcan0", "vcan1"])
    emulator = HuboCanEmulator(platform, board_table(platform), buses).start()
    try:
        client = RawClient.to(EmulatedRobot(platform, board_table(platform), emulator, "socketcan", ["vcan0", "vcan1"]))
        try:
            assert client.ask(0, commands.encoder_request(0x00)).source == "JMC0"
        finally:
            client.close()
    finally:
        emulator.stop()
        for bus in buses:
            bus.shutdown()


def test_remote_route_across_processes(tmp_path):
    stats = tmp_path / "stats.json"
    with emulator_process("drc_hubo", "--stats", str(stats)) as (urls, proc):
        assert all(url.startswith("ws://127.0.0.1:") for url in urls)
        buses = [open_bus("remote", url) for url in urls]
        try:
            decoder = ReplyDecoder(DRC_HUBO)

            def ask(bus, frame):
                buses[bus].send(can.Message(arbitration_id=frame.can_id, data=frame.data, is_extended_id=False))
                msg = buses[bus].recv(5.0)
                return decoder.decode(Frame(msg.arbitration_id, bytes(msg.data)))

            assert ask(0, commands.initialize(0x02)).source == "JMC2"
            assert ask(1, commands.encoder_request(0x24)).source == "EJMC4"
            start = time.perf_counter()
            for _ in range(50):
                assert ask(0, commands.encoder_request(0x00)).kind == "encoder"
            round_trip = (time.perf_counter() - start) / 50
            print(f"remote round trip {round_trip * 1e3:.2f} ms")
            assert round_trip < 0.02, f"remote round trip {round_trip * 1e3:.2f} ms"
        finally:
            for bus in buses:
                bus.shutdown()
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=10) == 0
    figures = json.loads(stats.read_text())
    assert figures["buses"][0]["frames"] == 2 * 51 and figures["buses"][1]["frames"] == 2
