"""solvers.NearlySymmetric: GMRES on MUMPS's LDLᵀ (SYM = 1, no pivoting) of the upper
triangle solves a nearly symmetric system in a few iterations, and a far-from-symmetric one,
or one whose LDLᵀ meets a zero pivot, is redone by LU (the same answer as LU, LU kept
afterwards). Serial and under ``mpirun -n 2``."""

import numpy as np
import pytest
from petsc4py import PETSc

from ancf_petsc.integrators import solvers

N = 60


def system(skew: float, seed: int = 0, S=None):
    """A = S + skew·K, S symmetric positive definite (a 1D Laplacian plus a random symmetric
    part) unless given, K skew; the same entries on every rank (rows distributed)."""
    rng = np.random.default_rng(seed)
    R = rng.normal(size=(N, N))
    if S is None:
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


def solve(M, b, nearly=True, prefix=None):
    ksp = PETSc.KSP().create(comm=M.getComm())
    if prefix:
        ksp.setOptionsPrefix(prefix)
    ksp.setOperators(M)
    if nearly:
        ns = solvers.NearlySymmetric(ksp, M)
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
    assert solvers.solver_switch(ksp) is None
    assert ksp.getConvergedReason() > 0 and ksp.getIterationNumber() <= 3
    assert ns.switched is None and ksp.getPC().getType() == "cholesky"
    assert solvers.factorization(ksp) == "cholesky+gmres"
    assert np.allclose(A @ full(x), full(b), rtol=0, atol=1e-9)


def test_far_from_symmetric_system_is_redone_by_lu_and_lu_kept(capsys):
    A, M, b = system(3.0)
    ksp, ns, x = solve(M, b)
    _, _, x_lu = solve(M, b, nearly=False)
    assert ns.switched is not None and ns.switched[1] == solvers.SKEW_MAX_IT
    assert solvers.solver_switch(ksp) == {"from": "cholesky+gmres", "to": "lu",
                                          "reason": "DIVERGED_MAX_IT",
                                          "gmres_iterations": solvers.SKEW_MAX_IT,
                                          "linear_solve": 1}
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


def mumps_sym(ksp, tmp_path) -> int:
    """MUMPS's SYM of the KSP's factor, as its detailed view prints it."""
    comm = PETSc.COMM_WORLD.tompi4py()
    path = comm.bcast(str(tmp_path / "factor.txt"))
    viewer = PETSc.Viewer().createASCII(path, comm=PETSc.COMM_WORLD)
    viewer.pushFormat(PETSc.Viewer.Format.ASCII_INFO_DETAIL)
    ksp.getPC().getFactorMatrix().view(viewer)
    viewer.destroy()
    comm.Barrier()
    line = next(ln for ln in open(path) if "SYM (matrix type)" in ln)
    return int(line.split(":")[1])


def test_the_ldlt_pivots_nothing_and_reads_the_options_under_the_prefix(tmp_path):
    A, M, b = system(1e-6)
    with solvers.scoped_options("tns_", {"mat_mumps_icntl_7": 0}):     # AMD
        ksp, ns, x = solve(M, b, prefix="tns_")
    assert mumps_sym(ksp, tmp_path) == 1
    assert ksp.getPC().getFactorMatrix().getMumpsIcntl(7) == 0
    assert np.allclose(A @ full(x), full(b), rtol=0, atol=1e-9)
    assert not M.isSymmetricKnown()[1]          # the SPD flag the factor needed is withdrawn


def test_an_indefinite_tangent_keeps_the_ldlt():
    """Diagonal entries of alternating sign (half the eigenvalues negative, every leading
    minor nonzero): the LDLᵀ without pivoting keeps its negative pivots and GMRES converges."""
    S = np.diag([(-1.0) ** i * (3.0 + 0.01 * i) for i in range(N)])
    S += 0.3 * (np.eye(N, k=1) + np.eye(N, k=-1))
    A, M, b = system(1e-6, S=S)
    ksp, ns, x = solve(M, b)
    assert ns.switched is None and ksp.getPC().getType() == "cholesky"
    assert ksp.getConvergedReason() > 0 and ksp.getIterationNumber() <= 3
    assert np.sum(np.linalg.eigvalsh(S) < 0) == N // 2
    assert np.allclose(A @ full(x), full(b), rtol=0, atol=1e-9)


def test_a_zero_pivot_of_the_ldlt_is_redone_by_lu(capsys):
    """[[0, 1], [1, 0]] blocks: every symmetric elimination order meets a zero pivot, so the
    LDLᵀ without pivoting fails (MUMPS INFOG(1) = −10) and the solve is LU's."""
    S = np.kron(np.eye(N // 2), np.array([[0.0, 1.0], [1.0, 0.0]]))
    A, M, b = system(0.0, S=S)
    ksp, ns, x = solve(M, b)
    _, _, x_lu = solve(M, b, nearly=False)
    assert ns.switched is not None and ns.switched[0] == "DIVERGED_PCSETUP_FAILED"
    if PETSc.COMM_WORLD.getRank() == 0:
        assert "INFOG(1) = -10" in capsys.readouterr().out
    assert ksp.getConvergedReason() > 0 and ksp.getPC().getType() == "lu"
    assert np.allclose(full(x), full(x_lu), rtol=1e-10, atol=1e-12)
    assert np.allclose(A @ full(x), full(b), rtol=0, atol=1e-9)
