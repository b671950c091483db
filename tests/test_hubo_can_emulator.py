"""The emulated boards at the wire: bring-up, references in lockstep, limits, faults, bus time."""

from __future__ import annotations

import time

import numpy as np
import pytest
from hubo_can_fixtures import RawClient, driven, fake_robot

from conductor_drivers.hubo_can import codec, commands
from conductor_drivers.hubo_can.emulator.faults import Fault, parse_fault
from conductor_drivers.hubo_can.frame import CAN_ERR_BUSOFF, REF_BASE, FrameError


@pytest.fixture
def client(drc_emulator):
    c = RawClient.to(drc_emulator)
    yield c
    c.close()


def encoder_rad(robot, client, board_name):
    board = robot.table.board(board_name)
    reply = client.ask(board.bus, commands.encoder_request(board.bno))
    _, counts = reply.value
    return [j.to_rad(counts[j.channel]) for j in robot.table.board_joints(board_name)]


def test_bring_up_state_machine():
    robot = fake_robot("drc_hubo")  # homing takes its 10 ms of fake time
    client = RawClient(robot.link, robot.table)
    jmc3 = robot.table.board("JMC3")
    info = client.ask(0, commands.initialize(jmc3.bno))
    assert info.kind == "info" and info.source == "JMC3" and info.value.channels == 2
    before = client.ask(0, commands.status_request(jmc3.bno)).value
    assert all(not m.controller_on and m.home_state == 0 for m in before)
    client.send(0, commands.home(jmc3.bno))
    searching = client.ask(0, commands.status_request(jmc3.bno)).value
    assert [m.home_state for m in searching] == [1, 1]
    robot.link.sleep(0.02)  # home_duration 0.01 s
    homed = client.ask(0, commands.status_request(jmc3.bno)).value
    assert all(m.homed for m in homed)
    client.send(0, commands.controller_on(jmc3.bno))
    running = client.ask(0, commands.status_request(jmc3.bno)).value
    assert all(m.controller_on and m.driver_on for m in running)
    client.send(0, commands.controller_off(jmc3.bno))
    assert not any(m.controller_on for m in client.ask(0, commands.status_request(jmc3.bno)).value)


def test_lockstep_steps_once_per_reference_cycle(drc_emulator, client):
    robot, emu = drc_emulator, drc_emulator.emulator
    knee = robot.table.joint("RKN")
    start = encoder_rad(robot, client, "JMC2")[0]
    for board in robot.table.boards:
        client.send(board.bus, commands.controller_on(board.bno))
    client.ask(1, commands.status_request(robot.table.board("EJMC5").bno))  # both buses processed
    assert emu.boards.cycles == 0
    target = start + 0.2
    positions = []
    for cycle in range(30):
        for board in robot.table.boards:
            joints = robot.table.board_joints(board.name)
            counts = [0] * (2 if board.kind == "2ch" else board.channels)
            q = dict(zip(robot.platform.joint_names, emu.joint_state()[0]))
            for j in joints:
                counts[j.channel] = j.to_counts(target if j.joint == "RKN" else q[j.joint])
            sent = counts if board.kind != "2ch" or len(joints) == 2 else counts[:1]
            for frame in codec.reference_frames(board, sent):
                client.send(board.bus, frame)
        positions.append(encoder_rad(robot, client, "JMC2")[0])  # waits for the cycle's step
        assert emu.boards.cycles == cycle + 1
    # first-order lag, time constant 0.02 s, one 5 ms step per cycle
    expected = [target - 0.2 * np.exp(-(k + 1) * 0.005 / 0.02) for k in range(30)]
    assert positions == pytest.approx(expected, abs=2 / knee.counts_per_rad)


def test_reference_is_clamped_to_position_limit(drc_emulator, client):
    robot = drc_emulator
    board = robot.table.board("JMC2")
    start = encoder_rad(robot, client, "JMC2")[0]
    limit = robot.table.joint("RKN").to_counts(start + 0.05)
    client.send(0, commands.position_limit(board.bno, 0, upper=True, counts=limit))
    client.send(0, commands.controller_on(board.bno))
    for _ in range(40):  # only JMC2 runs, so its references alone complete a cycle
        client.send(0, codec.reference_frames(board, [limit + 10_000])[0])
        position = encoder_rad(robot, client, "JMC2")[0]
    assert position == pytest.approx(start + 0.05, abs=1e-3)
    assert client.ask(0, commands.status_request(board.bno)).value[0].upper_limit_error


def test_zero_encoder(drc_emulator, client):
    board = drc_emulator.table.board("JMC3")
    client.send(0, commands.zero_encoder(board.bno))
    assert client.ask(0, commands.encoder_request(board.bno)).value == (0, [0, 0])


def test_currents_follow_torque(drc_emulator, client):
    robot = drc_emulator
    board = robot.table.board("JMC2")
    client.send(0, commands.controller_on(board.bno))
    knee = robot.table.joint("RKN")
    start = encoder_rad(robot, client, "JMC2")[0]
    client.send(0, codec.reference_frames(board, [knee.to_counts(start + 0.01)])[0])
    amps = client.ask(0, commands.current_request(board.bno)).value.amps[0]
    _, _, tau = robot.emulator.joint_state()
    expected = abs(tau[robot.platform.joint_names.index("RKN")]) / (0.0369 * knee.gear_ratio)
    assert amps == pytest.approx(expected, abs=0.01) and amps > 0


