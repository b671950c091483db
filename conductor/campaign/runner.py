"""Run a campaign: expand the spec, resume, distribute the trials, collect and report.

:func:`run_campaign` is what ``conductor campaign`` calls. Exit status: 0 every
trial has a result (whatever its outcome: a fall is data), 1 the campaign was
stopped (SIGINT or SIGTERM) before the end — every finished trial is kept and the
same command resumes — and 2 bad input (the spec, its config, ``--address``).

On SIGINT or SIGTERM the campaign stops in order: results that have arrived are
recorded, queued trials are cancelled, running ones are killed on their workers
(:func:`conductor.campaign.launcher.kill_trials`), an embedded cluster is shut
down, and the table, plot and recording of the finished trials are written.
"""

from __future__ import annotations

import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any, TextIO

from conductor.campaign.engine import Engine
from conductor.campaign.plot import draw, record
from conductor.campaign.progress import Progress
from conductor.campaign.results import category, table, text_table
from conductor.campaign.spec import LoadedSpec, load_spec
from conductor.campaign.store import Store
from conductor.campaign.trials import Trial, expand

#: Seconds between progress redraws while no trial finishes [s].
POLL = 0.2


class StopSignals:
    """Within ``with``: SIGINT and SIGTERM set :attr:`signum` instead of killing the process (main thread only)."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self._old: dict[int, Any] = {}

    def __enter__(self) -> StopSignals:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)

    def _handle(self, signum: int, frame: object) -> None:
        self.signum = self.signum or signum


def default_out(loaded: LoadedSpec) -> Path:
    """``runs/campaigns/<name>``."""
    return Path("runs") / "campaigns" / loaded.name


def run_campaign(spec_path: str | Path, *, out: str | Path | None = None, address: str | None = None,
                 workers: int | None = None, quiet: bool = False, dry_run: bool = False,
                 console: TextIO | None = None, status: TextIO | None = None) -> int:
    """Run (or resume) the campaign of ``spec_path``; the exit status.

    The console table goes to ``console`` (default stdout), messages and the
    progress bar to ``status`` (default stderr).

    Raises:
        ConfigError: a bad spec or config (naming the file and field), an output
            directory holding another spec's trials, an unreachable ``address``.
    """
    console, status = console or sys.stdout, status or sys.stderr
    loaded = load_spec(spec_path)
    trials = expand(loaded)
    if dry_run:
        for t in trials:
            print(f"{t.index:5d}  {t.id}  {t.label()}", file=console)
        print(f"{len(trials)} trials", file=console)
        return 0
    store = Store(out or default_out(loaded))
    try:
        finished = store.open(loaded, trials)
        results = list(finished.values())
        todo = [t for t in trials if t.id not in finished]
        print(f"campaign {loaded.name}: {len(trials)} trials, {len(finished)} finished before, {len(todo)} to run "
              f"-> {store.out}", file=status)
        counts: dict[str, int] = {}
        for r in results:
            key = category(r, loaded.spec.success)
            counts[key] = counts.get(key, 0) + 1
        progress = Progress(len(trials), counts, stream=None if quiet else status)
        stopped = _execute(loaded, store, todo, results, progress, address, workers, status) if todo else None
        progress.close()
        _report(loaded, store, results, console)
    finally:
        store.close()
    if stopped:
        print(f"stopped by {signal.Signals(stopped).name}: {len(results)} of {len(trials)} trials finished; "
              f"run the same command again to resume", file=status)
        return 1
    return 0


def _execute(loaded: LoadedSpec, store: Store, todo: list[Trial], results: list[dict[str, Any]],
             progress: Progress, address: str | None, workers: int | None, status: TextIO) -> int | None:
    """Run ``todo`` on the engine, recording each result as it arrives; the stopping signal, if any."""
    by_id = {t.id: t for t in todo}
    token = f"{store.out}:{time.time_ns()}"

    def collect(ac: Any, stopping: bool) -> bool:
        got = False
        for task, outcome in engine.finished(ac):
            got = True
            if stopping and outcome.get("engine_error"):
                continue  # a worker taken down by the same Ctrl-C is not the trial's result
            result = store.record(by_id[task["id"]], outcome)
            if result is not None:
                results.append(result)
                progress.add(category(result, loaded.spec.success))
        return got

    with StopSignals() as stop, Engine(address, workers, token) as engine:
        if progress.stream is not None:
            print(f"engine: {engine.description}", file=status)
        engine.submit([{"token": token, "id": t.id, "config": t.config, "script": str(loaded.script_path),
                        "out_dir": str(store.trial_dir(t)), "timeout_s": loaded.spec.timeout_s} for t in todo])
        ac = engine.watch()
        while engine.futures and stop.signum is None:
            if not collect(ac, stopping=False):
                progress.tick()
                time.sleep(POLL)
        if stop.signum is not None:
            collect(ac, stopping=True)
            engine.stop()
            collect(ac, stopping=True)
        engine.retire_servers()
        return stop.signum


def _report(loaded: LoadedSpec, store: Store, results: list[dict[str, Any]], console: TextIO) -> None:
    """``results.parquet``, ``headline.png``, ``campaign.rrd`` and the console table."""
    frame = table(results, loaded)
    frame.to_parquet(store.out / "results.parquet", index=False)
    print(text_table(frame, loaded), file=console)
    if frame.empty:
        print(f"wrote {store.out / 'results.parquet'} (no finished trial)", file=console)
        return
    image = draw(frame, loaded, store.out / "headline.png")
    record(frame, loaded, image, store.out / "campaign.rrd")
    print(f"wrote {store.out / 'results.parquet'}, {store.out / 'headline.png'}, {store.out / 'campaign.rrd'}",
          file=console)
