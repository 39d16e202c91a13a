"""BLAS threads per rank (:mod:`ancf_petsc.threads`): ranks sharing a node split its cores,
one rank keeps the BLAS default, the user's thread variables win; the count in effect is
recorded in the result."""

import os
import shutil
import subprocess
import sys

import h5py
import pytest

from ancf_petsc.threads import USER_VARIABLES, default_threads
from conftest import ROOT, example, world

CLEAN = {k: v for k, v in os.environ.items() if k not in USER_VARIABLES}


@pytest.mark.parametrize("ranks, cores, allowed, expected", [
    (1, 2, 2, None),        # one rank: the BLAS's own default
    (2, 2, 2, 1),           # this machine under mpirun -n 2
    (2, 8, 8, 4),
    (3, 8, 8, 2),
    (4, 2, 2, 1),           # more ranks than cores: still one thread
    (2, 8, 1, 1),           # mpirun bound the rank to one core
])
def test_default_threads_split_the_node(ranks, cores, allowed, expected):
    assert default_threads(ranks, cores, allowed, environ=CLEAN) == expected


@pytest.mark.parametrize("variable", USER_VARIABLES)
def test_the_users_thread_count_wins(variable):
    assert default_threads(2, 8, 8, environ=dict(CLEAN, **{variable: "3"})) is None
    assert default_threads(2, 8, 8, environ=dict(CLEAN, **{variable: ""})) == 4


@pytest.mark.skipif(world().size > 1, reason="spawns its own mpirun -n 2")
@pytest.mark.skipif(shutil.which("mpirun") is None, reason="needs mpirun")
@pytest.mark.parametrize("user, expected", [(None, max(1, min(len(os.sched_getaffinity(0)),
                                                                (os.cpu_count() or 1) // 2))),
                                            ("2", 2)])
def test_two_ranks_record_their_blas_threads(tmp_path, user, expected):
    """Unbound ranks (``--bind-to none``; MPICH's default): the BLAS would start a thread per
    core in each rank. (Open MPI binds each of 2 ranks to a core by default, and OpenBLAS
    then starts one thread anyway.)"""
    env = dict(CLEAN, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1")
    if user:
        env["OPENBLAS_NUM_THREADS"] = user
    out = tmp_path / "r.h5"
    res = subprocess.run(["mpirun", "-n", "2", "--bind-to", "none", sys.executable, "-m", "ancf_petsc", "run",
                          str(example("cantilever_static.toml")), "--out", str(out), "--quiet"],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    with h5py.File(out) as f:
        assert f.attrs["blas_threads_per_rank"] == expected