def test_sensors_report_the_backend(drc_emulator, client):
    weight = drc_emulator.platform.mass * 9.81
    left = client.ask(0, commands.ft_request(2)).value
    right = client.ask(0, commands.ft_request(1)).value
    assert left.fz + right.fz == pytest.approx(weight, abs=0.2)
    imu = client.ask(0, commands.imu_request(3)).value
    assert (imu.angle_x, imu.angle_y) == (0.0, 0.0)
    assert client.ask(1, commands.power_request()).value.voltage == pytest.approx(48.0)


def test_hubo2_finger_board_two_parts(hubo2_emulator):
    c = RawClient.to(hubo2_emulator)
    try:
        fingers = hubo2_emulator.table.board("EJMC4")
        assert c.ask(1, commands.encoder_request(fingers.bno, 0)).value[0] == 0
        assert c.ask(1, commands.encoder_request(fingers.bno, 1)).value[0] == 3
        assert len(c.ask(1, commands.status_request(fingers.bno)).value) == 5
    finally:
        c.close()


def test_fault_silent_board(drc_emulator, client):
    drc_emulator.emulator.inject(Fault("silent", board="JMC5"))
    assert client.ask(0, commands.encoder_request(0x05), timeout=0.1) is None
    assert client.ask(0, commands.encoder_request(0x04)).source == "JMC4"


def test_fault_garbled_replies(drc_emulator, client):
    drc_emulator.emulator.inject(parse_fault("garble:JMC1"))
    for _ in range(5):
        with pytest.raises(FrameError, match="JMC1"):
            client.ask(0, commands.encoder_request(0x01))


def test_fault_encoder_jump(drc_emulator, client):
    before = client.ask(0, commands.encoder_request(0x03)).value[1]
    drc_emulator.emulator.inject(parse_fault("encoder_jump:JMC3:1:-50000"))
    after = client.ask(0, commands.encoder_request(0x03)).value[1]
    assert after == [before[0], before[1] - 50000]


def test_fault_status_flag(drc_emulator, client):
    drc_emulator.emulator.inject(parse_fault("status:JMC2:0:big"))
    motor = client.ask(0, commands.status_request(0x02)).value[0]
    assert motor.errors == ["BIG"]
    drc_emulator.emulator.clear_faults()
    assert client.ask(0, commands.status_request(0x02)).value[0].errors == []


def test_fault_bus_off(drc_emulator, client):
    drc_emulator.emulator.inject(parse_fault("bus_off:0"))
    error = client.recv_frame(0)
    assert error.is_error_frame and error.arbitration_id & CAN_ERR_BUSOFF
    assert client.ask(0, commands.encoder_request(0x00), timeout=0.1) is None
    assert client.ask(1, commands.encoder_request(0x08)).source == "JMC8"  # the other bus still works


def test_bus_meter_counts_both_directions(drc_emulator, client):
    for _ in range(10):
        client.ask(0, commands.encoder_request(0x00))
    bus0 = drc_emulator.emulator.stats()["buses"][0]
    assert bus0["frames"] == 20
    # request DLC 2 and reply DLC 8 with exact stuffing: at least the unstuffed 63 + 111 bits each pair
    assert bus0["bits_per_cycle"] >= 10 * (63 + 111)


def test_table_must_cover_platform(drc_emulator):
    from conductor.runtime import load_platform
    from conductor_drivers.hubo_can.emulator.server import HuboCanEmulator

    with pytest.raises(ValueError, match="joints without a board"):
        HuboCanEmulator(load_platform("hubo2"), drc_emulator.table, [None, None])
    assert np.all(np.isfinite(drc_emulator.emulator.joint_state()[0]))


def delay_references(robot, bus: int, seconds: float) -> None:
    """Hold every reference frame the emulator receives on ``bus`` for ``seconds`` before serving it."""
    channel = robot.emulator.buses[bus]
    receive = channel.recv

    def late(timeout=None):
        msg = receive(timeout)
        if msg is not None and REF_BASE <= msg.arbitration_id < REF_BASE + 0x30:
            time.sleep(seconds)
        return msg

    channel.recv = late


def test_bring_up_steps_the_same_whichever_bus_thread_runs_first():
    """Activation sends every board its reference, then "controller on": one lockstep step, on every route.

    Bus 1's references are held back, so bus 0 handles its "controller on" first (the order a loaded
    machine may pick); the in-memory pair handles every frame in send order.
    """
    steps = {}
    with driven("drc_hubo", activate=False, memory=True) as (driver, _, robot):
        driver.activate()
        steps["memory"] = robot.boards.cycles
    with driven("drc_hubo", activate=False) as (driver, _, robot):
        delay_references(robot, 1, 0.05)
        driver.activate()
        steps["threaded, bus 1 late"] = robot.boards.cycles
    assert steps == {"memory": 1, "threaded, bus 1 late": 1}
