"""Dynamixel bus throughput: Conductor's bus against ROBOTIS dynamixel-sdk on the same emulated chain.

One cycle = the goal positions of 22 servos written (one SYNC_WRITE) and their
present positions read (protocol 1.0: 22 READs; 2.0: one SYNC_READ), the
transactions of a control tick. Each client has its own emulator, a child
process (as a USB adapter is outside ours) modeling wire time at 1 Mbps with
return delay 0, so the wire-time ceiling is the best any client can do.

Three clients per protocol:

- ``conductor``: :class:`~conductor_drivers.dynamixel.bus.DynamixelBus`;
- ``dynamixel-sdk``: ROBOTIS's SDK doing the same transactions (the peer);
- ``pty floor``: frames encoded once, then only ``os.write``, ``select`` and
  ``os.read`` of the reply bytes, nothing checked — what the pty, the
  emulator and the scheduler leave for any Python client on this machine.

Under protocol 1.0 the same clients also run against ``pty_floor.c``'s chain
(compiled with ``cc`` when one is installed): a C process on a pty that
models the same wire time and busy-waits it, answering every READ with a valid
status frame. It separates the client's share of the gap from the Python
emulator's; the C program's own client (``C floor``) is what the pty and the
scheduler leave when neither side runs Python.

The clients take turns in slices of a few cycles, so a load change on a
shared machine hits all of them alike. Printed per protocol and client: the
achieved rate (cycles / wall time) and its share of the ceiling, the share
at the median cycle time (the rate without the scheduling outliers), the
client's CPU time per cycle (``time.process_time``), transactions that timed
out (Conductor retried them, the SDK gave up after its fixed 34 ms), and the
CPU ratio SDK / Conductor; the load average before and after. A cycle shorter
than its wire time can only be a reply to an earlier request; such cycles are
counted and reported, since they void the figures.

    python bench/dynamixel.py [--seconds 3] [--protocol 1 2]

(The C floor runs on its own after the turns of the others; ``cc`` is
Debian's gcc here, and the rows are left out without one.)
"""

from __future__ import annotations

import argparse
import os
import select
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from conductor_drivers.dynamixel.bus import DynamixelBus
from conductor_drivers.dynamixel.link import SerialLink, open_serial
from conductor_drivers.dynamixel.models import RX28, XM430_W350
from conductor_drivers.dynamixel.packets import BROADCAST_ID, Instruction
from conductor_drivers.dynamixel.protocol import codec_for
from conductor_drivers.dynamixel.timing import BusTiming, fine_timer_slack

IDS = list(range(1, 23))
BAUD = 1_000_000
TABLES = {1: RX28, 2: XM430_W350}
SLICE = 20  # cycles a client runs before the next takes its turn


def start_emulator(protocol: int) -> tuple[subprocess.Popen, str]:
    """The CLI emulator in a child process; returns it and its port path."""
    code = "import sys; from conductor_drivers.dynamixel.emulator.cli import main; sys.exit(main(sys.argv[1:]))"
    args = ["--protocol", str(protocol), "--ids", "1-22", "--baud", str(BAUD), "--return-delay-us", "0"]
    proc = subprocess.Popen([sys.executable, "-c", code, *args], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                            text=True)
    return proc, proc.stdout.readline().strip()


def build_c_chain(workdir: str) -> str | None:
    """Compile ``pty_floor.c`` into ``workdir``; its path, or None without a C compiler."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        return None
    binary = os.path.join(workdir, "pty_floor")
    source = Path(__file__).with_name("pty_floor.c")
    done = subprocess.run([cc, "-O2", "-o", binary, str(source), "-lutil"], capture_output=True, text=True)
    return binary if done.returncode == 0 else None


def c_sizes() -> list[str]:
    """``pty_floor`` arguments of the protocol 1.0 cycle: servos, goal bytes, position bytes."""
    return [str(len(IDS)), str(RX28["goal_position"].size), str(RX28["present_position"].size)]


def start_c_chain(binary: str) -> tuple[subprocess.Popen, str]:
    """The C chain serving a pty in a child process; returns it and its port path."""
    proc = subprocess.Popen([binary, "1", *c_sizes(), "serve"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                            text=True)
    return proc, proc.stdout.readline().strip()


def c_floor(binary: str, seconds: float) -> tuple[float, float]:
    """Median and mean cycle time [s] of the C program's own client and chain."""
    cycles = max(int(seconds * ceiling(1)), 100)  # `seconds` or more
    out = subprocess.run([binary, str(cycles), *c_sizes(), "block"], capture_output=True, text=True, check=True)
    median, mean = (float(x) * 1e-6 for x in out.stdout.split())
    return median, mean


