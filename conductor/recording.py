"""Recording: every tick's state variables to Parquet parts and a rerun ``.rrd``.

Rows are buffered in memory and flushed every ``flush_period`` seconds of run
time. Each flush writes a *closed* Parquet file ``log/part-NNNNN.parquet`` (one
column per variable, plus ``tick``; units and descriptions in the schema metadata,
see :mod:`conductor.log_schema`), so a crash or an e-stop can lose at most
the unflushed rows, and :meth:`Recorder.close` — called on every exit path —
flushes those too. Files are written by a background thread, so a flush costs
the control loop one buffer copy, not the Parquet encoding. ``pandas.read_parquet(DIR / "log")`` reads the whole run.
The same rows go to rerun as scalar series under ``state/<variable path>`` on
the ``sim_time`` timeline; :meth:`Recorder.log_at` queues other timed logs (camera
frames, :mod:`conductor.camera`) to the same writer thread.

When writing fails (disk full, a file size limit), the first failure is kept
as :attr:`Recorder.failure` and the next :meth:`Recorder.record` raises it, so
the run stops within a tick or two of it, naming the file and the errno:

- a Parquet part is written under a hidden name and renamed when complete, so
  ``log/`` never holds a half-written part; a failed part is removed and later
  parts are not attempted;
- before each flush the free space of the output file system is compared with
  :data:`HEADROOM` flushes (the largest seen so far): below that the run stops
  *before* the disk is full, so the last rows, the ``.rrd`` footer and
  ``summary.json`` still fit and the ``.rrd`` stays valid; flushes the loop
  queued before it saw the failure go to Parquet only (the ``.rrd`` rows, with
  the 3D robot, are the large part), so a fast loop cannot spend that room;
- a rerun write error cannot be caught from Python (rerun 0.41 logs it and its
  file writer thread ends); it shows as a flush that fails or does not finish
  within :data:`RERUN_FLUSH_TIMEOUT`. The stream is then abandoned: after such a
  failure every further flush, the disconnect and even dropping the stream wait
  forever, so it is kept alive and rerun's exit hook is removed
  (:func:`_abandon`). The ``.rrd`` keeps what was written before the error.
"""

from __future__ import annotations

import ctypes
import errno
import fnmatch
import functools
import os
import queue
import resource
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import rerun as rr

from conductor.config import RecordConfig
from conductor.errors import RecordError
from conductor.log_schema import arrow_schema
from conductor.state import Schema, State

#: Called by the writer thread with each flushed block: (rows (n, len(schema)), the block's
#: ``sim_time`` index, the recording). Logs extra rerun columns computed from the rows.
ColumnLogger = Callable[[np.ndarray, Sequence[rr.TimeColumn], rr.RecordingStream], None]

#: Free space kept on the output file system, in flushes (the largest so far).
HEADROOM = 3
#: A rerun flush that takes longer than this [s] counts as a failed recording.
RERUN_FLUSH_TIMEOUT = 5.0
#: Rerun's description of a scalar series column (what ``rr.Scalars.columns`` sends).
SCALARS = {b"rerun:kind": b"data", b"rerun:archetype": b"rerun.archetypes.Scalars",
           b"rerun:component": b"Scalars:scalars", b"rerun:component_type": b"rerun.components.Scalar"}


def entity_path(variable: str) -> str:
    """Rerun entity of a state variable: ``joint.LHP.pos`` → ``state/joint/LHP/pos``."""
    return "state/" + variable.replace(".", "/")


def _error_text(code: int | None) -> str:
    return f"{os.strerror(code)} (errno {code} {errno.errorcode.get(code, '?')})" if code else "unknown error"


def _rerun_schema(names: Sequence[str]) -> pa.Schema:
    """Arrow schema of the rerun record batch: the ``sim_time`` index, then one scalar series per variable."""
    index = pa.field("sim_time", pa.duration("ns"),
                     metadata={b"rerun:kind": b"index", b"rerun:index_name": b"sim_time"})
    series = [pa.field(f"{entity_path(n)}:Scalars:scalars", pa.list_(pa.float64()),
                       metadata={**SCALARS, b"rerun:entity_path": entity_path(n).encode()}) for n in names]
    return pa.schema([index, *series])


def _abandon(stream: rr.RecordingStream) -> None:
    """Keep a failed rerun stream alive for good and drop rerun's exit hook, so exiting cannot hang on it."""
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(stream))
    rr.unregister_shutdown()


