"""Hubo CAN cycle cost at the configs' poll set: the ``hubo_can`` driver against a sequential python-can loop.

DRC-Hubo, the driver options of ``configs/drc_hubo_can.yaml`` (its poll
schedule: references to every board each cycle, encoders, F/T and IMU every
other cycle, one status per bus per cycle, currents where the budget leaves
room), 200 Hz. Every ratio below is two figures of the same run, measured with
the same number of cycles and the same statistic, the two sides taking turns
in slices of :data:`SLICE` cycles so a load change hits both alike.

1. codec only: encode one cycle's references and decode its replies with
   :mod:`conductor_drivers.hubo_can.codec` vs cantools on ``hubo.dbc``;
2. whole cycles against the emulated boards (first-order joints), each side
   with its own emulator, on two routes: python-can ``virtual`` buses with the
   emulators in this process, and ``remote`` (the configs' route: each emulator
   in its own process behind a loopback python-can-remote hub). Conductor's side is the driver's
   ``write`` + ``read`` (all of a cycle's requests sent, one wait); the peer
   sends the same requests the same cycle but waits for each reply before the
   next (hubo-ach's pattern) and decodes with cantools. Per cycle: wall time and
   the CPU time of the calling thread (p50, p99), for the driver also the CPU
   of its two receive threads and the part of its thread spent inside
   python-can's ``send`` (the transport: a deep copy per frame on ``virtual``,
   websocket framing on ``remote``; a socket write on SocketCAN), and what is
   left, the driver's own Python. On a loaded machine the CPU time is the
   figure to read: the wall time includes waiting for a core.
3. the bus: frames per cycle by kind, each bus's mean and busiest-cycle load
   with worst-case bit stuffing (every cycle), and with exact stuffing (one
   cycle in ``exact_load_every``).

    python bench/can.py [--cycles 2000]

Figures are for the machine it runs on; final figures need a quiet machine.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import time
from pathlib import Path

# run as a script, this file's folder comes first on sys.path and its name would shadow python-can
HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != HERE] + [str(HERE.parent / "tests")]

import can
import cantools
import numpy as np
import yaml
from hubo_can_fixtures import emulator_process, running_emulator

import conductor_drivers.hubo_can as hubo_can
from conductor.driver import DriverContext
from conductor.runtime import load_platform
from conductor.state import Schema, State
from conductor_drivers.hubo_can import codec, commands, sensors
from conductor_drivers.hubo_can.driver import HuboCanDriver, HuboCanOptions
from conductor_drivers.hubo_can.transport import open_buses

PERIOD = 0.005
SLICE = 20  # cycles one side runs before the other takes its turn
ROOT = HERE.parent
DBC = Path(hubo_can.__file__).with_name("hubo.dbc")
# hubo.dbc has several messages per id (one per frame length); cantools warns about each shared id.
logging.getLogger("cantools.database").setLevel(logging.ERROR)


def config_options() -> dict:
    """``driver.options`` of ``configs/drc_hubo_can.yaml`` without the route."""
    options = yaml.safe_load((ROOT / "configs" / "drc_hubo_can.yaml").read_text())["driver"]["options"]
    return {k: v for k, v in options.items() if k not in ("interface", "channels")}


def load() -> str:
    return f"load {os.getloadavg()[0]:.2f}"


def taking_turns(sides: dict, cycles: int) -> dict[str, dict[str, np.ndarray]]:
    """Run each side's ``cycle()`` ``cycles`` times in alternating slices; per side, per-cycle samples [s].

    A side returns a dict of extra per-cycle figures [s] (or None); wall and thread CPU are always taken.
    """
    out = {name: {"wall": [], "cpu": []} for name in sides}
    for start in range(0, cycles, SLICE):
        for name, cycle in sides.items():
            for _ in range(min(SLICE, cycles - start)):
                c0, w0 = time.thread_time(), time.perf_counter()
                extra = cycle()
                out[name]["wall"].append(time.perf_counter() - w0)
                out[name]["cpu"].append(time.thread_time() - c0)
                for key, value in (extra or {}).items():
                    out[name].setdefault(key, []).append(value)
    return {name: {k: np.array(v) for k, v in figures.items()} for name, figures in out.items()}


def stats(samples: np.ndarray) -> str:
    """``p50 / p99`` of per-cycle samples [s] in ms."""
    return f"{np.median(samples) * 1e3:6.3f} / {np.percentile(samples, 99) * 1e3:6.3f} ms"


def codec_bench(platform, table, cycles: int) -> None:
    """Encode references and decode replies of one cycle: ours vs cantools, same cycles, interleaved."""
    from conductor_drivers.hubo_can.state_map import References, board_maps

    db = cantools.database.load_file(str(DBC))
    maps = board_maps(platform, table)
    references = References(maps)
    q = np.array(platform.home_pose()) + 0.1
    replies = [codec.encoder_frame(bm.board, [bm.joints[0][0].to_counts(0.1)] + [0] * (bm.board.channels - 1))
               for bm in maps]
    ft = [sensors.ft_frame(s.sbno, sensors.FtReading(1.0, -2.0, 200.0)) for s in table.sensors if s.kind == "ft"]
    imu = sensors.imu_frame(3, sensors.ImuReading(1.0, 2.0, 3.0, 4.0))
    by_frame = dbc_messages(db)
    ref_msgs = [by_frame[(0x10 + bm.board.bno, 6)] for bm in maps]

    def ours():
        references.frames(q)
        for bm, frame in zip(maps, replies):
            codec.decode_encoder(bm.board, frame)
        for frame in ft:
            sensors.decode_ft(frame)
        sensors.decode_imu(imu)

    def peer():
        for bm, msg in zip(maps, ref_msgs):
            counts = [j.to_counts(q[i]) for j, i in bm.joints] + [0, 0, 0]
            if bm.board.kind == "2ch":
                msg.encode({f"M{m}_MAG": abs(c) for m, c in enumerate(counts[:2])}
                           | {f"M{m}_SIGN": int(c < 0) for m, c in enumerate(counts[:2])})
            else:
                msg.encode({f"R{c}": counts[c] for c in range(3)})
        for frame in replies + ft + [imu]:
            by_frame[(frame.can_id, frame.dlc)].decode(frame.data)

    result = taking_turns({"conductor": ours, "cantools": peer}, cycles)
    ours_cpu, peer_cpu = np.median(result["conductor"]["cpu"]), np.median(result["cantools"]["cpu"])
    print(f"codec, one DRC-Hubo cycle ({len(maps)} references, {len(replies) + len(ft) + 1} replies), "
          f"{cycles} cycles each, CPU p50 / p99, {load()}:")
    print(f"  conductor {stats(result['conductor']['cpu'])}   cantools {stats(result['cantools']['cpu'])}   "
          f"cantools/conductor x{peer_cpu / ours_cpu:.2f} (p50)")


def dbc_messages(db) -> dict:
    """DBC messages by (CAN id, length): several share an id (``conductor_drivers.hubo_can.dbc``)."""
    return {(m.frame_id, m.length): m for m in db.messages}


def started_driver(platform, interface: str, channels: list[str]):
    """The driver with the config's options on ``channels``, active, its state after a first read."""
    driver = HuboCanDriver(platform, HuboCanOptions(interface=interface, channels=channels, **config_options()),
                           DriverContext(PERIOD, True))
    state = State(Schema.for_platform(platform))
    state["time"] = 0.0
    driver.configure()
    driver.activate()
    driver.read(state)
    state.assign("joint.*.cmd", state.view("joint.*.pos"))
    return driver, state


