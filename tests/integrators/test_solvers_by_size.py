"""The iterative linear solver (ancf_petsc.integrators.solvers): the ANCF near-null space
(rigid translations and infinitesimal rotations of r and of every gradient), the block size
of the matrices, the choice direct / iterative and its overrides, and a GMRES + GAMG static
solve of the pressurized tire that agrees with the direct one."""

import json

import h5py
import numpy as np
import pytest
from petsc4py import PETSc

from ancf_petsc.cli import main
from ancf_petsc.integrators import solvers
from ancf_petsc.scene import load_scene
from ancf_petsc.scene.builder import build_model
from conftest import example, world


def model_of(scene, *overrides):
    return build_model(load_scene(example(scene), list(overrides)), PETSc.COMM_WORLD)


def modes(ns):
    vecs = ns.getVecs()
    return vecs, np.stack([v.getArray(readonly=True) for v in vecs], axis=1)


@pytest.mark.parametrize("scene,overrides,count", [
    ("clamped_plate.toml", ["constraints=[]", "loads=[]"], 6),
    ("tire_large.toml", ["bodies.tire.divisions=[12,4]", "constraints=[]"], 6),
    ("cantilever_static.toml", ["constraints=[]", "loads=[]"], 6),
])
def test_near_null_space_is_the_rigid_motions(scene, overrides, count):
    """Unclamped and unstressed: K v = 0 for every near-null vector (rigid motions strain
    nothing to first order, and the reference is stress-free); the vectors are orthonormal."""
    m = model_of(scene, *overrides)
    ns = m.near_null_space()
    vecs, V = modes(ns)
    assert len(vecs) == count
    mpi = world()
    assert np.allclose(mpi.allreduce(V.T @ V), np.eye(count), atol=1e-12)
    x, _ = m.initial_state()
    K = m.create_mat()
    m.jacobian(0.0, x, None, 0.0, 0.0, K)
    Kv = K.createVecLeft()
    scale = K.norm(PETSc.NormType.INFINITY)
    for v in vecs:
        K.mult(v, Kv)
        assert Kv.norm(PETSc.NormType.INFINITY) <= 1e-8 * scale
    # not a rigid motion: the dilation δe = e (every vector scaled) is resisted
    K.mult(x, Kv)
    assert Kv.norm(PETSc.NormType.INFINITY) > 1e-4 * scale * x.norm(PETSc.NormType.INFINITY)
    for o in (x, K, Kv, ns, *vecs):
        o.destroy()


def test_near_null_space_spans_translations_and_rotations_of_every_vector():
    """A rigid translation moves r only; a rotation about y turns r − c and every gradient."""
    m = model_of("tire_large.toml", "bodies.tire.divisions=[12,4]")
    ns = m.near_null_space()
    vecs, V = modes(ns)
    dm = m.dofmap
    owned = (dm.eq_loc >= dm.rstart) & (dm.eq_loc < dm.rend)
    rows, gl = dm.eq_loc[owned] - dm.rstart, dm.global_ldofs[owned]
    e = m.e_ref.reshape(-1, 4, 3)
    node, vec, comp = gl // 12, (gl % 12) // 3, gl % 3
    c = e[:, 0].mean(axis=0)
    w = np.array([0.0, 1.0, 0.0])
    u = np.zeros(dm.n_owned)
    v = e[node, vec] - np.where(vec[:, None] == 0, c, 0.0)
    u[rows] = np.cross(w, v)[np.arange(len(v)), comp]
    t = np.zeros(dm.n_owned)
    t[rows] = ((vec == 0) & (comp == 2)).astype(float)
    mpi = world()
    for target in (u, t):
        coef = mpi.allreduce(V.T @ target)
        rest = target - V @ coef
        assert np.sqrt(mpi.allreduce(rest @ rest)) <= 1e-12 * np.sqrt(mpi.allreduce(target @ target))
    for o in (ns, *vecs):
        o.destroy()


def test_block_size_is_the_node_vector():
    m = model_of("tire_large.toml", "bodies.tire.divisions=[12,4]")
    assert m.dofmap.block_size == 3
    A = m.create_mat()
    assert A.getBlockSize() == 3
    A.destroy()
    partial = model_of("cantilever_static.toml")           # clamps whole nodes too
    assert partial.dofmap.block_size == 3
    one = model_of("cantilever_static.toml", 'constraints.0.coordinates=["r", "r_x.y"]')
    assert one.dofmap.block_size == 1                       # a node vector partly fixed


def test_linear_solver_kind_and_overrides():
    kind = solvers.linear_solver_kind
    big = solvers.ITERATIVE_ABOVE + 1
    assert kind("t14_", 10, object()) == "direct"
    assert kind("t14_", big, object()) == "iterative"
    assert kind("t14_", big, None) == "direct"              # no near-null space: direct
    for opts, expect in (({"ksp_type": "gmres"}, "iterative"), ({"pc_type": "gamg"}, "iterative"),
                         ({"pc_type": "lu"}, "direct"), ({"ksp_type": "preonly"}, "direct"),
                         ({"pc_type": "cholesky"}, "direct")):
        with solvers.scoped_options("t14_", opts):
            assert kind("t14_", 10 if expect == "iterative" else big, object()) == expect


