"""``conductor emulate dynamixel``: serve an emulated servo chain on a pty until Ctrl-C.

Prints the port path on the first line of stdout (then a summary on stderr),
so a script can read it and open the port::

    conductor emulate dynamixel --protocol 1 --ids 1-22 --baud 1000000 --return-delay-us 0
    conductor emulate dynamixel --physics mujoco --platform mini_hubo --variant rx28

With ``--physics`` the chain is the platform's servo table (ids, model, sensor
nodes) and goal positions drive the simulated robot.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading

from .chain import EmulatorConfig
from .server import DynamixelEmulator


def parse_ids(text: str) -> tuple[int, ...]:
    """``"1-22"`` or ``"1,3,5-7"`` → ids; ``ArgumentTypeError`` on bad input."""
    ids: list[int] = []
    try:
        for part in text.split(","):
            low, _, high = part.partition("-")
            ids += range(int(low), int(high or low) + 1)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--ids: cannot read {text!r} (use e.g. 1-22 or 1,3,5-7)") from None
    if not ids or min(ids) < 0 or max(ids) > 252:
        raise argparse.ArgumentTypeError(f"--ids: {text!r} must name ids in 0..252")
    return tuple(ids)


def parse_nodes(text: str) -> dict[int, str]:
    """``"100:ft,101:ft,102:imu"`` → {id: kind}."""
    try:
        return {int(i): kind for i, kind in (item.split(":") for item in text.split(",") if item)}
    except ValueError:
        raise argparse.ArgumentTypeError(f"--sensor-nodes: cannot read {text!r} (use e.g. 100:ft,102:imu)") from None


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    ap = argparse.ArgumentParser(prog="conductor emulate dynamixel", description=__doc__.splitlines()[0])
    ap.add_argument("--protocol", type=int, choices=(1, 2), default=None, help="default: 1, or the table's")
    ap.add_argument("--ids", type=parse_ids, default=None, help="servo ids, e.g. 1-22 (default 1-22)")
    ap.add_argument("--model", default=None, help="servo model (default RX-28 / XM430-W350)")
    ap.add_argument("--baud", type=float, default=1_000_000)
    ap.add_argument("--return-delay-us", type=float, default=0.0)
    ap.add_argument("--sensor-nodes", type=parse_nodes, default={}, help="e.g. 100:ft,101:ft,102:imu")
    ap.add_argument("--no-wire-time", action="store_true", help="answer at once instead of modeling wire time")
    ap.add_argument("--spin-us", type=float, default=50.0, help="busy-wait the last µs of each modeled wait")
    ap.add_argument("--physics", choices=("mujoco", "pybullet"), default=None)
    ap.add_argument("--platform", default="mini_hubo", help="platform simulated with --physics")
    ap.add_argument("--variant", default=None, help="servo table variant (default: the platform's first)")
    ap.add_argument("--calibration", default=None, help="calibration YAML of the emulated robot")
    ap.add_argument("--clock", choices=("lockstep", "realtime"), default="lockstep")
    ap.add_argument("--rate", type=float, default=None, help="control rate of a lockstep tick [Hz]")
    ap.add_argument("--physics-rate", type=float, default=1000.0)
    return ap


def build_emulator(args: argparse.Namespace) -> DynamixelEmulator:
    """The emulator the arguments describe (physics-backed with ``--physics``)."""
    if args.physics is None:
        config = EmulatorConfig(
            protocol=args.protocol or 1, ids=args.ids or tuple(range(1, 23)), model=args.model, baud=args.baud,
            return_delay_us=args.return_delay_us, sensor_nodes=args.sensor_nodes,
            model_wire_time=not args.no_wire_time, spin_us=args.spin_us,
        )
        return DynamixelEmulator(config)
    from .physics_setup import physics_emulator  # imports a simulator: only when asked for

    return physics_emulator(
        physics=args.physics, platform_name=args.platform, variant=args.variant, calibration=args.calibration,
        lockstep=args.clock == "lockstep", rate=args.rate, physics_rate=args.physics_rate, baud=args.baud,
        return_delay_us=args.return_delay_us, model_wire_time=not args.no_wire_time, protocol=args.protocol,
    )


def main(argv: list[str]) -> int:
    """Serve until SIGINT or SIGTERM; 0 on a clean stop, 2 on bad arguments."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help or an argparse error (already printed)
        return int(exc.code or 0)
    try:
        emu = build_emulator(args)
    except (ValueError, KeyError) as exc:
        print(f"conductor emulate dynamixel: {exc}", file=sys.stderr)
        return 2
    if args.physics and args.clock == "realtime":
        sys.setswitchinterval(2e-4)  # the physics clock thread must not hold the GIL for 5 ms at a time
    stop = threading.Event()
    previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        emu.start()
        cfg = emu.config
        print(emu.port, flush=True)
        print(f"dynamixel emulator: protocol {cfg.protocol}.0, servos {list(cfg.ids)}, sensor nodes "
              f"{cfg.sensor_nodes or 'none'}, {cfg.baud:.0f} bps, return delay {cfg.return_delay_us:g} us; "
              "Ctrl-C stops", file=sys.stderr, flush=True)
        while not stop.wait(0.2):
            pass
    finally:
        emu.stop()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0
