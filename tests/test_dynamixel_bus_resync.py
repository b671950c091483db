"""After a stall longer than the reply timeout, the bus must not answer requests with stale replies.

The protocol has no sequence numbers: a reply that arrives after its request timed
out looks like the answer to the next request. The bus drains the line before a
retry; without that it stays one request behind for the rest of the run.
"""

from __future__ import annotations

import time

import numpy as np

from conductor_drivers.dynamixel.bus import DynamixelBus
from conductor_drivers.dynamixel.emulator import DynamixelEmulator, EmulatorConfig
from conductor_drivers.dynamixel.models import XM430_W350
from conductor_drivers.dynamixel.port import Port, open_serial
from conductor_drivers.dynamixel.timing import BusTiming

IDS = list(range(1, 23))


class CountingBackend:
    """Every servo reads ``0.01 rad × (measure calls mod 200)``; call 50 stalls 30 ms."""

    def __init__(self):
        self.calls = 0

    def command(self, servos, now, tick):
        pass

    def measure(self, servos, ids, now):
        self.calls += 1
        if self.calls == 50:
            time.sleep(0.03)  # longer than the 10 ms reply allowance below
        for i in ids:
            servos[i].position = 0.01 * (self.calls % 200)

    def sensor(self, node_id, kind, now):
        return np.zeros(6)

    def close(self):
        pass


def test_replies_stay_in_step_after_a_stall():
    present = XM430_W350["present_position"]
    backend = CountingBackend()
    with DynamixelEmulator(EmulatorConfig(protocol=2, ids=tuple(IDS)), backend=backend) as emu:
        bus = DynamixelBus(Port(open_serial(emu.port, 1e6)), 2, BusTiming(1e6, latency=0.01))
        try:
            lags = []
            for _ in range(120):
                block = bus.read_block(present.address, present.size, IDS)
                value = present.to_si(present.decode_array(block)[0])
                lags.append(round((backend.calls % 200) - value / 0.01))  # measures the client has not seen
        finally:
            bus.port.serial.close()
    assert bus.stats.retries >= 1, "the stall should have forced a retry"
    assert max(lags[-20:]) == 0, f"the bus answers with stale replies: lags {lags[-20:]}"