def driver_side(driver, state):
    """A cycle of the driver, reporting its receive threads' CPU and its time inside python-can's send."""
    link = driver.io.link
    clocks = [time.pthread_getcpuclockid(t.ident) for t in link._threads]
    spent = [0.0]
    for bus in link.buses:
        send = bus.send

        def timed(msg, timeout=None, send=send):
            t0 = time.thread_time()
            send(msg, timeout)
            spent[0] += time.thread_time() - t0

        bus.send = timed

    def cycle():
        spent[0] = 0.0
        rx0 = sum(time.clock_gettime(c) for c in clocks)
        driver.write(state)
        driver.read(state)
        return {"send": spent[0], "receive_threads": sum(time.clock_gettime(c) for c in clocks) - rx0}

    return cycle


def peer_side(platform, interface: str, channels: list[str], driver):
    """hubo-ach's pattern with python-can + cantools: the driver's cycle's requests, each awaited in turn."""
    from conductor_drivers.hubo_can.schedule import PollSchedule
    from conductor_drivers.hubo_can.state_map import References

    options = config_options()
    schedule = PollSchedule(driver.maps, driver.ft, driver.imu, encoder_divider=options["encoder_divider"],
                            ft_divider=options["ft_divider"], imu_divider=options["imu_divider"],
                            status_divider=options["status_divider"], current_divider=options["current_divider"],
                            budget=options["bus_budget"] * 1e6 * PERIOD)
    references = References(driver.maps)
    messages = dbc_messages(cantools.database.load_file(str(DBC)))
    buses = open_buses(interface, channels)
    q = driver.poller.readings.pos.copy()
    count = [0]

    def ask(bus: int, frame) -> None:
        buses[bus].send(can.Message(arbitration_id=frame.can_id, data=frame.data, is_extended_id=False))
        msg = buses[bus].recv(2.0)
        messages[(msg.arbitration_id, msg.dlc)].decode(msg.data)

    def cycle():
        polls = schedule.polls(count[0])
        count[0] += 1
        for bm, frames in references.frames(q):
            for frame in frames:
                buses[bm.board.bus].send(can.Message(arbitration_id=frame.can_id, data=frame.data,
                                                     is_extended_id=False))
        for bm in polls.encoders:
            parts = codec.encoder_parts(bm.board)
            for part in range(parts):
                ask(bm.board.bus, commands.encoder_request(bm.board.bno, part if parts > 1 else None))
        for s in polls.ft:
            ask(s.bus, commands.ft_request(s.sbno))
        for s in polls.imu:
            ask(s.bus, commands.imu_request(s.sbno))
        for bm in polls.status:
            ask(bm.board.bus, commands.status_request(bm.board.bno))
        for bm in polls.currents:
            ask(bm.board.bus, commands.current_request(bm.board.bno))

    return cycle, buses


