"""Hubo CAN cycle cost: Conductor's codec and driver against cantools and a sequential python-can loop.

DRC-Hubo, every joint, one 200 Hz cycle = references to every motor board,
encoders of every board, both foot and both wrist F/T boards and the IMU (the
hubo-ach cycle, full rate). Two measurements, each printed with the peer and
the ratio:

1. codec only: encode the cycle's references and decode its replies, with
   :mod:`conductor_drivers.hubo_can.codec` vs cantools on ``hubo.dbc``;
2. the whole cycle through python-can ``virtual`` buses against the in-process
   emulator (first-order joints): the ``hubo_can`` driver's ``write`` + ``read``
   (all requests sent, one wait) vs a straightforward loop that sends each
   request and waits for its reply before the next (hubo-ach's pattern) and
   decodes with cantools. Also: frames per second achieved vs the two buses'
   physical limit for the same frames (their exact bit times at 1 Mbit/s).

    python bench/can.py [--seconds 3]

Figures are for the machine it runs on; the emulator shares the process.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

# run as a script, this file's folder comes first on sys.path and its name would shadow python-can
HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != HERE] + [str(HERE.parent / "tests")]

import can
import cantools
import numpy as np
from hubo_can_fixtures import running_emulator

import conductor_drivers.hubo_can as hubo_can
from conductor.driver import DriverContext
from conductor.state import Schema, State
from conductor_drivers.hubo_can import codec, commands, sensors
from conductor_drivers.hubo_can.driver import HuboCanDriver, HuboCanOptions
from conductor_drivers.hubo_can.state_map import board_maps, reference_frames

PERIOD = 0.005
DBC = Path(hubo_can.__file__).with_name("hubo.dbc")
# hubo.dbc has several messages per id (one per frame length); cantools warns about each shared id.
logging.getLogger("cantools.database").setLevel(logging.ERROR)


def rate(fn, seconds: float) -> float:
    """Calls of ``fn`` per second over about ``seconds``."""
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        fn()
        n += 1
    return n / (time.perf_counter() - start)


def codec_bench(robot, seconds: float) -> None:
    """Encode references and decode replies of one cycle: ours vs cantools."""
    db = cantools.database.load_file(str(DBC))
    maps = board_maps(robot.platform, robot.table)
    q = np.array(robot.platform.home_pose()) + 0.1
    replies = [codec.encoder_frame(bm.board, [bm.joints[0][0].to_counts(0.1)] + [0] * (bm.board.channels - 1))
               for bm in maps]
    ft = [sensors.ft_frame(s.sbno, sensors.FtReading(1.0, -2.0, 200.0)) for s in robot.table.sensors if s.kind == "ft"]
    imu = sensors.imu_frame(3, sensors.ImuReading(1.0, 2.0, 3.0, 4.0))

    def ours():
        for bm in maps:
            reference_frames(bm, q)
        for bm, frame in zip(maps, replies):
            codec.decode_encoder(bm.board, frame)
        for frame in ft:
            sensors.decode_ft(frame)
        sensors.decode_imu(imu)

    by_frame = dbc_messages(db)
    ref_msgs = [by_frame[(0x10 + bm.board.bno, 6)] for bm in maps]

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

    ours_hz, peer_hz = rate(ours, seconds), rate(peer, seconds)
    print(f"codec, one DRC-Hubo cycle ({len(maps)} references, {len(replies) + len(ft) + 1} replies):")
    print(f"  conductor {1e6 / ours_hz:8.1f} µs   cantools {1e6 / peer_hz:8.1f} µs   "
          f"cantools/conductor x{ours_hz / peer_hz:.2f}")


def dbc_messages(db) -> dict:
    """DBC messages by (CAN id, length): several share an id (``conductor_drivers.hubo_can.dbc``)."""
    return {(m.frame_id, m.length): m for m in db.messages}


def sequential_cycle(robot, buses, messages, maps, q) -> int:
    """hubo-ach's pattern with python-can + cantools: one request, wait for its reply, next."""
    frames = 0
    for bm in maps:
        for frame in reference_frames(bm, q):
            buses[bm.board.bus].send(can.Message(arbitration_id=frame.can_id, data=frame.data, is_extended_id=False))
            frames += 1
    requests = [(bm.board.bus, commands.encoder_request(bm.board.bno)) for bm in maps]
    requests += [(s.bus, commands.ft_request(s.sbno) if s.kind == "ft" else commands.imu_request(s.sbno))
                 for s in robot.table.sensors]
    for bus, frame in requests:
        buses[bus].send(can.Message(arbitration_id=frame.can_id, data=frame.data, is_extended_id=False))
        msg = buses[bus].recv(1.0)
        messages[(msg.arbitration_id, msg.dlc)].decode(msg.data)
        frames += 2
    return frames


def cycle_bench(seconds: float) -> None:
    """Whole cycles over virtual buses: the driver vs the sequential peer."""
    options = dict(status_divider=1000, current_divider=1000)  # the full-rate hubo-ach set, no slow polls
    with running_emulator("drc_hubo") as robot:
        driver = HuboCanDriver(robot.platform, HuboCanOptions(interface="virtual", channels=robot.channels, **options),
                               DriverContext(PERIOD, True))
        state = State(Schema.for_platform(robot.platform))
        state["time"] = 0.0
        driver.configure()
        driver.activate()
        driver.read(state)
        state.assign("joint.*.cmd", state.view("joint.*.pos"))
        driver.io.reset_counts()

        def ours():
            driver.write(state)
            driver.read(state)

        ours_hz = rate(ours, seconds)
        meters = driver.io.meters
        frames_per_cycle = sum(m.frames for m in meters) / max(meters[0].cycles, 1)
        bits_per_frame = [m.bits / max(m.frames, 1) for m in meters]
        loads = [m.summary(PERIOD)["load"] for m in meters]
        driver.close()

        messages = dbc_messages(cantools.database.load_file(str(DBC)))
        maps = board_maps(robot.platform, robot.table)
        q = robot.emulator.joint_state()[0]
        buses = [can.Bus(interface="virtual", channel=ch, receive_own_messages=False) for ch in robot.channels]
        sequential_cycle(robot, buses, messages, maps, q)
        peer_hz = rate(lambda: sequential_cycle(robot, buses, messages, maps, q), seconds)
        for bus in buses:
            bus.shutdown()

    limit = sum(1e6 / b for b in bits_per_frame)  # both buses, frames of this mix per second
    print(f"cycle over python-can virtual buses, emulator in-process ({frames_per_cycle:.0f} frames per cycle):")
    print(f"  conductor driver {1e3 / ours_hz:6.2f} ms   sequential python-can+cantools {1e3 / peer_hz:6.2f} ms"
          f"   sequential/conductor x{ours_hz / peer_hz:.2f}")
    print(f"  frames/s: conductor {ours_hz * frames_per_cycle:8.0f}   bus limit for this mix {limit:8.0f}"
          f" (2 buses at 1 Mbit/s)   conductor/limit x{ours_hz * frames_per_cycle / limit:.2f}")
    print(f"  at 200 Hz this set loads bus 0 {loads[0]:.0%}, bus 1 {loads[1]:.0%} (exact stuffing)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="measuring time per variant [s]")
    args = parser.parse_args()
    with running_emulator("drc_hubo") as robot:
        codec_bench(robot, args.seconds)
    cycle_bench(args.seconds)


if __name__ == "__main__":
    main()
