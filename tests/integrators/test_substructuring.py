"""Substructuring (integrators/substructuring.py, assembly/neumann.py): the ranks' Neumann
matrices sum to the assembled tangent (with the mass shift too), the interface is the set
of coordinates more than one rank touches, one application of the substructured LDLᵀ is the
exact inverse of a symmetric tangent, and the nearly symmetric Newton solves of a static
and a ts_alpha run on 2 ranks use it, with the answer of MUMPS's distributed LDLᵀ
(-ancf_substructure false) to 1e-10, falling back to LU when a rank's factorization fails.
Serially the Schur machinery is tested with an interface chosen by hand (block elimination
is exact for any split of the coordinates); the rest needs more than one rank."""

import numpy as np
import pytest
from mpi4py import MPI
from petsc4py import PETSc

from ancf_petsc.assembly.neumann import NeumannMatrix
from ancf_petsc.integrators import make_integrator, solvers, substructuring
from ancf_petsc.scene import load_scene
from ancf_petsc.scene.builder import build_model
from conftest import example

COMM = PETSc.COMM_WORLD
SIZE = COMM.getSize()
TIRE = ["bodies.tire.divisions=[24,4]"]            # 96 plates, 960 free coordinates
TIRE_SYMMETRIC = TIRE + ["loads=[]", "gravity={g=[0.0, 0.0, -9.81]}"]
two_ranks = pytest.mark.skipif(SIZE < 2, reason="an interface needs more than one rank")


def tire(*over):
    return build_model(load_scene(example("tire_large.toml"), list(over)), COMM)


def deformed(m):
    x, v = m.initial_state()
    lo = x.getOwnershipRange()[0]
    x.array[:] += 1e-3 * np.sin(np.arange(x.getLocalSize()) + lo)
    v.array[:] = 0.1 * np.cos(np.arange(v.getLocalSize()) + lo)
    return x, v


def sum_of_neumann_products(m, N, u):
    """Σ_r P_rᵀ A_r P_r u (u global): each rank's A_r times u's local form, added into the
    owners' entries."""
    ul = m.dofmap.create_vec()
    u.copy(ul)
    ul.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
    out = m.dofmap.create_vec()
    with ul.localForm() as a, out.localForm() as b:
        w = PETSc.Vec().createSeq(N.n_local, comm=PETSc.COMM_SELF)
        w.setArray(a.getArray(readonly=True).copy())
        r = w.duplicate()
        N.mat.mult(w, r)
        b.setArray(r.getArray(readonly=True))
    out.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    return out


@pytest.mark.parametrize("shift_v, shift_a", [(0.0, 0.0), (0.3, 2.5e4)])
def test_the_neumann_matrices_sum_to_the_assembled_tangent(shift_v, shift_a):
    m = tire(*TIRE)
    x, v = deformed(m)
    J = m.create_mat()
    N = NeumannMatrix(m.dofmap, J)
    m.neumann = N
    m.jacobian(0.0, x, v, shift_v, shift_a, J)
    assert N.captures == 1
    other = m.create_mat()
    m.jacobian(0.0, x, v, shift_v, shift_a, other)       # not the target: not captured
    assert N.captures == 1
    u = J.createVecRight()
    u.setArray(np.cos(np.arange(u.getLocalSize()) * 0.7 + u.getOwnershipRange()[0]))
    Ju = J.createVecLeft()
    J.mult(u, Ju)
    s = sum_of_neumann_products(m, N, u)
    err = np.abs(s.getArray() - Ju.getArray()).max()
    mpi = COMM.tompi4py()
    scale = mpi.allreduce(np.abs(Ju.getArray()).max(), op=MPI.MAX)
    assert mpi.allreduce(err, op=MPI.MAX) <= 1e-12 * scale
    indptr, cols = N.indptr, N.indices                   # sorted columns in every row
    assert all(np.all(np.diff(cols[indptr[i]: indptr[i + 1]]) > 0) for i in range(N.n_local))
    m.neumann = None
    N.destroy()


def test_the_interface_is_what_more_than_one_rank_touches():
    m = tire(*TIRE)
    dm = m.dofmap
    lf, geq, whole = substructuring.interface(dm)
    mpi = COMM.tompi4py()
    if SIZE == 1:
        assert lf.size == geq.size == whole.size == 0
        return
    # ghosts are on it; every rank's interface equations are in the whole list, once
    assert np.all(np.isin(np.asarray(dm.ghosts), geq))
    assert np.all(np.isin(geq, whole)) and np.unique(whole).size == whole.size
    # an owned coordinate is on it exactly when another rank holds it as a ghost
    others = np.concatenate([g for r, g in enumerate(mpi.allgather(np.asarray(dm.ghosts)))
                             if r != mpi.Get_rank()])
    owned = dm.rstart + np.arange(dm.n_owned)
    assert np.array_equal(np.isin(owned, others), np.isin(owned, geq))
    # the blocks partition of the 24 x 4 tire cuts one ring of 24 nodes (12 coordinates each)
    assert whole.size == 24 * 12