def frames(protocol: int) -> tuple[bytes, bytes, int]:
    """(SYNC_WRITE of the default goals, one position read, its reply bytes); the read is for servo 1 under 1.0."""
    codec, table = codec_for(protocol), TABLES[protocol]
    goal, pos = table["goal_position"], table["present_position"]
    rows = [bytes((i,)) + goal.encode(goal.default) for i in IDS]
    if protocol == 1:
        write = codec.encode(BROADCAST_ID, Instruction.SYNC_WRITE, bytes((goal.address, goal.size)) + b"".join(rows))
        read = codec.encode(1, Instruction.READ, bytes((pos.address, pos.size)))
        return write, read, codec.status_overhead + pos.size
    head = goal.address.to_bytes(2, "little") + goal.size.to_bytes(2, "little")
    write = codec.encode(BROADCAST_ID, Instruction.SYNC_WRITE, head + b"".join(rows))
    head = pos.address.to_bytes(2, "little") + pos.size.to_bytes(2, "little")
    read = codec.encode(BROADCAST_ID, Instruction.SYNC_READ, head + bytes(IDS))
    return write, read, len(IDS) * (codec.status_overhead + pos.size)


def ceiling(protocol: int) -> float:
    """Wire-time-limited cycles per second (10 bits per byte, no gaps)."""
    write, read, reply = frames(protocol)
    reads = len(IDS) if protocol == 1 else 1
    return 1.0 / BusTiming(BAUD).wire_time(len(write) + reads * (len(read) + reply))


def conductor_client(port_path: str, protocol: int):
    """A cycle on :class:`DynamixelBus`."""
    table = TABLES[protocol]
    goal, pos = table["goal_position"], table["present_position"]
    bus = DynamixelBus(SerialLink(open_serial(port_path, BAUD)), protocol, BusTiming(BAUD, latency=0.02))
    goals = goal.encode_array(np.full(len(IDS), goal.default))

    def cycle():
        bus.sync_write(goal.address, goal.size, IDS, goals)
        bus.read_block(pos.address, pos.size, IDS)

    cycle.failed = lambda: bus.stats.timeouts  # retried by the bus; one that fails for good ends the benchmark
    return cycle, bus.link.close


def sdk_client(port_path: str, protocol: int):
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
    read = ph.read2ByteTxRx if pos.size == 2 else ph.read4ByteTxRx
    failures = [0]

    def cycle():
        # The SDK gives up on a reply after its fixed 34 ms timeout; count those and go on.
        failures[0] += writer.txPacket() != dxl.COMM_SUCCESS
        if reader is not None:
            failures[0] += reader.txRxPacket() != dxl.COMM_SUCCESS
            return
        for i in IDS:
            failures[0] += read(port, i, pos.address)[1] != dxl.COMM_SUCCESS

    cycle.failed = lambda: failures[0]
    return cycle, port.closePort


def floor_client(port_path: str, protocol: int):
    """The cycle's bytes through the pty with nothing else: frames made once, replies counted, not parsed."""
    ser = open_serial(port_path, BAUD)
    fd = ser.fd
    write, read, reply = frames(protocol)
    codec, pos = codec_for(protocol), TABLES[protocol]["present_position"]
    if protocol == 1:
        reads = [codec.encode(i, Instruction.READ, bytes((pos.address, pos.size))) for i in IDS]
    else:
        reads = [read]

    def cycle():
        os.write(fd, write)
        for frame in reads:
            os.write(fd, frame)
            got = 0
            while got < reply:
                if not select.select([fd], [], [], 0.5)[0]:
                    raise TimeoutError(f"pty floor on {port_path}: no reply within 0.5 s")
                got += len(os.read(fd, reply - got))

    cycle.failed = lambda: 0  # a missing reply raises
    return cycle, ser.close


