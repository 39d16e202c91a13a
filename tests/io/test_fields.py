"""Field output for ParaView (ancf_petsc.io.fields): the element measures under homogeneous
deformations, and the XDMF time series of a run read back by an independent reader (meshio):
times, cells, reference and deformed coordinates, 1 and 2 ranks alike."""

import json
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np
import pytest

from ancf_petsc.cli import main
from ancf_petsc.elements import beam2d, plate
from ancf_petsc.elements.plate_meshes import flat_rectangle, tire
from ancf_petsc.io import fields
from ancf_petsc.kernels.measures import element_measures2, element_measures3
from conftest import ROOT, example, world

meshio = pytest.importorskip("meshio")

ROT = np.array([[0.36, 0.48, -0.80], [-0.80, 0.60, 0.0], [0.48, 0.64, 0.60]])   # orthogonal


def homogeneous(nodes_e0, F, c):
    """Node vectors of x = F X + c: r -> F r + c, every gradient -> F gradient."""
    e = np.einsum("ij,nvj->nvi", F, nodes_e0)
    e[:, 0] += c
    return e


def plate_measures(F):
    nodes, conn, sizes, t = flat_rectangle(1.0, 0.5, 2, 2, 0.02)
    e0_el = plate.element_vectors(nodes, conn)
    G, wdet = plate.reference_data(e0_el, sizes=sizes, thickness=t)
    e = homogeneous(nodes, F, np.array([0.3, -0.2, 1.0]))
    out = np.zeros((len(conn), 2))
    conn_nv = (conn[:, :, None] * 4 + np.arange(4)).reshape(len(conn), -1)
    element_measures3(e.reshape(-1, 3), conn_nv, G, wdet, out)
    return out


def expected(F):
    eps = 0.5 * (F.T @ F - np.eye(len(F)))
    return np.linalg.det(F), np.linalg.norm(eps)


@pytest.mark.parametrize("F", [ROT, np.diag([1.1, 1.1, 1.1]), ROT @ np.array(
    [[1.2, 0.1, 0.0], [0.05, 0.9, 0.2], [0.0, -0.1, 1.05]])], ids=["rigid", "stretch", "general"])
def test_plate_measures_of_a_homogeneous_deformation(F):
    out = plate_measures(F)
    det, norm = expected(F)
    assert np.allclose(out[:, 0], det, rtol=1e-12)
    assert np.allclose(out[:, 1], norm, rtol=1e-10, atol=1e-14)
    if F is ROT:
        assert np.allclose(out, [1.0, 0.0], atol=1e-14)
    if F[0, 1] == 0 and F[0, 0] == 1.1:                  # √3 |λ² − 1| / 2
        assert out[0, 1] == pytest.approx(np.sqrt(3) * (1.1**2 - 1) / 2, rel=1e-12)


def test_beam2d_measures_of_a_homogeneous_deformation():
    L, h, n = 1.0, 0.05, 3
    x = np.linspace(0.0, L, n + 1)
    nodes = np.zeros((n + 1, 3, 2))
    nodes[:, 0, 0], nodes[:, 1, 0], nodes[:, 2, 1] = x, 1.0, 1.0
    conn = np.stack([np.arange(n), np.arange(1, n + 1)], axis=1)
    e0_el = beam2d.element_vectors(nodes, conn)
    G, wdet = beam2d.reference_data(e0_el, lengths=np.full(n, L / n), width=0.05, height=h)
    F = np.array([[0.6, -0.8], [0.8, 0.6]]) @ np.array([[1.1, 0.2], [0.0, 0.95]])
    e = np.einsum("ij,nvj->nvi", F, nodes)
    conn_nv = (conn[:, :, None] * 3 + np.arange(3)).reshape(n, -1)
    out = np.zeros((n, 2))
    element_measures2(e.reshape(-1, 2), conn_nv, G, wdet, out)
    det, norm = expected(F)
    assert np.allclose(out[:, 0], det, rtol=1e-12)
    assert np.allclose(out[:, 1], norm, rtol=1e-10)


