"""After a stall longer than the reply timeout, the bus must not answer requests with stale replies.

The protocol has no sequence numbers: a reply that arrives after its request timed
out looks like the answer to the next request. The bus drains the line before a
retry; without that it stays one request behind for the rest of the run. The
stall is modeled on the fake clock (the backend takes 30 ms of it on one
measurement), so the test is deterministic and takes no wall time.
"""

from __future__ import annotations

import numpy as np

from conductor_drivers.dynamixel.emulator.backend import ServoJoints, ServoMap
from conductor_drivers.dynamixel.models import XM430_W350
from conductor_drivers.emulation.backend import FirstOrderJoints
from conductor_drivers.emulation.clock import FakeClock

IDS = list(range(1, 23))


class CountingJoints(FirstOrderJoints):
    """Every joint reads ``0.01 rad × (joint_state calls mod 200)``; call 50 stalls 30 ms of the clock."""

    def __init__(self, clock: FakeClock):
        super().__init__(np.zeros(len(IDS)))
        self.clock = clock
        self.calls = 0

    def joint_state(self):
        self.calls += 1
        if self.calls == 50:
            self.clock.sleep(0.03)  # longer than the 10 ms reply allowance below
        q = np.full(len(IDS), 0.01 * (self.calls % 200))
        return q, np.zeros(len(IDS)), np.zeros(len(IDS))


def test_replies_stay_in_step_after_a_stall(chain_bus):
    clock = FakeClock()
    joints = CountingJoints(clock)
    bus = chain_bus(protocol=2, ids=tuple(IDS), latency=0.01, clock=clock,
                    backend=ServoJoints(joints, ServoMap.bare(IDS)))
    present = XM430_W350["present_position"]
    lags = []
    for _ in range(120):
        block = bus.read_block(present.address, present.size, IDS)
        value = present.to_si(present.decode_array(block)[0])
        lags.append(round((joints.calls % 200) - value / 0.01))  # measurements the client has not seen
    assert bus.stats.retries >= 1, "the stall should have forced a retry"
    assert max(lags[-20:]) == 0, f"the bus answers with stale replies: lags {lags[-20:]}"
