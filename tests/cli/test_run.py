"""The ``ancf-petsc run`` contract (DESIGN §6) on the §8.1 cantilever: static and dynamic,
JSON summary, HDF5 layout, overrides, and 1-rank vs 2-rank agreement."""

import json
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np
import pytest

from ancf_petsc.cli import main
from conftest import ROOT, example, world

F, L, E, A_SIDE = 5.0e4, 1.0, 2.0e11, 0.1
STATIC = F * L**3 / (3 * E * A_SIDE**4 / 12)          # 0.0100 m, Euler–Bernoulli
REQUIRED = {"method", "ranks", "wall_time_s", "steps_accepted", "steps_rejected",
            "force_evaluations", "jacobian_evaluations", "outer_iterations",
            "newton_iterations", "t_final"}


def run(capsys, *args):
    status = main(["run", *map(str, args), "--quiet"])
    out = capsys.readouterr().out.strip().splitlines()
    world().Barrier()
    summary = json.loads(out[-1]) if (status == 0 and world().rank == 0) else None
    return status, summary


def test_static_cantilever_tip_deflection(shared_tmp, capsys):
    out = shared_tmp / "static.h5"
    status, summary = run(capsys, example("cantilever_static.toml"), "--out", out)
    assert status == 0
    with h5py.File(out, "r") as f:
        t, tip = f["time"][:], f["probes/tip"][:]
        assert tip.shape == (len(t), 3)
        assert list(f["probes/tip"].attrs["columns"]) == ["x", "y", "z"]
        assert "[bodies.beam]" in f.attrs["scene_text"]
        assert REQUIRED <= set(f.attrs.keys())
    assert t[-1] == pytest.approx(5.0)
    deflection = -tip[-1, 2]
    assert deflection == pytest.approx(STATIC, rel=0.01)
    assert abs(tip[-1, 1]) < 1e-12
    # the load history follows eq. (23): half the deflection where the ramp is at one half
    k = np.argmin(abs(t - 2.0))
    assert -tip[k, 2] == pytest.approx(0.5 * deflection, rel=0.02)
    if world().rank == 0:
        assert REQUIRED <= set(summary)
        assert summary["method"] == "static" and summary["ranks"] == world().size


def test_dynamic_cantilever_oscillates_about_static(shared_tmp, capsys):
    out = shared_tmp / "dynamic.h5"
    status, _ = run(capsys, example("cantilever_dynamic.toml"), "--out", out,
                    "--set", "integrator.t_end=0.06", "--set", "integrator.dt=2e-4")
    assert status == 0
    with h5py.File(out, "r") as f:
        t, z = f["time"][:], -f["probes/tip"][:, 2]
    late = t > 0.02                     # load fully applied at t0 = 0.01 s
    mean = z[late].mean()
    assert mean == pytest.approx(STATIC, rel=0.05)
    assert z[late].max() - z[late].min() > 0.2 * STATIC          # undamped: it keeps oscillating
    assert z[late].max() > STATIC and z[late].min() < STATIC


def test_overrides_are_applied_and_recorded(shared_tmp, capsys):
    out = shared_tmp / "o.h5"
    status, summary = run(capsys, example("cantilever_static.toml"), "--out", out,
                          "--set", "integrator.dt=1.25", "--set", "loads.0.force=[0, 0, -2.5e4]")
    assert status == 0
    with h5py.File(out, "r") as f:
        assert len(f["time"]) == 5
        assert -f["probes/tip"][-1, 2] == pytest.approx(0.5 * STATIC, rel=0.01)
        assert "loads.0.force=[0, 0, -2.5e4]" in f.attrs["scene_text"]


@pytest.mark.skipif(world().size > 1, reason="spawns its own mpirun -n 2")
@pytest.mark.skipif(shutil.which("mpirun") is None, reason="needs mpirun")
@pytest.mark.parametrize("scene,extra", [
    ("cantilever_static.toml", []),
    ("cantilever_dynamic.toml", ["--set", "integrator.t_end=0.02", "--set", "integrator.dt=2e-4"]),
    ("pressurized_cylinder.toml", []),
    ("rod_verification.toml", ["--set", "integrator.t_end=0.05"]),
    # §8.3 tire on its rim (constraints): on 2 ranks MUMPS needs a larger workspace
    ("tire_pressurization.toml", ["--set", "integrator.t_end=0.002"]),
])
def test_one_and_two_ranks_agree(tmp_path, scene, extra):
    """The same scene on 1 and 2 ranks gives the same probe histories to 1e-10 relative."""
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1")
    files = {}
    for n in (1, 2):
        files[n] = tmp_path / f"r{n}.h5"
        cmd = ["mpirun", "-n", str(n), sys.executable, "-m", "ancf_petsc", "run",
               str(example(scene)), "--out", str(files[n]), "--quiet", *extra]
        res = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=1200)
        assert res.returncode == 0, res.stderr
        assert json.loads(res.stdout.strip().splitlines()[-1])["ranks"] == n
    with h5py.File(files[1]) as a, h5py.File(files[2]) as b:
        np.testing.assert_array_equal(a["time"][:], b["time"][:])
        for name in a["probes"]:
            pa, pb = a["probes"][name][:], b["probes"][name][:]
            scale = np.abs(pa).max()
            assert np.abs(pa - pb).max() <= 1e-10 * scale


def test_plot_script_draws_a_probe(shared_tmp, capsys):
    out = shared_tmp / "plot.h5"
    status, _ = run(capsys, example("cantilever_static.toml"), "--out", out)
    assert status == 0
    if world().rank == 0:
        import importlib.util
        spec = importlib.util.spec_from_file_location("plot_probes", ROOT / "scripts" / "plot_probes.py")
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        png = shared_tmp / "tip.png"
        mod.main([str(out), "--probe", "tip", "--column", "z", "--negate", "--reference", "0.01",
                  "--out", str(png)])
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        with pytest.raises(SystemExit):
            mod.main([str(out), "--probe", "nope", "--out", str(png)])
    world().Barrier()
