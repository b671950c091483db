"""Soak: a long 1 kHz wall-clock run and a long run of lockstep walks, watching memory and timing.

    python bench/soak.py [--wall-minutes 10] [--lockstep-minutes 30] [--sample-seconds 5] [--json PATH]
    python bench/soak.py --wall-minutes 0.5 --lockstep-minutes 0.5     # a smoke run

1. **Wall clock**: one run of the idle script on the MuJoCo driver, Mini-Hubo, 1 kHz control and
   physics, Parquet recording (as ``bench/loop.py``'s wall-clock part), for ``--wall-minutes``.
2. **Lockstep walking**: walks of ``--steps`` steps on Mini-Hubo in MuJoCo (the shipped
   ``mini_hubo_mujoco`` config: Parquet, rerun and the 3D robot view) back to back, each a fresh
   run in the same process, until ``--lockstep-minutes`` of wall time have passed. Run-level leaks
   (a model, a recording stream, a thread kept after its run) show here as growth across walks.

A sampler thread reads the process's resident set size (``/proc/self/statm``) and the recorder's
queue depth (flushes waiting for the writer thread, :attr:`Recorder.pending`) every
``--sample-seconds``. Figures per part: RSS at the start and end, its growth rate in MiB/hour
(a least-squares line through the samples after the first ``--warmup`` share of the part), the
largest queue depth; for the wall-clock part the overruns and lateness p99 of the run's own
timer, for the lockstep part the walks completed and their median real-time factor.
Every figure line ends with the load average: final figures need a quiet machine.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

import conductor.runtime as runtime
from conductor.config import DriverConfig, LoopConfig, RecordConfig, RunConfig, SafetyConfig, load_config
from conductor.runtime import assemble, execute
from conductor.shipped import find

ROOT = Path(__file__).resolve().parents[1]
PAGE = os.sysconf("SC_PAGE_SIZE")


def load() -> str:
    """The 1-minute load average, for every printed figure."""
    return f"load {os.getloadavg()[0]:.2f}"


def rss_bytes() -> int:
    """Resident set size of this process [B]."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * PAGE


class Sampler:
    """Samples (time [s], RSS [B], recorder queue depth) every ``period`` seconds in a thread,
    while a run's loop is going (from its first recorded tick).

    The recorder is the one :func:`conductor.runtime.open_recording` opened last (it is wrapped
    while the sampler runs), so back-to-back runs are followed without touching them.
    """

    def __init__(self, period: float):
        self.period = period
        self.samples: list[tuple[float, int, int]] = []
        self.recorder = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="soak-sampler", daemon=True)
        self._open = runtime.open_recording

    def _opened(self, *args, **kwargs):
        self.recorder = self._open(*args, **kwargs)
        return self.recorder

    def _run(self) -> None:
        start = time.perf_counter()
        while True:
            recorder = self.recorder
            if recorder is not None and recorder.last_tick >= 0:  # a loop is running: no set-up in the figures
                self.samples.append((time.perf_counter() - start, rss_bytes(), recorder.pending))
            if self._stop.wait(self.period):
                return

    def __enter__(self) -> Sampler:
        runtime.open_recording = self._opened
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()
        runtime.open_recording = self._open


def memory_figures(samples: list[tuple[float, int, int]], warmup: float) -> dict:
    """RSS at start/end/max [MiB], growth [MiB/hour] after the warm-up share, largest queue depth."""
    t = np.array([s[0] for s in samples])
    rss = np.array([s[1] for s in samples]) / 2**20
    steady = t >= warmup * t[-1]
    growth = float(np.polyfit(t[steady], rss[steady], 1)[0] * 3600) if steady.sum() >= 2 and np.ptp(t[steady]) > 0 \
        else float("nan")
    return {"samples": len(samples), "seconds": round(float(t[-1]), 1), "rss_start_mib": round(float(rss[0]), 1),
            "rss_end_mib": round(float(rss[-1]), 1), "rss_max_mib": round(float(rss.max()), 1),
            "rss_growth_mib_per_hour": round(growth, 2), "queue_depth_max": max(s[2] for s in samples)}


