"""pytest under MPI: one pytest per rank, each with its own base temp directory; only rank 0
reports, other ranks print their report only if they fail. Exit status: worst over ranks.

The base temp directories live in a directory of this run only (``/tmp/ancf-pytest-mpi-*``,
made by rank 0 and removed after a run that passed): pytest empties its base temp at start,
so a fixed path would let a second suite started on the same machine delete the files of a
running one.

A test that exceeds its time limit (tests/conftest.py: faulthandler's watchdog, default 900 s,
``ANCF_TEST_TIMEOUT``) prints every thread's stack on its rank and ends that rank with status
1; mpirun then ends the others, so a collective mismatch fails the run instead of hanging it."""

import io
import shutil
import sys
import tempfile

from mpi4py import MPI

import pytest

comm = MPI.COMM_WORLD
run_dir = comm.bcast(tempfile.mkdtemp(prefix="ancf-pytest-mpi-") if comm.rank == 0 else None)
args = sys.argv[1:] + [f"--basetemp={run_dir}/rank{comm.rank}", "-p", "no:cacheprovider"]
captured = None
if comm.rank != 0:
    captured = sys.stdout = io.StringIO()
status = int(pytest.main(args))
if captured is not None:
    sys.stdout = sys.__stdout__
    if status != 0:
        print(f"---- rank {comm.rank} report ----\n{captured.getvalue()}", file=sys.stderr)
worst = comm.allreduce(status, op=MPI.MAX)
if comm.rank == 0:
    if worst == 0:
        shutil.rmtree(run_dir, ignore_errors=True)
    else:
        print(f"mpi_pytest: the temporary files are kept in {run_dir}", file=sys.stderr)
sys.exit(worst)
