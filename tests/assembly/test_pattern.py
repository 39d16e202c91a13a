"""The model matrices' pattern (`assembly.node_graph`, `assembly.pattern`): element matrices
added straight into AIJ value arrays give the same matrix as PETSc's COO assembly of the same
element matrices, with exactly its nonzeros, on one rank and on two; the mass matrix is built
only when used; a refilled matrix is refactored by a solver."""

import numpy as np
import pytest
from petsc4py import PETSc

from ancf_petsc.assembly.node_graph import RowPattern, node_pairs
from ancf_petsc.scene import load_scene
from ancf_petsc.scene.builder import build_model
from conftest import example

COMM = PETSc.COMM_WORLD
SCENES = [
    ("cantilever_damped.toml", ["gravity.g=[0, 0, -9.81]"]),        # beam3d, damping
    ("pressurized_cylinder.toml", []),                                # plates, follower pressure
    ("tire_pressurization.toml", []),                                  # plates, clamped beads
    ("planar_pendulum.toml", []),                                      # planar beams, joints
    ("slider_crank_rigid.toml", []),                                   # rigid bodies (node blocks)
    ("clamped_plate.toml", []),
]


def coo_matrix(model, values):
    """An AIJ matrix assembled by PETSc's COO path from the model's element-matrix values."""
    A = PETSc.Mat().create(comm=COMM)
    n, N = model.dofmap.n_owned, model.dofmap.n_global
    A.setSizes(((n, N), (n, N)))
    A.setType(PETSc.Mat.Type.AIJ)
    A.setPreallocationCOO(*model.dofmap.coo_pattern())
    A.setValuesCOO(values)
    return A


def coo_reference(model, t, x, v, shift_v, shift_a):
    """The same Jacobian through PETSc's COO assembly of the model's element matrices."""
    return coo_matrix(model, model.jacobian_values(t, x, v, shift_v, shift_a))


def perturbed_state(model, seed=1):
    x, v = model.initial_state()
    rng = np.random.default_rng(seed + COMM.getRank())
    x.setArray(x.getArray() + 1e-3 * rng.standard_normal(x.getLocalSize()))
    v.setArray(rng.standard_normal(v.getLocalSize()))
    return x, v


@pytest.mark.parametrize("scene,sets", SCENES, ids=[s for s, _ in SCENES])
def test_direct_assembly_equals_coo(scene, sets):
    m = build_model(load_scene(example(scene), sets), COMM)
    x, v = perturbed_state(m)
    J = m.create_mat()
    for shift_v, shift_a in [(0.0, 0.0), (0.7, 3.0e4)]:
        m.jacobian(0.3, x, v, shift_v, shift_a, J)
        ref = coo_reference(m, 0.3, x, v, shift_v, shift_a)
        scale = ref.norm(PETSc.NormType.FROBENIUS)
        assert scale > 0 or shift_a == 0.0         # rigid bodies alone: no stiffness
        D = J.copy()
        D.axpy(-1.0, ref, PETSc.Mat.Structure.DIFFERENT_NONZERO_PATTERN)
        assert D.norm(PETSc.NormType.FROBENIUS) <= 1e-13 * scale
    # exactly the COO pattern's nonzeros: no entry missing, none extra
    assert J.getInfo(PETSc.Mat.InfoType.GLOBAL_SUM)["nz_used"] == \
        ref.getInfo(PETSc.Mat.InfoType.GLOBAL_SUM)["nz_used"]
    assert J.getBlockSize() == m.dofmap.block_size


def test_mass_matrix_equals_coo_and_is_made_on_use():
    m = build_model(load_scene(example("tire_pressurization.toml")), COMM)
    assert m.mass._mat is None                       # nothing asked for M yet
    A = coo_matrix(m, m.mass.values)
    D = m.mass.mat.copy()
    D.axpy(-1.0, A, PETSc.Mat.Structure.DIFFERENT_NONZERO_PATTERN)
    assert D.norm(PETSc.NormType.FROBENIUS) <= 1e-14 * A.norm(PETSc.NormType.FROBENIUS)


