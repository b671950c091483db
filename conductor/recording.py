"""Recording: every tick's state variables to Parquet parts and a rerun ``.rrd``.

Rows are buffered in memory and flushed every ``flush_period`` seconds of run
time. Each flush writes a *closed* Parquet file ``log/part-NNNNN.parquet`` (one
column per variable, plus ``tick``; units and descriptions in the schema metadata,
see :mod:`conductor.log_schema`), so a crash or an e-stop can lose at most
the unflushed rows, and :meth:`Recorder.close` — called on every exit path —
flushes those too. Files are written by a background thread, so a flush costs
the control loop one buffer copy, not the Parquet encoding. ``pandas.read_parquet(DIR / "log")`` reads the whole run.
The same rows go to rerun as scalar series under ``state/<variable path>`` on
the ``sim_time`` timeline.
"""

from __future__ import annotations

import fnmatch
import queue
import threading
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import rerun as rr

from conductor.config import RecordConfig
from conductor.log_schema import arrow_schema
from conductor.state import Schema, State

#: Called by the writer thread with each flushed block: (rows (n, len(schema)), the block's
#: ``sim_time`` index, the recording). Logs extra rerun columns computed from the rows.
ColumnLogger = Callable[[np.ndarray, Sequence[rr.TimeColumn], rr.RecordingStream], None]


def entity_path(variable: str) -> str:
    """Rerun entity of a state variable: ``joint.LHP.pos`` → ``state/joint/LHP/pos``."""
    return "state/" + variable.replace(".", "/")


class Recorder:
    """Writes a run's state variables as they are produced.

    Args:
        schema: the run's variables (column order).
        out_dir: output directory; ``log/`` and ``run.rrd`` are created inside.
        config: what to write and how often to flush.
        period: control period [s], to size the flush buffer.
        application: rerun application id.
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
        self.log_dir = self.out_dir / "log"
        self._arrow_schema = arrow_schema(schema)  # units and descriptions per column (conductor/log_schema.py)
        if config.parquet:
            self.log_dir.mkdir(parents=True, exist_ok=True)
            for old in self.log_dir.glob("part-*.parquet"):
                old.unlink()
        self.rec: rr.RecordingStream | None = None
        self._rerun_columns: list[tuple[int, str]] = []
        self._points2d: list[tuple[str, int, int]] = []
        self._column_loggers: list[ColumnLogger] = []
        if config.rerun:
            self.out_dir.mkdir(parents=True, exist_ok=True)
            self.rec = rr.RecordingStream(application)
            self.rec.save(str(self.out_dir / "run.rrd"))
            self._rerun_columns = [
                (i, entity_path(n)) for i, n in enumerate(schema.names)
                if any(fnmatch.fnmatchcase(n, p) for p in config.include)
            ]
        self._queue: queue.Queue = queue.Queue()
        self._error: BaseException | None = None
        self._writer = threading.Thread(target=self._write_loop, name="conductor-recorder", daemon=True)
        self._writer.start()

    def add_points2d(self, entity: str, x: str, y: str) -> None:
        """Also log variables ``x`` and ``y`` as a moving 2D point ``entity`` (top views)."""
        self._points2d.append((entity, self.schema.index(x), self.schema.index(y)))

    def add_column_logger(self, logger: ColumnLogger) -> None:
        """Also call ``logger`` on every flushed block, in the writer thread (e.g. the 3D robot)."""
        self._column_loggers.append(logger)

    def log_static(self, entity: str, archetype: object) -> None:
        """Log timeless geometry (planned footprints, terrain outline) to the recording."""
        if self.rec is not None:
            self.rec.log(entity, archetype, static=True)

    def record(self, tick: int, state: State) -> None:
        """Buffer one tick; flush when the buffer is full."""
        self._rows[self._count] = state.values
        self._ticks[self._count] = tick
        self._count += 1
        if self._count == self.capacity:
            self.flush()

    def flush(self) -> None:
        """Hand the buffered rows to the writer thread (a new Parquet part, rerun columns)."""
        n = self._count
        if n == 0:
            return
        self._queue.put((self._rows[:n].copy(), self._ticks[:n].copy()))
        self._count = 0

    def _write_loop(self) -> None:
        while (item := self._queue.get()) is not None:
            try:
                self._write(*item)
            except BaseException as exc:  # reported by close(); keep draining so close() cannot hang
                self._error = self._error or exc

    def _write(self, rows: np.ndarray, ticks: np.ndarray) -> None:
        if self.config.parquet:
            arrays = [pa.array(ticks)] + [pa.array(rows[:, i]) for i in range(rows.shape[1])]
            table = pa.Table.from_arrays(arrays, schema=self._arrow_schema)
            pq.write_table(table, self.log_dir / f"part-{self._parts:05d}.parquet")
            self._parts += 1
        if self.rec is not None:
            times = rows[:, self.schema.index("time")]
            index = [rr.TimeColumn("sim_time", duration=times)]
            for i, path in self._rerun_columns:
                rr.send_columns(path, indexes=index, columns=rr.Scalars.columns(scalars=rows[:, i]),
                                recording=self.rec)
            for entity, ix, iy in self._points2d:
                points = rr.Points2D.columns(positions=rows[:, [ix, iy]])
                rr.send_columns(entity, indexes=index, columns=points, recording=self.rec)
            for logger in self._column_loggers:
                logger(rows, index, self.rec)
            self.rec.flush()
        self.rows_written += len(rows)

    def close(self) -> None:
        """Flush what is left, wait for the writer and finish the ``.rrd`` (safe to call twice).

        Raises:
            OSError (or whatever the writer hit): after everything writable was written.
        """
        if self._writer.is_alive():
            self.flush()
            self._queue.put(None)
            self._writer.join()
        if self.rec is not None:
            self.rec.flush()
            self.rec.disconnect()
            self.rec = None
        if self._error is not None:
            error, self._error = self._error, None
            raise error
