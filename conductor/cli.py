"""The ``conductor`` command line.

Commands::

    conductor platforms                      list registered platforms
    conductor drivers                        list registered drivers
    conductor algorithms                     list registered algorithms
    conductor check CONFIG [--set k=v ...]   validate a config without running
    conductor run CONFIG SCRIPT [--set k=v ...] [--out DIR] [--quiet]
    conductor emulate NAME [ARGS ...]        start a wire emulator (dynamixel, hubo-can)
    conductor campaign SPEC [--address A] [--workers N] [--out DIR] [--quiet]   many seeded runs

Exit status: 0 success, 1 the run ended early (fall, fault, e-stop), 2 bad input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from conductor import registry
from conductor.campaign import cli as campaign_cli
from conductor.config import load_config
from conductor.errors import ConductorError


def _list(kind: str) -> int:
    rows = registry.describe(kind)
    if not rows:
        print(f"no {kind}s installed")
    width = max((len(r[0]) for r in rows), default=0)
    for name, _source, text in rows:
        print(f"{name:<{width}}  {text}")
    return 0


def _run(args: argparse.Namespace) -> int:
    from conductor.runtime import run

    config = load_config(args.config, args.set)
    out = Path(args.out) if args.out else Path("runs") / f"{Path(args.config).stem}-{Path(args.script).stem}"
    print(f"conductor: {config.platform} on {config.driver.name}, {args.script} -> {out}", file=sys.stderr)
    result = run(config, args.script, out, config_name=str(args.config), progress=not args.quiet)
    summary = result.summary
    print(f"outcome: {result.outcome}: {result.message}")
    loop = summary.get("loop", {})
    if loop.get("ticks"):
        print(f"loop: {loop['ticks']} ticks at {loop['achieved_rate_hz']} Hz (target {loop['target_rate_hz']}), "
              f"lateness p99 {loop['lateness_ms']['p99']} ms, overruns {loop['overruns']}, "
              f"real-time x{summary.get('real_time_factor')}")
    figures = summary.get("script")
    for key, value in (figures.items() if isinstance(figures, dict) else ()):
        if key != "path":
            print(f"{key}: {value}")
    print(f"wrote {out / 'summary.json'}, {out / 'log'}/, {out / 'run.rrd'}")
    return 0 if result.ok else 1


def _emulate(args: argparse.Namespace) -> int:
    main = registry.load("emulator", args.name)
    return int(main(args.args) or 0)


def parser() -> argparse.ArgumentParser:
    """The argument parser (documented in the README)."""
    p = argparse.ArgumentParser(prog="conductor", description="Run humanoid algorithms on any tier.")
    sub = p.add_subparsers(dest="command", required=True)
    for kind in ("platform", "driver", "algorithm", "emulator"):
        sub.add_parser(f"{kind}s", help=f"list registered {kind}s")
    check = sub.add_parser("check", help="validate a config file")
    check.add_argument("config")
    check.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    r = sub.add_parser("run", help="run a script on the robot a config describes")
    r.add_argument("config", help="YAML run config (configs/*.yaml)")
    r.add_argument("script", help="script file defining build(ctx), e.g. scripts/walk.py")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config field, e.g. --set loop.rate=500 --set script.steps=10")
    r.add_argument("--out", help="output directory (default runs/CONFIG-SCRIPT)")
    r.add_argument("--quiet", action="store_true", help="no progress line")
    e = sub.add_parser("emulate", help="start a wire-level hardware emulator")
    e.add_argument("name", help="emulator name (conductor emulators lists them)")
    e.add_argument("args", nargs=argparse.REMAINDER, help="emulator arguments (NAME --help)")
    campaign_cli.add_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``conductor`` console script."""
    args = parser().parse_args(argv)
    try:
        if args.command.endswith("s") and args.command[:-1] in registry.GROUPS:
            return _list(args.command[:-1])
        if args.command == "check":
            from conductor.runtime import build_driver, load_platform

            config = load_config(args.config, args.set)
            platform = load_platform(config.platform)
            build_driver(config, platform, 1.0 / (config.loop.rate or platform.control_rate), args.config)
            print(f"{args.config}: ok ({config.platform} on {config.driver.name})")
            return 0
        if args.command == "run":
            return _run(args)
        if args.command == "campaign":
            return campaign_cli.main(args)
        return _emulate(args)
    except ConductorError as exc:
        print(f"conductor: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
