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
               timeout: float, hint: str | None = None) -> None:
    """Initialize every board and check each answers within ``timeout`` seconds (``hint``: what to check)."""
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
        boards = [bm for bm in maps if bm.board.name in names]
        described = [f"{bm.board.name} on bus {bm.board.bus}" for bm in boards]
        described += [f"{s.kind} board {s.sensor} on bus {s.bus}" for s in sensors if s.sensor in names]
        described += [f"power board on bus {table.power_bus}"] if "power" in names else []
        raise DriverError.device_missing(
            f"board{'s' if len(described) > 1 else ''} {', '.join(described)}",
            f"no answer to initialize within {timeout:.2f} s", ids=[bm.board.bno for bm in boards],
            joints=[j.joint for bm in boards for j, _ in bm.joints], hint=hint)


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
    link = poller.io.link
    deadline = link.now() + home_timeout
    waiting = list(todo)
    while waiting:
        link.sleep(POLL_INTERVAL)
        statuses = _statuses(poller, waiting, reply_timeout)
        for bm in list(waiting):
            states = [statuses[bm.board.name][j.channel].home_state for j, _ in bm.joints]
            failed = [j.joint for (j, _), s in zip(bm.joints, states) if s in HOME_FAILED]
            if failed:
                raise DriverError.bringup(f"board {bm.board.name} on bus {bm.board.bus}", "homing failed",
                                          ids=[bm.board.bno], joints=failed)
            if all(s == 6 for s in states):
                waiting.remove(bm)
        if waiting and link.now() > deadline:
            raise _late(waiting, f"homing did not finish within {home_timeout:.1f} s")
    return [bm.board.name for bm in todo + narrow]


def controllers_on(poller: Poller, maps: list[BoardMap], reply_timeout: float, timeout: float) -> None:
    """Turn every controller on and wait until each board reports RUN."""
    for bm in maps:
        poller.io.send(bm.board.bus, commands.controller_on(bm.board.bno), "bringup")
    link = poller.io.link
    deadline = link.now() + timeout
    waiting = list(maps)
    while waiting:
        statuses = _statuses(poller, waiting, reply_timeout)
        waiting = [bm for bm in waiting
                   if not all(statuses[bm.board.name][j.channel].controller_on for j, _ in bm.joints)]
        if waiting and link.now() > deadline:
            raise _late(waiting, f"controller did not switch on within {timeout:.2f} s")
        if waiting:
            link.sleep(POLL_INTERVAL)


def _late(boards: list[BoardMap], what: str) -> DriverError:
    """``bringup`` fault naming the boards still waited for."""
    return DriverError.bringup(f"board{'s' if len(boards) > 1 else ''} "
                               + ", ".join(f"{bm.board.name} on bus {bm.board.bus}" for bm in boards), what,
                               ids=[bm.board.bno for bm in boards],
                               joints=[j.joint for bm in boards for j, _ in bm.joints])