def test_static_run_never_builds_the_mass_matrix():
    from ancf_petsc.integrators import make_integrator

    scene = load_scene(example("pressurized_cylinder.toml"))
    m = build_model(scene, COMM)
    stats = make_integrator(m, scene.data["integrator"]).run(lambda t, x, v=None: None)
    assert stats.steps_accepted >= 1
    assert m.mass._mat is None


def test_refilled_matrix_is_refactored():
    """Values written behind PETSc's back are seen: the state of J increases at assembly,
    so a direct solver refactors."""
    m = build_model(load_scene(example("tire_pressurization.toml")), COMM)
    x, v = m.initial_state()
    J = m.create_mat()
    ksp = PETSc.KSP().create(comm=COMM)
    ksp.setOperators(J)
    ksp.setType("preonly")
    ksp.getPC().setType("lu")
    ksp.getPC().setFactorSolverType("mumps")
    b, y = m.create_vec(), m.create_vec()
    b.set(1.0)
    sols = []
    for shift_a in (1e4, 1e6):
        m.jacobian(0.0, x, v, 0.0, shift_a, J)
        ksp.solve(b, y)
        r = b.duplicate()
        J.mult(y, r)
        r.axpy(-1.0, b)
        assert r.norm() <= 1e-8 * b.norm()
        sols.append(y.copy())
    sols[0].axpy(-1.0, sols[1])
    assert sols[0].norm() > 1e-3 * sols[1].norm()


def test_foreign_matrix_is_refused():
    m = build_model(load_scene(example("cantilever_static.toml")), COMM)
    x, v = m.initial_state()
    J = m.create_mat().duplicate()
    with pytest.raises(TypeError, match="not created on the model's pattern"):
        m.jacobian(0.0, x, v, 0.0, 0.0, J)


def test_node_pairs_equal_the_unique_pairs_of_every_block():
    """Blocks of 4-node and 2-node elements and a 1-node block, random nodes, some without
    free coordinates: the pairs are the sorted unique (A, B) sharing an element."""
    rng = np.random.default_rng(3)
    n = 60
    conns = [rng.integers(0, n, (40, 4)), rng.integers(0, n, (25, 2)), np.array([[7]]),
             np.zeros((0, 4), dtype=np.int64)]
    nfree = rng.integers(0, 3, n) * 3
    keys = np.unique(np.concatenate([(c[:, :, None] * n + c[:, None, :]).ravel()
                                     for c in conns if c.size]))
    a, b = keys // n, keys % n
    keep = (nfree[a] > 0) & (nfree[b] > 0)
    expected = np.stack([a[keep], b[keep]], axis=1)
    got = node_pairs(conns, nfree)
    assert got.dtype == np.int64 and np.array_equal(got, expected)
    assert node_pairs([np.zeros((0, 4), dtype=np.int64)], nfree).shape == (0, 2)


def test_node_pairs_and_rows_by_hand():
    """Two 2-node elements 0–1, 1–2; node 2 has no free coordinate: pairs among 0, 1 only;
    node 1's row runs: node 0 (2 free), node 1 (3 free) → offsets 0, 2; length 5."""
    conn = np.array([[0, 1], [1, 2]])
    nfree = np.array([2, 3, 0])
    pairs = node_pairs([conn], nfree)
    assert pairs.tolist() == [[0, 0], [0, 1], [1, 0], [1, 1]]
    eq0 = np.array([0, 2, -1])
    a, b = pairs[:, 0], pairs[:, 1]
    pat = RowPattern(3, a, eq0[b], nfree[b], np.ones(a.size, bool))
    assert pat.ptr.tolist() == [0, 2, 4, 4]
    assert pat.offset.tolist() == [0, 2, 0, 2]
    assert pat.row_len_d.tolist() == [5, 5, 0]
    # the second part (off-diagonal) stores −(offset + 1)
    pat2 = RowPattern(3, a, eq0[b], nfree[b], np.array([True, False, True, False]))
    assert pat2.offset.tolist() == [0, -1, 0, -1]
    assert pat2.row_len_d.tolist() == [2, 2, 0] and pat2.row_len_o.tolist() == [3, 3, 0]
