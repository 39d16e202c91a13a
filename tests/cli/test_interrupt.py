"""A run stopped by SIGTERM/SIGINT, by an integration failure or by a bug keeps its partial
file (``complete = false`` and the reason) and never touches an earlier result; every rank
stops at the same step. The signal is sent by the run's own progress callback, on the last
rank only, at the first step past a given time, so the stop step is known: under
``mpirun -n 2`` rank 0 has to learn of it from rank 1 (the collective agreement)."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest
from petsc4py import PETSc  # noqa: F401  (PETSc starts collectively: on every rank, here)

from ancf_petsc.cli import main
from ancf_petsc.io.results import write_hdf5
from ancf_petsc.io.stream import partial_path
from ancf_petsc.scene import load_scene
from conftest import ROOT, example, send_at, world

PENDULUM = ["--set", "materials.steel.young=2e6"]
CASES = {     # method: (scene, overrides, stop the run at the first step past this time)
    "static": ("cantilever_static.toml", [], 1.0),
    "ts_alpha": ("cantilever_dynamic.toml", ["--set", "integrator.t_end=0.01"], 0.002),
    "tlismni_hht": ("planar_pendulum.toml", PENDULUM + [
        "--set", 'integrator={method="tlismni_hht", t_end=0.05, dt=1.5e-4}'], 0.01),
    "tlismni_adams": ("planar_pendulum.toml", PENDULUM + [
        "--set", "integrator.t_end=0.05"], 0.01),
    "explicit_adams": ("planar_pendulum.toml", PENDULUM + [
        "--set", 'integrator={method="explicit_adams", t_end=0.05, dt=1e-5}'], 0.01),
    "kinematic": ("slider_crank_rigid.toml", [], 0.5),
}


def earlier_result(path):
    """An earlier, complete result at ``path`` (rank 0 writes it); returns its bytes."""
    if world().rank == 0:
        write_hdf5(str(path), {"time": (np.array([1.0, 2.0]), {})}, {"method": "earlier"},
                   load_scene(example("cantilever_static.toml")))
    world().Barrier()
    return path.read_bytes()


def run(capsys, scene, out, extra):
    status = main(["run", str(example(scene)), "--out", str(out), "--quiet", *extra])
    captured = capsys.readouterr()
    world().Barrier()
    return status, captured


def read_partial(out):
    with h5py.File(partial_path(str(out)), "r") as f:
        return f["time"][:], {k: f["probes"][k][:] for k in f.get("probes", {})}, dict(f.attrs)


@pytest.mark.parametrize("method", list(CASES))
def test_sigterm_stops_every_method_cleanly(shared_tmp, capsys, monkeypatch, method):
    scene, extra, t_stop = CASES[method]
    out = shared_tmp / "result.h5"
    before = earlier_result(out)
    handler = signal.getsignal(signal.SIGTERM)
    sent = send_at(monkeypatch, t_stop, signal.SIGTERM)
    status, captured = run(capsys, scene, out, extra)
    t_sent = world().bcast(sent[0] if sent else None, root=world().size - 1)
    assert status == 128 + signal.SIGTERM
    assert signal.getsignal(signal.SIGTERM) == handler          # restored after the run
    assert out.read_bytes() == before
    t, probes, attrs = read_partial(out)
    assert t_sent is not None and t[0] == 0.0 and t[-1] == t_sent      # stopped at that step
    assert np.all(np.diff(t) > 0) and all(len(p) == len(t) for p in probes.values())
    assert attrs["complete"] == False                          # noqa: E712 (numpy bool)
    assert attrs["reason"] == f"interrupted by SIGTERM at t = {t_sent:.6g} s"
    assert attrs["method"] == method and attrs["ranks"] == world().size
    assert attrs["steps_accepted"] >= len(t) - 1 and "scene_text" in attrs
    if world().rank == 0:
        assert "Traceback" not in captured.err
        assert f"kept in {partial_path(str(out))}" in captured.err
        summary = json.loads(captured.out.strip().splitlines()[-1])
        assert summary["complete"] is False and summary["output"] == partial_path(str(out))


def test_sigint_exits_130_and_says_so(shared_tmp, capsys, monkeypatch):
    scene, extra, t_stop = CASES["ts_alpha"]
    out = shared_tmp / "r.h5"
    send_at(monkeypatch, t_stop, signal.SIGINT)
    status, captured = run(capsys, scene, out, extra)
    assert status == 130 and not out.exists()
    assert read_partial(out)[2]["reason"].startswith("interrupted by SIGINT at t = ")
    if world().rank == 0:
        assert "Traceback" not in captured.err and f"{out} not written" in captured.err
        if world().size == 1:                                   # the rank that received it
            assert "SIGINT received: stopping after the current step" in captured.err


def test_a_complete_run_replaces_the_earlier_result_and_leaves_no_partial(shared_tmp, capsys):
    out = shared_tmp / "r.h5"
    earlier_result(out)
    status, _ = run(capsys, "cantilever_static.toml", out, [])
    assert status == 0 and not os.path.exists(partial_path(str(out)))
    with h5py.File(out) as f:
        assert f.attrs["complete"] == True and "reason" not in f.attrs    # noqa: E712
        assert f.attrs["method"] == "static" and len(f["time"]) == 21


def test_integration_failure_keeps_the_partial_file_with_the_integrators_message(
        shared_tmp, capsys):
    out = shared_tmp / "r.h5"
    before = earlier_result(out)
    status, captured = run(capsys, "planar_pendulum.toml", out,
                           PENDULUM + ["--set", "integrator.max_steps=5"])
    assert status == 1 and out.read_bytes() == before
    t, _, attrs = read_partial(out)
    assert attrs["complete"] == False                          # noqa: E712
    assert attrs["reason"].startswith("tlismni_adams: integration failed at t = ")
    assert "max_steps = 5" in attrs["reason"]
    assert len(t) == attrs["steps_accepted"] + 1
    if world().rank == 0:
        assert "Traceback" not in captured.err and "max_steps = 5" in captured.err


@pytest.mark.skipif(world().size > 1, reason="a bug aborts all ranks under MPI")
def test_a_bug_is_raised_and_recorded_in_the_partial_file(shared_tmp, capsys, monkeypatch):
    from ancf_petsc.model import Model

    original = Model.probe_values
    calls = []

    def broken(self, x):
        calls.append(1)
        if len(calls) > 3:
            raise ValueError("boom")
        return original(self, x)

    monkeypatch.setattr(Model, "probe_values", broken)
    out = shared_tmp / "r.h5"
    with pytest.raises(ValueError, match="boom"):
        main(["run", str(example("cantilever_static.toml")), "--out", str(out), "--quiet"])
    t, _, attrs = read_partial(out)
    assert attrs["reason"] == "internal error: ValueError: boom" and len(t) == 3


@pytest.mark.skipif(world().size > 1, reason="spawns its own mpirun -n 2")
@pytest.mark.skipif(shutil.which("mpirun") is None, reason="needs mpirun")
def test_sigterm_to_mpirun_stops_both_ranks_and_marks_the_partial_file(tmp_path):
    """The real thing: mpirun forwards SIGTERM to every rank (and SIGKILLs them 1 s later)."""
    out = tmp_path / "dyn.h5"
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_COMM_WORLD", "PMIX_"))}
    env.update(PYTHONPATH=str(ROOT), OMPI_ALLOW_RUN_AS_ROOT="1",
               OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMPI_MCA_rmaps_base_oversubscribe="1")
    proc = subprocess.Popen(["mpirun", "-n", "2", sys.executable, "-m", "ancf_petsc", "run",
                             str(example("cantilever_dynamic.toml")), "--out", str(out),
                             "--quiet", "--set", "integrator.t_end=100"], env=env, cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    partial, t0 = partial_path(str(out)), time.monotonic()
    try:
        while flushed_rows(partial) < 2:      # steps are being made (the first flushes)
            assert proc.poll() is None and time.monotonic() - t0 < 300
            time.sleep(0.2)
    finally:
        proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode != 0 and "Traceback" not in stderr
    with h5py.File(partial, "r") as f:
        t, attrs = f["time"][:], dict(f.attrs)
    assert attrs["complete"] == False and attrs["reason"].startswith("interrupted by SIGTERM")  # noqa: E712
    assert len(t) > 1 and np.all(np.diff(t) > 0) and not out.exists()


def flushed_rows(path) -> int:
    """Rows of /time the partial file holds on disk now (0 while it does not exist yet)."""
    try:
        with h5py.File(path, "r", locking=False) as f:
            return len(f["time"]) if "time" in f else 0
    except (OSError, KeyError):
        return 0