class Recorder:
    """Writes a run's state variables as they are produced.

    Args:
        schema: the run's variables (column order).
        out_dir: output directory; ``log/`` and ``run.rrd`` are created inside.
        config: what to write and how often to flush.
        period: control period [s], to size the flush buffer.
        application: rerun application id.

    Attributes:
        rows_written: rows in the log (Parquet when enabled, else rerun).
        last_tick: the latest tick recorded (-1 before the first).
        failure: the first write failure, or None.
        close_seconds: wall time :meth:`close` took: the writer's backlog, the last part and the
            ``.rrd`` footer [s].
        close_cpu_seconds: CPU time of the process (every thread) during :meth:`close` [s].
    """

    def __init__(self, schema: Schema, out_dir: Path, config: RecordConfig, period: float,
                 application: str = "conductor"):
        self.schema = schema
        self.out_dir = Path(out_dir)
        self.config = config
        self.capacity = max(1, int(round(config.flush_period / period)))
        self._rows = np.empty((self.capacity, len(schema)))
        self._ticks = np.empty(self.capacity, dtype=np.int64)
        self._count = 0
        self._parts = 0
        self.rows_written = 0
        self.last_tick = -1
        self.failure: RecordError | None = None
        self.close_seconds = 0.0
        self.close_cpu_seconds = 0.0
        self._largest_flush = 0
        self.log_dir = self.out_dir / "log"
        self.rrd_path = self.out_dir / "run.rrd"
        self._parquet = config.parquet
        self._arrow_schema = self._parquet_schema()
        if config.parquet:
            self.log_dir.mkdir(parents=True, exist_ok=True)
        self.rec: rr.RecordingStream | None = None
        self._rerun_columns: list[int] = []
        self._rerun_schema: pa.Schema | None = None
        self._points2d: list[tuple[str, int, int]] = []
        self._column_loggers: list[ColumnLogger] = []
        if config.rerun:
            self.out_dir.mkdir(parents=True, exist_ok=True)
            self.rec = rr.RecordingStream(application)
            self.rec.save(str(self.rrd_path))
            self._rerun_columns = [i for i, n in enumerate(schema.names)
                                   if any(fnmatch.fnmatchcase(n, p) for p in config.include)]
            self._rerun_schema = _rerun_schema([schema.names[i] for i in self._rerun_columns])
        self._queue: queue.Queue = queue.Queue()
        self._writer = threading.Thread(target=self._write_loop, name="conductor-recorder", daemon=True)
        self._writer.start()

    def _parquet_schema(self) -> pa.Schema:
        """Arrow schema of every part: ``tick`` then one float64 column per variable, in schema order,
        with units and descriptions per column (:mod:`conductor.log_schema`)."""
        return arrow_schema(self.schema)

    @property
    def recorded(self) -> list[str]:
        """What this recorder writes, as paths for messages (``log/``, ``run.rrd``)."""
        return [str(p) for p, on in ((self.log_dir, self.config.parquet), (self.rrd_path, self.config.rerun)) if on]

    def add_points2d(self, entity: str, x: str, y: str) -> None:
        """Also log variables ``x`` and ``y`` as a moving 2D point ``entity`` (top views)."""
        self._points2d.append((entity, self.schema.index(x), self.schema.index(y)))

    def add_column_logger(self, logger: ColumnLogger) -> None:
        """Also call ``logger`` on every flushed block, in the writer thread (e.g. the 3D robot)."""
        self._column_loggers.append(logger)

    def log_at(self, entity: str, sim_time: float, make: Callable[[], object]) -> None:
        """Log the archetype ``make()`` to ``entity`` at ``sim_time`` [s], built and sent by the writer
        thread in turn with the row blocks (camera frames: their compression stays off the control loop)."""
        if self.rec is not None:
            self._queue.put(functools.partial(self._log_timed, entity, sim_time, make))

    def _log_timed(self, entity: str, sim_time: float, make: Callable[[], object]) -> None:
        if self.rec is not None:
            self.rec.set_time("sim_time", duration=sim_time)
            self.rec.log(entity, make())

    def log_static(self, entity: str, archetype: object) -> None:
        """Log timeless geometry (planned footprints, terrain outline) to the recording."""
        if self.rec is not None:
            self.rec.log(entity, archetype, static=True)

    def record(self, tick: int, state: State) -> None:
        """Buffer one tick; flush when the buffer is full.

        Raises:
            RecordError: an earlier flush failed (:attr:`failure`); the run must stop. The
                tick is still buffered, for :meth:`close` to write where it can.
        """
        self._rows[self._count] = state.values
        self._ticks[self._count] = self.last_tick = tick
        self._count += 1
        if self._count == self.capacity:
            self.flush()
        if self.failure is not None:
            raise self.failure

    @property
    def pending(self) -> int:
        """Flushes handed to the writer thread and not yet written (its queue depth)."""
        return self._queue.qsize()

    def flush(self) -> None:
        """Hand the buffered rows to the writer thread (a new Parquet part, rerun columns)."""
        n = self._count
        if n == 0:
            return
        self._queue.put((self._rows[:n].copy(), self._ticks[:n].copy()))
        self._count = 0

    def _fail(self, error: RecordError) -> None:
        if self.failure is None:
            error.tick = self.last_tick
            self.failure = error

    def _write_loop(self) -> None:
        while (item := self._queue.get()) is not None:
            try:
                if callable(item):  # a timed log of :meth:`log_at`
                    item()
                else:
                    self._write(*item)
            except BaseException as exc:  # a bug here must still stop the run, and close() must not hang
                self._fail(RecordError(f"{self.out_dir}: recorder failed: {type(exc).__name__}: {exc}",
                                       file=str(self.out_dir)))

    def _write(self, rows: np.ndarray, ticks: np.ndarray) -> None:
        failed_before = self.failure is not None
        self._check_space(rows.nbytes)
        written, rrd_before, parts_bytes = 0, self._rrd_size(), 0
        if self._parquet:
            written, parts_bytes = self._write_part(rows, ticks)
        if self.rec is not None and not failed_before:
            sent = self._send_rerun(rows)
            written = written if self.config.parquet else sent
        self._largest_flush = max(self._largest_flush, parts_bytes + self._rrd_size() - rrd_before)
        self.rows_written += written

    def _check_space(self, estimate: int) -> None:
        """Fail (but still write this flush) when less than :data:`HEADROOM` flushes fit on the disk."""
        stat = os.statvfs(self.out_dir)
        free, need = stat.f_bavail * stat.f_frsize, HEADROOM * max(self._largest_flush, estimate)
        if free < need and self.failure is None:
            self._fail(RecordError(
                f"{self.out_dir}: {free // 1024} KiB free on its file system, less than the {need // 1024} KiB of "
                f"{HEADROOM} more flushes: stopped before {_error_text(errno.ENOSPC)}",
                file=str(self.out_dir), errno=errno.ENOSPC))

    def _write_part(self, rows: np.ndarray, ticks: np.ndarray) -> tuple[int, int]:
        """Write one part; (rows, bytes) written."""
        path = self.log_dir / f"part-{self._parts:05d}.parquet"
        partial = self.log_dir / f".part-{self._parts:05d}.parquet.partial"  # hidden: readers skip it
        arrays = [pa.array(ticks), *map(pa.array, np.ascontiguousarray(rows.T))]  # one copy, then no copy per column
        try:
            # no dictionary pages: float columns rarely repeat, and trying costs a quarter of the write
            pq.write_table(pa.Table.from_arrays(arrays, schema=self._arrow_schema), partial, use_dictionary=False)
            partial.replace(path)
        except OSError as exc:
            partial.unlink(missing_ok=True)
            self._parquet = False
            self._fail(RecordError(f"{path}: {_error_text(exc.errno)}", file=str(path), errno=exc.errno))
            return 0, 0
        self._parts += 1
        return len(rows), path.stat().st_size

    def _send_rerun(self, rows: np.ndarray) -> int:
        """Send rows to rerun and flush the file; rows sent.

        The scalar series go as one Arrow record batch, one column per entity, which rerun splits into
        one chunk per entity: what ``rr.send_columns`` of ``rr.Scalars`` per variable sends, in one call.
        """
        times = rows[:, self.schema.index("time")]
        index = [rr.TimeColumn("sim_time", duration=times)]
        if self._rerun_columns:
            offsets = pa.array(np.arange(len(rows) + 1, dtype=np.int32))  # one scalar per row
            series = [pa.ListArray.from_arrays(offsets, column)
                      for column in np.ascontiguousarray(rows[:, self._rerun_columns].T)]
            batch = pa.RecordBatch.from_arrays([index[0].as_arrow_array(), *series], schema=self._rerun_schema)
            rr.send_record_batch(batch, recording=self.rec)
        for entity, ix, iy in self._points2d:
            points = rr.Points2D.columns(positions=rows[:, [ix, iy]])
            rr.send_columns(entity, indexes=index, columns=points, recording=self.rec)
        for logger in self._column_loggers:
            logger(rows, index, self.rec)
        return len(rows) if self._flush_rerun() else 0

    def _flush_rerun(self) -> bool:
        """Flush the ``.rrd``; on failure abandon the stream and keep a :class:`RecordError`."""
        try:
            self.rec.flush(timeout_sec=RERUN_FLUSH_TIMEOUT)
            return True
        except Exception as exc:  # rerun raises RuntimeError for a dead writer and for a timeout
            code = self._likely_errno()
            _abandon(self.rec)
            self.rec = None
            self._fail(RecordError(f"{self.rrd_path}: rerun stopped writing ({exc}): likely {_error_text(code)}; "
                                   "the recording keeps what was written before", file=str(self.rrd_path), errno=code))
            return False

    def _rrd_size(self) -> int:
        try:
            return self.rrd_path.stat().st_size
        except OSError:
            return 0

    def _likely_errno(self) -> int | None:
        """Why rerun could not write: a full file system or the file size limit (rerun does not say)."""
        stat = os.statvfs(self.out_dir)
        if stat.f_bavail * stat.f_frsize < 64 * 1024:
            return errno.ENOSPC
        limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
        if limit != resource.RLIM_INFINITY and self._rrd_size() >= limit - 64 * 1024:
            return errno.EFBIG
        return None

    def close(self) -> None:
        """Flush what is left, wait for the writer and finish the ``.rrd`` (safe to call twice).

        Never raises: a failure is left in :attr:`failure` for the caller to report.
        """
        start, cpu_start = time.perf_counter(), time.process_time()
        if self._writer.is_alive():
            self.flush()
            self._queue.put(None)
            self._writer.join()
        if self.rec is not None and self._flush_rerun():
            self.rec.disconnect()  # writes the footer: the flush just proved the file writer alive
        self.rec = None
        self.close_seconds += time.perf_counter() - start
        self.close_cpu_seconds += time.process_time() - cpu_start
