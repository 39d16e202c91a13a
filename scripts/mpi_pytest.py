"""pytest under MPI: one pytest per rank, each with its own base temp directory; only rank 0
reports, other ranks print their report only if they fail. Exit status: worst over ranks.

A test that exceeds its time limit (tests/conftest.py: faulthandler's watchdog, default 900 s,
``ANCF_TEST_TIMEOUT``) prints every thread's stack on its rank and ends that rank with status
1; mpirun then ends the others, so a collective mismatch fails the run instead of hanging it."""

import io
import sys

from mpi4py import MPI

import pytest

comm = MPI.COMM_WORLD
args = sys.argv[1:] + [f"--basetemp=/tmp/ancf-pytest-mpi-rank{comm.rank}", "-p", "no:cacheprovider"]
captured = None
if comm.rank != 0:
    captured = sys.stdout = io.StringIO()
status = int(pytest.main(args))
if captured is not None:
    sys.stdout = sys.__stdout__
    if status != 0:
        print(f"---- rank {comm.rank} report ----\n{captured.getvalue()}", file=sys.stderr)
worst = comm.allreduce(status, op=MPI.MAX)
sys.exit(worst)
