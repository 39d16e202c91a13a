"""``ancf-petsc sweep`` (ancf_petsc.sweep): a 2×2 grid with --jobs 2, a rerun that skips the
complete points, --index for job arrays, failed points, --ranks, bad input. The sweep is a
parent of processes: under mpirun only rank 0 runs it (its points are their own jobs), the
other ranks wait for its status. Every rank checks the files of a sweep before rank 0 starts
the next one (which rewrites them): a rank that checked late would fail alone, and the
broadcasts rank 0 then made without it would be received by later tests (the 2-rank suite
deadlocked in test_distance_pendulum that way)."""

import csv
import json
import os

import pytest

from ancf_petsc.cli import main
from ancf_petsc.sweep import child_environment, split_values
from conftest import example, world

SCENE = str(example("cantilever_dynamic.toml"))
FAST = ["--set", "integrator.t_end=0.002", "--quiet"]


def sweep(capsys, *args):
    """(exit status, JSON summary) of ``ancf-petsc sweep`` run on rank 0, once every rank is
    done with the files of the previous one."""
    comm = world()
    comm.Barrier()
    result = None
    if comm.rank == 0:
        status = main(["sweep", SCENE, *args])
        out = capsys.readouterr().out.strip().splitlines()
        result = (status, json.loads(out[-1]) if status != 2 and out else None)
    return comm.bcast(result)


def rows(root):
    with open(os.path.join(root, "summary.csv")) as f:
        return list(csv.DictReader(f))


def test_split_values_keeps_arrays_and_tables():
    assert split_values("1e-3,5e-4") == ["1e-3", "5e-4"]
    assert split_values('[1, 2],{method="ts_alpha", dt=1e-4},"a,b"') == \
        ["[1, 2]", '{method="ts_alpha", dt=1e-4}', '"a,b"']
    for bad in ("[1,2", "1,,2", "a}"):
        with pytest.raises(ValueError):
            split_values(bad)


def test_grid_with_two_jobs_then_a_rerun_skips(capsys, shared_tmp):
    root = str(shared_tmp / "grid")
    status, s = sweep(capsys, "--vary", "integrator.dt=1e-3,5e-4", "--vary",
                      "bodies.beam.elements=2,4", "--jobs", "2", "--out", root, *FAST)
    assert status == 0
    assert (s["points"], s["ran"], s["skipped"], s["failed"], s["complete"]) == (4, 4, 0, [], 4)
    r = rows(root)
    assert [(x["integrator.dt"], x["bodies.beam.elements"]) for x in r] == \
        [("1e-3", "2"), ("1e-3", "4"), ("5e-4", "2"), ("5e-4", "4")]
    assert all(x["status"] == "complete" and x["method"] == "ts_alpha" for x in r)
    assert [int(x["steps_accepted"]) for x in r] == [2, 2, 4, 4]
    with open(os.path.join(root, "summary.json")) as f:
        doc = json.load(f)
    assert doc["vary"] == [["integrator.dt", ["1e-3", "5e-4"]],
                           ["bodies.beam.elements", ["2", "4"]]]
    assert all(os.path.exists(p["result"]) for p in doc["points"])
    assert doc["points"][3]["summary"]["terms"] == ["internal:beam:hooke", "point_force:0"]
    mtimes = [os.path.getmtime(p["result"]) for p in doc["points"]]
    status, s = sweep(capsys, "--vary", "integrator.dt=1e-3,5e-4", "--vary",
                      "bodies.beam.elements=2,4", "--jobs", "2", "--out", root, *FAST)
    assert status == 0 and (s["ran"], s["skipped"], s["complete"]) == (0, 4, 4)
    assert [os.path.getmtime(p["result"]) for p in doc["points"]] == mtimes
    # a changed grid: point 1 now has other values and runs again, point 0 is kept
    status, s = sweep(capsys, "--vary", "integrator.dt=1e-3,2.5e-4", "--vary",
                      "bodies.beam.elements=2", "--out", root, *FAST)
    assert status == 0 and (s["ran"], s["skipped"]) == (1, 1)
    assert [int(x["steps_accepted"]) for x in rows(root)] == [2, 8]


def test_index_runs_one_point_and_the_rest_resumes(capsys, shared_tmp):
    root = str(shared_tmp / "array")
    grid = ["--vary", "integrator.dt=1e-3,5e-4", "--out", root, *FAST]
    status, s = sweep(capsys, "--index", "1", *grid)
    assert status == 0 and (s["selected"], s["ran"], s["complete"]) == (1, 1, 1)
    assert [x["status"] for x in rows(root)] == ["pending", "complete"]
    status, s = sweep(capsys, *grid)
    assert status == 0 and (s["ran"], s["skipped"], s["complete"]) == (1, 1, 2)


def test_a_failed_point_is_reported_and_retried(capsys, shared_tmp):
    root = str(shared_tmp / "fail")
    grid = ["--vary", "integrator.max_steps=1,100", "--out", root, *FAST]
    status, s = sweep(capsys, *grid)
    assert status == 1 and s["failed"] == [0] and s["complete"] == 1
    r = rows(root)
    assert r[0]["status"] == "failed" and "max_steps" in r[0]["reason"]
    assert r[1]["status"] == "complete"
    status, s = sweep(capsys, *grid)                  # the failed point runs again
    assert status == 1 and (s["ran"], s["skipped"]) == (1, 1)


def test_points_under_mpirun(capsys, shared_tmp):
    root = str(shared_tmp / "ranks")
    status, s = sweep(capsys, "--vary", "integrator.dt=1e-3", "--ranks", "2", "--out", root,
                      *FAST)
    assert status == 0, open(os.path.join(root, "points", "p0000.log")).read()
    assert rows(root)[0]["ranks"] == "2"


def test_bad_input_is_refused_before_any_run(capsys, shared_tmp):
    root = shared_tmp / "bad"
    for args in (["--vary", "integrator.dt=1e-3,-1"],          # invalid value of one point
                 ["--vary", "integrator.nope=1"],               # unknown key
                 ["--vary", "integrator.dt"],                   # no values
                 ["--vary", "integrator.dt=1e-3", "--index", "3"],
                 ["--vary", "integrator.dt=1e-3", "--jobs", "0"]):
        status, _ = sweep(capsys, *args, "--out", str(root), *FAST)
        assert status == 2
        assert not root.exists()
    status, _ = sweep(capsys, "--vary", "integrator.dt=1e-3", "--out", str(root), *FAST)
    assert status == 0


def test_child_environment_leaves_the_launchers_job(monkeypatch):
    monkeypatch.setenv("OMPI_COMM_WORLD_RANK", "1")
    monkeypatch.setenv("PMIX_RANK", "1")
    monkeypatch.setenv("OMPI_ALLOW_RUN_AS_ROOT", "1")
    env = child_environment()
    assert "OMPI_COMM_WORLD_RANK" not in env and "PMIX_RANK" not in env
    assert env["OMPI_ALLOW_RUN_AS_ROOT"] == "1"
