"""BLAS threads per MPI rank.

The dense kernels of the direct solver (MUMPS's frontal matrices) run in the BLAS, which
(OpenBLAS, numpy's and the system's) starts one thread per core in *every* process. Under
``mpirun -n R`` on a node of C cores that is R·C threads on C cores: the ranks' threads spin
against each other. So when more than one rank shares a node, each rank's BLAS gets

    threads = max(1, min(cores the rank may run on, C // ranks on the node))

(one thread per rank on this 2-core machine under ``mpirun -n 2``). One rank alone keeps the
BLAS's own default. The cap applies to the BLAS libraries loaded so far (threadpoolctl) and,
through ``OPENBLAS_NUM_THREADS``, to those loaded later (scipy's). A thread count set by the
user (``OPENBLAS_NUM_THREADS``, ``OMP_NUM_THREADS``, ``MKL_NUM_THREADS``,
``BLIS_NUM_THREADS``) always wins. The count in
effect is recorded in every result (:func:`blas_threads`).
"""

from __future__ import annotations

import os

USER_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                  "BLIS_NUM_THREADS")


def default_threads(ranks_on_node: int, cores: int, allowed: int,
                    environ=os.environ) -> int | None:
    """The BLAS threads a rank should use, or None to leave the BLAS's (or the user's)
    choice: ``ranks_on_node`` ranks share ``cores`` cores, this rank may run on ``allowed``."""
    if any(environ.get(k) for k in USER_VARIABLES) or ranks_on_node <= 1:
        return None
    return max(1, min(allowed, cores // ranks_on_node))


def ranks_on_node(comm) -> int:
    """How many ranks of the mpi4py communicator ``comm`` share this rank's node (collective)."""
    from mpi4py import MPI

    local = comm.Split_type(MPI.COMM_TYPE_SHARED)
    try:
        return local.Get_size()
    finally:
        local.Free()


_applied: dict = {}


def limit_blas_threads(comm) -> int | None:
    """Apply :func:`default_threads` to every BLAS loaded in this process, once per process
    and communicator size (collective over ``comm``, an mpi4py communicator; call it after
    PETSc is loaded). Returns the count set, or None when left alone."""
    key = comm.Get_size()
    if key not in _applied:
        n = default_threads(ranks_on_node(comm), os.cpu_count() or 1,
                            len(os.sched_getaffinity(0)))
        if n is not None:
            from threadpoolctl import threadpool_limits
            threadpool_limits(limits=n, user_api="blas")       # the BLAS loaded so far
            os.environ["OPENBLAS_NUM_THREADS"] = str(n)        # and those loaded later
        _applied[key] = n
    return _applied[key]


def blas_threads() -> int:
    """The largest thread count of the BLAS libraries loaded in this process."""
    from threadpoolctl import threadpool_info
    return max((p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"),
               default=1)
