"""``[parallel] partition``: the graph partition of the elements (PETSc MatPartitioning) gives
the results of the contiguous blocks and of one rank; the partition is reported (summary,
result attributes, a setup line on rank 0); bad values are refused before any work."""

import json
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np
import pytest

from ancf_petsc.cli import main
from conftest import NO_PTSCOTCH, ROOT, example, has_ptscotch, world

REPORT = ("partition", "partitioner", "edge_cut", "dual_graph_edges", "ghost_fraction_max",
          "ghost_fraction_total")
ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
           OMPI_MCA_rmaps_base_oversubscribe="1")


def spawns_mpirun(test):
    """Skip a test that starts its own ``mpirun`` when already under MPI or without mpirun."""
    test = pytest.mark.skipif(world().size > 1, reason="spawns its own mpirun -n 2")(test)
    return pytest.mark.skipif(shutil.which("mpirun") is None, reason="needs mpirun")(test)


# A 128-plate tire (32 around x 4 across; PT-Scotch cuts the ring in two places, 8 edges: the
# ranks' element ids are not contiguous) two ways: spinning and translating freely, with a
# point mass (ts_alpha: probes at a node and an element measure, energy, momentum, fields),
# and clamped at the beads under the follower pressure (static).
TIRE = ["--set", "bodies.tire.divisions=[32,4]", "--set", "output.fields={every=3}",
        "--set", 'probes=[{name="crown", body="tire", node=50, quantity="position"}, '
                 '{name="det_j", body="tire", node=51, quantity="det_J"}]']
SPINNING = TIRE + [
    "--set", 'integrator={method="ts_alpha", t_end=6e-4, dt=1e-4, rho_infinity=0.9}',
    "--set", "output.energy=true", "--set", "output.momentum=true", "--set", "constraints=[]",
    "--set", 'point_masses=[{body="tire", node=61, mass=2.0}]',
    "--set", 'initial_velocities=[{body="tire", velocity=[1.0, 0.0, 0.5], '
             'angular_velocity=[0.0, 20.0, 0.0]}]']


def run_mpi(n, out, *args):
    cmd = ["mpirun", "-n", str(n), sys.executable, "-m", "ancf_petsc", "run",
           str(example("tire_large.toml")), "--out", str(out), "--quiet", *args]
    return subprocess.run(cmd, cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=1200)


def datasets(path):
    out = {}
    with h5py.File(path) as f:
        f.visititems(lambda n, o: out.__setitem__(n, o[()]) if isinstance(o, h5py.Dataset)
                     else None)
        attrs = dict(f.attrs)
    return out, attrs


def assert_same_results(a, b):
    """Every dataset equal: integers exactly, floats to 1e-10 of the largest value of the
    dataset; energies of the largest energy (the total is a difference of them); the
    dimensionless element measures (det J, strain norm) of max(1, largest value): a strain
    of 1e-5 from J^T J - I carries an absolute round-off of ~1e-15."""
    assert set(a) == set(b)
    energy = max((np.abs(v).max() for k, v in a.items() if k.startswith("energy/") and v.size),
                 default=0.0)
    for k, va in a.items():
        vb = b[k]
        assert va.shape == vb.shape, k
        if va.dtype.kind != "f":
            assert np.array_equal(va, vb), k
            continue
        scale = np.nanmax(np.abs(va), initial=0.0)
        if k.startswith("energy/"):
            scale = energy
        elif k.startswith(("fields/det_J/", "fields/strain_norm/")):
            scale = max(1.0, scale)
        np.testing.assert_array_equal(np.isnan(va), np.isnan(vb), err_msg=k)
        assert np.nanmax(np.abs(va - vb), initial=0.0) <= 1e-10 * scale, k


