#!/usr/bin/env python
"""A direct solve by substructuring (non-overlapping Schur complement) against MUMPS on the
whole matrix, on the tangent of the pressurized tire (examples/tire_large.toml), under
``mpirun -n N`` (N ≥ 2): what one rank factoring only its own elements would gain
(docs/notes.md, *the 2-rank solve*; built since as the Newton solves' substructured LDLᵀ,
``ancf_petsc/integrators/substructuring.py``).

Rank r assembles the matrix A_r of its own elements alone over its local free coordinates
(owned and ghost; not summed with the other ranks: a "Neumann" matrix) from the model's COO
element values. Its interface Γ_r = the coordinates of nodes that elements of another rank
touch too; everything else is interior to r, so A_r's interior rows are those of the
assembled A. MUMPS on the rank alone factors A_r with Γ_r as its Schur variables (PETSc's
``MatFactorSetSchurIS``, called through ctypes: petsc4py lacks it), which yields
S_r = A_ΓΓ,r − A_ΓI,r A_II,r⁻¹ A_IΓ,r; the interface system S = Σ_r S_r is summed densely
(Allreduce) and factored by LAPACK on every rank. A solve is one interior solve
(ICNTL(26) = 0: MUMPS solves with A_II alone), the interface solve, and a second interior
solve. Reported per rank (JSON lines, rank 0): the local and interface sizes, the COO assembly,
the factorization with the Schur complement (first, and a numeric refactorization; MUMPS's
flops), the interface sum and LU, the
solve, and the relative residual against the assembled matrix; then MUMPS on the assembled
matrix over all ranks (AMF, what the package uses) for comparison.

    mpirun -n 2 python scripts/bench_schur_dd.py [--divisions 200 50] [--partition graph] [--ldlt]

``--ldlt``: MUMPS's LDLᵀ without pivoting (SYM = 1, what ``solvers.NearlySymmetric`` uses) of
the upper triangles, for the ranks' matrices and the reference alike, instead of LU; MUMPS then
returns the lower triangle of S_r, which is mirrored.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
VP = ctypes.c_void_p


def interface_nodes(conns, el_ranks, n_nodes) -> np.ndarray:
    """Nodes touched by elements of more than one rank (whole-mesh arrays)."""
    lo = np.full(n_nodes, np.iinfo(np.int64).max)
    hi = np.full(n_nodes, -1)
    for conn, ranks in zip(conns, el_ranks):
        r = np.repeat(ranks, conn.shape[1])
        np.minimum.at(lo, conn.ravel(), r)
        np.maximum.at(hi, conn.ravel(), r)
    return (hi >= 0) & (lo != hi)


def factor_type(pc, ldlt: bool):
    """MUMPS LU on ``pc`` (its operators set), or with ``ldlt`` its LDLᵀ without pivoting
    (SYM = 1)."""
    if ldlt:
        from ancf_petsc.integrators.solvers import factor_without_pivoting
        pc.setType("cholesky")
        pc.setFactorSolverType("mumps")
        factor_without_pivoting(pc)
    else:
        pc.setType("lu")
        pc.setFactorSolverType("mumps")
        pc.setFactorSetUpSolverType()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--divisions", type=int, nargs=2, default=[200, 50])
    ap.add_argument("--partition", choices=("blocks", "graph"), default="blocks")
    ap.add_argument("--ldlt", action="store_true",
                    help="LDLᵀ without pivoting (SYM = 1) instead of LU, both solvers")
    args, petsc_args = ap.parse_known_args()
    import petsc4py
    petsc4py.init([sys.argv[0]] + petsc_args)
    from mpi4py import MPI
    from petsc4py import PETSc
    import scipy.linalg as sl

    from ancf_petsc.integrators.substructuring import libpetsc
    from ancf_petsc.scene import load_scene
    from ancf_petsc.scene.builder import build_model

    comm = PETSc.COMM_WORLD
    mpi = comm.tompi4py()
    if comm.getSize() < 2:
        print("bench_schur_dd.py: run it under mpirun -n 2 (or more)", file=sys.stderr)
        return 2
    lib = libpetsc()
    a, b = args.divisions
    m = build_model(load_scene(ROOT / "examples" / "tire_large.toml",
                               [f"bodies.tire.divisions=[{a},{b}]",
                                f"parallel.partition={args.partition}"]), comm)
    dm = m.dofmap
    x, _ = m.initial_state()
    J = m.create_mat()
    m.jacobian(1.0, x, None, 0.0, 0.0, J)
    vals = m.jacobian_values(1.0, x, None, 0.0, 0.0)
    out = {"ranks": comm.getSize(), "plates": a * b, "partition": args.partition}

    def clock():
        mpi.Barrier()
        return time.perf_counter()

    # ---- the rank's Neumann matrix over its local form (owned, then ghost coordinates)
    lf = dm.lf_of_ldof
    n_loc = dm.n_owned + dm.ghosts.size
    rows, cols = [], []
    for blk in dm.blocks.values():
        idx = lf[blk.ldofs]
        rows.append(np.repeat(idx[:, :, None], blk.n_dof, axis=2).ravel())
        cols.append(np.repeat(idx[:, None, :], blk.n_dof, axis=1).ravel())
    t = clock()
    A = PETSc.Mat().create(PETSc.COMM_SELF)
    A.setSizes(n_loc)
    A.setType("seqaij")
    A.setPreallocationCOO(np.concatenate(rows).astype(PETSc.IntType),
                          np.concatenate(cols).astype(PETSc.IntType))
    A.setValuesCOO(vals)
    A.assemble()
    out["assembly_s"] = clock() - t
    # ---- interface coordinates: local-form indices and global equations
    part = dm.partition
    flex = [bd for bd in m.bodies if not bd.rigid]
    el_ranks = [np.zeros(bd.n_elements, np.int64) for bd in flex]   # every element's rank
    for k, got in enumerate(dm.comm.tompi4py().allgather(part.elements)):
        for r, els in zip(el_ranks, got):
            r[els] = k
    iface = interface_nodes([bd.conn + bd.node_offset for bd in flex], el_ranks, dm.n_nodes)
    node_of_ldof = np.repeat(dm.local_nodes, dm.dofs_per_node)
    on = iface[node_of_ldof] & (lf >= 0)
    order = np.argsort(lf[on])
    gamma = lf[on][order].astype(PETSc.IntType)
    geq = dm.eq_loc[on][order]
    interior = np.ones(n_loc, bool)
    interior[gamma] = False
    # ---- factor A_r with the Schur complement on Γ_r
    ksp = PETSc.KSP().create(PETSc.COMM_SELF)
    ksp.setOperators(A)
    ksp.setType("preonly")
    pc = ksp.getPC()
    factor_type(pc, args.ldlt)
    F = pc.getFactorMatrix()
    F.setMumpsIcntl(7, 2)
    schur_is = PETSc.IS().createGeneral(gamma, comm=PETSc.COMM_SELF)
    if lib.MatFactorSetSchurIS(VP(F.handle), VP(schur_is.handle)) != 0:
        raise RuntimeError("MatFactorSetSchurIS failed")
    k = gamma.size

    def factor_with_schur() -> np.ndarray:
        """Factor A_r (analysis the first time, numeric after) and copy out S_r."""
        ksp.setUp()
        S_h, status = VP(), ctypes.c_int()
        lib.MatFactorGetSchurComplement(VP(F.handle), ctypes.byref(S_h), ctypes.byref(status))
        ptr = ctypes.POINTER(ctypes.c_double)()
        lib.MatDenseGetArrayRead(S_h, ctypes.byref(ptr))
        S_r = np.ctypeslib.as_array(ptr, shape=(k * k,)).reshape(k, k, order="F").copy()
        lib.MatDenseRestoreArrayRead(S_h, ctypes.byref(ptr))
        lib.MatFactorRestoreSchurComplement(VP(F.handle), ctypes.byref(S_h), status)
        if args.ldlt:                             # the lower triangle holds S_r
            S_r = np.tril(S_r) + np.tril(S_r, -1).T
        return S_r

    t = clock()
    S_r = factor_with_schur()
    out["factor_schur_s"] = clock() - t
    A.setValuesCOO(vals)                          # the same values, a new state
    A.assemble()
    t = clock()
    S_r = factor_with_schur()                     # numeric refactorization only
    out["refactor_schur_s"] = clock() - t
    out["factor_gflops"] = mpi.allgather(float(F.getMumpsRinfog(3)) / 1e9)
    # ---- the interface system S = Σ_r S_r (dense, on every rank)
    t = clock()
    gamma_eq = np.unique(np.concatenate(mpi.allgather(geq)))
    pos = np.searchsorted(gamma_eq, geq)
    S = np.zeros((gamma_eq.size, gamma_eq.size))
    S[np.ix_(pos, pos)] += S_r
    mpi.Allreduce(MPI.IN_PLACE, S)
    lu = sl.lu_factor(S, overwrite_a=True, check_finite=False)
    out["interface_s"] = clock() - t
    out["local"] = mpi.allgather(int(n_loc))
    out["interface_local"] = mpi.allgather(int(k))
    out["interface"] = int(gamma_eq.size)
    # ---- a solve, b = 1
    rhs = J.createVecLeft()
    rhs.set(1.0)
    F.setMumpsIcntl(26, 0)                        # interior solves: MUMPS uses A_II alone
    b_loc = np.zeros(n_loc)
    b_loc[:dm.n_owned] = rhs.getArray(readonly=True)
    w = PETSc.Vec().createSeq(n_loc, comm=PETSc.COMM_SELF)
    y, Aw = w.duplicate(), A.createVecLeft()
    t = clock()
    w.setArray(np.where(interior, b_loc, 0.0))
    F.solve(w, y)                                 # y = A_II⁻¹ b_I
    w.setArray(np.where(interior, y.getArray(readonly=True), 0.0))
    A.mult(w, Aw)
    g = np.zeros(gamma_eq.size)
    owned = gamma < dm.n_owned
    g[pos[owned]] += b_loc[gamma[owned]]          # b_Γ, each entry once (its owner)
    g[pos] -= Aw.getArray(readonly=True)[gamma]   # − Σ_r A_ΓI,r y_r
    mpi.Allreduce(MPI.IN_PLACE, g)
    u_gamma = sl.lu_solve(lu, g, check_finite=False)
    z = np.zeros(n_loc)
    z[gamma] = u_gamma[pos]
    w.setArray(z)
    A.mult(w, Aw)
    w.setArray(np.where(interior, b_loc - Aw.getArray(readonly=True), 0.0))
    F.solve(w, y)                                 # u_I = A_II⁻¹ (b_I − A_IΓ u_Γ)
    u = y.getArray().copy()
    u[gamma] = u_gamma[pos]
    out["solve_s"] = clock() - t
    sol, res = rhs.duplicate(), rhs.duplicate()
    sol.setArray(u[:dm.n_owned])
    J.mult(sol, res)
    res.axpy(-1.0, rhs)
    out["residual"] = res.norm() / rhs.norm()
    # ---- MUMPS on the assembled matrix, all ranks (the package's direct solve)
    ref = PETSc.KSP().create(comm)
    ref.setOperators(J)
    ref.setType("preonly")
    rpc = ref.getPC()
    factor_type(rpc, args.ldlt)
    rpc.getFactorMatrix().setMumpsIcntl(7, 2)
    t = clock()
    ref.setUp()
    out["mumps_factor_s"] = clock() - t
    m.jacobian(1.0, x, None, 0.0, 0.0, J)
    t = clock()
    ref.setUp()                                   # a numeric refactorization
    out["mumps_refactor_s"] = clock() - t
    out["mumps_gflops"] = float(rpc.getFactorMatrix().getMumpsRinfog(3)) / 1e9
    t = clock()
    ref.solve(rhs, sol)
    out["mumps_solve_s"] = clock() - t
    if comm.getRank() == 0:
        print(json.dumps(out), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
