"""Checkpoint and restart (issue 13, item 2): a run continued from a checkpoint reproduces the
uninterrupted run (same steps, same probe histories, the whole history in one result file),
for every method, on the same number of ranks and across rank counts; a checkpoint that does
not fit the scene is refused before any work (exit 2, the reason named, no result touched).

The checkpoint of a complete run with ``checkpoint_every`` between t_end/2 and t_end is the
state at the first step past checkpoint_every (the latest one): restarting from it must give
the complete run again."""

import json
import os
import shutil
import signal
import subprocess
import sys

import h5py
import numpy as np
import pytest
from petsc4py import PETSc  # noqa: F401  (PETSc starts collectively: on every rank, here)

from ancf_petsc.cli import main
from ancf_petsc.io.checkpoint import FORMAT, checkpoint_path
from ancf_petsc.io.stream import partial_path
from conftest import ROOT, example, send_at, world

SOFT = ["--set", "materials.steel.young=2e6"]
CASES = {     # name: (scene, overrides, checkpoint_every)
    "ts_alpha": ("cantilever_dynamic.toml", ["--set", "integrator.t_end=0.01"], 0.006),
    "ts_alpha_adaptive": ("planar_pendulum.toml", SOFT + [
        "--set", 'integrator={method="ts_alpha", t_end=0.05, tol=1e-5}'], 0.03),
    "ts_alpha_constrained": ("planar_pendulum.toml", SOFT + [
        "--set", 'integrator={method="ts_alpha", t_end=0.05, dt=5e-4}'], 0.03),
    "tlismni_adams": ("planar_pendulum.toml", SOFT + ["--set", "integrator.t_end=0.05"], 0.03),
    "tlismni_hht": ("planar_pendulum.toml", SOFT + [
        "--set", 'integrator={method="tlismni_hht", t_end=0.05, dt=1.5e-4}'], 0.03),
    "explicit_adams": ("planar_pendulum.toml", SOFT + [
        "--set", 'integrator={method="explicit_adams", t_end=0.05, dt=1e-5}'], 0.03),
    "static": ("cantilever_static.toml", [], 3.0),
    "kinematic": ("slider_crank_rigid.toml", [], 1.2),
}


def run(capsys, scene, out, extra):
    status = main(["run", str(example(scene)), "--out", str(out), "--quiet", *extra])
    captured = capsys.readouterr()
    world().Barrier()
    summary = None
    if world().rank == 0 and captured.out.strip():
        summary = json.loads(captured.out.strip().splitlines()[-1])
    return status, captured, world().bcast(summary)


def read(path):
    with h5py.File(path, "r") as f:
        return (f["time"][:], {k: f["probes"][k][:] for k in f["probes"]},
                {k: f["integrator"][k][:] for k in f.get("integrator", {})}, dict(f.attrs))


def assert_same_history(a, b, rtol):
    (ta, pa, la, _), (tb, pb, lb, _) = read(a), read(b)
    assert len(ta) == len(tb)
    assert np.abs(tb - ta).max() <= rtol * np.abs(ta).max()
    # relative to the largest probe value (the positions' size): the midpoint deformation
    # is a small difference of positions and inherits their round-off
    scale = max(max(np.nanmax(np.abs(v)) for v in pa.values()), 1e-300)
    for k in pa:
        assert np.nanmax(np.abs(pb[k] - pa[k])) <= rtol * scale, k
    for k in la:                       # the step log: exactly, or its times and steps
        if rtol <= 1e-12:
            np.testing.assert_allclose(lb[k], la[k], rtol=rtol, atol=0.0)
        elif k in ("t", "h"):          # a step is a time difference: to round-off of t
            assert np.abs(lb[k] - la[k]).max() <= rtol * np.abs(ta).max(), k