@pytest.mark.skipif(not has_ptscotch(), reason=NO_PTSCOTCH)
@pytest.mark.parametrize("extra", [SPINNING, TIRE], ids=["spinning_ts_alpha", "clamped_static"])
@spawns_mpirun
def test_graph_partition_gives_the_results_of_blocks_and_one_rank(tmp_path, extra):
    files = {}
    for n, method in ((1, "blocks"), (2, "blocks"), (2, "graph")):
        files[n, method] = tmp_path / f"{method}{n}.h5"
        res = run_mpi(n, files[n, method], *extra, "--set", f"parallel.partition={method}")
        assert res.returncode == 0, res.stderr
        summary = json.loads(res.stdout.strip().splitlines()[-1])
        assert summary["partition"] == method and summary["ranks"] == n
        line = [s for s in res.stderr.splitlines() if s.startswith("ancf-petsc: partition")]
        if n > 1:
            name = "ptscotch" if method == "graph" else "contiguous"
            assert line and line[0].startswith(f"ancf-petsc: partition {method} ({name}) over 2")
            assert f"edge cut {summary['edge_cut']} of {summary['dual_graph_edges']}" in line[0]
        else:
            assert not line and summary["edge_cut"] == 0
    ref, _ = datasets(files[1, "blocks"])
    cut = {}
    for key in ((2, "blocks"), (2, "graph")):
        got, attrs = datasets(files[key])
        assert_same_results(ref, got)
        assert attrs["partition"] == key[1]
        assert all(k in attrs for k in REPORT)
        assert 0 < attrs["edge_cut"] < attrs["dual_graph_edges"] == 2 * 32 * 4 - 32
        assert attrs["ghost_fraction_max"] >= attrs["ghost_fraction_total"] > 0
        cut[key[1]] = attrs["edge_cut"]
    assert cut["graph"] <= cut["blocks"] == 32           # blocks: the tread split from the beads


@spawns_mpirun
def test_unknown_graph_partitioner_is_refused_before_any_work(tmp_path):
    out = tmp_path / "r.h5"
    res = run_mpi(2, out, "--set", "bodies.tire.divisions=[24,4]",
                  "--set", "parallel.partition=graph",
                  "-ancf_partition_mat_partitioning_type", "nosuchpartitioner")
    assert res.returncode == 2
    assert "scene error at 'parallel.partition'" in res.stderr and "nosuchpartitioner" in res.stderr
    assert not out.exists() and not (tmp_path / "r.partial.h5").exists()


def test_bad_partition_value_is_refused(shared_tmp, capsys):
    out = shared_tmp / "bad.h5"
    status = main(["run", str(example("cantilever_static.toml")), "--out", str(out), "--quiet",
                   "--set", "parallel.partition=metis"])
    err = capsys.readouterr().err
    world().Barrier()
    assert status == 2
    if world().rank == 0:
        assert "parallel.partition" in err and "'blocks', 'graph'" in err
    assert not out.exists()


@pytest.mark.skipif(not has_ptscotch(), reason=NO_PTSCOTCH)
@spawns_mpirun
def test_partition_study_reports_both_partitions():
    """scripts/partition_study.py on the 96-plate tire, 2 ranks: the JSON last line, the
    graph partition no worse than the blocks (24 edges: a tread ring from the beads)."""
    res = subprocess.run([sys.executable, str(ROOT / "scripts" / "partition_study.py"),
                          "--plates", "96", "--ranks", "2"], cwd=ROOT,
                         env=dict(ENV, PYTHONPATH=str(ROOT)), capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr
    runs = json.loads(res.stdout.strip().splitlines()[-1])["runs"]
    by = {r["partition"]: r for r in runs}
    assert set(by) == {"blocks", "graph"} and by["graph"]["partitioner"] == "ptscotch"
    assert by["blocks"]["edge_cut"] == 24 and 0 < by["graph"]["edge_cut"] <= 24
    for r in runs:
        assert r["ranks"] == 2 and r["setup_s"] > 0 and r["partition_s"] > 0
        assert r["ghost"][0] == 0 and sum(r["owned"]) == 12 * 24 * 3    # 3 free node rings


def test_checkpoints_do_not_depend_on_the_partition():
    """A checkpoint of a run with one partition restarts with the other (the state is
    partition-independent, as it is rank-count independent): [parallel] is not hashed."""
    from ancf_petsc.io.checkpoint import scene_hash
    from ancf_petsc.scene import load_scene

    a = load_scene(example("cantilever_static.toml"), [])
    b = load_scene(example("cantilever_static.toml"), ["parallel.partition=graph"])
    c = load_scene(example("cantilever_static.toml"), ["integrator.dt=0.5"])
    assert a.data["parallel"] == {"partition": "blocks"}
    assert scene_hash(a) == scene_hash(b) != scene_hash(c)
