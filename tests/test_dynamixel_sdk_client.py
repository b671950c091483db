"""ROBOTIS's dynamixel-sdk as an independent client of the emulator.

The SDK has its own encoder, parser and CRC; if it agrees with the emulator on
ping, read, write, sync write and sync read, the emulator speaks the real
protocol and not just our reading of it. The emulator runs in its own process
(``conductor emulate dynamixel``), as hardware would: the SDK busy-polls and
would starve an emulator thread of the GIL in its own process.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

from conductor_drivers.dynamixel.models import RX28, XM430_W350

dxl = pytest.importorskip("dynamixel_sdk")

IDS = tuple(range(1, 23))


@pytest.fixture
def emulator():
    """Factory: ``emulator("--protocol", "2", ...)`` → the port of a CLI emulator process (stopped at teardown)."""
    procs = []

    def start(*args: str) -> str:
        code = "import sys; from conductor_drivers.dynamixel.emulator.cli import main; sys.exit(main(sys.argv[1:]))"
        proc = subprocess.Popen([sys.executable, "-c", code, *args], stdout=subprocess.PIPE, text=True)
        procs.append(proc)
        port = proc.stdout.readline().strip()
        assert port.startswith("/dev/pts/"), f"emulator did not start ({proc.poll()})"
        return port

    yield start
    for proc in procs:
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0


@pytest.fixture
def sdk_port(monkeypatch):
    """Open SDK ports on an emulator path; closed at teardown.

    The SDK's reply timeout is 2 × its LATENCY_TIMER (an FTDI's 16 ms) + 2 ms;
    the test machine is shared and can deschedule a process for longer, so the
    timer is raised to 100 ms here.
    """
    monkeypatch.setattr(dxl.port_handler, "LATENCY_TIMER", 100)
    ports = []

    def make(path: str, baud: int = 1_000_000):
        port = dxl.PortHandler(path)
        assert port.openPort() and port.setBaudRate(baud)
        ports.append(port)
        return port

    yield make
    for port in ports:
        port.closePort()


def ok(comm, error=0):
    assert comm == dxl.COMM_SUCCESS, f"SDK result {comm}"
    assert error == 0, f"servo error 0x{error:02X}"


def settle():
    """Let the first-order servo lag (20 ms, 6.3 rad/s) reach any goal within the range."""
    time.sleep(0.6)


@pytest.mark.parametrize("protocol, table", [(1, RX28), (2, XM430_W350)])
def test_ping_read_write(emulator, sdk_port, protocol, table):
    path = emulator("--protocol", str(protocol), "--ids", "1,7")
    port, ph = sdk_port(path), dxl.PacketHandler(float(protocol))
    model, comm, err = ph.ping(port, 7)
    ok(comm, err)
    assert model == table.model_number
    _, comm, _ = ph.ping(port, 9)
    assert comm == dxl.COMM_RX_TIMEOUT

    ok(*ph.write1ByteTxRx(port, 7, table["torque_enable"].address, 1))
    goal = 700 if protocol == 1 else 3000
    write = ph.write2ByteTxRx if protocol == 1 else ph.write4ByteTxRx
    ok(*write(port, 7, table["goal_position"].address, goal))
    settle()
    read = ph.read2ByteTxRx if protocol == 1 else ph.read4ByteTxRx
    position, comm, err = read(port, 7, table["present_position"].address)
    ok(comm, err)
    assert position == goal
    torque = [ph.read1ByteTxRx(port, i, table["torque_enable"].address) for i in (7, 1)]
    for _, comm, err in torque:
        ok(comm, err)
    assert [t[0] for t in torque] == [1, 0]


def test_protocol1_sync_write_moves_every_servo(emulator, sdk_port):
    port, ph = sdk_port(emulator("--protocol", "1", "--ids", "1-22")), dxl.PacketHandler(1.0)
    torque = dxl.GroupSyncWrite(port, ph, RX28["torque_enable"].address, 1)
    goals = dxl.GroupSyncWrite(port, ph, RX28["goal_position"].address, 2)
    targets = [300 + 17 * k for k in range(len(IDS))]
    for servo_id, goal in zip(IDS, targets):
        assert torque.addParam(servo_id, [1])
        assert goals.addParam(servo_id, [goal & 0xFF, goal >> 8])
    ok(torque.txPacket())
    ok(goals.txPacket())
    settle()
    for servo_id, goal in zip(IDS, targets):
        position, comm, err = ph.read2ByteTxRx(port, servo_id, RX28["present_position"].address)
        ok(comm, err)
        assert position == goal, f"servo {servo_id}"


def test_protocol2_sync_write_and_sync_read(emulator, sdk_port):
    port, ph = sdk_port(emulator("--protocol", "2", "--ids", "1-22")), dxl.PacketHandler(2.0)
    torque = dxl.GroupSyncWrite(port, ph, XM430_W350["torque_enable"].address, 1)
    goals = dxl.GroupSyncWrite(port, ph, XM430_W350["goal_position"].address, 4)
    targets = [1000 + 97 * k for k in range(len(IDS))]
    for servo_id, goal in zip(IDS, targets):
        assert torque.addParam(servo_id, [1])
        assert goals.addParam(servo_id, list(goal.to_bytes(4, "little")))
    ok(torque.txPacket())
    ok(goals.txPacket())
    settle()

    reader = dxl.GroupSyncRead(port, ph, XM430_W350["present_position"].address, 4)
    for servo_id in IDS:
        assert reader.addParam(servo_id)
    ok(reader.txRxPacket())
    address = XM430_W350["present_position"].address
    for servo_id, goal in zip(IDS, targets):
        assert reader.isAvailable(servo_id, address, 4)
        assert reader.getData(servo_id, address, 4) == goal, f"servo {servo_id}"


def test_protocol2_bulk_read_servos_and_sensor_nodes(emulator, sdk_port):
    path = emulator("--protocol", "2", "--ids", "1-2", "--sensor-nodes", "100:ft,102:imu")
    port, ph = sdk_port(path), dxl.PacketHandler(2.0)
    reader = dxl.GroupBulkRead(port, ph)
    assert reader.addParam(1, XM430_W350["present_position"].address, 4)
    assert reader.addParam(2, XM430_W350["model_number"].address, 2)
    assert reader.addParam(102, 36, 2)  # IMU qw
    ok(reader.txRxPacket())
    assert reader.getData(1, XM430_W350["present_position"].address, 4) == 2048
    assert reader.getData(2, XM430_W350["model_number"].address, 2) == 1020
    assert reader.getData(102, 36, 2) == 16384  # level and at rest: qw = 1
    model, comm, err = ph.ping(port, 100)
    ok(comm, err)
    assert model == 0xF710
