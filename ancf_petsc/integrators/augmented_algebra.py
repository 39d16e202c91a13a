"""Eqs. 17–19 with sparse augmented systems, for any number of constraint equations.

The second of the two algebras behind the TLISMNI core (:mod:`.tlismni_core`; the first,
:mod:`.replicated_algebra`, replicates the m × m blocks when m is small). Layout: the
augmented [q; λ] numbering of :meth:`ConstraintSet.augmented_eq
<ancf_petsc.assembly.constraint_set.ConstraintSet.augmented_eq>` (rank r owns its n_r free
coordinates followed by its m_r constraint rows).

* **Eqs. 18, 19** (dependent coordinates and velocities): the rectangular system
  [C_q; I_i] x = [rhs; 0] embedded in the square saddle-point form

      [ P_i      P_d C_qᵀ ] [x]   [ 0  ]          P_i, P_d: 0/1 diagonals selecting the
      [ C_q      0        ] [μ] = [rhs ]          independent / dependent coordinates.

  Its rows for independent coordinates read x_i = 0, those for dependent ones C_qdᵀ μ = 0,
  so μ = 0 and C_qd x_d = rhs: exactly eqs. 18/19, nonsingular iff C_qd is (its singular
  values are 1 and those of C_qd). Zero pivots on the P_i block make this a system for
  MUMPS (pivoting), whatever its size.
* **Eq. 17**: [[M, C_qᵀ], [C_q, 0]] [q̈; λ] = [Q; Q_c], one monolithic AIJ matrix (COO
  pattern: mass pattern + C_q + C_qᵀ, built once), refactored only when C_q changed. It needs
  no M⁻¹C_qᵀ (m solves) and stays sparse for any m; it also solves systems with a singular M
  that C_q makes regular (a flat rigid body).

No dense n × n or n × m matrix is formed.
"""

from __future__ import annotations

import numpy as np
from petsc4py import PETSc

from .collectives import Collectives
from .partitioning import condition_1norm
from .replicated_algebra import SingularBlock
from .solvers import DirectSolver

INT = PETSc.IntType

__all__ = ["AugmentedAlgebra"]