# ---------------------------------------------------------------- a run, read back
N_AROUND, N_ACROSS = 12, 4
CROWN = N_AROUND * (N_ACROSS // 2)                  # node i = 0 (+x) of the crown row
TIRE_SET = [f"bodies.tire.divisions=[{N_AROUND},{N_ACROSS}]", "integrator.dt=0.25",
            "output.fields={every=3}",
            f'probes=[{{name="crown", body="tire", node={CROWN}, quantity="position"}}]']


def run(capsys, scene, out, overrides):
    args = ["run", str(scene), "--out", str(out), "--quiet"]
    for o in overrides:
        args += ["--set", o]
    status = main(args)
    captured = capsys.readouterr()
    lines = captured.out.strip().splitlines()
    world().Barrier()
    run.err = captured.err
    return status, (json.loads(lines[-1]) if status == 0 and world().rank == 0 else None)


def read_series(path):
    with meshio.xdmf.TimeSeriesReader(str(path)) as r:
        points, cells = r.read_points_cells()
        steps = [r.read_data(k) for k in range(r.num_steps)]
    return points, cells, steps


def test_tire_fields_read_back_with_meshio(shared_tmp, capsys):
    out = shared_tmp / "tire.h5"
    status, summary = run(capsys, example("tire_large.toml"), out, TIRE_SET)
    assert status == 0
    xdmf = shared_tmp / "tire.xdmf"
    if world().rank == 0:
        assert summary["xdmf"] == str(xdmf)
    world().Barrier()
    assert xdmf.exists() and not (shared_tmp / "tire.partial.xdmf").exists()
    text = xdmf.read_text()
    assert "tire.h5:/fields/positions/000000" in text and "partial" not in text
    points, cells, steps = read_series(xdmf)
    with h5py.File(out, "r") as f:
        t_fields, t_probes, crown = f["fields/time"][:], f["time"][:], f["probes/crown"][:]
        assert f["fields"].attrs["every"] == 3
    # snapshots at t = 0, every 3rd of the 4 load steps (t = 0.75) and the last (t = 1)
    times = [s[0] for s in steps]
    assert times == pytest.approx([0.0, 0.75, 1.0], abs=1e-14)
    assert np.array_equal(times, t_fields)
    assert times == pytest.approx(t_probes[[0, 3, 4]], abs=1e-14)
    # cells and reference coordinates from the mesh generator (independently of the model)
    nodes, conn, _, _ = tire(0.279, 1.054, 0.5715, N_AROUND, N_ACROSS, 0.015)
    assert len(cells) == 1 and cells[0].type == "quad"
    assert np.array_equal(cells[0].data, conn)
    assert np.allclose(points, nodes[:, 0], atol=1e-14)
    assert np.allclose(steps[0][1]["position"], nodes[:, 0], atol=1e-14)
    # deformed coordinates: the crown probe at each snapshot; the clamped beads do not move
    for (t, pd, cd), row in zip(steps, crown[[0, 3, 4]]):
        assert np.allclose(pd["position"][CROWN], row, rtol=0, atol=1e-13)
    final = steps[-1][1]["position"]
    beads = np.r_[0:N_AROUND, N_AROUND * N_ACROSS:N_AROUND * (N_ACROSS + 1)]
    assert np.allclose(final[beads], nodes[beads, 0], atol=1e-14)
    growth = np.hypot(final[:, 0], final[:, 2]) - np.hypot(nodes[:, 0, 0], nodes[:, 0, 2])
    assert growth[CROWN] > 1e-3                      # the tire inflates
    # element measures: undeformed at t = 0, the carcass stretched under pressure after
    det0, eps0 = steps[0][2]["det_J"][0], steps[0][2]["strain_norm"][0]
    assert np.allclose(det0, 1.0, atol=1e-12) and np.all(eps0 < 1e-12)
    det1, eps1 = steps[-1][2]["det_J"][0], steps[-1][2]["strain_norm"][0]
    assert np.all(det1 > 1.0) and np.all(eps1 > 1e-4) and np.all(np.isfinite(eps1))


def test_xdmf_rewritten_from_the_result_file(shared_tmp, capsys):
    """``python -m ancf_petsc.io.fields FILE.h5`` gives the XDMF file the run wrote."""
    out = shared_tmp / "again.h5"
    status, _ = run(capsys, example("tire_large.toml"), out, TIRE_SET[:3])
    assert status == 0
    if world().rank == 0:
        xdmf = shared_tmp / "again.xdmf"
        first = xdmf.read_text()
        xdmf.unlink()
        assert fields.main([str(out)]) == 0
        assert xdmf.read_text() == first
        other = shared_tmp / "sub" / "view.xdmf"            # elsewhere: a relative reference
        other.parent.mkdir()
        assert fields.main([str(out), str(other)]) == 0
        assert "../again.h5:/fields/" in other.read_text()
        assert read_series(other)[2][-1][0] == 1.0
    world().Barrier()


def test_beam_fields_are_polylines(shared_tmp, capsys):
    out = shared_tmp / "beam.h5"
    status, _ = run(capsys, example("cantilever_static.toml"), out,
                    ["output.fields={every=2}"])
    assert status == 0
    points, cells, steps = read_series(shared_tmp / "beam.xdmf")
    with h5py.File(out, "r") as f:
        t, tip = f["time"][:], f["probes/tip"][:]
    assert cells[0].type == "line" and len(cells[0].data) == len(points) - 1
    assert [s[0] for s in steps] == pytest.approx(np.r_[t[::2], t[-1]] if (len(t) - 1) % 2
                                                  else t[::2])
    assert np.allclose(steps[-1][1]["position"][-1], tip[-1], atol=1e-13)


def test_bad_fields_and_a_foreign_xdmf_are_refused(shared_tmp, capsys):
    out = shared_tmp / "refused.h5"
    status, _ = run(capsys, example("tire_large.toml"), out,
                    TIRE_SET[:2] + ["output.fields={every=0}"])
    assert status == 2
    foreign = shared_tmp / "refused.xdmf"
    if world().rank == 0:
        foreign.write_text("not a ParaView file\n")
    world().Barrier()
    status, _ = run(capsys, example("tire_large.toml"), out, TIRE_SET[:3])
    assert status == 2
    assert foreign.read_text() == "not a ParaView file\n" and not out.exists()
    err = run.err
    if world().rank == 0:
        assert "refused.xdmf" in err and "not an XDMF file" in err
    world().Barrier()
    rigid = shared_tmp / "rigid.h5"                  # nothing to show: refused before any work
    status, _ = run(capsys, example("slider_crank_rigid.toml"), rigid, ["output.fields={every=1}"])
    assert status == 2 and not rigid.exists()
    if world().rank == 0:
        assert "output.fields" in run.err and "no ANCF body" in run.err
    world().Barrier()


@pytest.mark.slow
@pytest.mark.skipif(world().size > 1, reason="spawns its own mpirun -n 2")
@pytest.mark.skipif(shutil.which("mpirun") is None, reason="needs mpirun")
def test_tire_at_a_thousand_plates_one_and_two_ranks_agree(tmp_path):
    """examples/tire_large.toml as shipped (100 x 10 = 1,000 plates): the field snapshots of
    1 and 2 ranks agree to 1e-10 (positions relative to the tire's size, det J, strain)."""
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1", PYTHONPATH=str(ROOT))
    files = {n: tmp_path / f"r{n}.h5" for n in (1, 2)}
    for n, f in files.items():
        cmd = ["mpirun", "-n", str(n), sys.executable, "-m", "ancf_petsc", "run",
               str(example("tire_large.toml")), "--out", str(f), "--quiet",
               "--set", "output.fields={every=1}"]
        res = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=1200)
        assert res.returncode == 0, res.stderr
    with h5py.File(files[1]) as a, h5py.File(files[2]) as b:
        assert np.array_equal(a["fields/time"][:], b["fields/time"][:])
        for name in ("positions", "det_J", "strain_norm"):
            for k in a[f"fields/{name}"]:
                x, y = a[f"fields/{name}/{k}"][:], b[f"fields/{name}/{k}"][:]
                assert np.abs(x - y).max() <= 1e-10 * max(1.0, np.abs(x).max()), (name, k)


def test_mixed_cells_are_an_xdmf_mixed_topology():
    """Plates and beams in one scene: the XDMF "Mixed" array (code, [nodes,] node ids ...),
    decoded by meshio's own reader of it."""
    from meshio.xdmf.common import translate_mixed_cells

    quads = np.array([[0, 1, 2, 3], [1, 4, 5, 2]])
    lines = np.array([[6, 7], [7, 8], [8, 9]])
    kind, flat = fields.topology([("shell", "plate", quads), ("rod", "beam3d", lines)])
    assert kind == "Mixed"
    blocks = translate_mixed_cells(flat)
    assert [b.type for b in blocks] == ["quad", "line"]
    assert np.array_equal(blocks[0].data, quads) and np.array_equal(blocks[1].data, lines)
    kind, conn = fields.topology([("shell", "plate", quads)])
    assert kind == "Quadrilateral" and np.array_equal(conn, quads)
