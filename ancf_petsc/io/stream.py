"""Results written as they are made: the side file of a running simulation (DESIGN §6).

While a run goes on, rank 0 writes to the **partial file** ``<out stem>.partial.h5`` beside
the result file ``--out`` (same directory, hence the same file system, so that the final move
is an atomic rename). It is created before the first step with the provenance attributes,
``complete = false`` and a ``reason`` that holds for a process killed without warning
(:data:`KILLED`). Rows (``/time``, ``/probes/<name>``, the integrator's step log
``/integrator/<key>``) are kept in memory and **flushed** -- the chunked datasets resized,
the new rows written, ``H5Fflush`` -- after the first row, every :data:`FLUSH_ROWS` rows and
at least every :data:`FLUSH_SECONDS` seconds of wall time.

Why this survives ``kill -9``: between flushes no HDF5 call is made, so the file on disk is
the file as the last flush left it, which HDF5 guarantees consistent; it opens with plain
``h5py.File(path)`` and holds every row up to the last completed flush (no SWMR: a file
written in SWMR mode and killed does not open without ``h5clear``). A kill during a flush
itself (a few ms every few seconds) can leave that flush's rows as NaN, the datasets' fill
value, never the earlier rows (tests/io/test_kill.py measures both).

At the end, :meth:`ResultStream.close` writes the run summary and ``complete``; a complete file
is moved onto ``--out`` (an earlier result there is replaced only now), an incomplete one stays
at its partial path with ``complete = false`` and the reason. While the run goes on the file
is locked by HDF5; read it with ``h5py.File(path, "r", locking=False)``.
"""

from __future__ import annotations

import os
import time

import numpy as np

from .results import provenance_attributes, write_attributes

FLUSH_ROWS = 1000
"""Flush at the latest after this many rows of ``/time`` (bounds the memory of the buffer)."""
FLUSH_SECONDS = 5.0
"""Flush at the latest this many seconds of wall time after the previous flush."""
KILLED = ("the run did not finish and could not record why: it is still running, or it was "
          "killed (SIGKILL, out of memory, node failure); the rows are those of the last flush")
"""The ``reason`` of a partial file until the run records another one."""


def partial_path(out: str) -> str:
    """The partial file of result file ``out``: ``results/x.h5`` -> ``results/x.partial.h5``."""
    stem, ext = os.path.splitext(out)
    return f"{stem}.partial{ext or '.h5'}"


class _Series:
    """One appendable dataset: the rows not yet flushed, and the row count on disk."""

    def __init__(self, dataset):
        self.dataset = dataset
        self.rows: list = []
        self.written = dataset.shape[0]

    def flush(self):
        if not self.rows:
            return
        new = np.asarray(self.rows, dtype=self.dataset.dtype).reshape(
            (len(self.rows),) + self.dataset.shape[1:])
        n = self.written + len(new)
        self.dataset.resize(n, axis=0)
        self.dataset[self.written:n] = new
        self.written, self.rows = n, []


