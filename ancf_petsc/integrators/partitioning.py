"""Coordinate partitioning (§6.1): which coordinates are dependent.

The m dependent coordinates are the pivot columns of a QR factorization with column pivoting
of the dense constraint Jacobian C_q (m × n), taken over the columns in *global coordinate
order*, so the choice (ties included) does not depend on the number of ranks. The dependent
block C_qd is then the best-conditioned square block that pivoting finds, and its 1-norm
condition estimate tells the inner loop when to repartition.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg

__all__ = ["PartitionError", "best_partition", "condition_1norm"]


class PartitionError(ValueError):
    """C_q is rank deficient (redundant or conflicting constraints)."""


def condition_1norm(B):
    """1-norm condition estimate of a square dense matrix (inf if singular)."""
    if B.shape[0] == 0:
        return 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        lu, _ = scipy.linalg.lu_factor(B, check_finite=False)
    if not np.all(np.isfinite(lu)) or np.any(np.diag(lu) == 0.0):
        return np.inf
    anorm = np.abs(B).sum(axis=0).max()
    rcond, info = scipy.linalg.lapack.dgecon(lu, anorm, norm="1")
    return np.inf if (info != 0 or rcond <= 0.0) else 1.0 / rcond


def best_partition(A, coord_ids, m, rank_tol=1e-10):
    """(dependent column indices, sorted; condition estimate of A[:, dependent]) for the dense
    m × n Jacobian ``A`` whose columns have global coordinate ids ``coord_ids``."""
    if m == 0:
        return np.zeros(0, np.int64), 1.0
    nat = np.argsort(coord_ids)                              # columns by coordinate id
    R, P = scipy.linalg.qr(A[:, nat], mode="r", pivoting=True)
    piv = np.abs(np.diag(R))
    rank = int(np.sum(piv > rank_tol * max(piv[0], np.finfo(float).tiny)))
    if rank < m:
        raise PartitionError(f"constraint Jacobian has rank {rank} < m = {m} "
                             "(redundant or conflicting constraints)")
    dep = np.sort(nat[P[:m]])
    return dep, condition_1norm(A[:, dep])
