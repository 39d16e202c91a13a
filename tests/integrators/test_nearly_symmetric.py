"""solvers.NearlySymmetric: GMRES on MUMPS's LDLᵀ of the upper triangle solves a nearly
symmetric system in a few iterations, and a far-from-symmetric one is redone by LU (the same
answer as LU, LU kept afterwards). Serial and under ``mpirun -n 2``."""

import numpy as np
import pytest
from petsc4py import PETSc

from ancf_petsc.integrators import solvers

N = 60


def system(skew: float, seed: int = 0):
    """A = S + skew·K, S symmetric positive definite (a 1D Laplacian plus a random symmetric
    part), K skew; the same entries on every rank (rows distributed)."""
    rng = np.random.default_rng(seed)
    R = rng.normal(size=(N, N))
    S = 0.1 * (R + R.T) + np.diag(np.full(N, 6.0)) - np.eye(N, k=1) - np.eye(N, k=-1)
    K = np.triu(rng.normal(size=(N, N)), 1)
    A = S + skew * (K - K.T)
    comm = PETSc.COMM_WORLD
    M = PETSc.Mat().createAIJ((N, N), comm=comm)
    M.setUp()
    lo, hi = M.getOwnershipRange()
    for i in range(lo, hi):
        M.setValues(i, np.arange(N, dtype=PETSc.IntType), A[i])
    M.assemble()
    b = M.createVecLeft()
    b.setValues(np.arange(lo, hi, dtype=PETSc.IntType), rng.normal(size=N)[lo:hi])
    b.assemble()
    return A, M, b


def solve(M, b, nearly=True):
    ksp = PETSc.KSP().create(comm=M.getComm())
    ksp.setOperators(M)
    if nearly:
        ns = solvers.NearlySymmetric(ksp)
    else:
        ns = None
        solvers.configure_direct(ksp, N, "mumps")
    x = b.duplicate()
    ksp.solve(b, x)
    return ksp, ns, x


def full(v):
    return np.concatenate(PETSc.COMM_WORLD.tompi4py().allgather(v.getArray()))


def test_nearly_symmetric_system_converges_in_a_few_iterations():
    A, M, b = system(1e-6)
    ksp, ns, x = solve(M, b)
    assert ksp.getConvergedReason() > 0 and ksp.getIterationNumber() <= 3
    assert ns.switched is None and ksp.getPC().getType() == "cholesky"
    assert solvers.factorization(ksp) == "cholesky+gmres"
    assert np.allclose(A @ full(x), full(b), rtol=0, atol=1e-9)


def test_far_from_symmetric_system_is_redone_by_lu_and_lu_kept(capsys):
    A, M, b = system(3.0)
    ksp, ns, x = solve(M, b)
    _, _, x_lu = solve(M, b, nearly=False)
    assert ns.switched is not None and ns.switched[1] == solvers.SKEW_MAX_IT
    assert ksp.getConvergedReason() > 0 and ksp.getPC().getType() == "lu"
    assert np.allclose(full(x), full(x_lu), rtol=1e-10, atol=1e-12)
    if PETSc.COMM_WORLD.getRank() == 0:
        assert "far from symmetric" in capsys.readouterr().out
    y = x.duplicate()                       # the next solve: LU as the preconditioner
    ksp.solve(b, y)
    assert ksp.getIterationNumber() == 1 and np.allclose(full(y), full(x_lu), rtol=1e-10,
                                                         atol=1e-12)


@pytest.mark.parametrize("option", [{"pc_type": "lu"}, {"ksp_type": "preonly"}])
def test_a_named_ksp_or_pc_keeps_the_users_choice(option):
    with solvers.scoped_options("tns_", option):
        assert solvers.user_chose_linear_solver("tns_")
    assert not solvers.user_chose_linear_solver("tns_")