@pytest.mark.parametrize("case", list(CASES))
def test_a_restarted_run_reproduces_the_uninterrupted_one(shared_tmp, capsys, case):
    scene, extra, every = CASES[case]
    full, cont = shared_tmp / "full.h5", shared_tmp / "cont.h5"
    status, _, s_full = run(capsys, scene, full, extra + ["--set",
                                                          f"output.checkpoint_every={every}"])
    ckpt = checkpoint_path(str(full), {})
    assert status == 0 and os.path.exists(ckpt)
    with h5py.File(ckpt, "r") as f:
        attrs = dict(f.attrs)
    assert attrs["format"] == FORMAT and attrs["ranks"] == world().size
    assert every <= attrs["t"] < 2 * every and attrs["t"] == s_full["checkpoint_t"]
    status, captured, s_cont = run(capsys, scene, cont, extra + ["--restart", ckpt])
    assert status == 0, captured.err
    assert s_cont["restart_t"] == attrs["t"] and s_cont["restarted_from"] == os.path.abspath(ckpt)
    assert_same_history(full, cont, 1e-12)
    for k in ("steps_accepted", "steps_rejected", "t_final", "stiffness_history",
              "step_size_min", "step_size_max", "outer_iterations", "inner_loop_calls",
              "newton_iterations", "repartitions", "force_evaluations"):
        assert s_cont[k] == s_full[k], k
    t, _, _, fattrs = read(cont)
    assert fattrs["complete"] == True and t[0] == 0.0        # noqa: E712 - the whole history


def test_sigterm_leaves_a_checkpoint_that_continues_the_run(shared_tmp, capsys, monkeypatch):
    scene, extra, _ = CASES["tlismni_adams"]
    full, stopped, cont = (shared_tmp / n for n in ("full.h5", "stopped.h5", "cont.h5"))
    assert run(capsys, scene, full, extra)[0] == 0
    with monkeypatch.context() as mp:
        send_at(mp, 0.02, signal.SIGTERM)
        status, captured, summary = run(capsys, scene, stopped, extra)
    ckpt = checkpoint_path(str(stopped), {})
    assert status == 128 + signal.SIGTERM and os.path.exists(ckpt)
    t_stop = read(partial_path(str(stopped)))[0][-1]
    with h5py.File(ckpt, "r") as f:
        assert f.attrs["t"] == t_stop == summary["checkpoint_t"]
    if world().rank == 0:
        assert f"continue with --restart {ckpt}" in captured.err
    status, captured, _ = run(capsys, scene, cont, extra + ["--restart", ckpt])
    assert status == 0, captured.err
    assert_same_history(full, cont, 1e-12)


def test_a_finished_run_continues_beyond_its_t_end(shared_tmp, capsys):
    """t_end is not part of the scene hash: a checkpoint at the end of a run continues it."""
    scene = "cantilever_static.toml"
    a, b, c = (shared_tmp / n for n in ("a.h5", "b.h5", "c.h5"))
    assert run(capsys, scene, a, ["--set", "integrator.t_end=6.0"])[0] == 0
    assert run(capsys, scene, b, ["--set", "integrator.t_end=3.0",
                                  "--set", "output.checkpoint_every=3.0"])[0] == 0
    status, captured, _ = run(capsys, scene, c, ["--set", "integrator.t_end=6.0", "--restart",
                                                 checkpoint_path(str(b), {})])
    assert status == 0, captured.err
    assert_same_history(a, c, 1e-12)


def bad_restart(capsys, shared_tmp, ckpt, extra=()):
    out = shared_tmp / "r.h5"
    status, captured, _ = run(capsys, "cantilever_static.toml", out,
                              ["--restart", str(ckpt), *extra])
    assert status == 2 and not out.exists() and not os.path.exists(partial_path(str(out)))
    if world().rank == 0:
        assert "Traceback" not in captured.err
    return world().bcast(captured.err if world().rank == 0 else None)


