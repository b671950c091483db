"""``conductor serve-driver CONFIG``: the driver side of a split run (``docs/split-processes.md``).

    conductor serve-driver configs/mini_hubo_mujoco.yaml --listen tcp/127.0.0.1:7450 --out runs/driver
    conductor run configs/mini_hubo_mujoco.yaml scripts/walk.py --set driver.name=remote \\
        --set 'driver.options={endpoint: tcp/127.0.0.1:7450, serves: mujoco}'

It prints ``serving ...`` once it listens, serves one controller, and writes
``summary.json`` and ``log/`` (Parquet, every tick it served or held) to ``--out``.
It is a run like any other for ``conductor estop OUT`` and the stop signals:
each latches the driver in its safe state and ends it.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path

from conductor import shipped

HELP = "serve a config's driver, safety layer and e-stop latch to a controller in another process"
DESCRIPTION = ("Build CONFIG's driver and serve one controller (a run with driver.name: remote) over Zenoh: every "
               "command passes this side's safety layer, every reading its fall detection. A controller silent for "
               "--command-timeout latches the driver in hold, ticked on this side's clock; --torque-off-after then "
               "makes it limp. Writes summary.json and log/ to --out. Exit 0 when the controller closed the session "
               "normally, 1 otherwise, 128+N when signal N stopped it first.")
#: Outcomes that exit 0.
OK = ("completed",)


def arguments(p: argparse.ArgumentParser) -> None:
    """The command's arguments."""
    p.add_argument("config", help="the YAML run config of the robot's side (platform, driver, loop rate, safety, "
                                  "world): a path or a shipped config's name")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a config field")
    p.add_argument("--listen", action="append", metavar="ENDPOINT",
                   help="endpoint the controller connects to (default tcp/127.0.0.1:7450; repeatable)")
    p.add_argument("--command-timeout", type=float, metavar="S", help="controller silence between ticks before the "
                                                                       "driver holds (default 0.25 s)")
    p.add_argument("--start-timeout", type=float, metavar="S", help="silence allowed from activate to the first "
                                                                     "tick (default 30 s)")
    p.add_argument("--torque-off-after", type=float, metavar="S", help="after a loss, hold this long, then torque "
                                                                        "off (default: hold until stopped)")
    p.add_argument("--out", help="output directory (default runs/CONFIG-serve-driver)")


def main(args: argparse.Namespace) -> int:
    """Serve one controller; the exit status of the outcome."""
    from conductor.config import load_config
    from conductor.remote.server import DriverServer, ServeOptions
    from conductor.rundir import claim
    from conductor.stopping import StopRequest
    from conductor.typed import from_data, to_data

    path = shipped.find("config", args.config)
    config = load_config(path, args.set)
    given = {"listen": args.listen, "command_timeout": args.command_timeout, "start_timeout": args.start_timeout,
             "torque_off_after": args.torque_off_after}
    options = from_data(ServeOptions, {k: v for k, v in given.items() if v is not None}, "serve")
    server = DriverServer(config, options, str(path))
    out = Path(args.out) if args.out else Path("runs") / f"{path.stem}-serve-driver"
    with StopRequest() as stop, claim(out, config=str(path), script="serve-driver") as run_dir:
        print(f"serving {config.platform} on {server.driver.name} at {', '.join(options.listen)} -> {run_dir.path}",
              flush=True)
        figures = server.serve(run_dir.path, stop)
        summary = {"outcome": figures["outcome"], "platform": config.platform, "driver": server.driver.name,
                   "config": str(path), "listen": options.listen, "options": to_data(options),
                   "signal": stop.signal, **figures}
        run_dir.write_summary(json.dumps(summary, indent=2, default=float) + "\n")
    latch = figures["latch"]
    print(f"outcome: {figures['outcome']}" + (f" ({latch['by']}: {latch['reason']})" if latch else ""))
    if figures["outcome"] in OK:
        return 0
    if stop.signal and figures["outcome"] == stop.outcome:
        return 128 + signal.Signals[stop.signal].value
    print(f"conductor serve-driver: the driver is latched ({figures['outcome']})", file=sys.stderr)
    return 1
