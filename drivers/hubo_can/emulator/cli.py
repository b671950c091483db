"""``conductor emulate hubo-can``: run the emulated Hubo boards until stopped.

Examples::

    conductor emulate hubo-can --platform drc_hubo --interface remote --physics mujoco
    conductor emulate hubo-can --platform hubo2 --interface socketcan --channels vcan0,vcan1

Once serving, one line goes to stdout::

    hubo-can emulator ready: platform=drc_hubo interface=remote bus0=ws://127.0.0.1:PORT/ bus1=ws://...

``bus0``/``bus1`` are what the driver opens (its ``channels`` option). The
emulator stops on SIGINT/SIGTERM or after ``--duration`` seconds and can write
its bus statistics as JSON (``--stats``).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
import time
import uuid
from collections.abc import Sequence
from pathlib import Path

from conductor.errors import ConductorError
from conductor.world import World
from conductor_drivers.hubo_can.tables import board_table
from conductor_drivers.hubo_can.transport import INTERFACES, open_buses

from .boards import EmulatorConfig
from .device import BoardConfig
from .faults import parse_scheduled
from .physics_setup import BACKENDS, make_backend
from .server import HuboCanEmulator, RemoteHub


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="conductor emulate hubo-can", description=__doc__.splitlines()[0])
    p.add_argument("--platform", help="hubo2 or drc_hubo (default: the --config platform)")
    p.add_argument("--interface", choices=INTERFACES, default="remote",
                   help="remote (python-can-remote hub on 127.0.0.1), socketcan, or virtual "
                        "(in-process: reachable only when main() is called from the driver's process)")
    p.add_argument("--channels", help="two comma-separated channels (socketcan default vcan0,vcan1; "
                                      "virtual/remote: virtual channel names, default unique)")
    p.add_argument("--ports", default="0,0", help="remote: TCP ports of bus 0 and 1 on 127.0.0.1 (0 = free port)")
    p.add_argument("--physics", choices=BACKENDS, default="none",
                   help="joint backend: first-order model (none) or a physics world")
    p.add_argument("--physics-rate", type=float, default=1000.0, help="physics steps per second [Hz]")
    p.add_argument("--config", help="run config YAML whose world: section is the terrain")
    p.add_argument("--realtime", action="store_true", help="advance by the wall clock instead of lockstep")
    p.add_argument("--period", type=float, default=0.005, help="control period [s]")
    p.add_argument("--home-duration", type=float, default=0.05, help="wall time of a homing search [s]")
    p.add_argument("--fault", action="append", default=[], metavar="SPEC[@CYCLE]",
                   help="inject a fault (e.g. silent:JMC3@400, status:JMC2:0:jam, bus_off:0)")
    p.add_argument("--duration", type=float, help="stop after this many wall seconds")
    p.add_argument("--stats", help="write bus statistics (JSON) here on exit")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the emulator; returns the process exit code."""
    args = _parser().parse_args(list(argv) if argv is not None else None)
    try:
        from conductor.config import load_config
        from conductor.runtime import load_platform

        config = load_config(args.config) if args.config else None
        platform_name = args.platform or (config.platform if config else None)
        if platform_name is None:
            raise ValueError("give --platform (hubo2 or drc_hubo) or --config")
        platform = load_platform(platform_name)
        table = board_table(platform)
        faults = [parse_scheduled(spec) for spec in args.fault]
        backend = make_backend(platform, args.physics, config.world if config else World(), args.physics_rate)
    except (ConductorError, ValueError, KeyError, OSError) as exc:
        print(f"conductor emulate hubo-can: {exc}", file=sys.stderr)
        return 2

    if args.channels:
        channels = args.channels.split(",")
    elif args.interface == "socketcan":
        channels = ["vcan0", "vcan1"]
    else:
        tag = uuid.uuid4().hex[:8]
        channels = [f"hubo-can-{tag}-0", f"hubo-can-{tag}-1"]
    if len(channels) != 2:
        print("conductor emulate hubo-can: --channels needs exactly two channels", file=sys.stderr)
        return 2
    hub = None
    if args.interface == "remote":
        hub = RemoteHub(channels, [int(p) for p in args.ports.split(",")]).start()
    buses = open_buses("socketcan" if args.interface == "socketcan" else "virtual", channels)
    config = EmulatorConfig(period=args.period, lockstep=not args.realtime,
                            boards=BoardConfig(home_duration=args.home_duration))
    emulator = HuboCanEmulator(platform, table, buses, backend, config)
    stop = threading.Event()
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: stop.set())
    try:
        for cycle, fault in faults:
            emulator.schedule(fault, cycle)
        emulator.start()
        where = hub.urls if hub else channels
        print(f"hubo-can emulator ready: platform={platform.name} interface={args.interface} "
              f"bus0={where[0]} bus1={where[1]}", flush=True)
        end = time.monotonic() + args.duration if args.duration is not None else None
        while not stop.wait(0.01):
            if end is not None and time.monotonic() >= end:
                break
    finally:
        emulator.stop()
        if args.stats:
            Path(args.stats).write_text(json.dumps(emulator.stats(), indent=2) + "\n")
        for bus in buses:
            bus.shutdown()
        if hub is not None:
            hub.close()
        backend.close()
    return 0
