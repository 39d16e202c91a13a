"""The result file of a run (ancf_petsc.io.results, recorder, stream through the CLI):
layout, provenance, the streamed step log, and the output-path checks."""

import json
import os
import stat

import h5py
import numpy as np
import pytest
from petsc4py import PETSc  # noqa: F401  (PETSc starts collectively: on every rank, here)

from ancf_petsc.cli import main
from ancf_petsc.io import results
from ancf_petsc.scene import load_scene
from conftest import example, world


def run(capsys, *argv):
    status = main(["run", *map(str, argv), "--quiet"])
    lines = capsys.readouterr().out.strip().splitlines()
    world().Barrier()
    return status, (json.loads(lines[-1]) if world().rank == 0 else None)


def test_run_result_layout_and_provenance(shared_tmp, capsys):
    out = shared_tmp / "r.h5"
    status, summary = run(capsys, example("cantilever_static.toml"), "--out", out,
                          "--set", "integrator.dt=0.5")
    assert status == 0
    with h5py.File(out, "r") as f:
        assert set(f) == {"time", "probes"} and list(f["probes"]) == ["tip"]
        t, tip = f["time"][:], f["probes/tip"]
        assert t.shape == (11,) and tip.shape == (11, 3) and np.all(np.diff(t) > 0)
        assert list(tip.attrs["columns"]) == ["x", "y", "z"] and tip.attrs["node"] == 10
        assert tip.attrs["quantity"] == "position" and tip.attrs["unit"] == "m"
        a = f.attrs
        assert a["complete"] == True and "reason" not in a               # noqa: E712
        assert a["method"] == "static" and a["ranks"] == world().size
        assert a["steps_accepted"] == 10 and a["t_final"] == 5.0
        assert json.loads(a["summary_json"])["steps_accepted"] == 10
        assert json.loads(a["terms"]) == ["internal:beam:hooke", "point_force:0"]
        assert "[bodies.beam]" in a["scene_text"] and "integrator.dt=0.5" in a["scene_text"]
        assert json.loads(a["scene_overrides"]) == ["integrator.dt=0.5"]
        assert a["scene_source"].endswith("cantilever_static.toml")
        assert a["command"].startswith("ancf-petsc run ") and "integrator.dt=0.5" in a["command"]
        assert a["petsc_version"].startswith("3.")
        assert a["ancf_petsc_version"] and a["created"].endswith("+00:00")
        assert json.loads(a["integrator_parameters"]) is not None
    if world().rank == 0:
        assert summary["complete"] is True and summary["output"] == str(out)


def test_every_keeps_every_nth_row_and_the_last(shared_tmp, capsys):
    out = shared_tmp / "r.h5"
    status, _ = run(capsys, example("cantilever_static.toml"), "--out", out,
                    "--set", "output.every=3")
    assert status == 0
    with h5py.File(out) as f:
        np.testing.assert_allclose(f["time"][:], np.r_[np.arange(0, 20, 3), 20] * 0.25)


def test_step_log_is_streamed_with_the_probes(shared_tmp, capsys):
    out = shared_tmp / "r.h5"
    status, _ = run(capsys, example("planar_pendulum.toml"), "--out", out,
                    "--set", "materials.steel.young=2e6", "--set", "integrator.t_end=0.01")
    assert status == 0
    with h5py.File(out) as f:
        log = {k: f["integrator"][k][:] for k in f["integrator"]}
        assert set(log) == {"t", "h", "error", "outer", "flag", "stiff"}
        n = f.attrs["steps_accepted"]
        assert all(len(v) == n for v in log.values())
        np.testing.assert_array_equal(log["t"], f["time"][1:])
        assert np.all(log["error"] <= 1e-6)


def test_modes_result_is_written_at_once_and_complete(shared_tmp, capsys):
    out = shared_tmp / "m.h5"
    status = main(["modes", str(example("cantilever_static.toml")), "--modes", "3",
                   "--out", str(out), "--no-table"])
    world().Barrier()
    assert status == 0
    with h5py.File(out) as f:
        assert f.attrs["complete"] == True and f["modes/omega"].shape == (3,)  # noqa: E712
        assert "[bodies.beam]" in f.attrs["scene_text"]
    assert [p.name for p in shared_tmp.iterdir()] == ["m.h5"]


def test_check_output_path(tmp_path):
    scene = load_scene(example("cantilever_static.toml"))
    ok = tmp_path / "new" / "deeper" / "r.h5"
    assert results.check_output_path(str(ok)) is None and ok.parent.is_dir()
    assert list(ok.parent.iterdir()) == []                      # the write test left nothing
    h5 = tmp_path / "old.h5"
    results.write_hdf5(str(h5), {"t": (np.zeros(1), {})}, {}, scene)
    assert results.check_output_path(str(h5)) is None
    text = tmp_path / "notes.txt"
    text.write_text("precious")
    assert "is not an HDF5 file" in results.check_output_path(str(text))
    assert "is a directory" in results.check_output_path(str(tmp_path))
    assert "is a directory" in results.check_output_path(str(h5), str(tmp_path))
    os.chmod(h5, stat.S_IRUSR)
    assert "is read-only" in results.check_output_path(str(h5))
    assert "not writable" in results.check_output_path(str(text / "r.h5"))
    assert "not writable" in results.check_output_path("/proc/ancf-test/r.h5")


def test_hdf5_signature_after_a_user_block(tmp_path):
    p = tmp_path / "ub.h5"
    with h5py.File(p, "w", userblock_size=512) as f:
        f["x"] = 1
    assert results._is_hdf5(str(p)) and not results._is_hdf5(str(tmp_path / "missing"))
