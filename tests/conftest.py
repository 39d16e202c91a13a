"""Shared test fixtures. The suite runs serially and under ``mpirun -n 2`` (scripts/test.sh):
every test must issue the same collective calls on every rank.

Every test has a time limit (``ANCF_TEST_TIMEOUT`` seconds, default 900; a test may set its
own with ``@pytest.mark.timeout(seconds)``): a collective mismatch under MPI (one rank waits
in a call the others never make) then fails instead of hanging. The watchdog is
faulthandler's C thread, which fires even while the main thread is blocked inside MPI: it
prints every thread's Python stack to the real standard error and ends the process with
status 1, and mpirun then ends the other ranks.
"""

import faulthandler
import os
import pathlib

import pytest

os.environ.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
os.environ.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")

ROOT = pathlib.Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
TIMEOUT = float(os.environ.get("ANCF_TEST_TIMEOUT", "900"))
_stderr = None          # the process's real standard error (pytest captures fd 2 in tests)


def world():
    from mpi4py import MPI
    return MPI.COMM_WORLD


def pytest_configure(config):
    global _stderr
    config.addinivalue_line("markers", "timeout(seconds): time limit of the test (default "
                                       "ANCF_TEST_TIMEOUT, 900 s)")
    capman = config.pluginmanager.getplugin("capturemanager")
    if capman is not None:
        with capman.global_and_fixture_disabled():
            _stderr = os.fdopen(os.dup(2), "w")
    else:
        _stderr = os.fdopen(os.dup(2), "w")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    marker = item.get_closest_marker("timeout")
    limit = float(marker.args[0]) if marker else TIMEOUT
    if limit > 0:
        faulthandler.dump_traceback_later(limit, exit=True, file=_stderr)
    try:
        yield
    finally:
        faulthandler.cancel_dump_traceback_later()


@pytest.fixture
def shared_tmp(tmp_path):
    """A temporary directory that is the same on every rank (rank 0's tmp_path)."""
    comm = world()
    path = comm.bcast(str(tmp_path) if comm.rank == 0 else None)
    return pathlib.Path(path)


def example(name: str) -> pathlib.Path:
    return EXAMPLES / name


NO_PTSCOTCH = ("this PETSc has no PT-Scotch (MatPartitioning type 'ptscotch'), which the "
               "graph partition needs; scripts/setup.sh builds PETSc with it")


def has_ptscotch() -> bool:
    """Whether this PETSc build has PT-Scotch behind MatPartitioning."""
    from ancf_petsc.assembly.mesh_partition import available
    return available("ptscotch")
