"""Loop clocks: the wall clock paces ticks and re-phases after a stall instead of bursting."""

import time

from conductor.timing import LockstepClock, WallClock


def test_wall_clock_paces_ticks():
    clock = WallClock(0.01)
    start = time.perf_counter()
    lateness = [clock.wait(k) for k in range(1, 11)]
    assert time.perf_counter() - start >= 0.1 - 1e-4
    assert clock.rephased == 0 and min(lateness) >= 0.0


def test_wall_clock_rephases_after_a_stall():
    clock = WallClock(0.01)
    clock.wait(1)
    time.sleep(0.05)  # a stall of five periods
    assert clock.wait(2) > 0.03
    assert clock.rephased == 1
    t0 = time.perf_counter()
    clock.wait(3)  # due one period after the late tick, not immediately
    assert time.perf_counter() - t0 > 0.005


def test_lockstep_never_waits():
    clock = LockstepClock(1.0)
    t0 = time.perf_counter()
    assert all(clock.wait(k) == 0.0 for k in range(1000))
    assert time.perf_counter() - t0 < 0.5
