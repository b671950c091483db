"""The distributed engine: Dask distributed, embedded on loopback or an existing cluster.

Why Dask and not Ray, measured on this machine: docs/campaigns.md ("Engine").

:class:`Engine` is a context manager. Without an address it starts a
``LocalCluster`` of worker processes (one thread each: a trial is one
single-threaded simulation) with every server bound to 127.0.0.1 and no
dashboard; with ``tcp://HOST:PORT`` it connects to a running scheduler and
leaves that cluster running when done. Trials are submitted as tasks of
:func:`conductor.campaign.launcher.run_trial`; :meth:`Engine.stop` cancels the
queued ones and kills the running ones on every worker, so that a stopped
campaign leaves no trial process behind.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import threading
import time
from collections.abc import Iterator
from typing import Any

from distributed import Client, Future, LocalCluster, as_completed

from conductor.campaign.launcher import KILL_GRACE, close_servers, kill_trials, run_trial
from conductor.errors import ConfigError

#: Loopback, for every server of the embedded cluster.
LOOPBACK = "127.0.0.1"


@contextlib.contextmanager
def _ignoring_sigint() -> Iterator[None]:
    """Start processes with SIGINT ignored (they keep it so, and Python leaves it so): a terminal's Ctrl-C
    then reaches the campaign alone, which stops the workers in order (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


class Engine:
    """Workers that run trials.

    Args:
        address: scheduler address (``tcp://127.0.0.1:8786``) of an existing cluster; None
            starts an embedded one.
        workers: embedded cluster size; None: one per core.
        token: the campaign's name on the workers (:func:`~conductor.campaign.launcher.kill_trials`).
    """

    def __init__(self, address: str | None, workers: int | None, token: str):
        self.address = address
        self.workers = workers or os.cpu_count() or 1
        self.token = token
        self.cluster: LocalCluster | None = None
        self.client: Client | None = None
        self.futures: dict[Future, dict[str, Any]] = {}

    def __enter__(self) -> Engine:
        if self.address:
            try:
                self.client = Client(self.address, timeout=30, set_as_default=False)
            except OSError as exc:
                raise ConfigError(f"--address {self.address}: no scheduler answered ({exc})") from None
        else:
            with _ignoring_sigint():
                self.cluster = LocalCluster(
                    n_workers=self.workers, threads_per_worker=1, processes=True, host=LOOPBACK,
                    dashboard_address=None, scheduler_kwargs={"dashboard_address": f"{LOOPBACK}:0"},
                    worker_dashboard_address=None, silence_logs=logging.ERROR,
                )
            self.client = Client(self.cluster, set_as_default=False)
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def description(self) -> str:
        """``"2 local workers on 127.0.0.1"`` or ``"cluster tcp://... (3 workers)"``."""
        n = len(self.client.scheduler_info(n_workers=-1).get("workers", {}))
        if self.cluster is not None:
            return f"{n} local workers on {LOOPBACK}"
        return f"cluster {self.address} ({n} workers)"

    def submit(self, tasks: list[dict[str, Any]]) -> None:
        """Queue trial tasks (each a :func:`run_trial` argument)."""
        for task in tasks:
            future = self.client.submit(run_trial, task, key=f"trial-{self.token}-{task['id']}", pure=False)
            self.futures[future] = task

    def watch(self) -> as_completed:
        """An iterator over the submitted futures as they complete (for :meth:`finished`)."""
        return as_completed(list(self.futures), loop=self.client.loop)

    def finished(self, ac: as_completed) -> Iterator[tuple[dict[str, Any], dict[str, Any]]]:
        """(task, outcome) of the futures ``ac`` has ready now, without blocking.

        A task that raised in the worker, or whose worker died, becomes an outcome too,
        marked ``engine_error``; cancelled futures are dropped.
        """
        for future in ac.next_batch(block=False):
            task = self.futures.pop(future, None)
            if task is None or future.status == "cancelled":
                continue
            if future.status == "finished":
                yield task, future.result()
                continue
            exc = future.exception()
            kind = "crashed" if type(exc).__name__ == "KilledWorker" else "error"
            yield task, {"outcome": kind, "reason": f"engine: {type(exc).__name__}: {exc}"[:500],
                         "exit_code": None, "trial_wall_s": None, "host": None, "worker_pid": None,
                         "summary": None, "engine_error": True}

    def stop(self) -> int:
        """Cancel queued trials, kill running ones on every worker and wait for them; how many were running."""
        processing = {key for keys in self.client.processing().values() for key in keys}
        queued = [f for f in self.futures if f.key not in processing and not f.done()]
        self.client.cancel(queued, force=True)
        for future in queued:
            self.futures.pop(future, None)
        killed = sum(self.client.run(kill_trials, self.token).values())
        deadline = time.monotonic() + KILL_GRACE + 10  # a trial outliving this is cancelled when the client closes
        while not all(f.done() for f in self.futures) and time.monotonic() < deadline:
            time.sleep(0.05)
        return killed

    def retire_servers(self) -> None:
        """Let every worker's idle fork servers exit (on an existing cluster they would otherwise stay)."""
        self.client.run(close_servers)

    def close(self) -> None:
        """Disconnect; an embedded cluster's workers are shut down."""
        if self.client is not None:
            self.client.close()
            self.client = None
        if self.cluster is not None:
            self.cluster.close()
            self.cluster = None
