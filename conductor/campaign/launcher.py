"""The worker side: run one trial in a fresh process, classify how it ended.

:func:`run_trial` is the task a campaign sends to the engine's workers. It writes
the trial's resolved config to its directory, has this thread's fork server
(:mod:`conductor.campaign.forkserver`) run ``conductor run`` on it, waits at most
the trial's timeout, and returns a plain :class:`TrialOutcome` mapping. Nothing a
trial does — an exception, a segfault, a hang — escapes as an exception: it
becomes an outcome with its reason. :func:`kill_trials` stops one campaign's
running trials on this worker (the campaign calls it on every worker when it is
stopped). This module is imported by every worker: it imports nothing heavy.
"""

from __future__ import annotations

import json
import os
import select
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import yaml

#: Seconds a trial has to end after SIGTERM (timeout, campaign stop) before SIGKILL [s].
KILL_GRACE = 5.0
#: Seconds the fork server has to import and answer ``ready`` [s].
SERVER_START_TIMEOUT = 300.0
#: Outcomes that say the trial was stopped from outside, not how it runs: a resumed campaign re-runs it.
NOT_FINAL = ("terminated", "interrupted")
#: Thread count of the numeric libraries in trials: one trial per core, no oversubscription.
SINGLE_THREADED = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

_local = threading.local()
_lock = threading.Lock()
_running: dict[int, str] = {}  # trial pid -> campaign token
_stopped: set[str] = set()  # campaign tokens told to stop on this worker
_servers: list[ForkServer] = []  # every thread's server, for close_servers()


class ServerDied(RuntimeError):
    """The fork server exited; the message has the tail of its stderr."""


class _Lines:
    """Lines read from a pipe with a deadline (``select`` plus our own buffer)."""

    def __init__(self, fd: int):
        self.fd = fd
        self.buffer = b""

    def read(self, timeout: float) -> dict[str, Any] | None:
        """The next JSON line, or None when ``timeout`` [s] passes first."""
        deadline = time.monotonic() + timeout
        while b"\n" not in self.buffer:
            remaining = deadline - time.monotonic()
            if remaining <= 0 or not select.select([self.fd], [], [], remaining)[0]:
                return None
            chunk = os.read(self.fd, 65536)
            if not chunk:
                raise EOFError
            self.buffer += chunk
        line, self.buffer = self.buffer.split(b"\n", 1)
        return json.loads(line)


class ForkServer:
    """A :mod:`~conductor.campaign.forkserver` process owned by one worker thread."""

    def __init__(self) -> None:
        self.log = tempfile.TemporaryFile()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "conductor.campaign.forkserver"], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, stderr=self.log, env={**os.environ, **SINGLE_THREADED},
            start_new_session=True,  # a terminal's Ctrl-C reaches the campaign, which stops trials in order
        )
        self.lines = _Lines(self.proc.stdout.fileno())
        self.retired = False
        self.busy = False
        self._expect("ready", SERVER_START_TIMEOUT)

    def usable(self) -> bool:
        """True while the server runs and has not been retired by :func:`close_servers`."""
        return not self.retired and self.proc.poll() is None

    def run(self, argv: list[str], cwd: Path, stdout: Path, stderr: Path, timeout: float,
            token: str) -> tuple[int, bool]:
        """Run one trial; (exit code, timed out). Negative exit codes are signals."""
        request = {"argv": argv, "cwd": str(cwd), "stdout": str(stdout), "stderr": str(stderr)}
        pid = None
        try:
            self.proc.stdin.write((json.dumps(request) + "\n").encode())
            self.proc.stdin.flush()
            pid = self._expect("pid", 60.0)
            with _lock:
                _running[pid] = token
            reply = self._read(timeout)
            if reply is not None:
                return reply["exit"], False
            _signal(pid, signal.SIGTERM)
            reply = self._read(KILL_GRACE)
            if reply is None:
                _signal(pid, signal.SIGKILL)
                reply = self._read(60.0)
            return (reply["exit"] if reply else -signal.SIGKILL), True
        except BrokenPipeError:
            raise ServerDied(f"fork server exited with {self.proc.wait(10)}") from None
        finally:
            self.busy = False
            with _lock:
                _running.pop(pid, None)

    def retire(self) -> None:
        """Close stdin and wait a moment: an idle server exits at once (and is reaped, no zombie)."""
        self.retired = True
        self.proc.stdin.close()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            pass  # still finishing a trial: it exits after it

    def _read(self, timeout: float) -> dict[str, Any] | None:
        try:
            return self.lines.read(timeout)
        except EOFError:
            self.proc.wait(10)
            self.log.seek(0)
            tail = self.log.read().decode(errors="replace").strip().splitlines()[-3:]
            raise ServerDied(f"fork server exited with {self.proc.returncode}: {' | '.join(tail)}") from None

    def _expect(self, key: str, timeout: float) -> int:
        reply = self._read(timeout)
        if reply is None or key not in reply:
            self.proc.kill()
            raise ServerDied(f"fork server sent no {key!r} within {timeout:.0f} s")
        return reply[key]


