"""The hubo_can driver against the emulated boards: bring-up, mapping, frame budget, e-stop."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hubo_can_fixtures import RawClient, driven, emulator_process, running_emulator, settle

from conductor.driver import DriverContext
from conductor.errors import ConfigError, DriverError
from conductor.rotations import quat_to_matrix, rpy_from_quat
from conductor.runtime import load_platform
from conductor.state import Schema, State
from conductor.typed import from_data
from conductor_drivers.emulation.backend import FirstOrderJoints
from conductor_drivers.hubo_can import commands
from conductor_drivers.hubo_can.busload import frame_bits
from conductor_drivers.hubo_can.driver import HuboCanDriver, HuboCanOptions
from conductor_drivers.hubo_can.emulator.faults import Fault

PERIOD = 0.005


def cycles(driver, state, n):
    for _ in range(n):
        driver.write(state)
        driver.read(state)


def test_bring_up():
    with driven(activate=False) as (driver, state, robot):
        assert not any(b.running for b in robot.emulator.boards.motors.values())
        start = robot.emulator.joint_state()[0].copy()
        driver.activate()
        boards = robot.emulator.boards.motors.values()
        assert all(b.running for b in boards)
        assert all(s.homed for b in boards if b.board.kind == "2ch" for s, j in zip(b.status, b.channels) if j)
        # the controllers were switched on holding the measured pose
        np.testing.assert_allclose(robot.emulator.boards.joints.targets, start, atol=1e-4)


def test_configure_names_the_board_that_does_not_answer():
    with running_emulator("drc_hubo") as robot:
        robot.emulator.inject(Fault("silent", board="JMC5"))
        driver = HuboCanDriver(robot.platform, HuboCanOptions(interface="virtual", channels=robot.channels,
                                                               bringup_timeout=0.2, lockstep_reply_timeout=0.2),
                               DriverContext(PERIOD, True))
        try:
            with pytest.raises(DriverError, match=r"no reply within 200.0 ms \(JMC5: no encoder/status\)") as info:
                driver.configure()
            fault = info.value
            assert (fault.kind, fault.device, fault.ids, fault.joints) == (
                "device_missing", "board JMC5 on bus 0", (5,), ("LHP",))
            assert driver.bringup_warnings == ["board JMC5 on bus 0: no board-info reply to initialize within "
                                               "0.20 s (tolerated; its data replies are checked instead)"]
            assert "conductor emulate hubo-can --platform drc_hubo" in fault.hint
        finally:
            driver.close()


def test_homing_timeout_names_boards():
    with running_emulator("drc_hubo", home_duration=10.0) as robot:
        opts = HuboCanOptions(interface="virtual", channels=robot.channels, home_timeout=0.1)
        driver = HuboCanDriver(robot.platform, opts, DriverContext(PERIOD, True))
        try:
            driver.configure()
            with pytest.raises(DriverError, match=r"homing did not finish within 0.1 s") as info:
                driver.activate()
            assert info.value.kind == "bringup" and "JMC0 on bus 0" in info.value.device
            assert {"RHY", "RHR"} <= set(info.value.joints)
        finally:
            driver.close()


def test_commands_reach_the_boards_in_counts():
    with driven() as (driver, state, robot):
        names = robot.platform.joint_names
        cmd = state.view("joint.*.cmd").copy()
        for name, delta in (("RKN", 0.1), ("LHR", -0.05), ("LWR", 0.3), ("WST", 0.2)):
            cmd[names.index(name)] += delta
        state.assign("joint.*.cmd", cmd)
        cycles(driver, state, 60)
        for name in ("RKN", "LHR", "LWR", "WST"):
            joint = robot.table.joint(name)
            i = names.index(name)
            assert robot.emulator.boards.joints.targets[i] == joint.to_rad(joint.to_counts(cmd[i]))
            assert state[f"joint.{name}.pos"] == pytest.approx(cmd[i], abs=2e-3)  # first-order lag after 0.3 s
            q = robot.emulator.joint_state()[0][i]
            assert state[f"joint.{name}.pos"] == joint.to_rad(joint.to_counts(q))


def test_torque_from_currents():
    with driven(current_divider=1) as (driver, state, robot):
        names = robot.platform.joint_names
        cmd = state.view("joint.*.cmd").copy()
        cmd[names.index("RHP")] += 0.2
        state.assign("joint.*.cmd", cmd)
        driver.write(state)
        driver.read(state)
        _, _, tau = robot.emulator.joint_state()
        for name in ("RHP", "LHP"):
            joint = robot.table.joint(name)
            quantum = 0.01 * driver.options.torque_constant * joint.gear_ratio  # 10 mA
            assert state[f"joint.{name}.tau"] == pytest.approx(abs(tau[names.index(name)]), abs=quantum)
        assert state["joint.RHP.tau"] > 10.0


class LoadedBackend(FirstOrderJoints):
    """First-order joints with a fixed wrench on every F/T sensor and a tilted, turning pelvis."""

    WRENCH = np.array([5.0, -4.0, 300.0, 3.0, -2.0, 1.0])
    RPY = (0.1, -0.05, 0.3)
    RATE = np.array([0.2, -0.1, 0.5])

    def wrench(self, sensor):
        return self.WRENCH.copy()

    def imu(self, sensor):
        r, p, y = (x / 2 for x in self.RPY)
        quat = np.array([
            math.cos(r) * math.cos(p) * math.cos(y) + math.sin(r) * math.sin(p) * math.sin(y),
            math.sin(r) * math.cos(p) * math.cos(y) - math.cos(r) * math.sin(p) * math.sin(y),
            math.cos(r) * math.sin(p) * math.cos(y) + math.sin(r) * math.cos(p) * math.sin(y),
            math.cos(r) * math.cos(p) * math.sin(y) - math.sin(r) * math.sin(p) * math.cos(y)])
        return quat, self.RATE.copy(), np.array([0.0, 0.0, 9.81])


def test_ft_mapping_and_drc_right_foot_sign():
    with driven(backend=lambda name: LoadedBackend.standing(load_platform(name))) as (driver, state, robot):
        for sensor in ("lfoot", "rfoot", "lwrist", "rwrist"):
            values = [state[f"ft.{sensor}.{a}"] for a in ("fx", "fy", "fz", "mx", "my", "mz")]
            assert values == pytest.approx([0.0, 0.0, 300.0, 3.0, -2.0, 0.0]), sensor  # 3-axis: fx = fy = mz = 0
        client = RawClient.to(robot)
        try:  # on the wire the DRC-Hubo right foot reads x and y with the opposite sign
            assert client.ask(0, commands.ft_request(1)).value.mx == pytest.approx(-3.0)
            assert client.ask(0, commands.ft_request(2)).value.mx == pytest.approx(3.0)
        finally:
            client.close()


def test_imu_mapping():
    with driven(backend=lambda name: LoadedBackend.standing(load_platform(name))) as (driver, state, robot):
        q = np.array([state[f"imu.pelvis.q{a}"] for a in "wxyz"])
        roll, pitch, yaw = rpy_from_quat(q)
        assert (roll, pitch, yaw) == pytest.approx((0.1, -0.05, 0.0), abs=math.radians(0.01))
        w = [state[f"imu.pelvis.w{a}"] for a in "xyz"]
        assert w == pytest.approx([0.2, -0.1, 0.0], abs=math.radians(0.01))  # z rate is not measured
        acc = np.array([state[f"imu.pelvis.a{a}"] for a in "xyz"])
        np.testing.assert_allclose(acc, quat_to_matrix(q).T @ [0.0, 0.0, 9.81], atol=1e-9)


def test_frame_budget_and_bus_load_match_the_emulator():
    with driven("hubo2", exact_load_every=1) as (driver, state, robot):
        robot.emulator.reset_stats()
        driver.io.reset_counts()
        cycles(driver, state, 100)
        metrics = driver.metrics()
        emulator = robot.emulator
        for bus in (0, 1):
            # both ends saw the same frames: the same bits, counted independently
            assert driver.io.meters[bus].bits == emulator.boards.meters[bus].bits
            kinds = metrics["buses"][bus]["frames_per_cycle_by_kind"]
            boards = [bm for bm in driver.maps if bm.board.bus == bus]
            frames = sum(2 if bm.board.kind == "5ch" else 1 for bm in boards)
            closed = driver.io.meters[bus].cycles  # the last read's cycle is still open
            assert kinds["reference"] == frames * 100 / closed
            assert kinds["encoder"] == frames * 50 / closed  # every other cycle (encoder_divider 2)
            assert 0.3 < metrics["buses"][bus]["load"] < 1.0
        assert emulator.boards.incomplete_cycles == 0 and emulator.boards.cycles == 100
        assert metrics["timeouts"] == 0


def test_bus_load_is_the_sum_of_frame_bits():
    with driven(exact_load_every=1) as (driver, state, robot):
        driver.io.reset_counts()
        sent = []
        original = driver.io.send

        def spy(bus, frame, category, message=None):
            sent.append((bus, frame))
            original(bus, frame, category, message)

        driver.io.send = spy
        cycles(driver, state, 20)
        driver.io.send = original
        meter = driver.io.meters[0]
        sent_bits = sum(frame_bits(f) for b, f in sent if b == 0)
        assert sent_bits < meter.bits  # the rest are the boards' replies
        assert meter.summary(PERIOD)["load"] == pytest.approx(meter.bits / (meter.cycles * PERIOD * 1e6))


def test_torque_off_turns_every_controller_off():
    with driven(safe_mode="torque_off") as (driver, state, robot):
        cycles(driver, state, 10)
        driver.safe_state()
        driver.safe_state()
        stepped = robot.emulator.boards.cycles
        state.assign("joint.*.cmd", state.view("joint.*.pos") + 0.1)
        cycles(driver, state, 5)  # commands are ignored; the limp robot's time goes on
        assert not any(b.running for b in robot.emulator.boards.motors.values())
        assert robot.emulator.boards.cycles >= stepped + 5
        np.testing.assert_allclose(robot.emulator.boards.joints.targets, state.view("joint.*.pos"), atol=1e-4)
        assert np.all(state.view("joint.*.tau") == 0.0)


def test_hold_keeps_the_measured_pose():
    with driven(safe_mode="hold") as (driver, state, robot):
        cycles(driver, state, 10)
        held = state.view("joint.*.pos").copy()
        driver.safe_state()
        state.assign("joint.*.cmd", held + 0.1)
        cycles(driver, state, 20)
        assert all(b.running for b in robot.emulator.boards.motors.values())
        np.testing.assert_allclose(robot.emulator.boards.joints.targets, held, atol=1e-4)
        np.testing.assert_allclose(state.view("joint.*.pos"), held, atol=1e-3)


def test_options_are_validated():
    with pytest.raises(ConfigError, match="channels: need bus 0 and bus 1"):
        from_data(HuboCanOptions, {"channels": ["can0"]}, "driver.options")
    with pytest.raises(ConfigError, match="driver.options.interface"):
        from_data(HuboCanOptions, {"interface": "udp_multicast"}, "driver.options")
    assert from_data(HuboCanOptions, {"interface": "virtual", "channels": ["a", "b"]}).channels == ["a", "b"]


def test_driver_across_processes():
    with emulator_process("drc_hubo") as (urls, proc):
        platform = load_platform("drc_hubo")
        driver = HuboCanDriver(platform, HuboCanOptions(interface="remote", channels=urls),
                               DriverContext(PERIOD, True))
        state = State(Schema.for_platform(platform))
        state["time"] = 0.0
        try:
            driver.configure()
            driver.activate()
            driver.read(state)
            state.assign("joint.*.cmd", state.view("joint.*.pos"))
            cycles(driver, state, 50)
            assert np.all(np.isfinite(state.view("joint.*.pos")))
            assert driver.metrics()["timeouts"] == 0
        finally:
            driver.safe_state()
            driver.close()


def test_failed_activation_switches_controllers_off_again():
    with running_emulator("drc_hubo") as robot:
        opts = HuboCanOptions(interface="virtual", channels=robot.channels, lockstep_reply_timeout=0.2,
                              bringup_timeout=0.2)
        driver = HuboCanDriver(robot.platform, opts, DriverContext(PERIOD, True))
        try:
            driver.configure()
            robot.emulator.inject(Fault("silent", board="JMC9"))
            with pytest.raises(DriverError, match="no reply") as info:
                driver.activate()
            assert (info.value.kind, info.value.device, info.value.joints) == (
                "no_reply", "board JMC9 on bus 1", ("RSY", "REB"))
            settle(robot)
            assert not any(b.running for b in robot.emulator.boards.motors.values())
        finally:
            driver.close()
