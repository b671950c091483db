"""``conductor emulate dynamixel``: serve an emulated servo chain on a pty until Ctrl-C.

Prints the port path on the first line of stdout (then a summary on stderr),
so a script can read it and open the port::

    conductor emulate dynamixel --protocol 1 --ids 1-22 --baud 1000000 --return-delay-us 0
    conductor emulate dynamixel --config configs/mini_hubo_rx28.yaml --physics mujoco
    conductor emulate dynamixel --config configs/mini_hubo_rx28.yaml --physics mujoco --fault silent:6@500

With ``--physics`` the chain is the platform's servo table (ids, model, sensor
nodes) and goal positions drive the simulated robot. ``--config`` takes the
platform, servo variant, protocol, baud rate, calibration, world, control rate
and clock from the run config the driver will run (``loop.clock: lockstep``:
one control period per goal SYNC_WRITE; ``wall``: the physics keeps wall time),
so the two cannot disagree; an option given as well must match it. Without
``--config`` a lockstep tick is the platform's control period (``--rate``).
``--fault SPEC[@CYCLE]`` injects a fault from a cycle (one goal SYNC_WRITE, a
control tick) on: the text form of :mod:`.faults`. ``--latency-timer-ms`` puts
the model of an FTDI USB-serial adapter between the pty and the chain
(:mod:`.adapter`): the rates a real robot's adapter allows.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading

from conductor.errors import ConductorError

from .adapter import ftdi
from .chain import EmulatorConfig
from .faults import check_fault, parse_scheduled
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
    ap.add_argument("--config", default=None, help="run config whose platform, driver options and loop to emulate")
    ap.add_argument("--protocol", type=int, choices=(1, 2), default=None, help="default: 1, or the table's")
    ap.add_argument("--ids", type=parse_ids, default=None, help="servo ids, e.g. 1-22 (default 1-22)")
    ap.add_argument("--model", default=None, help="servo model (default RX-28 / XM430-W350)")
    ap.add_argument("--baud", type=float, default=None, help="line rate [bit/s] (default 1000000)")
    ap.add_argument("--return-delay-us", type=float, default=None, help="initial return delay [us] (default 0)")
    ap.add_argument("--sensor-nodes", type=parse_nodes, default={}, help="e.g. 100:ft,101:ft,102:imu")
    ap.add_argument("--no-wire-time", action="store_true", help="answer at once instead of modeling wire time")
    ap.add_argument("--spin-us", type=float, default=50.0, help="busy-wait the last µs of each modeled wait")
    ap.add_argument("--physics", choices=("mujoco", "pybullet"), default=None)
    ap.add_argument("--platform", default=None, help="platform simulated with --physics (default mini_hubo)")
    ap.add_argument("--variant", default=None, help="servo table variant (default: the platform's first)")
    ap.add_argument("--calibration", default=None, help="calibration YAML of the emulated robot")
    ap.add_argument("--clock", choices=("lockstep", "realtime"), default=None, help="default lockstep")
    ap.add_argument("--rate", type=float, default=None, help="control rate of a lockstep tick [Hz]")
    ap.add_argument("--physics-rate", type=float, default=1000.0)
    ap.add_argument("--fault", action="append", default=[], metavar="SPEC[@CYCLE]",
                    help="inject a fault (e.g. silent:6@500, checksum:3:0.01, alarm:9:overload, bus_off@200)")
    ap.add_argument("--latency-timer-ms", type=float, default=None,
                    help="model an FTDI USB-serial adapter with this latency timer (16 default, 1 tuned)")
    ap.add_argument("--high-speed", action="store_true", help="the modeled adapter is high speed (FT232H)")
    return ap


def from_config(args: argparse.Namespace) -> dict:
    """The physics emulator's arguments: the run config's (``--config``), checked against the options given."""
    from conductor.config import load_config
    from conductor.runtime import load_platform

    config = load_config(args.config)
    if config.driver.name != "dynamixel":
        raise ValueError(f"{args.config}: driver.name is {config.driver.name!r}, not 'dynamixel'")
    if args.physics is None:
        raise ValueError(f"--config {args.config} emulates a robot: give --physics mujoco or pybullet")
    options = config.driver.options
    wanted = {
        "platform": config.platform, "variant": options.get("variant"), "protocol": options.get("protocol") or None,
        "baud": float(options.get("baud", 1_000_000)), "return_delay_us": float(options.get("return_delay_us", 0.0)),
        "calibration": options.get("calibration") or None,
        "rate": float(config.loop.rate or load_platform(config.platform).control_rate),
        "clock": "lockstep" if config.loop.clock == "lockstep" else "realtime",
    }
    fields = {"platform": "platform", "variant": "driver.options.variant", "protocol": "driver.options.protocol",
              "baud": "driver.options.baud", "return_delay_us": "driver.options.return_delay_us",
              "calibration": "driver.options.calibration", "rate": "loop.rate", "clock": "loop.clock"}
    for name, value in wanted.items():
        given = getattr(args, name)
        if given is not None and value is not None and given != value:
            shown = [f"{v:g}" if isinstance(v, float) else str(v) for v in (given, value)]
            raise ValueError(f"--{name.replace('_', '-')} {shown[0]} contradicts {args.config} {fields[name]} "
                             f"({shown[1]}): the emulator must run what the driver runs; drop the option or edit "
                             "the config")
    return {**wanted, "world": config.world}


def build_emulator(args: argparse.Namespace) -> DynamixelEmulator:
    """The emulator the arguments describe (physics-backed with ``--physics``), its faults scheduled."""
    if args.config is not None:
        chosen = from_config(args)
    elif args.physics is not None:
        chosen = {"platform": args.platform or "mini_hubo", "variant": args.variant, "protocol": args.protocol,
                  "baud": args.baud or 1_000_000, "return_delay_us": args.return_delay_us or 0.0,
                  "calibration": args.calibration, "rate": args.rate, "clock": args.clock or "lockstep",
                  "world": None}
    else:
        chosen = None
    faults = [parse_scheduled(spec) for spec in args.fault]
    adapter = ftdi(args.latency_timer_ms, args.high_speed) if args.latency_timer_ms else None
    if chosen is None:
        config = EmulatorConfig(
            protocol=args.protocol or 1, ids=args.ids or tuple(range(1, 23)), model=args.model,
            baud=args.baud or 1_000_000, return_delay_us=args.return_delay_us or 0.0, sensor_nodes=args.sensor_nodes,
            model_wire_time=not args.no_wire_time, spin_us=args.spin_us, adapter=adapter,
        )
        emu = DynamixelEmulator(config)
    else:
        from .physics_setup import physics_emulator  # imports a simulator: only when asked for

        emu = physics_emulator(
            physics=args.physics, platform_name=chosen["platform"], variant=chosen["variant"],
            calibration=chosen["calibration"], lockstep=chosen["clock"] == "lockstep", rate=chosen["rate"],
            physics_rate=args.physics_rate, baud=chosen["baud"], return_delay_us=chosen["return_delay_us"],
            model_wire_time=not args.no_wire_time, protocol=chosen["protocol"], world=chosen["world"],
            adapter=adapter,
        )
    for cycle, fault in faults:
        check_fault(fault, emu.chain.by_id, emu.chain.protocol)
        emu.faults.schedule(fault, cycle)
    return emu


def describe(emu: DynamixelEmulator, args: argparse.Namespace) -> str:
    """The summary line printed on stderr once serving."""
    cfg = emu.config
    line = (f"dynamixel emulator: protocol {cfg.protocol}.0, servos {list(cfg.ids)}, sensor nodes "
            f"{cfg.sensor_nodes or 'none'}, {cfg.baud:.0f} bps, return delay {cfg.return_delay_us:g} us")
    if cfg.adapter is not None:
        line += (f", behind a USB-serial adapter (latency timer {cfg.adapter.latency_timer * 1e3:g} ms, "
                 f"{cfg.adapter.frame * 1e6:g} us frames)")
    backend = emu.backend
    if args.physics is not None and backend.clock == "lockstep":
        line += (f"; lockstep: one goal SYNC_WRITE advances the physics {backend.period * 1e3:g} ms "
                 f"({1 / backend.period:g} Hz)")
        if args.config is None:
            line += ": a run at another loop.rate moves the robot at the wrong speed (give --config)"
    elif args.physics is not None:
        line += "; real time: the physics keeps wall time from the first torque enable"
    return line + "; Ctrl-C stops"


def main(argv: list[str]) -> int:
    """Serve until SIGINT or SIGTERM; 0 on a clean stop, 2 on bad arguments."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help or an argparse error (already printed)
        return int(exc.code or 0)
    try:
        emu = build_emulator(args)
    except (ConductorError, ValueError, KeyError, OSError) as exc:
        print(f"conductor emulate dynamixel: {exc}", file=sys.stderr)
        return 2
    if emu.backend.clock == "realtime":
        sys.setswitchinterval(2e-4)  # the physics clock thread must not hold the GIL for 5 ms at a time
    stop = threading.Event()
    previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        emu.start()
        print(emu.port, flush=True)
        print(describe(emu, args), file=sys.stderr, flush=True)
        while not stop.wait(0.2):
            pass
    finally:
        emu.stop()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0
