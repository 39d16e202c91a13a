"""The test harness itself: a test over its time limit fails the run instead of hanging it,
serially and under mpirun with a collective mismatch (tests/conftest.py, scripts/mpi_pytest.py).
Subprocesses: run in the serial suite only."""

import os
import shutil
import subprocess
import sys
import time

import pytest

from conftest import ROOT, world

pytestmark = pytest.mark.skipif(world().size > 1, reason="spawns its own processes")

HANGS = '''
import time
import pytest
from mpi4py import MPI

def test_quick():
    MPI.COMM_WORLD.Barrier()

@pytest.mark.timeout(3)
def test_sleeps():
    if MPI.COMM_WORLD.size == 1:
        time.sleep(60)

def test_collective_mismatch():
    if MPI.COMM_WORLD.rank == 0:
        MPI.COMM_WORLD.Barrier()          # rank 1 never comes
'''


def run(tmp_path, cmd):
    (tmp_path / "test_hangs.py").write_text(HANGS)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_COMM_WORLD", "PMIX_"))}
    env.update(PYTHONPATH=str(ROOT / "tests"), ANCF_TEST_TIMEOUT="5",
               OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1")
    t0 = time.monotonic()
    res = subprocess.run(cmd + ["-q", "-p", "conftest", "-p", "no:cacheprovider",
                                str(tmp_path / "test_hangs.py")], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=120)
    return res, time.monotonic() - t0


def test_a_test_over_its_time_limit_ends_the_run(tmp_path):
    res, wall = run(tmp_path, [sys.executable, "-m", "pytest"])
    assert res.returncode != 0 and wall < 60
    assert "Timeout (0:00:03)!" in res.stderr and "in test_sleeps" in res.stderr


@pytest.mark.skipif(shutil.which("mpirun") is None, reason="needs mpirun")
def test_a_collective_mismatch_under_mpirun_fails_instead_of_hanging(tmp_path):
    res, wall = run(tmp_path, ["mpirun", "-n", "2", sys.executable,
                               str(ROOT / "scripts" / "mpi_pytest.py"), "-k", "not sleeps"])
    assert res.returncode != 0 and wall < 60
    assert "Timeout (0:00:05)!" in res.stderr + res.stdout
