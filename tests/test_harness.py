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
    env.update(PYTHONPATH=str(ROOT / "tests"), ANCF_TEST_TIMEOUT="5", TMPDIR=str(tmp_path),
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


def test_concurrent_mpi_suites_have_their_own_temp_directories(tmp_path):
    """pytest empties its base temp at start: two suites sharing one would delete each other's
    files (seen: a partial result vanished under a running test)."""
    (tmp_path / "test_where.py").write_text(
        "def test_where(tmp_path):\n    print('TMP', tmp_path)\n")
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_COMM_WORLD", "PMIX_"))}
    env.update(PYTHONPATH=str(ROOT / "tests"), TMPDIR=str(tmp_path))
    paths = []
    for _ in range(2):
        res = subprocess.run([sys.executable, str(ROOT / "scripts" / "mpi_pytest.py"), "-q",
                              "-s", "-p", "conftest", str(tmp_path / "test_where.py")],
                             cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
        assert res.returncode == 0, res.stderr
        paths += [line.split()[1] for line in res.stdout.splitlines() if line.startswith("TMP")]
    assert len(paths) == 2 and paths[0] != paths[1]
    assert all(p.startswith(str(tmp_path / "ancf-pytest-mpi-")) for p in paths)
    assert not list(tmp_path.glob("ancf-pytest-mpi-*"))          # removed after passing
