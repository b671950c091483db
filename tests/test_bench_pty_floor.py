"""``bench/pty_floor.c``, the C chain of ``bench/dynamixel.py``, speaks protocol 1.0 and models wire time.

Its rows in ``docs/performance.md`` mean something only if the bus gets valid
replies from it, each no sooner than the wire allows.
"""

from __future__ import annotations

import importlib.util
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from conductor_drivers.dynamixel.bus import DynamixelBus
from conductor_drivers.dynamixel.link import SerialLink, open_serial
from conductor_drivers.dynamixel.models import RX28
from conductor_drivers.dynamixel.timing import BusTiming

BENCH = Path(__file__).resolve().parents[1] / "bench" / "dynamixel.py"

pytestmark = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None,
                                reason="no C compiler to build bench/pty_floor.c")


def load_bench():
    spec = importlib.util.spec_from_file_location("bench_dynamixel", BENCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_c_chain_answers_reads_no_sooner_than_the_wire(tmp_path):
    bench = load_bench()
    binary = bench.build_c_chain(str(tmp_path))
    assert binary is not None, "pty_floor.c did not compile"
    proc, port = bench.start_c_chain(binary)
    try:
        bus = DynamixelBus(SerialLink(open_serial(port, bench.BAUD)), 1, BusTiming(bench.BAUD, latency=0.05))
        goal, pos = RX28["goal_position"], RX28["present_position"]
        cycles, start = 20, time.perf_counter()
        for _ in range(cycles):
            bus.sync_write(goal.address, goal.size, bench.IDS, goal.encode_array(np.full(len(bench.IDS), 512)))
            block = bus.read_block(pos.address, pos.size, bench.IDS)
        elapsed = (time.perf_counter() - start) / cycles
        bus.link.close()
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    assert block.shape == (len(bench.IDS), pos.size) and not block.any()  # the chain's zero data, every servo
    assert bus.stats.corrupt == 0 and bus.stats.timeouts == 0
    assert elapsed >= 1.0 / bench.ceiling(1), f"a cycle took {elapsed * 1e3:.2f} ms, under its wire time"