CLIENTS = {"conductor": conductor_client, "dynamixel-sdk": sdk_client, "pty floor": floor_client}


def measure(cycles: dict, seconds: float) -> dict[str, tuple[np.ndarray, float]]:
    """Per client: the cycle times [s] and CPU seconds per cycle, clients taking turns until each ran ``seconds``."""
    times = {name: [] for name in cycles}
    cpu = dict.fromkeys(cycles, 0.0)
    for cycle in cycles.values():
        for _ in range(SLICE):
            cycle()
    while min(sum(t) for t in times.values()) < seconds:
        for name, cycle in cycles.items():
            cpu0 = time.process_time()
            for _ in range(SLICE):
                t0 = time.perf_counter()
                cycle()
                times[name].append(time.perf_counter() - t0)
            cpu[name] += time.process_time() - cpu0
    return {name: (np.array(t), cpu[name] / len(t)) for name, t in times.items()}


def run_protocol(protocol: int, seconds: float, chain: str | None) -> dict[tuple[str, str], tuple]:
    """Per (emulator, client): cycle times, CPU per cycle and failures, all clients taking turns."""
    runs = [("python", name) for name in CLIENTS]
    if protocol == 1 and chain is not None:
        runs += [("C chain", "conductor"), ("C chain", "pty floor")]
    emulators, cycles, closers = [], {}, []
    try:
        for kind, name in runs:
            emulators.append(start_emulator(protocol) if kind == "python" else start_c_chain(chain))
            cycles[kind, name], close = CLIENTS[name](emulators[-1][1], protocol)
            closers.append(close)
        results = measure(cycles, seconds)
    finally:
        for close in closers:
            close()
        for proc, _ in emulators:
            proc.terminate()
            proc.wait(timeout=10)
    return {key: (times, cpu, cycles[key].failed()) for key, (times, cpu) in results.items()}


def main(argv: list[str]) -> int:
    """Run the comparison and print one table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="wall time per client and protocol")
    ap.add_argument("--protocol", type=int, nargs="+", default=[1, 2], choices=(1, 2))
    args = ap.parse_args(argv)
    fine_timer_slack()  # as the driver does in configure()
    print(f"{time.strftime('%Y-%m-%d %H:%M')}, load average {os.getloadavg()[0]:.2f} "
          f"on {os.cpu_count()} CPUs")
    print(f"{'protocol':>8} {'emulator':>8} {'client':>13} {'rate Hz':>8} {'ceiling':>8} {'of ceiling':>10}"
          f" {'at median':>9} {'CPU ms/cycle':>12} {'failed':>6}")
    with tempfile.TemporaryDirectory() as workdir:
        chain = build_c_chain(workdir)
        if chain is None:
            print("no C compiler: the C chain rows are left out")
        for protocol in args.protocol:
            results = run_protocol(protocol, args.seconds, chain)
            top = ceiling(protocol)
            for (kind, name), (times, cpu, failed) in results.items():
                rate = len(times) / times.sum()
                median = 1.0 / np.median(times)
                print(f"{protocol:>8} {kind:>8} {name:>13} {rate:8.1f} {top:8.1f} {rate / top:10.1%}"
                      f" {median / top:9.1%} {cpu * 1e3:12.3f} {failed:6d}")
                impossible = int(np.count_nonzero(times < 1.0 / top))
                if impossible:  # replies answering an earlier request: the figures above are void
                    print(f"{'':>8} {name}: {impossible} cycles shorter than their wire time (stale replies)")
            if protocol == 1 and chain is not None:
                median, mean = c_floor(chain, args.seconds)
                print(f"{protocol:>8} {'C chain':>8} {'C floor':>13} {1.0 / mean:8.1f} {top:8.1f}"
                      f" {1.0 / mean / top:10.1%} {1.0 / median / top:9.1%}")
            ratio = results["python", "dynamixel-sdk"][1] / results["python", "conductor"][1]
            print(f"{'':>8} CPU per cycle, dynamixel-sdk / conductor: {ratio:.1f}x")
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
