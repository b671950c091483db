"""The ``conductor`` command line.

Commands::

    conductor platforms | drivers | algorithms | emulators    list registered plugins
    conductor check CONFIG [SCRIPT] [--set k=v ...]            validate as `run` would, touching no device
    conductor run CONFIG SCRIPT [--set k=v ...] [--out DIR] [--quiet]
    conductor estop [OUT_DIR] [--wait S]                       e-stop a running run (no OUT_DIR: every one)
    conductor emulate NAME [ARGS ...]                          start a wire emulator (dynamixel, hubo-can)
    conductor campaign SPEC [--address A] [--workers N] [--out DIR]   many seeded runs (docs/campaigns.md)
    conductor console [PLATFORM] [--robot EP] [--stream EP] [--port P]  the operator's web page on 127.0.0.1
    conductor serve-driver CONFIG [--listen EP] [--out DIR]     the driver side of a split run (docs/split-processes.md)
    conductor --version

CONFIG and SCRIPT are paths, or names of the configs and scripts shipped with
Conductor (``conductor run mini_hubo_mujoco walk``).

Exit status: 0 success; 1 the run ended early (fall, fault, e-stop, record error;
the reason is in ``summary.json``); 2 bad input; 128 + N stopped by signal N
(130 Ctrl-C, 143 SIGTERM, 129 SIGHUP). See ``docs/lifecycle.md``.

Each subcommand is one :class:`Subcommand` in :data:`SUBCOMMANDS`: its
arguments and its handler. A new command adds one entry.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from conductor import __version__, registry, shipped
from conductor.campaign import cli as campaign_cli
from conductor.console import cli as console_cli
from conductor.errors import ConductorError
from conductor.remote import cli as remote_cli


@dataclass(frozen=True)
class Subcommand:
    """One ``conductor`` subcommand.

    Attributes:
        name: the word on the command line.
        help: one line for ``conductor --help``.
        arguments: adds the command's arguments to its parser.
        handler: runs the command; returns the exit status.
        description: longer text for ``conductor NAME --help`` (default: ``help``).
    """

    name: str
    help: str
    arguments: Callable[[argparse.ArgumentParser], None]
    handler: Callable[[argparse.Namespace], int]
    description: str = ""


def _set_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config field by dotted path, repeatable; the value parses as YAML "
                        "(--set loop.rate=500 --set script.steps=10)")


def _config_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", help="YAML run config: a path, or a shipped config's name "
                                  f"({', '.join(shipped.shipped_names('config')) or 'none installed'})")


# -- plugin lists ----------------------------------------------------------------------------------


def _lister(kind: str) -> Callable[[argparse.Namespace], int]:
    def list_plugins(args: argparse.Namespace) -> int:
        rows = registry.describe(kind)
        if not rows:
            print(f"no {kind}s installed")
        width = max((len(r[0]) for r in rows), default=0)
        for name, _source, text in rows:
            print(f"{name:<{width}}  {text}")
        return 0

    return list_plugins


def _no_arguments(p: argparse.ArgumentParser) -> None:
    pass


# -- check -----------------------------------------------------------------------------------------


def _check_arguments(p: argparse.ArgumentParser) -> None:
    _config_argument(p)
    p.add_argument("script", nargs="?", help="script to validate with it (its script: parameters, its "
                                             "algorithms' variables); without it script: is not checked")
    _set_argument(p)


def _check(args: argparse.Namespace) -> int:
    from conductor.config import load_config
    from conductor.runtime import assemble

    path = shipped.find("config", args.config)
    config = load_config(path, args.set)
    assembly = assemble(config=config, script=args.script, config_name=str(path))
    what = f"{config.platform} on {config.driver.name}"
    if assembly.script_path is None:
        unchecked = "; script: parameters not checked (give a SCRIPT)" if config.script else ""
        print(f"{path}: ok ({what}{unchecked})")
    else:
        print(f"{path}: ok ({what}; {assembly.script_path.name}: {len(assembly.ctx.algorithms)} algorithms, "
              f"{len(assembly.schema)} state variables)")
    return 0


# -- run -------------------------------------------------------------------------------------------


def _run_arguments(p: argparse.ArgumentParser) -> None:
    _config_argument(p)
    p.add_argument("script", help="script defining build(ctx): a path, or a shipped script's name "
                                  f"({', '.join(shipped.shipped_names('script')) or 'none installed'})")
    _set_argument(p)
    p.add_argument("--out", help="output directory (default runs/CONFIG-SCRIPT); an earlier run's outputs "
                                 "there move to OUT/archive/")
    p.add_argument("--quiet", action="store_true", help="no progress line")


def _run(args: argparse.Namespace) -> int:
    from conductor.config import load_config
    from conductor.runtime import run

    config_path, script_path = shipped.find("config", args.config), shipped.find("script", args.script)
    config = load_config(config_path, args.set)
    out = Path(args.out) if args.out else Path("runs") / f"{config_path.stem}-{script_path.stem}"
    print(f"conductor: {config.platform} on {config.driver.name}, {script_path} -> {out}", file=sys.stderr)
    result = run(config, script_path, out, config_name=str(config_path), progress=not args.quiet)
    try:
        _report(result)
    except OSError:  # the terminal went away (SIGHUP); summary.json already says it all
        pass
    return result.exit_status


def _rounded(value):
    """A figure for the console: floats to 4 significant digits (summary.json keeps full precision)."""
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(str(_rounded(v)) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_rounded(v)}" for k, v in value.items()) + "}"
    return value


def _report(result) -> None:
    """What happened, and only that: outcome, loop figures, warnings, script figures, files written."""
    summary = result.summary
    if summary.get("archived_previous_run"):
        print(f"moved the previous run's outputs to {summary['archived_previous_run']}")
    print(f"outcome: {result.outcome}: {result.message}")
    loop = summary.get("loop", {})
    if loop.get("ticks"):
        rtf = f", real-time x{summary['real_time_factor']}" if summary.get("real_time_factor") else ""
        print(f"loop: {loop['ticks']} ticks at {loop['achieved_rate_hz']} Hz (target {loop['target_rate_hz']}), "
              f"lateness p99 {loop['lateness_ms']['p99']} ms, overruns {loop['overruns']}{rtf}")
    for warning in [summary.get("timing_warning"), *summary.get("warnings", []), *summary.get("cleanup_errors", [])]:
        if warning:
            print(f"warning: {warning}", file=sys.stderr)
    figures = summary.get("script")
    for key, value in (figures.items() if isinstance(figures, dict) else ()):
        if key != "path":
            print(f"{key}: {_rounded(value)}")
    if summary.get("summary_error"):
        print(f"conductor: error: could not write the summary: {summary['summary_error']}", file=sys.stderr)
    print(f"wrote {', '.join(result.written)}" if result.written else "wrote nothing")


# -- estop -----------------------------------------------------------------------------------------


def _estop_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("out_dir", nargs="?", help="output directory of the run to stop (default: every run of "
                                              "this user on this machine)")
    p.add_argument("--wait", type=float, default=10.0, metavar="S",
                   help="seconds to wait for each run to stop (default 10)")


def _estop(args: argparse.Namespace) -> int:
    from conductor.stopping import send_estop

    reports = send_estop(args.out_dir, wait=args.wait)
    if not reports:
        print("conductor estop: no running conductor run found", file=sys.stderr)
        return 1
    for r in reports:
        state = "stopped" if r.stopped else (r.error or f"still running after {args.wait:g} s")
        print(f"e-stop {r.run.describe()} -> {r.run.out}: {state}")
    return 0 if all(r.stopped for r in reports) else 1


# -- emulate ---------------------------------------------------------------------------------------


def _emulate_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", help="emulator name (conductor emulators lists them)")
    p.add_argument("args", nargs=argparse.REMAINDER, help="emulator arguments (conductor emulate NAME --help)")


def _emulate(args: argparse.Namespace) -> int:
    main = registry.load("emulator", args.name)
    return int(main(args.args) or 0)


SUBCOMMANDS: list[Subcommand] = [
    *(Subcommand(f"{kind}s", f"list registered {kind}s", _no_arguments, _lister(kind),
                 f"List the installed {kind} plugins (entry point group {registry.GROUPS[kind]}), one line each.")
      for kind in registry.GROUPS),
    Subcommand("check", "validate a config (and script) exactly as run does, touching no device",
               _check_arguments, _check,
               "Assemble the run as `conductor run` does — plugins, options, script parameters, state variables, "
               "stream endpoints — without opening a device, a socket or the output directory. Exit 0 when "
               "`run` would start, 2 naming the file and field otherwise."),
    Subcommand("run", "run a script on the robot a config describes", _run_arguments, _run,
               "Run SCRIPT on the robot CONFIG describes; write summary.json, log/ (Parquet) and run.rrd to "
               "--out. Ctrl-C, SIGTERM, SIGHUP and `conductor estop` stop it at the next tick boundary with "
               "the robot in its safe state and the outputs closed."),
    Subcommand("estop", "e-stop running runs from another shell on this machine", _estop_arguments, _estop,
               "Latch the driver of a running run in its safe state and end the run (outcome e-stop, exit 1). "
               "Local only: a signal to the pid in OUT_DIR's lock file, no network. Exit 0 when every run "
               "found stopped, 1 when none was found or one did not stop within --wait."),
    Subcommand("emulate", "start a wire-level hardware emulator", _emulate_arguments, _emulate),
    Subcommand("campaign", campaign_cli.HELP, campaign_cli.arguments, campaign_cli.main, campaign_cli.DESCRIPTION),
    Subcommand("console", console_cli.HELP, console_cli.arguments, console_cli.main, console_cli.DESCRIPTION),
    Subcommand("serve-driver", remote_cli.HELP, remote_cli.arguments, remote_cli.main, remote_cli.DESCRIPTION),
]


def parser() -> argparse.ArgumentParser:
    """The argument parser (documented in the README)."""
    p = argparse.ArgumentParser(prog="conductor", description="Run humanoid algorithms on any tier.",
                                epilog="exit status: 0 success, 1 the run ended early, 2 bad input, "
                                       "128+N stopped by signal N")
    p.add_argument("--version", action="version", version=f"conductor {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in SUBCOMMANDS:
        command.arguments(sub.add_parser(command.name, help=command.help,
                                         description=command.description or command.help))
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``conductor`` console script."""
    args = parser().parse_args(argv)
    handler = next(c.handler for c in SUBCOMMANDS if c.name == args.command)
    try:
        return handler(args)
    except ConductorError as exc:
        print(f"conductor: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # before the run installed its own handling
        print("conductor: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