def cycle_bench(platform, interface: str, channels: list[str], peer_channels: list[str], cycles: int) -> None:
    """Whole cycles on one route: the driver vs the sequential peer (on its own emulator), taking turns."""
    driver, state = started_driver(platform, interface, channels)
    ours = driver_side(driver, state)
    for _ in range(SLICE):
        ours()
    driver.io.reset_counts()
    peer, buses = peer_side(platform, interface, peer_channels, driver)
    try:
        result = taking_turns({"conductor": ours, "peer": peer}, cycles)
        metrics = driver.metrics()
    finally:
        for bus in buses:
            bus.shutdown()
        driver.close()
    c, p = result["conductor"], result["peer"]
    own = c["cpu"] - c["send"]
    total = c["cpu"] + c["receive_threads"]
    print(f"\nwhole cycle, {interface} route, config poll set, {cycles} cycles each, p50 / p99, {load()}:")
    print(f"  conductor driver  wall {stats(c['wall'])}   CPU {stats(c['cpu'])} (thread) "
          f"+ receive threads {np.mean(c['receive_threads']) * 1e3:.3f} ms mean")
    print(f"    of its thread: python-can send {stats(c['send'])}, the driver's own Python {stats(own)} (goal 1 ms)")
    print(f"    driver thread + receive threads {stats(total)}")
    print(f"  sequential python-can + cantools  wall {stats(p['wall'])}   CPU {stats(p['cpu'])}")
    print(f"  sequential / conductor: wall x{np.median(p['wall']) / np.median(c['wall']):.2f}, "
          f"CPU x{np.median(p['cpu']) / np.median(total):.2f} (p50; conductor CPU with its receive threads)")
    for bus, m in enumerate(metrics["buses"]):
        kinds = ", ".join(f"{k} {v:.2f}" for k, v in m["frames_per_cycle_by_kind"].items())
        print(f"  bus {bus}: {m['frames_per_cycle']:.1f} frames per cycle ({kinds}); worst-case stuffing "
              f"{m['load_worst_case_stuffing']:.1%} mean, busiest cycle {m['peak_cycle_load_worst_case_stuffing']:.1%};"
              f" exact stuffing {m['load']:.1%} mean, busiest {m['peak_cycle_load']:.1%} "
              f"({m['exact_stuffing_cycles']} cycles sampled)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=2000, help="cycles per side and route")
    args = parser.parse_args()
    platform = load_platform("drc_hubo")
    print(f"{time.strftime('%Y-%m-%d %H:%M')}, {load()} on {os.cpu_count()} CPUs")
    with running_emulator("drc_hubo") as robot, running_emulator("drc_hubo") as peer:
        codec_bench(platform, robot.table, args.cycles)
        cycle_bench(platform, "virtual", robot.channels, peer.channels, args.cycles)
    with emulator_process("drc_hubo") as (urls, _), emulator_process("drc_hubo") as (peer_urls, _):
        cycle_bench(platform, "remote", urls, peer_urls, args.cycles)
    print(f"\n{load()} at the end")


if __name__ == "__main__":
    main()
