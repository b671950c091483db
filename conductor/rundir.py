"""The output directory of a run: one run at a time, earlier outputs archived, a registry of live runs.

:func:`claim` takes an output directory for one run, before the driver is opened:

1. the directory is created (``--out`` naming a file, or a place that cannot be
   written, is bad input: :class:`~conductor.errors.ConfigError`, exit 2);
2. its lock file :data:`LOCK` is locked with ``flock``; a live run holding it
   is named in the error (pid, config, script, start time). The kernel drops the
   lock when the process dies, however it dies, so a stale lock never blocks;
3. the outputs of an earlier run (:data:`OUTPUTS`) move to ``archive/<end time>/``,
   so an earlier ``summary.json`` never looks current and Parquet parts of two
   runs (two schemas) never share ``log/``;
4. :data:`RESERVE` bytes are set aside (where the file system allows) so that
   ``summary.json`` can still be written when something else fills the disk;
5. the run is entered in the registry of live runs (:func:`registry_dir`), which
   ``conductor estop`` reads to reach every run of this user on this machine.

:meth:`RunDir.release` undoes 4, 5 and the lock, on every exit path.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from conductor.errors import ConfigError

#: Lock file inside the output directory; holds the owning run's :class:`RunInfo`.
LOCK = ".conductor.lock"
#: Space kept free for ``summary.json`` until it is written.
RESERVE_FILE = ".conductor.reserve"
#: Bytes reserved for ``summary.json`` (a walk's summary is about 10 KiB).
RESERVE = 128 * 1024
#: What a run writes; these are archived before the next run into the same directory.
OUTPUTS = ("summary.json", "log", "run.rrd")
#: Folder of earlier runs' outputs, one subfolder per run.
ARCHIVE = "archive"


@dataclass(frozen=True)
class RunInfo:
    """Who owns an output directory (the lock file and the registry entry hold this as JSON).

    Attributes:
        pid: process id of the run.
        out: absolute output directory.
        config: config file of the run.
        script: script file of the run.
        started: start time, ISO 8601 local time.
    """

    pid: int
    out: str
    config: str
    script: str
    started: str

    def describe(self) -> str:
        """One line for messages: pid, config, script and start time."""
        return f"pid {self.pid} ({self.config} {self.script}, started {self.started})"

    @classmethod
    def parse(cls, text: str) -> RunInfo | None:
        """The info in a lock file or registry entry; None when it is unreadable."""
        try:
            data = json.loads(text)
            return cls(int(data["pid"]), str(data["out"]), str(data["config"]), str(data["script"]),
                       str(data["started"]))
        except (ValueError, KeyError, TypeError):
            return None


def registry_dir() -> Path:
    """Where live runs register: ``$XDG_RUNTIME_DIR/conductor/runs``, else ``/tmp/conductor-<uid>/runs``.

    Per user, mode 0700: only this user's runs are listed, and only this user (or
    root) may signal them anyway.
    """
    base = os.environ.get("XDG_RUNTIME_DIR")
    root = Path(base) / "conductor" if base else Path("/tmp") / f"conductor-{os.getuid()}"
    return root / "runs"


def _private_dir(path: Path) -> Path:
    """``path`` created 0700; refuse it (and its parent) if another user owns them."""
    path.mkdir(parents=True, exist_ok=True, mode=0o700)
    for directory in (path.parent, path):
        owner = directory.stat().st_uid
        if owner != os.getuid():  # e.g. a /tmp/conductor-<uid> planted by someone else
            raise PermissionError(errno.EPERM, f"owned by uid {owner}, not by this user", str(directory))
    return path


def _lock_holder(lock: Path) -> RunInfo | None:
    """The live run holding ``lock``, or None when no process holds it."""
    try:
        fd = os.open(lock, os.O_RDONLY)
    except OSError:
        return None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return RunInfo.parse(os.pread(fd, 65536, 0).decode("utf-8", "replace")) or RunInfo(
                0, str(lock.parent), "?", "?", "?")
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


def holder(out_dir: str | Path) -> RunInfo | None:
    """The live run using ``out_dir``, or None."""
    return _lock_holder(Path(out_dir) / LOCK)


def live_runs() -> list[RunInfo]:
    """Every live run of this user on this machine (stale registry entries are removed)."""
    runs = []
    directory = registry_dir()
    for entry in sorted(directory.glob("*.json")) if directory.is_dir() else ():
        info = RunInfo.parse(entry.read_text(errors="replace"))
        live = holder(info.out) if info is not None else None
        if live is not None and live.pid == info.pid:
            runs.append(live)
        else:
            entry.unlink(missing_ok=True)
    return runs


def _os_error(path: Path, exc: OSError) -> ConfigError:
    name = errno.errorcode.get(exc.errno, "?") if exc.errno else "?"
    return ConfigError(f"--out {path}: cannot write there: {exc.strerror or exc} ({name})")


class RunDir:
    """An output directory owned by this run (see :func:`claim`).

    Attributes:
        path: the directory.
        info: this run's entry.
        archived: where the earlier run's outputs went, or None.
        warning: why the run is not in the registry of live runs, or None.
    """

    def __init__(self, path: Path, info: RunInfo, lock_fd: int, archived: Path | None):
        self.path = path
        self.info = info
        self.archived = archived
        self.warning: str | None = None
        self._lock_fd: int | None = lock_fd
        self._entry: Path | None = None

    def register(self) -> None:
        """Enter this run in the registry of live runs (``conductor estop`` finds it there).

        A registry that cannot be written only sets :attr:`warning`: ``conductor
        estop OUT_DIR`` still reaches the run through its lock file.
        """
        try:
            entry = _private_dir(registry_dir()) / f"{self.info.pid}.json"
            entry.write_text(json.dumps(asdict(self.info)) + "\n")
            self._entry = entry
        except OSError as exc:
            self.warning = (f"not registered for `conductor estop` without OUT_DIR ({registry_dir()}: "
                            f"{exc.strerror or exc}); `conductor estop {self.path}` still reaches it")

    def write_summary(self, text: str) -> Path:
        """Write ``summary.json`` atomically, using the reserved space first.

        Raises:
            OSError: it could not be written even so (the caller says so on stderr).
        """
        (self.path / RESERVE_FILE).unlink(missing_ok=True)
        target, partial = self.path / "summary.json", self.path / ".summary.json.partial"
        try:
            partial.write_text(text)
            partial.replace(target)
        except OSError:
            partial.unlink(missing_ok=True)
            raise
        return target

    def __enter__(self) -> RunDir:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()

    def release(self) -> None:
        """Leave the registry, free the reserve and unlock (safe to call twice)."""
        (self.path / RESERVE_FILE).unlink(missing_ok=True)
        if self._entry is not None:
            self._entry.unlink(missing_ok=True)
            self._entry = None
        if self._lock_fd is not None:
            os.close(self._lock_fd)  # closing drops the flock
            self._lock_fd = None


def claim(out_dir: str | Path, *, config: str, script: str) -> RunDir:
    """Take ``out_dir`` for this run: create, lock, archive earlier outputs, reserve space, register.

    The caller must :meth:`RunDir.release` it (or use it as a context manager).

    Raises:
        ConfigError: ``out_dir`` is a file or cannot be written, or another live run
            holds it (the message names that run).
    """
    path = Path(out_dir).absolute()
    if path.exists() and not path.is_dir():
        raise ConfigError(f"--out {path}: is a file, not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd = os.open(path / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise _os_error(path, exc) from None
    if not _lock(fd):
        other = RunInfo.parse(os.pread(fd, 65536, 0).decode("utf-8", "replace"))
        os.close(fd)
        who = other.describe() if other else "another run"
        raise ConfigError(f"--out {path}: in use by {who}; wait for it to end or choose another --out")
    info = RunInfo(os.getpid(), str(path), config, script, time.strftime("%Y-%m-%dT%H:%M:%S"))
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(asdict(info)) + "\n").encode(), 0)
        archived = _archive(path)
    except OSError as exc:
        os.close(fd)
        raise _os_error(path, exc) from None
    _reserve(path / RESERVE_FILE)
    run_dir = RunDir(path, info, fd, archived)
    run_dir.register()
    return run_dir


def _lock(fd: int, attempts: int = 5) -> bool:
    """Lock ``fd`` exclusively; retry briefly, since :func:`holder` probes with a shared lock for a moment."""
    for attempt in range(attempts):
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return True
        except BlockingIOError:
            if attempt + 1 < attempts:
                time.sleep(0.02)
    return False


def _reserve(path: Path) -> None:
    """Set :data:`RESERVE` bytes aside in ``path``; best effort (a file size limit may forbid it)."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        try:
            os.posix_fallocate(fd, 0, RESERVE)
        finally:
            os.close(fd)
    except OSError:
        path.unlink(missing_ok=True)


def _archive(path: Path) -> Path | None:
    """Move an earlier run's outputs to ``archive/<its end time>/``; return that folder."""
    present = [path / name for name in OUTPUTS if (path / name).exists()]
    if not present:
        return None
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(max(p.stat().st_mtime for p in present)))
    target = path / ARCHIVE / stamp
    suffix = 1
    while target.exists():
        target, suffix = path / ARCHIVE / f"{stamp}-{suffix}", suffix + 1
    target.mkdir(parents=True)
    for item in present:
        item.rename(target / item.name)
    return target
