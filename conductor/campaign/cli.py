"""``conductor campaign SPEC.yaml``: the subcommand's arguments, added to ``conductor``'s parser.

    conductor campaign configs/campaigns/kp_stride.yaml                 # embedded cluster, one worker per core
    conductor campaign SPEC --workers 4 --out runs/campaigns/kp         # four local workers
    conductor campaign SPEC --address tcp://127.0.0.1:8786              # an existing Dask cluster
    conductor campaign SPEC --dry-run                                   # list the trials, run nothing

Exit status: 0 every trial has a result, 1 stopped early (rerun to resume), 2 bad input.
"""

from __future__ import annotations

import argparse

from conductor.errors import ConfigError

#: One line for ``conductor --help``.
HELP = "run many seeded trials of a script on a local or existing Dask cluster"
#: Text for ``conductor campaign --help``.
DESCRIPTION = ("Run every trial of SPEC (a grid and/or seeded draws over --set paths) as an ordinary run with "
               "its own output directory; collect one Parquet table, a plot and a console table. Rerunning "
               "into the same --out resumes. See docs/campaigns.md.")


def arguments(p: argparse.ArgumentParser) -> None:
    """The ``campaign`` subcommand's arguments."""
    p.add_argument("spec", help="campaign spec (configs/campaigns/*.yaml; docs/campaigns.md)")
    p.add_argument("--address", help="scheduler of an existing Dask cluster, e.g. tcp://127.0.0.1:8786 "
                                     "(default: start local workers on 127.0.0.1)")
    p.add_argument("--workers", type=int, help="local workers (default: one per core); not with --address")
    p.add_argument("--out", help="output directory (default runs/campaigns/NAME); rerunning into it resumes")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--dry-run", action="store_true", help="list the trials and exit")


def main(args: argparse.Namespace) -> int:
    """Run the ``campaign`` subcommand; the exit status."""
    from conductor.campaign.runner import run_campaign

    if args.workers is not None and args.address:
        raise ConfigError("--workers sizes the local cluster; the cluster at --address has its own workers")
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers: expected at least 1, got {args.workers}")
    return run_campaign(args.spec, out=args.out, address=args.address, workers=args.workers, quiet=args.quiet,
                        dry_run=args.dry_run)