def test_bad_checkpoints_are_refused_before_any_work(shared_tmp, capsys):
    good = shared_tmp / "g.h5"
    assert run(capsys, "cantilever_static.toml", good,
               ["--set", "output.checkpoint_every=2.0"])[0] == 0
    ckpt = checkpoint_path(str(good), {})
    err = bad_restart(capsys, shared_tmp, shared_tmp / "missing.h5")
    assert "--restart: checkpoint" in err and "not found" in err
    err = bad_restart(capsys, shared_tmp, example("cantilever_static.toml"))
    assert "damaged or not a checkpoint" in err
    err = bad_restart(capsys, shared_tmp, good)          # an HDF5 result, not a checkpoint
    assert "not an ancf_petsc checkpoint" in err
    if world().rank == 0:
        data = open(ckpt, "rb").read()
        open(shared_tmp / "cut.h5", "wb").write(data[: len(data) // 2])
    world().Barrier()
    assert "damaged" in bad_restart(capsys, shared_tmp, shared_tmp / "cut.h5")
    err = bad_restart(capsys, shared_tmp, ckpt, ["--set", "materials.steel.young=1e9"])
    assert "another scene" in err and "materials.steel.young" in err
    err = bad_restart(capsys, shared_tmp, ckpt, ["--set", "integrator.t_end=4.0"])
    assert "not before integrator.t_end = 4" in err


def _mpirun(args, cwd):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_COMM_WORLD", "PMIX_"))}
    env.update(PYTHONPATH=str(ROOT), OMPI_ALLOW_RUN_AS_ROOT="1",
               OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMPI_MCA_rmaps_base_oversubscribe="1")
    proc = subprocess.run(["mpirun", "-n", "2", sys.executable, "-m", "ancf_petsc", "run",
                           *args, "--quiet"], env=env, cwd=cwd, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.skipif(world().size > 1, reason="spawns its own mpirun -n 2")
@pytest.mark.skipif(shutil.which("mpirun") is None, reason="needs mpirun")
@pytest.mark.parametrize("case", ["tlismni_adams", "ts_alpha_adaptive"])
def test_checkpoints_move_between_rank_counts(tmp_path, capsys, case):
    """2 ranks -> 1 rank and 1 -> 2: the continued run agrees with the uninterrupted run as
    closely as runs on 1 and 2 ranks agree with each other (their LU factorizations differ:
    PETSc's serial LU against MUMPS; measured ~5e-12 relative on the tip, docs/notes.md)."""
    scene, extra, _ = CASES[case]
    extra, every = [a.replace("0.05", "0.02") for a in extra], 0.012
    scene = str(example(scene))
    one, two = tmp_path / "one.h5", tmp_path / "two.h5"
    assert run(capsys, scene, one, extra + ["--set", f"output.checkpoint_every={every}"])[0] == 0
    _mpirun([scene, "--out", str(two), *extra, "--set", f"output.checkpoint_every={every}"],
            tmp_path)
    assert run(capsys, scene, tmp_path / "2to1.h5",
               extra + ["--restart", checkpoint_path(str(two), {})])[0] == 0
    _mpirun([scene, "--out", str(tmp_path / "1to2.h5"), *extra, "--restart",
             checkpoint_path(str(one), {})], tmp_path)
    assert_same_history(two, one, 1e-10)                      # 1 and 2 ranks
    assert_same_history(one, tmp_path / "2to1.h5", 1e-10)
    assert_same_history(two, tmp_path / "1to2.h5", 1e-10)


# ------------------------------------------------------------------ energies and fields
def _energies(path):
    with h5py.File(path, "r") as f:
        return {k: f["energy"][k][:] for k in f["energy"]}


@pytest.mark.parametrize("case", ["ts_alpha", "tlismni_adams"])
def test_a_restart_continues_the_energy_account(shared_tmp, capsys, case):
    """The work integrals (external, dissipated, constraint) carry over: the restarted run's
    /energy series are the uninterrupted run's."""
    scene, extra, every = CASES[case]
    extra = extra + ["--set", "output.energy=true"]
    full, cont = shared_tmp / "full.h5", shared_tmp / "cont.h5"
    assert run(capsys, scene, full, extra + ["--set", f"output.checkpoint_every={every}"])[0] == 0
    status, captured, _ = run(capsys, scene, cont,
                              extra + ["--restart", checkpoint_path(str(full), {})])
    assert status == 0, captured.err
    assert_same_history(full, cont, 1e-12)
    a, b = _energies(full), _energies(cont)
    assert set(a) == set(b) and len(a["total"]) == len(read(full)[0])
    scale = max(np.abs(a[k]).max() for k in ("kinetic", "strain", "external_work"))
    assert scale > 0.0
    for k in a:
        assert np.abs(b[k] - a[k]).max() <= 1e-12 * scale, k


def test_a_restart_without_the_energy_account_in_the_checkpoint_is_refused(shared_tmp, capsys):
    good = shared_tmp / "g.h5"
    assert run(capsys, "cantilever_static.toml", good,
               ["--set", "output.checkpoint_every=2.0"])[0] == 0
    err = bad_restart(capsys, shared_tmp, checkpoint_path(str(good), {}),
                      ["--set", "output.energy=true"])
    assert "written without output.energy" in err and "restart with output.energy = false" in err


def test_a_restart_continues_the_field_snapshots(shared_tmp, capsys):
    """Snapshots taken before the checkpoint are carried in it: the restarted result holds the
    whole series, numbered and timed as the uninterrupted run's, and its XDMF lists them."""
    meshio = pytest.importorskip("meshio")
    scene, extra, every = CASES["ts_alpha"]
    extra = extra + ["--set", "output.fields={every = 7}"]
    full, cont = shared_tmp / "full.h5", shared_tmp / "cont.h5"
    assert run(capsys, scene, full, extra + ["--set", f"output.checkpoint_every={every}"])[0] == 0
    status, captured, _ = run(capsys, scene, cont,
                              extra + ["--restart", checkpoint_path(str(full), {})])
    assert status == 0, captured.err
    with h5py.File(full, "r") as fa, h5py.File(cont, "r") as fb:
        ta, tb = fa["fields/time"][:], fb["fields/time"][:]
        assert len(ta) == 16 and np.array_equal(ta, tb)     # t = 0, every 7th of 100, the last
        for kind in ("positions", "det_J", "strain_norm"):
            assert sorted(fa["fields"][kind]) == sorted(fb["fields"][kind])
            for key in fa["fields"][kind]:
                a, b = fa["fields"][kind][key], fb["fields"][kind][key]
                assert a.attrs["time"] == b.attrs["time"]
                np.testing.assert_allclose(b[()], a[()], rtol=0, atol=1e-12 * max(
                    np.abs(a[()]).max(), 1.0))
    if world().rank == 0:
        with meshio.xdmf.TimeSeriesReader(str(os.path.splitext(cont)[0] + ".xdmf")) as r:
            r.read_points_cells()
            times = [r.read_data(k)[0] for k in range(r.num_steps)]
        np.testing.assert_allclose(times, ta, rtol=1e-15)


def test_a_restart_with_a_lagged_jacobian_says_it_is_not_bit_for_bit(shared_tmp, capsys):
    """A lagged Jacobian keeps its count inside PETSc: the continuation agrees to the
    tolerances, and the run says so (stderr, summary, result attributes)."""
    scene = "planar_pendulum.toml"
    extra = SOFT + ["--set", 'integrator={method="ts_alpha", t_end=0.05, tol=1e-5, '
                             'jacobian_lag=3}']
    full, cont = shared_tmp / "full.h5", shared_tmp / "cont.h5"
    assert run(capsys, scene, full, extra + ["--set", "output.checkpoint_every=0.03"])[0] == 0
    status, captured, summary = run(capsys, scene, cont,
                                    extra + ["--restart", checkpoint_path(str(full), {})])
    assert status == 0 and summary["restart_exact"] is False
    if world().rank == 0:
        assert "note: --restart: the continuation agrees with an uninterrupted run to the " \
            "Newton and step tolerances, not bit for bit" in captured.err
    (ta, pa, _, _), (tb, pb, _, attrs) = read(full), read(cont)
    assert attrs["complete"] == True and attrs["restart_exact"] == False   # noqa: E712
    assert abs(tb[-1] - ta[-1]) <= 1e-12 and np.abs(pb["tip"][-1] - pa["tip"][-1]).max() < 1e-4


def test_petsc_adapt_refuses_checkpoints_before_any_work(shared_tmp, capsys):
    """PETSc's TSAdapt cannot be continued (a restarted run rejected every step): checkpoints
    and restarts of error_norm = "petsc" are refused with the reason."""
    table = ["--set", 'integrator={method="ts_alpha", t_end=0.004, tol=1e-4, '
                      'error_norm="petsc"}']
    out = shared_tmp / "r.h5"
    status, captured, _ = run(capsys, "cantilever_dynamic.toml", out,
                              table + ["--set", "output.checkpoint_every=0.002"])
    assert status == 2 and not out.exists()
    good = shared_tmp / "g.h5"
    assert run(capsys, "cantilever_dynamic.toml", good,
               ["--set", "integrator.t_end=0.004", "--set", "output.checkpoint_every=0.002"])[0] == 0
    status, captured2, _ = run(capsys, "cantilever_dynamic.toml", out,
                               table + ["--restart", checkpoint_path(str(good), {})])
    assert status == 2 and not out.exists()
    if world().rank == 0:
        assert "scene error at 'output.checkpoint_every': integrator.error_norm = \"petsc\" " \
            "cannot be checkpointed" in captured.err
        assert "--restart: integrator.error_norm = \"petsc\" cannot be checkpointed" \
            in captured2.err