def wall_soak(minutes: float, sample_seconds: float, warmup: float) -> dict:
    """One idle run at 1 kHz wall clock for ``minutes``: memory and the run's timing figures."""
    config = RunConfig(platform="mini_hubo", driver=DriverConfig(name="mujoco", options={"physics_rate": 1000.0}),
                       loop=LoopConfig(rate=1000.0, clock="wall"), safety=SafetyConfig(ramp_time=0.0),
                       record=RecordConfig(parquet=True, rerun=False, robot=False),
                       script={"duration": 60.0 * minutes})
    assembly = assemble(config=config, script=ROOT / "scripts" / "idle.py")
    with tempfile.TemporaryDirectory() as out, Sampler(sample_seconds) as sampler:
        ending = execute(assembly, out_dir=Path(out))
    assert ending.outcome == "completed", ending.message
    timing = ending.timer.summary()
    return {**memory_figures(sampler.samples, warmup), "ticks": timing["ticks"],
            "achieved_rate_hz": timing["achieved_rate_hz"], "overruns": timing["overruns"],
            "overrun_share": timing["overrun_share"], "lateness_p99_ms": timing["lateness_ms"]["p99"],
            "lateness_max_ms": timing["lateness_ms"]["max"], "rephased": ending.loop.rephased, "load": load()}


def lockstep_soak(minutes: float, steps: int, sample_seconds: float, warmup: float) -> dict:
    """Walks back to back in lockstep until ``minutes`` of wall time passed: memory across walks."""
    config = load_config(find("config", "mini_hubo_mujoco"), [f"script.steps={steps}"])
    script = find("script", "walk")
    rtfs, outcomes = [], []
    deadline = time.perf_counter() + 60.0 * minutes
    with Sampler(sample_seconds) as sampler:
        while not rtfs or time.perf_counter() < deadline:
            assembly = assemble(config=config, script=script)
            with tempfile.TemporaryDirectory() as out:
                ending = execute(assembly, out_dir=Path(out))
            outcomes.append(ending.outcome)
            rtfs.append(ending.loop.sim_time / ending.loop.wall_time if ending.loop and ending.loop.wall_time else 0.0)
    return {**memory_figures(sampler.samples, warmup), "walks": len(rtfs),
            "completed": outcomes.count("completed"), "median_rtf": round(statistics.median(rtfs), 2),
            "load": load()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--wall-minutes", type=float, default=10.0, help="1 kHz wall-clock run length [min]; 0: skip")
    parser.add_argument("--lockstep-minutes", type=float, default=30.0, help="lockstep walks for [min]; 0: skip")
    parser.add_argument("--steps", type=int, default=10, help="steps per walk")
    parser.add_argument("--sample-seconds", type=float, default=5.0, help="RSS and queue sampling period [s]")
    parser.add_argument("--warmup", type=float, default=0.2, help="share of each part left out of the growth fit")
    parser.add_argument("--json", type=Path, help="also write the figures here")
    args = parser.parse_args()
    print(time.strftime("%Y-%m-%d %H:%M"), load())
    figures = {}
    if args.wall_minutes > 0:
        figures["wall"] = wall_soak(args.wall_minutes, args.sample_seconds, args.warmup)
        print(f"wall clock, 1 kHz, {args.wall_minutes:g} min:", json.dumps(figures["wall"]))
    if args.lockstep_minutes > 0:
        figures["lockstep"] = lockstep_soak(args.lockstep_minutes, args.steps, args.sample_seconds, args.warmup)
        print(f"lockstep walks, {args.lockstep_minutes:g} min:", json.dumps(figures["lockstep"]))
    if args.json:
        args.json.write_text(json.dumps(figures, indent=2))


if __name__ == "__main__":
    main()
