"""Board bring-up: initialize → home → controller on, each step with a timeout.

- :func:`initialize`: every motor board, the driver's sensor boards and the
  power board must answer ``initialize`` with their board info.
- :func:`home`: boards whose channels do not report HME = 6 get the homing
  command; their status is polled until every channel is homed, one fails
  (HME 0xD–0xF) or the timeout passes. 3- and 5-channel boards do not report a
  homing state: they get the command once and are not waited for.
- :func:`controllers_on`: every board gets "controller on"; the status must
  show RUN on every used channel before the timeout.
"""

from __future__ import annotations

import time

from conductor.errors import DriverError
from conductor_drivers.hubo_can import commands
from conductor_drivers.hubo_can.bus_io import BusIO
from conductor_drivers.hubo_can.poll import Poller
from conductor_drivers.hubo_can.state_map import BoardMap
from conductor_drivers.hubo_can.status import HOME_FAILED
from conductor_platforms.hubo_can_boards import HuboCanTable, SensorBoard

#: Pause between status polls while waiting for a board [s].
POLL_INTERVAL = 0.01


def initialize(io: BusIO, table: HuboCanTable, maps: list[BoardMap], sensors: list[SensorBoard],
               timeout: float) -> None:
    """Initialize every board and check each answers within ``timeout`` seconds."""
    expected = set()
    for bm in maps:
        io.send(bm.board.bus, commands.initialize(bm.board.bno), "bringup")
        expected.add(("info", bm.board.name, 0))
    for s in sensors:
        io.send(s.bus, commands.initialize(s.bno), "bringup")
        expected.add(("info", s.sensor, 0))
    if table.power_board is not None:
        io.send(table.power_bus, commands.initialize(table.power_board), "bringup")
        expected.add(("info", "power", 0))
    result = io.collect(expected, timeout, "bringup")
    if result.missing:
        names = {m[1] for m in result.missing}
        described = [f"{bm.board.name} (bus {bm.board.bus}, joints {bm.joint_names})" for bm in maps
                     if bm.board.name in names]
        described += [f"{s.kind} board {s.sensor} (bus {s.bus})" for s in sensors if s.sensor in names]
        described += ["power board (bus 1)"] if "power" in names else []
        raise DriverError(f"hubo_can: no answer to initialize within {timeout:.2f} s from {', '.join(described)}")


def _statuses(poller: Poller, boards: list[BoardMap], timeout: float) -> dict[str, list]:
    poller.exchange(timeout=timeout, encoders=[], status=boards)
    return {bm.board.name: poller.readings.status[bm.board.name] for bm in boards}


def home(poller: Poller, maps: list[BoardMap], reply_timeout: float, home_timeout: float) -> list[str]:
    """Home the boards that are not homed; returns their names."""
    statuses = _statuses(poller, maps, reply_timeout)
    wide = [bm for bm in maps if bm.board.kind == "2ch"]
    todo = [bm for bm in wide if not all(statuses[bm.board.name][j.channel].homed for j, _ in bm.joints)]
    narrow = [bm for bm in maps if bm.board.kind != "2ch"]
    for bm in todo + narrow:
        poller.io.send(bm.board.bus, commands.home(bm.board.bno), "bringup")
    deadline = time.monotonic() + home_timeout
    waiting = list(todo)
    while waiting:
        time.sleep(POLL_INTERVAL)
        statuses = _statuses(poller, waiting, reply_timeout)
        for bm in list(waiting):
            states = [statuses[bm.board.name][j.channel].home_state for j, _ in bm.joints]
            failed = [j.joint for (j, _), s in zip(bm.joints, states) if s in HOME_FAILED]
            if failed:
                raise DriverError(f"hubo_can: homing failed on {bm.board.name} (bus {bm.board.bus}): joints {failed}")
            if all(s == 6 for s in states):
                waiting.remove(bm)
        if waiting and time.monotonic() > deadline:
            raise DriverError(f"hubo_can: homing did not finish within {home_timeout:.1f} s on "
                              + ", ".join(f"{bm.board.name} (joints {bm.joint_names})" for bm in waiting))
    return [bm.board.name for bm in todo + narrow]


def controllers_on(poller: Poller, maps: list[BoardMap], reply_timeout: float, timeout: float) -> None:
    """Turn every controller on and wait until each board reports RUN."""
    for bm in maps:
        poller.io.send(bm.board.bus, commands.controller_on(bm.board.bno), "bringup")
    deadline = time.monotonic() + timeout
    waiting = list(maps)
    while waiting:
        statuses = _statuses(poller, waiting, reply_timeout)
        waiting = [bm for bm in waiting
                   if not all(statuses[bm.board.name][j.channel].controller_on for j, _ in bm.joints)]
        if waiting and time.monotonic() > deadline:
            raise DriverError(f"hubo_can: controller did not switch on within {timeout:.2f} s on "
                              + ", ".join(f"{bm.board.name} (joints {bm.joint_names})" for bm in waiting))
        if waiting:
            time.sleep(POLL_INTERVAL)
