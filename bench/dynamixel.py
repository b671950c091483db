"""Dynamixel bus throughput: Conductor's bus against ROBOTIS dynamixel-sdk on the same emulated chain.

One cycle = the goal positions of 22 servos written (one SYNC_WRITE) and their
present positions read (protocol 1.0: 22 READs; 2.0: one SYNC_READ), the
transactions of a control tick. The emulator runs in its own process (as a
USB adapter would be outside ours) and models wire time at 1 Mbps with return
delay 0, so the wire-time ceiling is the best any client can do. Printed per
protocol and client: achieved rate, rate / ceiling, and the client's CPU time
per cycle (``time.process_time``), with the CPU ratio SDK / Conductor.

    python bench/dynamixel.py [--seconds 3] [--protocol 1 2]

Figures are for the machine it runs on; run it alone (it keeps one core busy
while the SDK busy-polls).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

import numpy as np

from conductor_drivers.dynamixel.bus import DynamixelBus
from conductor_drivers.dynamixel.models import RX28, XM430_W350
from conductor_drivers.dynamixel.port import Port, open_serial
from conductor_drivers.dynamixel.timing import BusTiming, fine_timer_slack

IDS = list(range(1, 23))
BAUD = 1_000_000
TABLES = {1: RX28, 2: XM430_W350}


def start_emulator(protocol: int) -> tuple[subprocess.Popen, str]:
    """The CLI emulator in a child process; returns it and its port path."""
    code = "import sys; from conductor_drivers.dynamixel.emulator_cli import main; sys.exit(main(sys.argv[1:]))"
    args = ["--protocol", str(protocol), "--ids", "1-22", "--baud", str(BAUD), "--return-delay-us", "0"]
    proc = subprocess.Popen([sys.executable, "-c", code, *args], stdout=subprocess.PIPE, text=True)
    return proc, proc.stdout.readline().strip()


def ceiling(protocol: int) -> float:
    """Wire-time-limited cycles per second (10 bits per byte, no gaps)."""
    timing = BusTiming(BAUD)
    table = TABLES[protocol]
    goal, pos = table["goal_position"], table["present_position"]
    if protocol == 1:
        write = 6 + 2 + len(IDS) * (1 + goal.size)
        read = len(IDS) * (6 + 2 + 6 + pos.size)
    else:
        write = 10 + 4 + len(IDS) * (1 + goal.size)
        read = 10 + 4 + len(IDS) + len(IDS) * (11 + pos.size)
    return 1.0 / timing.wire_time(write + read)


def measure(cycle, seconds: float) -> tuple[float, float]:
    """(cycles per second, CPU seconds per cycle) of ``cycle()`` over ``seconds``."""
    for _ in range(20):
        cycle()
    n, wall0, cpu0 = 0, time.perf_counter(), time.process_time()
    while time.perf_counter() - wall0 < seconds:
        cycle()
        n += 1
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    return n / wall, cpu / n


def conductor_cycle(port_path: str, protocol: int):
    """A cycle on :class:`DynamixelBus`."""
    table = TABLES[protocol]
    goal, pos = table["goal_position"], table["present_position"]
    bus = DynamixelBus(Port(open_serial(port_path, BAUD)), protocol, BusTiming(BAUD, latency=0.02))
    goals = goal.encode_array(np.full(len(IDS), goal.default))

    def cycle():
        bus.sync_write(goal.address, goal.size, IDS, goals)
        bus.read_block(pos.address, pos.size, IDS)

    cycle.failures = [0]  # the bus raises instead: a failed transaction ends the benchmark

    return cycle, bus.port.serial.close


def sdk_cycle(port_path: str, protocol: int):
    """The same cycle on dynamixel-sdk (GroupSyncWrite, then READs or GroupSyncRead)."""
    import dynamixel_sdk as dxl

    table = TABLES[protocol]
    goal, pos = table["goal_position"], table["present_position"]
    port = dxl.PortHandler(port_path)
    assert port.openPort() and port.setBaudRate(BAUD)
    ph = dxl.PacketHandler(float(protocol))
    writer = dxl.GroupSyncWrite(port, ph, goal.address, goal.size)
    for i in IDS:
        writer.addParam(i, list(goal.encode(goal.default)))
    reader = None
    if protocol == 2:
        reader = dxl.GroupSyncRead(port, ph, pos.address, pos.size)
        for i in IDS:
            reader.addParam(i)

    failures = [0]

    def cycle():
        # The SDK gives up on a reply after its fixed 34 ms timeout; count those and go on.
        failures[0] += writer.txPacket() != dxl.COMM_SUCCESS
        if reader is not None:
            failures[0] += reader.txRxPacket() != dxl.COMM_SUCCESS
            return
        for i in IDS:
            failures[0] += ph.read2ByteTxRx(port, i, pos.address)[1] != dxl.COMM_SUCCESS

    cycle.failures = failures
    return cycle, port.closePort


def main(argv: list[str]) -> int:
    """Run the comparison and print one table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--protocol", type=int, nargs="+", default=[1, 2], choices=(1, 2))
    args = ap.parse_args(argv)
    fine_timer_slack()  # as the driver does in configure()
    print(f"{'protocol':>8} {'client':>13} {'rate Hz':>8} {'ceiling':>8} {'of ceiling':>10} {'CPU ms/cycle':>12}"
          f" {'failed':>6}")  # fmt: skip
    for protocol in args.protocol:
        proc, port = start_emulator(protocol)
        try:
            results = {}
            for name, make in (("conductor", conductor_cycle), ("dynamixel-sdk", sdk_cycle)):
                cycle, close = make(port, protocol)
                try:
                    results[name] = measure(cycle, args.seconds)
                finally:
                    close()
                rate, cpu = results[name]
                top = ceiling(protocol)
                print(f"{protocol:>8} {name:>13} {rate:8.1f} {top:8.1f} {rate / top:10.1%} {cpu * 1e3:12.3f}"
                      f" {cycle.failures[0]:6d}")  # fmt: skip
            ratio = results["dynamixel-sdk"][1] / results["conductor"][1]
            print(f"{'':>8} CPU per cycle, dynamixel-sdk / conductor: {ratio:.2f}x")
        finally:
            proc.terminate()
            proc.wait(timeout=10)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
