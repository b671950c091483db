"""The configs' poll schedule: status faults within 10 cycles on every board, every cycle within the bus budget.

Runs the ``hubo_can`` driver with the options of ``configs/<robot>_can.yaml`` on
the in-memory bus pair (deterministic). For every motor board of both robots a
status fault (JAM, BIG, or the board switching its controller off) is injected
right after the board's status was read, the worst phase of the round robin;
the driver must raise naming that board within 10 cycles (50 ms at 200 Hz). The bus
meters of the same runs give each cycle's worst-case-stuffing load, which must
stay within 60 % on both buses in every cycle, currents included.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from hubo_can_fixtures import driven

from conductor.errors import DriverError
from conductor_drivers.hubo_can import commands
from conductor_drivers.hubo_can.emulator.faults import parse_fault

ROOT = Path(__file__).resolve().parents[1]
DETECT_WITHIN = 10  # cycles


def config_options(robot: str) -> dict:
    options = yaml.safe_load((ROOT / "configs" / f"{robot}_can.yaml").read_text())["driver"]["options"]
    return {k: v for k, v in options.items() if k not in ("interface", "channels")}


def cycles_to_detect(driver, state, limit: int) -> tuple[int | None, DriverError | None]:
    for cycle in range(1, limit + 1):
        driver.write(state)
        try:
            driver.read(state)
        except DriverError as exc:
            return cycle, exc
    return None, None


@pytest.mark.parametrize("robot", ["drc_hubo", "hubo2"])
def test_status_faults_show_within_ten_cycles_on_every_board_within_the_bus_budget(robot):
    worst = {}
    with driven(robot, memory=True, **config_options(robot)) as (driver, state, fake):
        driver.io.reset_counts()
        polled = record_polls(driver)
        for k, bm in enumerate(driver.maps):
            board = bm.board
            while not polled or bm not in polled[-1].status:  # the worst phase: its status was just read
                driver.write(state)
                driver.read(state)
            if k % 3 == 2:  # the board switches its controller off by itself
                fake.link.send(board.bus, _message(commands.controller_off(board.bno)))
            else:
                flag, channel = ("jam", bm.joints[0][0].channel) if k % 3 == 0 else ("big", bm.joints[-1][0].channel)
                fake.inject(parse_fault(f"status:{board.name}:{channel}:{flag}"))
            cycle, error = cycles_to_detect(driver, state, 3 * DETECT_WITHIN)
            assert error is not None, f"{board.name}: status fault not detected"
            assert (error.kind, error.device) == ("status", f"board {board.name} on bus {board.bus}"), error.fault
            worst[board.name] = cycle
            fake.boards.clear_faults()
            if k % 3 == 2:
                fake.link.send(board.bus, _message(commands.controller_on(board.bno)))
        assert max(worst.values()) <= DETECT_WITHIN, worst
        buses = driver.metrics()["buses"]
        currents = {bm.board.name for polls in polled for bm in polls.currents}
        boards = {bm.board.name for bm in driver.maps}
    print(robot, "cycles to detect a status fault injected right after its board's status was read:", worst)
    for bus in buses:
        print(robot, f"busiest cycle {bus['peak_cycle_load_worst_case_stuffing']:.1%} worst case, "
                     f"mean {bus['load_worst_case_stuffing']:.1%} ({bus['cycles']} cycles)")
        assert bus["peak_cycle_load_worst_case_stuffing"] <= 0.60, bus
    assert currents == boards  # every board's currents were read, within the budget


def record_polls(driver) -> list:
    """The schedule's polls of every cycle from now on (the last is the latest read's)."""
    seen, plan = [], driver.schedule.polls

    def polls(cycle):
        seen.append(plan(cycle))
        return seen[-1]

    driver.schedule.polls = polls
    return seen


def _message(frame):
    import can

    return can.Message(arbitration_id=frame.can_id, data=frame.data, is_extended_id=False)
