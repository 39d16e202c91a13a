"""The test harness itself: a test over its time limit fails the run instead of hanging it,
serially and under mpirun with a collective mismatch, every rank printing its stacks; under
mpirun the run stops at the first test whose ranks part ways (tests/conftest.py, watchdog.py,
lockstep.py, scripts/mpi_pytest.py). Subprocesses: run in the serial suite only."""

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


PARTS_WAYS = '''
from mpi4py import MPI

def test_fails_on_rank_1_only():
    comm = MPI.COMM_WORLD
    assert comm.rank == 0, "rank 1 alone"
    comm.bcast("stale", root=0)           # rank 0 goes on (an eager send): nobody receives it

def test_a_rank_skips_a_broadcast():
    if MPI.COMM_WORLD.rank == 0:
        MPI.COMM_WORLD.bcast("stale", root=0)

def test_next():
    comm = MPI.COMM_WORLD
    assert comm.bcast("fresh" if comm.rank == 0 else None, root=0) == "fresh"
'''

ONE_RANK_RAISES = '''
from mpi4py import MPI
from petsc4py import PETSc

from ancf_petsc.integrators import make_integrator
from ancf_petsc.scene import parse_scene
from ancf_petsc.scene.builder import build_model

SCENE = """
[scene]
name = "bob"
[bodies.bob]
element = "rigid"
mass = 1.0
inertia = 1e-3
position = [0.5, 0.0]
[[constraints]]
type = "distance"
body = "bob"
ground = [0.0, 0.0]
[gravity]
g = [0.0, -9.81]
[integrator]
method = "tlismni_hht"
t_end = 0.01
dt = 0.005
"""

def test_one_rank_raises_in_a_run():
    scene = parse_scene(SCENE)
    integ = make_integrator(build_model(scene, PETSc.COMM_WORLD), scene.data["integrator"])
    if MPI.COMM_WORLD.rank == 1:          # rank 1 raises, rank 0 waits for it in the set-up
        def _run(observer, stats):
            raise RuntimeError("rank 1 alone")
        integ._run = _run
    integ.run()
'''


def run(tmp_path, cmd, name="test_hangs.py", text=HANGS):
    (tmp_path / name).write_text(text)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_COMM_WORLD", "PMIX_"))}
    env.update(PYTHONPATH=os.pathsep.join([str(ROOT / "tests"), str(ROOT)]),
               ANCF_TEST_TIMEOUT="5", TMPDIR=str(tmp_path),
               OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1")
    t0 = time.monotonic()
    res = subprocess.run(cmd + ["-q", "-p", "conftest", "-p", "no:cacheprovider",
                                str(tmp_path / name)], cwd=tmp_path, env=env,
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
    out = res.stderr + res.stdout
    assert out.count("Timeout (0:00:05)!") == 2                 # every rank prints its stacks
    rank0, rank1 = (out.index(f"in rank_{r}_of_2") for r in (0, 1))
    # rank 0 waits in the test's Barrier, or (1 run in ~10 here) just after it in the
    # harness's next collective: MPI leaves mismatched collectives undefined, and Open MPI's
    # Barrier can complete against rank 1's later broadcast on COMM_WORLD. Rank 1, done with
    # the test, waits in the harness (its comparison or the closing Allreduce) either way.
    stack0 = out[out.rfind("Timeout", 0, rank0):rank0]
    assert "in test_collective_mismatch" in stack0 or "tests/lockstep.py" in stack0
    assert "in test_collective_mismatch" not in out[out.rfind("Timeout", 0, rank1):rank1]


@pytest.mark.skipif(shutil.which("mpirun") is None, reason="needs mpirun")
@pytest.mark.parametrize("case,says", [
    ("test_fails_on_rank_1_only", "rank 0 passed, rank 1 failed; rank(s) [1] received a "
                                  "broadcast left unmatched"),
    ("test_a_rank_skips_a_broadcast", "rank 0 passed, rank 1 passed; rank(s) [1] received a "
                                      "broadcast left unmatched"),
])
def test_the_run_stops_where_the_ranks_part_ways(tmp_path, case, says):
    """Not at the next broadcast (test_next would receive "stale" on rank 1), nor hundreds of
    tests later in a deadlock."""
    res, wall = run(tmp_path, ["mpirun", "-n", "2", sys.executable,
                               str(ROOT / "scripts" / "mpi_pytest.py"), "-k", f"{case} or next"],
                    "test_parts.py", PARTS_WAYS)
    out = res.stderr + res.stdout
    assert res.returncode != 0 and wall < 60 and "Timeout" not in out
    assert f"the ranks parted ways in test_parts.py::{case} ({says}" in out
    assert "Interrupted" in out and "test_next" not in out


@pytest.mark.skipif(shutil.which("mpirun") is None, reason="needs mpirun")
def test_a_rank_that_raises_alone_is_named_with_its_traceback(tmp_path):
    """The other rank waits for it: the watchdog ends the run, and the log says which rank
    raised what, where (pytest would show the captured message only when the test ends)."""
    res, wall = run(tmp_path, ["mpirun", "-n", "2", sys.executable,
                               str(ROOT / "scripts" / "mpi_pytest.py")],
                    "test_raises.py", ONE_RANK_RAISES)
    out = res.stderr + res.stdout
    assert res.returncode != 0 and wall < 90
    assert "mpi harness: rank 1: unexpected RuntimeError in tlismni_hht" in out
    assert "RuntimeError: rank 1 alone" in out and out.count("Timeout (0:00:05)!") == 2
    assert "in rank_0_of_2" in out and "in rank_1_of_2" in out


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
