"""Shared test fixtures. The suite runs serially and under ``mpirun -n 2`` (scripts/test.sh):
every test must issue the same collective calls on every rank.

Every test has a time limit (``ANCF_TEST_TIMEOUT`` seconds, default 900; a test may set its
own with ``@pytest.mark.timeout(seconds)``): a collective mismatch under MPI (one rank waits
in a call the others never make) then fails instead of hanging. The watchdog
(tests/watchdog.py) fires even while the main thread is blocked inside MPI: at the limit it
prints every thread's Python stack to the real standard error, a grace period later it ends
the process, and mpirun then ends the other ranks; every rank prints its own stacks first.
Under MPI the ranks also compare their outcomes after every test and the run stops at the
first test whose ranks parted ways (tests/lockstep.py): the unmatched messages it leaves
behind would make a later, unrelated test fail on one rank or deadlock.
"""

import os
import pathlib

import pytest

import watchdog
from lockstep import Lockstep

os.environ.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
os.environ.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")

ROOT = pathlib.Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
TIMEOUT = float(os.environ.get("ANCF_TEST_TIMEOUT", "900"))
_stderr = None          # the process's real standard error (pytest captures fd 2 in tests)
_lockstep = None


def world():
    from mpi4py import MPI
    return MPI.COMM_WORLD


def pytest_configure(config):
    global _stderr, _lockstep
    config.addinivalue_line("markers", "timeout(seconds): time limit of the test (default "
                                       "ANCF_TEST_TIMEOUT, 900 s)")
    capman = config.pluginmanager.getplugin("capturemanager")
    if capman is not None:
        with capman.global_and_fixture_disabled():
            _stderr = os.fdopen(os.dup(2), "w")
    else:
        _stderr = os.fdopen(os.dup(2), "w")
    _lockstep = Lockstep(_stderr)


def pytest_collection_finish(session):
    _lockstep.name_errors_at_once()


def pytest_runtest_logreport(report):
    _lockstep.record(report)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    marker = item.get_closest_marker("timeout")
    limit = float(marker.args[0]) if marker else TIMEOUT
    if limit > 0:
        watchdog.arm(limit, _stderr)
    try:
        yield
        _lockstep.check(item)                 # under the watchdog: a rank may be stuck
    finally:
        watchdog.disarm()


@pytest.fixture
def shared_tmp(tmp_path):
    """A temporary directory that is the same on every rank (rank 0's tmp_path)."""
    comm = world()
    path = comm.bcast(str(tmp_path) if comm.rank == 0 else None)
    return pathlib.Path(path)


def example(name: str) -> pathlib.Path:
    return EXAMPLES / name


def send_at(monkeypatch, t_stop, sig) -> list:
    """Make the last rank send itself the signal ``sig`` at the first progress report at a
    time >= ``t_stop`` (a run's progress callback, monkeypatched). Returns the list that
    receives that time once sent."""
    import os

    from ancf_petsc.io.progress import Progress

    original = Progress.__call__
    sent = []

    def progress(self, t):
        original(self, t)
        if not sent and t >= t_stop and world().rank == world().size - 1:
            sent.append(t)
            os.kill(os.getpid(), sig)

    monkeypatch.setattr(Progress, "__call__", progress)
    return sent


def run_example(capsys, scene: str, out, sets=(), extra=()) -> pathlib.Path:
    """``ancf-petsc run examples/<scene> --out <out> --quiet`` with ``--set`` of each of
    ``sets`` and the further arguments ``extra``, in this process on every rank; asserts it
    succeeded, swallows its output and waits for every rank. Returns the result's path."""
    from ancf_petsc.cli import main

    args = ["run", str(example(scene)), "--out", str(out), "--quiet", *extra]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 0
    capsys.readouterr()
    world().Barrier()
    return pathlib.Path(out)


NO_PTSCOTCH = ("this PETSc has no PT-Scotch (MatPartitioning type 'ptscotch'), which the "
               "graph partition needs; scripts/setup.sh builds PETSc with it")


def has_ptscotch() -> bool:
    """Whether this PETSc build has PT-Scotch behind MatPartitioning."""
    from ancf_petsc.assembly.mesh_partition import available
    return available("ptscotch")