class AugmentedAlgebra:
    """The sparse augmented systems of eqs. 17–19 for ``cs`` and ``model`` (options prefix
    ``<prefix>pos_`` for eqs. 18/19, ``<prefix>acc_`` for eq. 17)."""

    name = "augmented"

    def __init__(self, cs, model, prefix: str):
        self.cs, self.model = cs, model
        comm = cs.comm
        self._coll = Collectives(comm)
        N = cs.n + cs.m
        nloc = cs.n_owned + cs.m_owned
        self.n_owned = cs.n_owned
        mi, mj = model.dofmap.coo_pattern()
        mi, mj = cs.augmented_eq(mi), cs.augmented_eq(mj)
        d = cs.augmented_eq(np.arange(cs.rstart, cs.rend))
        ci, cj = cs.augmented_row(cs.coo_i), cs.augmented_eq(cs.coo_j)
        self._n_mass, self._n_diag, self._n_cq = mi.size, d.size, ci.size

        def mat(ii, jj):
            A = PETSc.Mat().create(comm=comm)
            A.setSizes(((nloc, N), (nloc, N)))
            A.setType(PETSc.Mat.Type.AIJ)
            A.setPreallocationCOO(np.concatenate(ii).astype(INT), np.concatenate(jj).astype(INT))
            return A

        # eq. 17 (a zero diagonal block keeps the λ-diagonal in the pattern); eqs. 18/19
        self.K17 = mat([mi, d, ci, cj], [mj, d, cj, ci])
        self.K18 = mat([d, ci, cj], [d, cj, ci])
        self._k17_vals = np.zeros(mi.size + d.size + 2 * ci.size)
        self._k17_vals[:mi.size] = model.mass.values
        self._k18_vals = np.zeros(d.size + 2 * ci.size)
        # MUMPS (pivoting) at any size: eqs. 18/19 have zero pivots on the P_i block, and
        # eq. 17 is solved here when M may be singular (a flat rigid body)
        self.solver18 = DirectSolver(self.K18, prefix + "pos_", N, solver="mumps")
        self.solver17 = DirectSolver(self.K17, prefix + "acc_", N, solver="mumps")
        self._rhs = PETSc.Vec().createMPI((nloc, N), comm=comm)
        self._sol = self._rhs.duplicate()
        self._k17_at = self._k18_at = None
        self._partition_id = 0

    @property
    def factorizations(self) -> int:
        return self.solver17.factorizations + self.solver18.factorizations

    # ------------------------------------------------------------------ partition
    def set_partition(self, dep_mask: np.ndarray):
        cs = self.cs
        self._partition_id += 1
        self._indep_owned = (~dep_mask[cs.rstart:cs.rend]).astype(np.float64)
        j = cs.coo_j
        self._cqT_mask = np.where(j >= 0, dep_mask[np.maximum(j, 0)], False).astype(np.float64)
        self._dep_mask = dep_mask

    def _kept(self, key, cached_key) -> bool:
        """A cache hit decided by all ranks together (see ReplicatedAlgebra._kept)."""
        return self._coll.all(key == cached_key)

    def _assemble_k18(self):
        key = (self._partition_id, self.cs.cq_version)
        if self._kept(key, self._k18_at):
            return
        v = self._k18_vals
        nd, nc = self._n_diag, self._n_cq
        cq = self.cs.cq_values
        v[:nd] = self._indep_owned
        v[nd:nd + nc] = cq
        v[nd + nc:] = cq * self._cqT_mask
        self.K18.setValuesCOO(v)                       # assembles
        self._k18_at = key

    def _assemble_k17(self):
        if self._kept(self.cs.cq_version, self._k17_at):
            return
        v = self._k17_vals
        o = self._n_mass + self._n_diag
        nc = self._n_cq
        cq = self.cs.cq_values
        v[o:o + nc] = cq
        v[o + nc:] = cq
        self.K17.setValuesCOO(v)                       # assembles
        self._k17_at = self.cs.cq_version

    def _solve(self, solver, top, bottom):
        self._rhs.setArray(np.concatenate([top, bottom]))
        if not solver.solve(self._rhs, self._sol):
            return None
        a = self._sol.getArray(readonly=True)
        return a[:self.n_owned].copy(), a[self.n_owned:].copy()

    # ------------------------------------------------------------------ eqs. 18, 19
    def condition(self) -> float:
        """1-norm condition estimate of C_qd (dense on rank 0, from the gathered block)."""
        cs = self.cs
        i, j, v = cs.cq_triples()
        keep = self._dep_mask[j] if j.size else np.zeros(0, bool)
        comm = cs.comm.tompi4py()
        parts = comm.gather((i[keep], j[keep], v[keep]), root=0)
        cond = None
        if comm.rank == 0:
            dep = np.flatnonzero(self._dep_mask)
            col = np.full(cs.n, -1, dtype=np.int64)
            col[dep] = np.arange(dep.size)
            B = np.zeros((cs.m, cs.m))
            for a, b, c in parts:
                np.add.at(B, (a, col[b]), c)
            cond = condition_1norm(B)
        return float(comm.bcast(cond, root=0))

    def dependent_solve(self, rhs_rows: np.ndarray) -> np.ndarray | None:
        """x (n_owned,) with C_qd x_d = rhs (owned rows), x_i = 0; None if it failed."""
        self._assemble_k18()
        sol = self._solve(self.solver18, np.zeros(self.n_owned), rhs_rows)
        return None if sol is None else sol[0]

    # ------------------------------------------------------------------ eq. 17
    def accelerations(self, f: PETSc.Vec, Qc_rows: np.ndarray, out: PETSc.Vec):
        """q̈ into ``out`` and λ (owned rows) from f = R = −Q and Q_c. Raises SingularBlock."""
        self._assemble_k17()
        sol = self._solve(self.solver17, -f.getArray(readonly=True), Qc_rows)
        if sol is None:
            raise SingularBlock(f"augmented system of eq. 17: {self.solver17.failure}")
        out.setArray(sol[0])
        return out, sol[1]

    def project(self, v0: PETSc.Vec, r_rows: np.ndarray, out: PETSc.Vec) -> PETSc.Vec:
        """out = the M-orthogonal projection of v0 onto C_q q̇ = −C_t (r = C_q v0 + C_t):
        [[M, C_qᵀ], [C_q, 0]] [q̇; μ] = [M v0; C_q v0 − r]. Raises SingularBlock."""
        self._assemble_k17()
        Mv = v0.duplicate()
        self.model.mass.mat.mult(v0, Mv)
        cs = self.cs
        sol = self._solve(self.solver17, Mv.getArray(readonly=True),
                          cs.cq_mult(cs.gather(v0)) - r_rows)
        Mv.destroy()
        if sol is None:
            raise SingularBlock(f"velocity projection (eq. 17's matrix): {self.solver17.failure}")
        out.setArray(sol[0])
        return out

    def destroy(self):
        for o in (self.solver17, self.solver18, self.K17, self.K18, self._rhs, self._sol):
            o.destroy()
