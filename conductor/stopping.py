"""Stopping a run from outside it: signals become a stop request honoured at the next tick boundary.

=========================  ==============  ===============================================
signal                     outcome         sent by
=========================  ==============  ===============================================
SIGINT                     ``interrupted``  Ctrl-C; ``kill -INT`` (also when the shell started
                                           the run in the background with SIGINT ignored)
SIGTERM, SIGHUP            ``terminated``   ``timeout``, systemd, ``docker stop``, a closed terminal
SIGUSR1                    ``e-stop``       ``conductor estop`` (:func:`send_estop`)
=========================  ==============  ===============================================

The handler only records the request (:class:`StopRequest`); the loop reads it
after each tick's write, logs it in ``loop.stop`` (:data:`STOP_CODES`) and ends,
and the runtime then puts the driver in its safe state, closes the recording and
writes ``summary.json``. Nothing is interrupted half-way, so a bus transaction or
a Parquet part is never cut. A second signal while the run is still starting or
looping (a driver call that hangs) stops it at once with :class:`KeyboardInterrupt`;
the cleanup itself is never interrupted.

Only a run on the main thread installs handlers (Python allows no other); runs
on other threads (tests) stop as before.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from dataclasses import dataclass

from conductor.errors import ConfigError
from conductor.rundir import RunInfo, holder, live_runs

#: ``loop.stop`` values, the outcome each stands for and its priority (an e-stop overrides a SIGTERM).
STOP_CODES = {0: "running", 1: "interrupted", 2: "terminated", 3: "e-stop"}
#: Stop code of each handled signal.
SIGNALS = {signal.SIGINT: 1, signal.SIGTERM: 2, signal.SIGHUP: 2, signal.SIGUSR1: 3}
#: The signal ``conductor estop`` sends.
ESTOP_SIGNAL = signal.SIGUSR1


class StopRequest:
    """The stop request of one run, set by signal handlers, read by the loop.

    Attributes:
        code: highest :data:`STOP_CODES` value requested so far (0: none).
        signal: name of the signal behind ``code`` (``"SIGTERM"``), or None.
        source: who asked when ``code`` comes from :meth:`request`, not a signal
            (``"operator link: ..."``), or None.
        urgent: while True, a second signal raises :class:`KeyboardInterrupt` at once.
    """

    def __init__(self) -> None:
        self.code = 0
        self.signal: str | None = None
        self.urgent = False
        self.source: str | None = None
        self._received = 0
        self._previous: dict[int, object] = {}

    @property
    def outcome(self) -> str:
        """The run outcome this request stands for (``running`` when none)."""
        return STOP_CODES[self.code]

    def request(self, code: int, source: str) -> None:
        """Record a stop that comes from inside the run (an operator's e-stop over the teleop link).

        The loop honours it like a signal's, at the end of the tick; ``code`` ranks as
        the signals' do (:data:`STOP_CODES`), ``source`` is named in the run's message.
        """
        if code not in STOP_CODES or code == 0:
            raise ValueError(f"stop code {code!r} is not one of {sorted(STOP_CODES)[1:]}")
        if code >= self.code:
            self.code, self.signal, self.source = code, None, source

    def install(self) -> bool:
        """Handle :data:`SIGNALS` until :meth:`restore`; False (nothing installed) off the main thread."""
        if threading.current_thread() is not threading.main_thread():
            return False
        for signum in SIGNALS:
            self._previous[signum] = signal.signal(signum, self._handle)
        self.urgent = True
        return True

    def restore(self) -> None:
        """Put the previous handlers back."""
        self.urgent = False
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()

    def __enter__(self) -> StopRequest:
        self.install()
        return self

    def __exit__(self, *exc: object) -> None:
        self.restore()

    def _handle(self, signum: int, frame: object) -> None:
        self._received += 1
        code = SIGNALS[signum]
        if code >= self.code:
            self.code, self.signal, self.source = code, signal.Signals(signum).name, None
        if self.urgent and self._received > 1:
            self.urgent = False
            raise KeyboardInterrupt(f"second stop signal ({signal.Signals(signum).name})")


def _still_running(run: RunInfo) -> bool:
    current = holder(run.out)
    return current is not None and current.pid == run.pid


@dataclass(frozen=True)
class EstopReport:
    """What :func:`send_estop` did for one run.

    Attributes:
        run: the run.
        stopped: the run released its output directory within the wait.
        error: why the signal could not be sent, or None.
    """

    run: RunInfo
    stopped: bool
    error: str | None = None


def send_estop(out_dir: str | None = None, *, wait: float = 10.0) -> list[EstopReport]:
    """E-stop the run using ``out_dir`` (None: every live run of this user) and wait for each to end.

    Local only: the request is :data:`ESTOP_SIGNAL` to the pid in the output
    directory's lock file, checked to be held by a live process first.

    Raises:
        ConfigError: ``out_dir`` is given and no live run uses it.
    """
    if out_dir is not None:
        run = holder(out_dir)
        if run is None:
            raise ConfigError(f"{out_dir}: no live conductor run uses this directory")
        runs = [run]
    else:
        runs = live_runs()
    reports, sent = [], []
    for run in runs:
        if run.pid <= 0:  # never signal a process group: the lock file did not name a pid
            reports.append(EstopReport(run, False, f"{run.out}: the lock file names no pid"))
            continue
        try:
            os.kill(run.pid, ESTOP_SIGNAL)
            sent.append(run)
        except OSError as exc:
            reports.append(EstopReport(run, False, f"cannot signal pid {run.pid}: {exc.strerror}"))
    deadline = time.monotonic() + wait
    for run in sent:
        while (alive := _still_running(run)) and time.monotonic() < deadline:
            time.sleep(0.05)
        reports.append(EstopReport(run, not alive))
    return reports