TIRE = ["bodies.tire.divisions=[24,4]", "probes=[{name=\"crown\", body=\"tire\", node=48, "
        "quantity=\"position\"}]"]


def test_gamg_tire_agrees_with_the_direct_solve(shared_tmp, capsys):
    """The pressurized tire, static: GMRES + GAMG (selected by -ancf_ksp_type gmres, here
    through the scene's petsc_options) gives the direct solve's equilibrium, with the
    Eisenstat-Walker tolerances by default and with the fixed one when they are turned off."""
    crowns, params, rtol = {}, {}, {}
    for name, extra in (("direct", []),
                        ("gamg", ['integrator.petsc_options={ksp_type="gmres"}']),
                        ("gamg_fixed", ['integrator.petsc_options={ksp_type="gmres", '
                                        'snes_ksp_ew="false"}'])):
        out = shared_tmp / f"{name}.h5"
        args = ["run", str(example("tire_large.toml")), "--out", str(out), "--quiet"]
        for o in TIRE + extra:
            args += ["--set", o]
        assert main(args) == 0
        capsys.readouterr()
        world().Barrier()
        with h5py.File(out, "r") as f:
            crowns[name] = f["probes/crown"][-1]
            p = json.loads(f.attrs["integrator_parameters"])
            params[name], rtol[name] = p["linear_solver"], p["linear_rtol"]
    assert params == {"direct": "direct", "gamg": "iterative", "gamg_fixed": "iterative"}
    # the direct solve: PETSc's LU serially (~1000 unknowns); on 2 ranks MUMPS, and the
    # follower pressure's small skew part makes it GMRES on the LDLᵀ (solvers.NearlySymmetric)
    direct = None if world().size == 1 else solvers.SKEW_RTOL
    assert rtol == {"direct": direct, "gamg": "eisenstat-walker", "gamg_fixed": solvers.KSP_RTOL}
    for name in ("gamg", "gamg_fixed"):
        moved = np.linalg.norm(crowns["direct"] - crowns[name])
        assert moved <= 1e-7 * np.linalg.norm(crowns["direct"]), name


def scaling_study(tmp_path, *args) -> dict:
    """The JSON last line of ``scripts/scaling_study.py --plates 96 --repeats 1 *args``."""
    import os
    import subprocess
    import sys

    from conftest import ROOT

    env = dict(os.environ, PYTHONPATH=str(ROOT))
    res = subprocess.run([sys.executable, str(ROOT / "scripts" / "scaling_study.py"), "--plates",
                          "96", "--repeats", "1", "--out-dir", str(tmp_path), *args],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=1200)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(world().size > 1, reason="spawns its own mpirun")
def test_scaling_study_setup_only_times_the_setup_and_its_fresh_memory(tmp_path):
    """--setup-only: the set-up figures (its time, CPU, fresh memory and the time to touch as
    much fresh memory) and nulls for the figures it skips."""
    out = scaling_study(tmp_path, "--ranks", "1", "--setup-only")
    for key in ("setup_s", "setup_cpu_s"):
        assert out[key]["1"][0] > 0, key
    assert isinstance(out["setup_fresh_mb"]["1"][0], float)   # RSS growth: ~0 at 96 plates
    assert out["setup_touch_s"]["1"][0] >= 0
    assert out["solve_s"]["1"] == [None] and out["step_s"]["1"] == [None]


@pytest.mark.skipif(world().size > 1, reason="spawns its own mpirun")
def test_scaling_study_rounds_keep_each_rank_counts_best_run(tmp_path):
    """--rounds 2: two interleaved runs of each rank count, all recorded; the figures are those
    of the faster round (its set-up, and the user/system split of that run's CPU time)."""
    out = scaling_study(tmp_path, "--ranks", "1", "2", "--rounds", "2", "--setup-only")
    assert out["rounds"] == 2
    for r in ("1", "2"):
        (samples,) = out["setup_s_rounds"][r]
        assert len(samples) == 2 and all(t > 0 for t in samples)
        assert out["setup_s"][r] == [min(samples)]
        assert out["setup_user_s"][r][0] >= 0 and out["setup_sys_s"][r][0] >= 0
        assert out["setup_page_faults"][r][0] >= 0


@pytest.mark.slow
@pytest.mark.skipif(world().size > 1, reason="spawns its own mpirun")
def test_scaling_study_reports_every_figure(tmp_path):
    """scripts/scaling_study.py on a 96-plate tire, 1 rank: the JSON last line the issue
    specifies (each figure maps a rank count to a list over plates) and the plot."""
    out = scaling_study(tmp_path, "--ranks", "1", "--dynamic-steps", "1", "--solver",
                        "iterative")
    assert out["plates"] == [96] and out["ranks"] == [1]
    for key in ("setup_s", "residual_s", "jacobian_s", "solve_s", "step_s",
                "memory_mb_per_rank", "ksp_iterations"):
        assert len(out[key]["1"]) == 1 and out[key]["1"][0] > 0, key
    assert out["linear_solver"]["1"] == ["iterative"] and out["ksp_iterations"]["1"][0] > 1
    assert out["partition"] == "blocks"
    assert out["edge_cut"]["1"] == [0] and out["ghost_fraction"]["1"] == [0.0]
    assert (tmp_path / "scaling_study.png").stat().st_size > 0


