"""Split-process benchmark: the latency the process boundary adds per tick, and the fastest wall-clock rate that holds.

    python bench/split.py [--seconds 5] [--rates 200 250 500 1000]

Mini-Hubo standing still (``scripts/idle.py``) on MuJoCo at 1 kHz physics, each
rate run twice in the same way, one after the other: once in one process, once
split (``conductor serve-driver`` in a subprocess on a loopback port, the
controller's driver ``remote``).

1. Lockstep at 200 Hz: the controller's round trip per tick (request, the
   server's safety + write + read, reply) beside the server's own work per tick
   (safety + write + read); the difference is what the split adds. Next to
   them, the single-process write + read stages (mean, p99: what the loop records).
2. Wall clock at each rate: achieved rate share and overrun share, single and
   split. A rate holds when the run keeps >= 99 % of its rate with < 1 % overruns.

It prints the load average: figures from a loaded machine are sanity checks only.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from conductor.config import DriverConfig, LoopConfig, RecordConfig, RunConfig, SafetyConfig
from conductor.runtime import run

ROOT = Path(__file__).resolve().parents[1]
IDLE = ROOT / "scripts" / "idle.py"
CONFIG = ROOT / "configs" / "mini_hubo_mujoco.yaml"
PORT = 7493
#: A rate holds with at least this share of its ticks per second and fewer overruns than :data:`OVERRUNS`.
RATE_SHARE, OVERRUNS = 0.99, 0.01


def one_run(rate: float, clock: str, seconds: float, split: bool) -> tuple[dict, dict | None]:
    """The controller's summary and, when split, the server's."""
    options = {"physics_rate": 1000.0}
    driver = DriverConfig(name="mujoco", options=options)
    if split:
        driver = DriverConfig(name="remote", options={"endpoint": f"tcp/127.0.0.1:{PORT}", "serves": "mujoco",
                                                      "serves_options": options})
    cfg = RunConfig(platform="mini_hubo", driver=driver, loop=LoopConfig(rate=rate, clock=clock),
                    safety=SafetyConfig(ramp_time=0.0), record=RecordConfig(rerun=False), script={"duration": seconds})
    with tempfile.TemporaryDirectory() as out:
        server = None
        if split:
            server = subprocess.Popen(
                [str(Path(sys.executable).with_name("conductor")), "serve-driver", str(CONFIG), "--listen",
                 f"tcp/127.0.0.1:{PORT}", "--out", f"{out}/driver", "--set", "record.rerun=false",
                 "--set", f"loop.rate={rate}", "--set", f"loop.clock={clock}", "--set", "safety.ramp_time=0"],
                stdout=subprocess.PIPE, text=True)
            server.stdout.readline()  # "serving ..."
        try:
            result = run(cfg, IDLE, f"{out}/controller")
            far = None
            if server is not None:
                server.wait(60)
                far = json.loads(Path(f"{out}/driver/summary.json").read_text())
        finally:
            if server is not None:
                server.kill()
    assert result.ok, result.message
    return result.summary, far


def main() -> None:
    """Run both parts and print their figures."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0, help="seconds per run")
    ap.add_argument("--rates", type=float, nargs="+", default=[200, 250, 500, 1000], help="wall-clock rates [Hz]")
    args = ap.parse_args()
    print(f"load average at start: {os.getloadavg()}")

    single, _ = one_run(200, "lockstep", args.seconds, False)
    split, far = one_run(200, "lockstep", args.seconds, True)
    stages = single["loop"]["stages_ms"]
    trip, work = split["driver_metrics"]["round_trip_ms"], far["work_ms"]
    print("lockstep 200 Hz, per tick [ms]:")
    print(f"  split: controller round trip p50 {trip['p50']:.3f} p99 {trip['p99']:.3f}; "
          f"server work p50 {work['p50']:.3f} p99 {work['p99']:.3f}; "
          f"added p50 {trip['p50'] - work['p50']:.3f} p99 {trip['p99'] - work['p99']:.3f}")
    print(f"  single: write mean {stages['write']['mean']:.3f} p99 {stages['write']['p99']:.3f}, "
          f"read mean {stages['read']['mean']:.3f} p99 {stages['read']['p99']:.3f}")

    print("wall clock: rate share / overrun share (holds: share >= 0.99, overruns < 1 %)")
    best = {"single": None, "split": None}
    for rate in args.rates:
        row = []
        for name, is_split in (("single", False), ("split", True)):
            loop = one_run(rate, "wall", args.seconds, is_split)[0]["loop"]
            holds = loop["rate_share"] >= RATE_SHARE and loop["overrun_share"] < OVERRUNS
            if holds:
                best[name] = rate
            row.append(f"{name} {loop['rate_share']:.3f} / {loop['overrun_share']:.3f}{' holds' if holds else ''}")
        print(f"  {rate:6.0f} Hz: " + "; ".join(row))
    print(f"largest rate that holds: single {best['single']} Hz, split {best['split']} Hz")
    print(f"load average at end: {os.getloadavg()}")


if __name__ == "__main__":
    main()
