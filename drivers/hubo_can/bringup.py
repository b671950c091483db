"""Board bring-up: initialize → check → home → controller on, each step with a timeout.

What each board kind must answer (a board that sends something else is not
refused for it; the run's summary lists every warning under
``driver_metrics.bringup_warnings``):

- motor board (JMC, EJMC): its encoder reply(ies) and status reply are
  required; a missing board-info reply to ``initialize`` and a missing current
  reply are tolerated (its currents are then never polled and its
  ``joint.*.tau`` stays NaN);
- F/T and IMU board: its sensor reply is required, the board-info reply tolerated;
- power board: nothing is required (the driver does not read it), the
  board-info reply tolerated.

hubo-ach sent ``initialize`` to every board and went on whatever came back,
so a board's info reply proves little; the data the driver reads every cycle
proves the board is there.

- :func:`initialize`: every motor board, the driver's sensor boards and the
  power board get ``initialize``; the boards that do not answer with their
  board info are returned as warnings.
- :func:`check_present`: one read of every board's encoders and status and of
  every sensor board; a board that answers none of it is ``device_missing``.
- :func:`probe_currents`: the boards that do not answer a current request.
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
               timeout: float) -> list[str]:
    """Initialize every board; a warning per board whose board info did not come within ``timeout`` [s]."""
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
    names = {m[1] for m in result.missing}
    described = [f"board {bm.board.name} on bus {bm.board.bus}" for bm in maps if bm.board.name in names]
    described += [f"{s.kind} board {s.sensor} on bus {s.bus}" for s in sensors if s.sensor in names]
    described += [f"power board on bus {table.power_bus}"] if "power" in names else []
    return [f"{what}: no board-info reply to initialize within {timeout:.2f} s (tolerated; its data replies are "
            "checked instead)" for what in described]


def check_present(poller: Poller, maps: list[BoardMap], ft: list[SensorBoard], imu: list[SensorBoard],
                  timeout: float, hint: str | None = None) -> None:
    """Read every board's encoders and status and every sensor board once; ``device_missing`` naming the silent."""
    try:
        poller.exchange(timeout=timeout, ft=ft, imu=imu, status=maps)
    except DriverError as exc:
        if exc.kind != "no_reply":
            raise
        raise DriverError.device_missing(exc.device, exc.what, ids=exc.ids, joints=exc.joints, hint=hint) from exc


def probe_currents(poller: Poller, maps: list[BoardMap], timeout: float) -> tuple[list[BoardMap], list[str]]:
    """Ask every board for its currents once: (the boards that did not answer, a warning for each)."""
    silent = poller.exchange_optional(timeout=timeout, currents=maps)
    missing = [bm for bm in maps if bm.board.name in silent]
    return missing, [f"board {bm.board.name} on bus {bm.board.bus}: no current reply within {timeout:.2f} s "
                     f"(tolerated; its currents are not polled, joint.*.tau of {bm.joint_names} stays NaN)"
                     for bm in missing]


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
