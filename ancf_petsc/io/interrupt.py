"""Stopping a run cleanly: SIGINT and SIGTERM, agreed by all ranks at the same step.

A signal reaches the ranks of an MPI job at different moments (mpirun forwards SIGTERM to
every rank; a batch system may signal one process), so a rank must not stop on its own: the
others would wait forever in their next collective call. The handler only records the
signal; the observer calls :meth:`StopRequests.check` after every accepted step, one
Allreduce (MAX) of one integer, and every rank raises :class:`RunInterrupted` at the same step
when any rank has a pending signal or a local failure (rank 0 could not write the results).

A second signal while the first is pending stops the process at once with the default action
of the signal (for a run stuck in a long solve): the partial result file then holds what was
flushed, which the first signal has already done (``on_signal``).
"""

from __future__ import annotations

import signal
import sys

import numpy as np

SIGNALS = (signal.SIGINT, signal.SIGTERM)
"""The signals that stop a run cleanly."""

_FAILURE = 1 << 20
"""Stop code of a local failure (larger than any signal number, so it wins the MAX)."""


class RunInterrupted(Exception):
    """Raised by an observer to stop a run. ``reason`` says why ("interrupted by SIGTERM");
    ``signum`` is the signal (None for another cause), ``status`` the exit status to use
    (128 + signal number, the shell convention; 1 otherwise)."""

    def __init__(self, reason: str, signum: int | None = None):
        super().__init__(reason)
        self.reason, self.signum = reason, signum
        self.status = 128 + signum if signum else 1


def find_interruption(exc: BaseException | None) -> RunInterrupted | None:
    """The :class:`RunInterrupted` that caused ``exc``, following ``__cause__`` and an
    unsuppressed ``__context__`` (an integrator may wrap an observer's exception, e.g. PETSc
    TS turns it into a PETSc.Error and the integrator into an IntegrationError)."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, RunInterrupted):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or (None if exc.__suppress_context__ else exc.__context__)
    return None


class StopRequests:
    """Context manager: SIGINT/SIGTERM handlers for the duration of a run (restored on exit).

    ``comm`` is an mpi4py communicator; ``on_signal(reason)`` is called from the handler on
    the first signal (rank 0 uses it to flush and mark the partial result at once, in case the
    clean stop is cut short: Open MPI's mpirun sends SIGKILL 1 s after forwarding SIGTERM).
    """

    def __init__(self, comm, on_signal=None, stream=None):
        self.comm = comm
        self.on_signal = on_signal
        self.stream = stream if stream is not None else sys.stderr
        self.pending: int | None = None
        self.failure: str | None = None
        self._saved: dict = {}
        self._send = np.zeros(1, dtype=np.int64)
        self._recv = np.zeros(1, dtype=np.int64)
        self._max = None
        if comm is not None and comm.size > 1:
            from mpi4py import MPI
            self._max = MPI.MAX

    def __enter__(self):
        for s in SIGNALS:
            self._saved[s] = signal.signal(s, self._handler)
        return self

    def __exit__(self, *exc):
        for s, h in self._saved.items():
            signal.signal(s, h)
        self._saved.clear()
        return False

    def _say(self, text: str):
        if self.comm is None or self.comm.rank == 0:
            self.stream.write(f"\nancf-petsc: {text}\n")
            self.stream.flush()

    def _handler(self, signum, frame):
        name = signal.Signals(signum).name
        if self.pending is not None:              # the second signal: stop now
            self._say(f"second {name}: stopping at once")
            signal.signal(signum, signal.SIG_DFL)
            signal.raise_signal(signum)
            return
        self.pending = signum
        self._say(f"{name} received: stopping after the current step (send it again to stop "
                  "at once)")
        if self.on_signal is not None:
            self.on_signal(f"interrupted by {name}")

    def fail(self, reason: str):
        """Record a local failure; every rank stops at the next :meth:`check`."""
        if self.failure is None:
            self.failure = reason

    def check(self):
        """Collective: raise :class:`RunInterrupted` on every rank if any rank has a pending
        signal or a failure. One Allreduce of one integer (none on one rank)."""
        code = _FAILURE if self.failure is not None else (self.pending or 0)
        if self._max is not None:
            self._send[0] = code
            self.comm.Allreduce(self._send, self._recv, op=self._max)
            code = int(self._recv[0])
        if code == 0:
            return
        if code == _FAILURE:
            raise RunInterrupted(self.failure or "another rank failed")
        raise RunInterrupted(f"interrupted by {signal.Signals(code).name}", signum=code)