def _signal(pid: int, sig: int) -> None:
    try:
        os.kill(pid, sig)
    except ProcessLookupError:
        pass


def _server() -> ForkServer:
    """This thread's fork server, marked busy (:meth:`ForkServer.run` clears the mark)."""
    with _lock:
        server = getattr(_local, "server", None)
        if server is not None and server.usable():
            server.busy = True
            return server
    server = ForkServer()
    server.busy = True
    with _lock:
        _local.server = server
        _servers.append(server)
    return server


def close_servers() -> int:
    """Retire this worker's idle fork servers (a campaign ends); how many. The next trial starts a new one."""
    with _lock:
        idle = [s for s in _servers if not s.busy]
        for server in idle:
            server.retire()
            _servers.remove(server)
    return len(idle)


def run_trial(task: dict[str, Any]) -> dict[str, Any]:
    """Run one trial on this worker; never raises for what the trial does.

    Args:
        task: ``token`` (campaign), ``id``, ``config`` (raw run config), ``script`` (absolute
            path), ``out_dir`` (the trial's directory), ``timeout_s``.

    Returns:
        A mapping: ``outcome``, ``reason``, ``exit_code``, ``trial_wall_s`` [s], ``host``,
        ``worker_pid``, ``summary`` (the run's ``summary.json``, None without one).
    """
    out = Path(task["out_dir"])
    started = time.perf_counter()
    if task["token"] in _stopped:
        return _outcome("terminated", "the campaign was stopped", None, started, None)
    if out.exists():
        shutil.rmtree(out)  # a trial that did not finish before: start it clean
    out.mkdir(parents=True)
    config = out / "config.yaml"
    config.write_text(yaml.safe_dump(task["config"], sort_keys=False))
    argv = ["run", str(config), task["script"], "--out", str(out), "--quiet"]
    try:
        code, timed_out = _server().run(argv, out, out / "stdout.txt", out / "stderr.txt", task["timeout_s"],
                                        task["token"])
    except ServerDied as exc:
        return _outcome("crashed", str(exc), None, started, None)
    summary = _summary(out)
    if task["token"] in _stopped:
        return _outcome("terminated", "the campaign was stopped", code, started, summary)
    if timed_out:
        return _outcome("timeout", f"still running after {task['timeout_s']:g} s; stopped", code, started, summary)
    if summary is not None:
        return _outcome(summary.get("outcome", "error"), _first_line(summary.get("message", "")), code, started,
                        summary)
    last = _last_line(out / "stderr.txt")
    if code < 0:
        return _outcome("crashed", f"killed by {signal.Signals(-code).name}{_crash_site(out / 'stderr.txt')}", code,
                        started, None)
    if code == 2:
        return _outcome("bad_input", last, code, started, None)
    return _outcome("error", last or f"exit code {code} and no summary.json", code, started, None)


def kill_trials(token: str) -> int:
    """Stop campaign ``token``'s trials on this worker (SIGTERM, SIGKILL after :data:`KILL_GRACE`).

    Later tasks of that campaign return ``terminated`` without running. Returns how many were running.
    """
    with _lock:
        _stopped.add(token)
        pids = [pid for pid, owner in _running.items() if owner == token]
    for pid in pids:
        _signal(pid, signal.SIGTERM)
    deadline = time.monotonic() + KILL_GRACE
    while time.monotonic() < deadline and any(_exists(pid) for pid in pids):
        time.sleep(0.05)
    for pid in pids:
        _signal(pid, signal.SIGKILL)
    return len(pids)


def _exists(pid: int) -> bool:
    with _lock:
        if pid not in _running:
            return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def _outcome(outcome: str, reason: str, code: int | None, started: float, summary: dict | None) -> dict[str, Any]:
    return {"outcome": outcome, "reason": reason, "exit_code": code,
            "trial_wall_s": round(time.perf_counter() - started, 3), "host": socket.gethostname(),
            "worker_pid": os.getpid(), "summary": summary}


def _summary(out: Path) -> dict[str, Any] | None:
    try:
        return json.loads((out / "summary.json").read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def _first_line(text: str) -> str:
    return (text.strip().splitlines() or [""])[0][:500]


def _crash_site(stderr: Path) -> str:
    """``" in File "x.py", line 3 in build"``: the innermost frame faulthandler printed, if any."""
    try:
        lines = stderr.read_text(errors="replace").splitlines()
    except FileNotFoundError:
        return ""
    frames = [line.strip() for line in lines if line.strip().startswith("File ")]
    return f" in {frames[0]}" if frames else ""


def _last_line(path: Path) -> str:
    try:
        lines = [line for line in path.read_text(errors="replace").splitlines() if line.strip()]
    except FileNotFoundError:
        return ""
    return lines[-1].strip()[:500] if lines else ""
