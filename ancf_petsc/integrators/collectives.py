"""The reductions that steer a run, in one place (every integrator uses these).

Every rank gets the same value, so every rank takes the same decision (accept a step, stop
an iteration, repartition). Maxima and logical reductions are exact. **Sums are
reproducible**: their value does not depend on the number of ranks or on how the entries
are distributed, only on the entries themselves, so an adaptive run takes the same decisions
on 1 and N ranks whenever it is handed the same numbers (issue 13; a plain ``MPI_Allreduce``
adds the partial sums of the ranks in rank order, and its round-off changes with the
partition).

:func:`reproducible_sum` follows the one-pass error-free extraction of Demmel & Nguyen
(*Fast reproducible floating-point summation*, ARITH 2013): with M the global max |x_i|
and n the global count, σ = 2^⌈log2(2nM)⌉ and q_i = fl(σ + x_i) − σ splits x_i exactly
into q_i (a multiple of ulp(σ)/2) and r_i = x_i − q_i; the sum of the q_i is exact in any
order (it is a multiple of ulp(σ)/2 below σ), so each rank sums its own q_i, the partial
sums add exactly across ranks, and the residuals r_i (|r_i| ≤ ulp(σ)/2) go to the next fold.
Two folds leave an absolute error below n · 2^-52 · ulp(σ₁)/2 ≈ 2^-100 n² M (the last
residuals are dropped, the same way on every partition).
"""

from __future__ import annotations

import math

import numpy as np
from mpi4py import MPI
from numba import njit

from .. import jit  # noqa: F401  (package cache key: before any @njit)

__all__ = ["Collectives", "reproducible_sum", "fold_sums"]

FOLDS = 2


def fold_sums(x: np.ndarray, M: float, n: int, folds: int = FOLDS) -> np.ndarray:
    """The exact per-fold sums of this rank's entries ``x`` given the global max |x| (M)
    and count (n); summing them over the ranks is exact. Pure (no communication)."""
    out = np.zeros(folds)
    if M == 0.0 or not np.isfinite(M):
        out[0] = np.sum(x) if not np.isfinite(M) else 0.0   # NaN/Inf propagate
        return out
    r = np.asarray(x, dtype=np.float64)
    # bound of every later partial sum: n · (M + ulp) < σ
    e = math.ceil(math.log2(2.0 * n * M)) + 1
    for k in range(folds):
        sigma = math.ldexp(1.0, e)
        q = (sigma + r) - sigma
        out[k] = float(np.sum(q))            # exact: multiples of ulp(σ)/2, |Σ| < σ
        r = r - q                            # exact residual, |r| ≤ ulp(σ)/2 = 2^(e−53)
        e = e - 52 + math.ceil(math.log2(2.0 * n))
    return out


@njit(cache=True)
def fold_sums_rows(x, M, n, folds=FOLDS):
    """:func:`fold_sums` of every row of the (k, n_local) array ``x`` at once (row maxima
    ``M``, global count ``n``): (k, folds), the same numbers as row by row (IEEE order: no
    fastmath, so that q = fl(σ + r) − σ is an exact extraction)."""
    k, m = x.shape
    out = np.zeros((k, folds))
    r = np.empty(m)
    grow = math.ceil(math.log2(2.0 * n))
    for i in range(k):
        if not (M[i] > 0.0 and M[i] < np.inf):     # zero rows; NaN/Inf propagate
            if not M[i] == 0.0:
                out[i, 0] = np.sum(x[i])
            continue
        e = math.ceil(math.log2(2.0 * n * M[i])) + 1
        r[:] = x[i]
        for f in range(folds):
            s = 2.0 ** e
            acc = 0.0
            for j in range(m):
                q = (s + r[j]) - s
                acc += q
                r[j] -= q
            out[i, f] = acc
            e = e - 52 + grow
    return out


def reproducible_sum(x: np.ndarray, comm=None) -> float:
    """Σ x_i over the local arrays of all ranks of ``comm`` (mpi4py comm or None = serial),
    independent of the partition (module docstring)."""
    x = np.asarray(x, dtype=np.float64).ravel()
    local_max = float(np.max(np.abs(x))) if x.size else 0.0
    if comm is None or comm.size == 1:
        M, n = local_max, x.size
    else:
        M = comm.allreduce(local_max, op=MPI.MAX)
        n = comm.allreduce(x.size, op=MPI.SUM)
    parts = fold_sums(x, M, max(n, 1))
    if comm is not None and comm.size > 1:
        total = np.empty_like(parts)
        comm.Allreduce(parts, total, op=MPI.SUM)
        parts = total
    s = 0.0
    for p in parts:                          # fixed order on every rank
        s += p
    return s


class Collectives:
    """Reductions over the ranks of a PETSc communicator, identical on every rank."""

    def __init__(self, comm):
        self.comm = comm.tompi4py() if hasattr(comm, "tompi4py") else comm
        self.size = self.comm.size
        self.rank = self.comm.rank

    # ------------------------------------------------------------------ exact reductions
    def max(self, x: float) -> float:
        return x if self.size == 1 else self.comm.allreduce(x, op=MPI.MAX)

    def max_array(self, a: np.ndarray) -> np.ndarray:
        """Element-wise maximum of a small array over the ranks."""
        a = np.asarray(a, dtype=np.float64)
        if self.size == 1:
            return a
        out = np.empty_like(a)
        self.comm.Allreduce(a, out, op=MPI.MAX)
        return out

    def all(self, flag: bool) -> bool:
        return bool(flag) if self.size == 1 else bool(self.comm.allreduce(bool(flag), op=MPI.LAND))

    def any(self, flag: bool) -> bool:
        return bool(flag) if self.size == 1 else bool(self.comm.allreduce(bool(flag), op=MPI.LOR))

    def count(self, k: int) -> int:
        """Σ of integers (exact)."""
        return int(k) if self.size == 1 else int(self.comm.allreduce(int(k), op=MPI.SUM))

    def all_finite(self, *arrays) -> bool:
        return self.all(all(bool(np.all(np.isfinite(a))) for a in arrays))

    # ------------------------------------------------------------------ reproducible sums
    def sum(self, x: np.ndarray) -> float:
        """Σ of the local arrays, independent of the partition."""
        return reproducible_sum(x, self.comm)

    def norm2(self, x: np.ndarray) -> float:
        """Euclidean norm of the distributed vector with local entries ``x`` (reproducible)."""
        x = np.asarray(x, dtype=np.float64)
        return math.sqrt(self.sum(x * x))

    def norms2(self, rows: np.ndarray) -> np.ndarray:
        """Euclidean norms of the rows of a (k, n_local) array (reproducible; the same
        values as :meth:`norm2` row by row, in two reductions for all rows)."""
        sq = np.atleast_2d(np.asarray(rows, dtype=np.float64)) ** 2
        k = sq.shape[0]
        M = sq.max(axis=1, initial=0.0)
        n = sq.shape[1]
        if self.size > 1:
            mx = np.empty_like(M)
            self.comm.Allreduce(M, mx, op=MPI.MAX)
            M, n = mx, self.comm.allreduce(n, op=MPI.SUM)
        parts = fold_sums_rows(sq, np.ascontiguousarray(M), max(n, 1))
        if self.size > 1:
            total = np.empty_like(parts)
            self.comm.Allreduce(parts, total, op=MPI.SUM)
            parts = total
        out = np.zeros(k)
        for j in range(parts.shape[1]):                 # fixed order on every rank
            out += parts[:, j]
        return np.sqrt(out)