class ResultStream:
    """The partial file of one run (rank 0 only). Raises OSError if it cannot be created
    (an unwritable directory, or another run writing the same file: HDF5 locks it).

    ``series`` are declared with :meth:`add_series`, rows given with :meth:`append`;
    ``step_log()`` (optional) returns the integrator's per-step record, a dict of equal-length
    lists that grows during the run, streamed to ``/integrator/<key>``; ``command`` is the
    command line recorded (default: this process's).
    """

    def __init__(self, out: str, scene, flush_rows: int = FLUSH_ROWS,
                 flush_seconds: float = FLUSH_SECONDS, step_log=None, clock=time.monotonic,
                 command: str | None = None):
        import h5py

        self.out, self.path = out, partial_path(out)
        self.flush_rows, self.flush_seconds = max(1, int(flush_rows)), float(flush_seconds)
        self.step_log, self.clock = step_log, clock
        provenance = provenance_attributes(scene, command)    # first: it may start PETSc and MPI,
        # whose daemon (a singleton's orted) must not inherit the open, HDF5-locked file
        os.makedirs(os.path.dirname(os.path.abspath(self.path)), exist_ok=True)
        self.file = h5py.File(self.path, "w")
        self.series: dict[str, _Series] = {}
        self._log_written: dict[str, int] = {}
        self._pending = 0              # rows given since the last flush
        self._flushed = False          # a first flush of rows happened
        self._busy = False             # inside a method of this object (see mark)
        self.closed = False
        try:
            write_attributes(self.file, provenance)
            write_attributes(self.file, {"complete": False, "reason": KILLED})
            self.file.flush()
        except BaseException:
            self.file.close()
            raise
        self._last_flush = clock()

    # ------------------------------------------------------------------ writing
    def add_series(self, name: str, columns: int | None = None, attrs: dict | None = None):
        """An appendable float dataset ``name``: rows of ``columns`` values (None: scalars)."""
        shape = (0,) if columns is None else (0, columns)
        width = 1 if columns is None else max(1, columns)
        chunk_rows = max(64, 8192 // width)
        ds = self.file.create_dataset(name, shape=shape, maxshape=(None,) + shape[1:],
                                      chunks=(chunk_rows,) + shape[1:], dtype="f8",
                                      fillvalue=np.nan)
        write_attributes(ds, attrs or {})
        self.series[name] = _Series(ds)
        self.file.flush()

    def append(self, rows: dict):
        """Append one row to each named series (``{"time": t, "probes/tip": [x, y, z]}``);
        flushes when :data:`FLUSH_ROWS` rows are pending or :data:`FLUSH_SECONDS` have passed
        (and after the very first row)."""
        self._busy = True
        try:
            for name, row in rows.items():
                self.series[name].rows.append(row)
            self._pending += 1
            if (not self._flushed or self._pending >= self.flush_rows
                    or self.clock() - self._last_flush >= self.flush_seconds):
                self._flush()
        finally:
            self._busy = False

    def flush(self):
        self._busy = True
        try:
            self._flush()
        finally:
            self._busy = False

    def _flush(self):
        for s in self.series.values():
            s.flush()
        self._flush_step_log()
        self.file.flush()
        self._flushed = self._flushed or self._pending > 0
        self._pending = 0
        self._last_flush = self.clock()

    def _flush_step_log(self):
        log = self.step_log() if self.step_log is not None else None
        for key, values in (log or {}).items():
            name = f"integrator/{key}"
            if name not in self.series:
                self.add_series(name)
            done = self._log_written.get(key, 0)
            self.series[name].rows.extend(values[done:])
            self._log_written[key] = len(values)
            self.series[name].flush()

    def snapshot(self) -> dict:
        """Every row given so far (flushed or not) of every series but the integrator's step
        log (which the integrator's own state holds): {name: array} (for checkpoints)."""
        out = {}
        for name, s in self.series.items():
            if name.startswith("integrator/"):
                continue
            done = s.dataset[:s.written]
            new = np.asarray(s.rows, dtype=np.float64).reshape((len(s.rows),) + done.shape[1:])
            out[name] = np.concatenate([done, new])
        return out

    def preload(self, series: dict):
        """Rows recorded before a restart ({name: array}, :meth:`snapshot`), ahead of the new
        ones; flushed at once."""
        for name, rows in series.items():
            if name not in self.series:
                self.add_series(name, None if np.ndim(rows) == 1 else np.shape(rows)[1])
            self.series[name].rows.extend(np.asarray(rows))
        self.flush()

    def rows(self, name: str = "time") -> int:
        """Rows of ``name`` given so far (flushed or not)."""
        s = self.series[name]
        return s.written + len(s.rows)

    # ------------------------------------------------------------------ ending
    def mark(self, reason: str):
        """Flush and set ``reason`` now (from a signal handler: skipped when the signal arrived
        inside this object, whose next flush or close comes soon anyway)."""
        if self._busy or self.closed:
            return
        self._busy = True
        try:
            self._flush()
            write_attributes(self.file, {"reason": f"{reason}; the run was stopping at the end "
                                                   "of its step when this was written"})
            self.file.flush()
        finally:
            self._busy = False

    def close(self, complete: bool, reason: str = "", attrs: dict | None = None) -> str:
        """Flush, write ``attrs`` (the run summary, ...) and ``complete``; move a complete file
        onto the result path. Returns the path of the file."""
        self._busy = True
        try:
            self._flush()
            write_attributes(self.file, attrs or {})
            write_attributes(self.file, {"complete": bool(complete)})
            if complete:
                if "reason" in self.file.attrs:
                    del self.file.attrs["reason"]
            else:
                write_attributes(self.file, {"reason": reason})
            self.file.close()
            self.closed = True
            if complete:
                os.replace(self.path, self.out)
                return self.out
            return self.path
        finally:
            self._busy = False

    def abandon(self, reason: str):
        """Best effort after an unexpected error: record the reason, close, keep the file."""
        try:
            if not self.closed:
                self.close(False, reason)
        except Exception:               # the original error is the one to report
            pass
