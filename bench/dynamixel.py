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

Every client, the C floor included, takes its turn in slices of a few cycles,
so a load change on a shared machine hits all of them alike, and each runs the
same number of cycles. Printed per protocol and client: the achieved rate
(cycles / their total time) and its share of the ceiling, the share at the
median cycle time (the rate without the scheduling outliers), the client's CPU
time per cycle (``time.process_time``; not for the C floor, another process),
transactions that timed out (Conductor retried them, the SDK gave up after its
fixed 34 ms), and the ratios Conductor / C floor (on the C chain: the same chain,
so only the client differs; and on Conductor's own emulator), Conductor / SDK
and the CPU ratio SDK / Conductor, with the load average. A cycle shorter than
its wire time can only be a reply to an earlier request; such cycles are
counted and reported, since they void the figures.

Last, what a real Mini-Hubo can expect through a USB-serial adapter
(``drivers/dynamixel/emulator/adapter.py``): the driver's own tick (every servo
read, the sensor nodes' BULK_READ, the goals' SYNC_WRITE) on the in-memory
chain behind the FTDI model, on the fake clock (no host CPU time: an upper bound).

    python bench/dynamixel.py [--seconds 3] [--protocol 1 2]

(``cc`` is Debian's gcc here; the C rows are left out without one.)
"""

from __future__ import annotations

import argparse
import dataclasses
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


class CFloor:
    """The C program's own client and chain (``turns`` mode): runs cycles when asked, reports their times."""

    failed = staticmethod(lambda: 0)

    def __init__(self, binary: str):
        self.proc = subprocess.Popen([binary, "0", *c_sizes(), "turns"], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True)

    def run(self, cycles: int) -> tuple[list[float], float | None]:
        """``cycles`` cycle times [s]; no CPU figure (another process)."""
        self.proc.stdin.write(f"{cycles}\n")
        self.proc.stdin.flush()
        return [float(x) * 1e-6 for x in self.proc.stdout.readline().split()], None

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(timeout=10)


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


class PythonClient:
    """A client cycle of this process, timed per cycle."""

    def __init__(self, cycle):
        self.cycle = cycle
        self.failed = cycle.failed

    def run(self, cycles: int) -> tuple[list[float], float]:
        """``cycles`` cycle times [s] and the CPU seconds they took."""
        times, cpu0 = [], time.process_time()
        for _ in range(cycles):
            t0 = time.perf_counter()
            self.cycle()
            times.append(time.perf_counter() - t0)
        return times, time.process_time() - cpu0


def measure(clients: dict, seconds: float) -> dict[str, tuple[np.ndarray, float | None]]:
    """Per client: the cycle times [s] and CPU seconds per cycle, taking turns until the slowest ran ``seconds``.

    Every client runs the same number of cycles.
    """
    times = {name: [] for name in clients}
    cpu: dict[str, float | None] = dict.fromkeys(clients, 0.0)
    for client in clients.values():
        client.run(SLICE)
    while min(sum(t) for t in times.values()) < seconds:
        for name, client in clients.items():
            slice_times, slice_cpu = client.run(SLICE)
            times[name] += slice_times
            cpu[name] = None if slice_cpu is None else cpu[name] + slice_cpu
    return {name: (np.array(t), None if cpu[name] is None else cpu[name] / len(t)) for name, t in times.items()}


def run_protocol(protocol: int, seconds: float, chain: str | None) -> dict[tuple[str, str], tuple]:
    """Per (emulator, client): cycle times, CPU per cycle and failures, all clients taking turns."""
    runs = [("python", name) for name in CLIENTS]
    if protocol == 1 and chain is not None:
        runs += [("C chain", "conductor"), ("C chain", "pty floor"), ("C chain", "C floor")]
    emulators, clients, closers = [], {}, []
    try:
        for kind, name in runs:
            if name == "C floor":
                clients[kind, name] = CFloor(chain)
                closers.append(clients[kind, name].close)
                continue
            emulators.append(start_emulator(protocol) if kind == "python" else start_c_chain(chain))
            cycle, close = CLIENTS[name](emulators[-1][1], protocol)
            clients[kind, name] = PythonClient(cycle)
            closers.append(close)
        results = measure(clients, seconds)
    finally:
        for close in closers:
            close()
        for proc, _ in emulators:
            proc.terminate()
            proc.wait(timeout=10)
    return {key: (times, cpu, clients[key].failed()) for key, (times, cpu) in results.items()}


def adapter_rates() -> None:
    """The driver's own tick through the USB-serial adapter model, on the fake clock (no host CPU time)."""
    sys.path.append(str(Path(__file__).resolve().parents[1] / "tests"))
    from dynamixel_fixtures import tick_time

    from conductor_drivers.dynamixel.emulator.adapter import ftdi

    settings = [("no adapter (the wire alone)", None), ("FT232R, latency timer 16 ms (FTDI default)", ftdi(16)),
                ("FT232R, 1 ms", ftdi(1)), ("FT232R, 1 ms, write in the reply's frame", ftdi(1, same_frame=True)),
                ("FT232H (high speed), 16 ms", ftdi(16, True)), ("FT232H, 1 ms", ftdi(1, True))]
    print("\nMini-Hubo's tick through a USB-serial adapter (model, fake clock, driver's transactions):")
    print(f"  {'adapter':45} {'RX-28, 1.0':>16} {'XM430, 2.0':>16}")
    for label, adapter in settings:
        cells = []
        for variant in ("rx28", "xm430"):
            elapsed = tick_time(variant, adapter and dataclasses.replace(adapter))
            cells.append(f"{1 / elapsed:6.1f} Hz {elapsed * 1e3:5.1f} ms")
        print(f"  {label:45} {cells[0]:>16} {cells[1]:>16}")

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
            rates = {}
            for (kind, name), (times, cpu, failed) in results.items():
                rate, median = len(times) / times.sum(), 1.0 / np.median(times)
                rates[kind, name] = rate, median
                cpu_text = "–" if cpu is None else f"{cpu * 1e3:.3f}"
                print(f"{protocol:>8} {kind:>8} {name:>13} {rate:8.1f} {top:8.1f} {rate / top:10.1%}"
                      f" {median / top:9.1%} {cpu_text:>12} {failed:6d}")
                impossible = int(np.count_nonzero(times < 1.0 / top))
                if impossible:  # replies answering an earlier request: the figures above are void
                    print(f"{'':>8} {name}: {impossible} cycles shorter than their wire time (stale replies)")
            ratios = [("conductor / dynamixel-sdk", ("python", "conductor"), ("python", "dynamixel-sdk"))]
            if ("C chain", "C floor") in rates:
                floor = ("C chain", "C floor")
                ratios += [("conductor / C floor, both on the C chain", ("C chain", "conductor"), floor),
                           ("conductor on its emulator / C floor", ("python", "conductor"), floor)]
            for label, a, b in ratios:
                print(f"{'':>8} {label}: {rates[a][0] / rates[b][0]:.2f} (rate), {rates[a][1] / rates[b][1]:.2f} "
                      f"(at median), load {os.getloadavg()[0]:.2f}")
            cpu_ratio = results["python", "dynamixel-sdk"][1] / results["python", "conductor"][1]
            print(f"{'':>8} CPU per cycle, dynamixel-sdk / conductor: {cpu_ratio:.1f}x")
    adapter_rates()
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