def _pc(dd, J):
    ksp = PETSc.KSP().create(COMM)
    ksp.setOperators(J)
    ksp.setType("preonly")
    pc = ksp.getPC()
    pc.setType("python")
    pc.setPythonContext(dd)
    ksp.setUp()
    return ksp


def _hand_interface(m):
    """Serially: the coordinates of every third node as the Schur variables."""
    eq = np.flatnonzero(np.arange(m.dofmap.n_owned) // 12 % 3 == 0)
    return eq.astype(PETSc.IntType), eq.astype(np.int64), eq.astype(np.int64)


def test_one_application_inverts_a_symmetric_tangent():
    """J symmetric (gravity, no follower pressure): J · PC(b) = b to round-off."""
    m = tire(*TIRE_SYMMETRIC)
    x, v = deformed(m)
    J = m.create_mat()
    gamma = _hand_interface(m) if SIZE == 1 else None
    dd = substructuring.Substructured(m, J, "t_dd_", gamma)
    assert dd.n_interface > 0
    m.jacobian(0.0, x, None, 0.0, 0.0, J)
    ksp = _pc(dd, J)
    assert dd.setups == 1 and dd.failure is None
    b = J.createVecLeft()
    b.setArray(np.sin(np.arange(b.getLocalSize()) * 1.3 + b.getOwnershipRange()[0]))
    y, r = b.duplicate(), b.duplicate()
    ksp.getPC().apply(b, y)
    J.mult(y, r)
    r.axpy(-1.0, b)
    assert r.norm() <= 1e-10 * b.norm()
    ksp.destroy()
    dd.destroy()
    assert m.neumann is None


@two_ranks
def test_the_default_applies_on_more_than_one_rank_and_can_be_turned_off():
    m = tire(*TIRE)
    J = m.create_mat()
    dd = solvers.substructured_ldlt(m, J, "t_sub_")
    assert dd is not None and m.neumann is dd.neumann
    dd.destroy()
    opts = PETSc.Options()
    opts["t_sub_substructure"] = "false"
    try:
        assert solvers.substructured_ldlt(m, J, "t_sub_") is None
    finally:
        del opts["t_sub_substructure"]
    limit = substructuring.INTERFACE_MAX
    substructuring.INTERFACE_MAX = 10
    try:                                                   # an interface too long for it
        assert solvers.substructured_ldlt(m, J, "t_sub_") is None
    finally:
        substructuring.INTERFACE_MAX = limit


def test_one_rank_never_substructures():
    """A model on one rank (each rank's own, on COMM_SELF, under mpirun)."""
    m = build_model(load_scene(example("tire_large.toml"), TIRE), PETSc.COMM_SELF)
    assert solvers.substructured_ldlt(m, m.create_mat(), "t_one_") is None


def _run(name, over, *options):
    opts = PETSc.Options()
    for k in options:
        opts[k] = "false"
    try:
        sc = load_scene(example(name), over)
        m = build_model(sc, COMM)
        integ = make_integrator(m, sc.data["integrator"])
        seen = []
        integ.run(lambda t, q, v: seen.append(q.getArray().copy()))
        return integ, np.concatenate(COMM.tompi4py().allgather(seen[-1])), m
    finally:
        for k in options:
            del opts[k]


@two_ranks
@pytest.mark.parametrize("name, over", [
    ("tire_large.toml", TIRE),                                             # static, pressure
    ("cantilever_damped.toml", ["bodies.beam.elements=300", 'integrator={method="ts_alpha", '
                                't_end=3e-5, dt=1e-5, rho_infinity=0.9}']),   # damping, M
])
def test_newton_solves_are_substructured_with_the_answer_of_the_distributed_ldlt(name, over):
    integ, q, m = _run(name, over)
    assert integ.parameters["substructuring"]["ranks"] == SIZE
    assert integ.factorization == "cholesky+gmres"
    assert "factorization_switch" not in integ.parameters
    assert m.neumann is None                              # released at the end of the run
    ref, q_ref, _ = _run(name, over, "ancf_substructure")
    assert "substructuring" not in ref.parameters
    assert np.abs(q - q_ref).max() <= 1e-10 * np.abs(q_ref).max()


@two_ranks
def test_a_failed_rank_factorization_switches_to_lu(monkeypatch):
    """A rank's LDLᵀ held to 1 MB (ICNTL(23)): the PC fails, the solve is redone by LU and LU
    kept, recorded as the switch; the answer is LU's."""
    over = TIRE
    _, q_ref, _ = _run("tire_large.toml", over, "ancf_substructure")
    original = solvers.factor_without_pivoting

    def starved(pc):
        original(pc)
        if pc.getOptionsPrefix().endswith("dd_"):
            pc.getFactorMatrix().setMumpsIcntl(23, 1)

    monkeypatch.setattr(solvers, "factor_without_pivoting", starved)
    integ, q, _ = _run("tire_large.toml", over)
    switch = integ.parameters["factorization_switch"]
    assert switch["to"] == "lu" and switch["linear_solve"] == 1
    assert np.abs(q - q_ref).max() <= 1e-10 * np.abs(q_ref).max()