@pytest.mark.slow
@pytest.mark.skipif(world().size > 1, reason="spawns its own mpirun")
def test_scaling_study_reports_the_graph_partition(tmp_path):
    """--partition graph on 2 ranks: the edge cut and ghost fraction maps of the JSON line."""
    from conftest import NO_PTSCOTCH, has_ptscotch

    if not has_ptscotch():
        pytest.skip(NO_PTSCOTCH)
    out = scaling_study(tmp_path, "--ranks", "2", "--dynamic-steps", "0", "--partition", "graph")
    assert out["partition"] == "graph" and out["ranks"] == [2]
    assert 0 < out["edge_cut"]["2"][0] < 2 * 24 * 4 - 24          # the 24 x 4 tire's edges
    assert out["ghost_fraction"]["2"][0] >= out["ghost_fraction_total"]["2"][0] > 0


def test_run_options_by_model():
    """The solver defaults of a run: AMF ordering for models without constraints; for
    constrained ones auto ordering and, on more than one rank, a MUMPS workspace of 200 %."""
    free = solvers.run_options(model_of("tire_large.toml"))
    assert free["mat_mumps_icntl_7"] == 2 and "mat_mumps_icntl_14" not in free
    assert free["pc_gamg_threshold"] == 0.05
    tied = solvers.run_options(model_of("tire_pressurization.toml"))
    assert "mat_mumps_icntl_7" not in tied
    assert tied.get("mat_mumps_icntl_14") == (200 if PETSc.COMM_WORLD.getSize() > 1 else None)


def test_run_options_yield_to_the_command_line():
    opts = PETSc.Options()
    opts["ancf_mat_mumps_icntl_7"] = "4"
    try:
        with solvers.scoped_options("ancf_", solvers.run_options(model_of("tire_large.toml"))):
            assert opts.getInt("ancf_mat_mumps_icntl_7") == 4
    finally:
        opts.delValue("ancf_mat_mumps_icntl_7")
    with solvers.scoped_options("ancf_", solvers.run_options(model_of("tire_large.toml"))):
        assert opts.getInt("ancf_mat_mumps_icntl_7") == 2
    assert not opts.hasName("ancf_mat_mumps_icntl_7")


def test_mesh_description_per_rank_falls_with_the_ranks():
    """scripts/memory_breakdown.py's ``mesh_description_bytes`` on the 24 x 4 tire (120 nodes,
    96 plates): the arrays are those of the rank's local nodes and elements (one rank: the
    whole mesh, 8 + 3 · 96 + 8 + 8 B per node and 8 B per plate; two ranks: each about half)
    (docs/notes.md, *Distributed setup*)."""
    import importlib.util

    from conftest import ROOT

    spec = importlib.util.spec_from_file_location("memory_breakdown",
                                                  ROOT / "scripts" / "memory_breakdown.py")
    mb = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mb)
    m = model_of("tire_large.toml", "bodies.tire.divisions=[24,4]")
    got = mb.mesh_description_bytes(m)
    dm = m.dofmap
    n_loc, n_el = dm.local_nodes.size, len(dm.partition.elements[0])
    assert got == {"e_ref_loc": 96 * n_loc, "v0_loc": 96 * n_loc, "partition.eq_loc": 96 * n_loc,
                   "partition.owner_loc": 8 * n_loc, "partition.local_nodes": 8 * n_loc,
                   "partition.elements": 8 * n_el}
    whole = (96 * 3 + 16) * 120 + 8 * 96
    total = sum(got.values())
    if world().size == 1:
        assert total == whole
    else:                   # a half of the ring of elements, with one ghost node ring
        assert total <= 0.6 * whole


@pytest.mark.skipif(world().size > 1, reason="spawns its own mpirun")
def test_schur_substructuring_bench_solves_the_assembled_system():
    """scripts/bench_schur_dd.py on the 24 x 4 tire, 2 ranks: the interface is the node ring
    between the two halves (24 nodes x 12 coordinates) and the substructured solve meets the
    assembled matrix to round-off."""
    import os
    import subprocess
    import sys

    from conftest import ROOT

    env = dict(os.environ, PYTHONPATH=str(ROOT), OMPI_ALLOW_RUN_AS_ROOT="1",
               OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    res = subprocess.run(["mpirun", "-n", "2", sys.executable,
                          str(ROOT / "scripts" / "bench_schur_dd.py"), "--divisions", "24", "4"],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert out["interface"] == 24 * 12 and out["interface_local"] == [288, 288]
    assert out["residual"] < 1e-10
