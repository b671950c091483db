"""Campaign benchmark: a 40-trial campaign against the same trials run one after another, in one run.

    python bench/campaign.py [--duration 2.0] [--subprocess-trials 10] [--workers N]

The 40 trials are Mini-Hubo MuJoCo stands of ``--duration`` seconds of simulated
time (lockstep, recording off) over kp_scale × gravity × 2 seeds. Measured, in order:

1. sequential: ``conductor.runtime.run`` on each trial's config in this process, one after
   another (Conductor already imported: the baseline pays no start-up);
2. the campaign on the embedded cluster with ``--workers`` workers (default: one per core),
   from ``run_campaign`` call to return (cluster start, fork servers, table, plot included);
3. the same campaign with 1 worker: what the engine adds per trial, without parallelism;
4. ``conductor run`` as a subprocess per trial, for the first ``--subprocess-trials`` trials:
   the start-up a trial would pay without the fork server (median per trial, against the
   median of the same trials in 1).

Every side is timed in this run with the same trials and statistic; the load average
is printed before and after. This machine is shared: final figures need a quiet machine.
"""

from __future__ import annotations

import argparse
import copy
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd
import yaml

from conductor.campaign.runner import run_campaign
from conductor.campaign.spec import load_spec
from conductor.campaign.trials import expand
from conductor.config import RunConfig
from conductor.runtime import run
from conductor.typed import from_data

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "mini_hubo_mujoco.yaml"
STAND = ROOT / "scripts" / "stand.py"


def spec_file(folder: Path, duration: float) -> Path:
    """The 40-trial spec: 4 stiffnesses × 5 gravities × 2 seeds."""
    path = folder / "bench_campaign.yaml"
    path.write_text(yaml.safe_dump({
        "config": str(CONFIG), "script": str(STAND), "set": [f"script.duration={duration}"],
        "grid": {"driver.options.kp_scale": [0.5, 1.0, 2.0, 4.0], "world.gravity": [9.6, 9.7, 9.8, 9.9, 10.0]},
        "seeds": 2, "plot": {"y": "script.zmp_error_rms_m"},
    }))
    return path


def sequential(trials, folder: Path) -> list[float]:
    """Each trial run in this process; its wall time [s]."""
    times = []
    for t in trials:
        started = time.perf_counter()
        result = run(from_data(RunConfig, copy.deepcopy(t.config)), STAND, folder / f"seq{t.index}")
        times.append(time.perf_counter() - started)
        assert result.ok, result.message
    return times


def campaign(spec: Path, out: Path, workers: int) -> tuple[float, pd.DataFrame]:
    """The campaign's wall time [s] and its results table."""
    with open(os.devnull, "w") as devnull:
        started = time.perf_counter()
        code = run_campaign(spec, out=out, workers=workers, quiet=True, console=devnull)
        elapsed = time.perf_counter() - started
    assert code == 0
    frame = pd.read_parquet(out / "results.parquet")
    assert (frame["outcome"] == "completed").all(), frame["reason"]
    return elapsed, frame


def subprocess_runs(trials, folder: Path) -> list[float]:
    """Each trial as ``conductor run CONFIG SCRIPT`` in a new process; its wall time [s]."""
    times = []
    for t in trials:
        config = folder / f"sub{t.index}.yaml"
        config.write_text(yaml.safe_dump(t.config))
        started = time.perf_counter()
        subprocess.run([sys.executable, "-m", "conductor.cli", "run", str(config), str(STAND), "--quiet",
                        "--out", str(folder / f"sub{t.index}")], check=True, capture_output=True)
        times.append(time.perf_counter() - started)
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=2.0, help="simulated seconds per trial")
    parser.add_argument("--subprocess-trials", type=int, default=10, help="trials timed as conductor run subprocesses")
    parser.add_argument("--workers", type=int, default=os.cpu_count(), help="campaign workers")
    args = parser.parse_args()
    print(f"{time.strftime('%Y-%m-%d %H:%M')}, {os.cpu_count()} cores, load average before "
          f"{os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f}")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        spec = spec_file(folder, args.duration)
        trials = expand(load_spec(spec))
        n = len(trials)
        seq = sequential(trials, folder)
        t_seq = sum(seq)
        t_camp, frame = campaign(spec, folder / "campaign", args.workers)
        t_one, frame_one = campaign(spec, folder / "campaign1", 1)
        figure = "script.zmp_error_rms_m"
        same = frame.set_index("index")[figure].equals(frame_one.set_index("index")[figure])
        k = min(args.subprocess_trials, n)
        sub = subprocess_runs(trials[:k], folder)
    print(f"{n} trials of {args.duration:g} s stands; load average after {os.getloadavg()[0]:.2f}; "
          f"figures of the two campaigns identical: {same}")
    print(f"sequential, in process:        {t_seq:7.1f} s   ({t_seq / n:.2f} s per trial, median "
          f"{statistics.median(seq):.2f} s)")
    print(f"campaign, {args.workers} workers:            {t_camp:7.1f} s   speedup x{t_seq / t_camp:.2f}")
    print(f"campaign, 1 worker:            {t_one:7.1f} s   engine overhead {(t_one - t_seq) / n:+.2f} s per trial "
          f"(start-up amortized over {n})")
    trial_wall = frame_one["trial_wall_s"]
    print(f"  per trial, as its worker saw it: median {trial_wall.median():.2f} s (slowest, with the fork server's "
          f"start: {trial_wall.max():.2f} s) vs {statistics.median(seq):.2f} s in process")
    print(f"conductor run subprocess:      median {statistics.median(sub):.2f} s per trial over {k} trials vs "
          f"{statistics.median(seq[:k]):.2f} s in process for the same {k}")


if __name__ == "__main__":
    main()
