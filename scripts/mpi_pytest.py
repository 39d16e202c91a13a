"""pytest under MPI: one pytest per rank, each with its own base temp directory; only rank 0
reports, other ranks print their report only if they fail. Exit status: worst over ranks.

The base temp directories live in a directory of this run only (``/tmp/ancf-pytest-mpi-*``,
made by rank 0 and removed after a run that passed): pytest empties its base temp at start,
so a fixed path would let a second suite started on the same machine delete the files of a
running one.

A test that exceeds its time limit (tests/conftest.py and tests/watchdog.py, default 900 s,
``ANCF_TEST_TIMEOUT``) makes every rank print every thread's stack, then ends the rank; mpirun
then ends the others, so a collective mismatch fails the run instead of hanging it. The same
watchdog guards the closing Allreduce (a rank that finished its tests while another waits in
one). Everything runs inside a function named ``rank_<r>_of_<n>``, so each printed stack of
the main thread says which rank it is."""

import io
import os
import pathlib
import shutil
import sys
import tempfile
import types

from mpi4py import MPI

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tests"))
import watchdog  # noqa: E402

comm = MPI.COMM_WORLD


def suite(argv):
    """pytest on this rank; the exit status, worst over the ranks (collective)."""
    run_dir = comm.bcast(tempfile.mkdtemp(prefix="ancf-pytest-mpi-") if comm.rank == 0 else None)
    args = argv + [f"--basetemp={run_dir}/rank{comm.rank}", "-p", "no:cacheprovider"]
    captured = None
    if comm.rank != 0:
        captured = sys.stdout = io.StringIO()
    status = int(pytest.main(args))
    if captured is not None:
        sys.stdout = sys.__stdout__
        if status != 0:
            print(f"---- rank {comm.rank} report ----\n{captured.getvalue()}", file=sys.stderr)
    limit = float(os.environ.get("ANCF_TEST_TIMEOUT", "900"))
    if limit > 0:
        watchdog.arm(limit, sys.stderr)
    worst = comm.allreduce(status, op=MPI.MAX)
    watchdog.disarm()
    if comm.rank == 0:
        if worst == 0:
            shutil.rmtree(run_dir, ignore_errors=True)
        else:
            print(f"mpi_pytest: the temporary files are kept in {run_dir}", file=sys.stderr)
    return worst


on_this_rank = types.FunctionType(
    suite.__code__.replace(co_name=f"rank_{comm.rank}_of_{comm.size}"), globals())
sys.exit(on_this_rank(sys.argv[1:]))
