"""A preloaded fork server: each trial is a fresh process forked from one that has imported Conductor.

Why (docs/campaigns.md, "Running a trial"): a trial run in the worker process
itself shares the simulator's process state with every other trial and takes
the worker down when MuJoCo segfaults; a ``conductor run`` subprocess per trial
is isolated but pays the imports (≈2 s here) every time. This server imports
once, then forks one child per request: the child is a new process (its own
memory, killable on timeout, a crash is an exit status), started in milliseconds.

Run as ``python -m conductor.campaign.forkserver`` by :mod:`conductor.campaign.launcher`,
one per worker thread. Protocol, one JSON object per line: requests on stdin
``{"argv": [...], "cwd": DIR, "stdout": FILE, "stderr": FILE}``; replies on the
original stdout ``{"ready": PID}`` once, then per request ``{"pid": PID}`` and
``{"exit": CODE}`` (negative: killed by that signal). The child runs
``conductor.cli.main(argv)``, so a trial is exactly a ``conductor run``.

The server and its children die with their parent (Linux ``PR_SET_PDEATHSIG``), and
the server exits when its stdin closes: a killed worker leaves no trial behind.
"""

from __future__ import annotations

import ctypes
import faulthandler
import importlib
import json
import os
import signal
import sys
import traceback

#: Modules imported once by the server, so that children start warm.
PRELOAD = (
    "numpy", "pandas", "pyarrow.parquet", "pyarrow.dataset", "yaml", "rerun", "mujoco", "pinocchio",
    "conductor.cli", "conductor.runtime", "conductor.dashboard", "conductor_algorithms.walking",
    "conductor_algorithms.balance", "conductor_drivers.sim.mujoco_driver",
)
#: ``prctl`` option: the signal a process receives when its parent dies.
PR_SET_PDEATHSIG = 1


def die_with_parent(sig: int = signal.SIGTERM) -> None:
    """Ask the kernel to send ``sig`` to this process when its parent exits (Linux; elsewhere nothing)."""
    if not sys.platform.startswith("linux"):
        return
    parent = os.getppid()
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0)
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)


def preload() -> None:
    """Import :data:`PRELOAD`; a module that fails is left for the trial to report."""
    for name in PRELOAD:
        try:
            importlib.import_module(name)
        except Exception:  # the child imports it again and fails with a traceback
            pass


def serve(requests, replies) -> None:
    """Answer requests until stdin closes; one child at a time."""
    for line in requests:
        request = json.loads(line)
        pid = os.fork()
        if pid == 0:
            replies.close()  # a child must not hold the protocol pipe open after the server dies
            _child(request)
        _reply(replies, pid=pid)
        _, status = os.waitpid(pid, 0)
        _reply(replies, exit=os.waitstatus_to_exitcode(status))


def _reply(replies, **message) -> None:
    replies.write(json.dumps(message) + "\n")
    replies.flush()


def _child(request: dict) -> None:
    """Run ``conductor.cli.main`` with the request's argv and files; never returns."""
    code = 1
    try:
        die_with_parent()
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        for fd, key in ((1, "stdout"), (2, "stderr")):
            target = os.open(request[key], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            os.dup2(target, fd)
            os.close(target)
        devnull = os.open(os.devnull, os.O_RDONLY)
        os.dup2(devnull, 0)
        os.close(devnull)
        faulthandler.enable()
        os.chdir(request["cwd"])
        from conductor.cli import main

        code = int(main(request["argv"]) or 0)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    except BaseException:  # everything the trial raised goes to its stderr
        traceback.print_exc()
        code = 1
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)


def main() -> None:
    """Entry point: protocol replies keep the real stdout; anything else printed goes to stderr."""
    die_with_parent()
    replies = os.fdopen(os.dup(1), "w")
    os.dup2(2, 1)
    preload()
    _reply(replies, ready=os.getpid())
    serve(sys.stdin, replies)


if __name__ == "__main__":
    main()
