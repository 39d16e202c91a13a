"""Eqs. 17–19 for a small number m of constraint equations, with the m × m algebra replicated.

The paper's examples have few constraint equations (a revolute joint: 2; a rigid body's
orthonormality: 3 or 6) on many ANCF coordinates. Then the sparse saddle-point systems of
the TLISMNI inner loop reduce to m × m dense problems that every rank solves identically
(same data gathered in rank order, same LAPACK calls, hence the same decisions):

* eq. 18: C_qd Δq_d = −C (the independent coordinates fixed), with the LU of the m × m
  dependent block C_qd, kept while C_q and the partition are unchanged; its 1-norm
  condition estimate comes from the same factorization;
* eq. 19: C_qd q̇_d = −C_t − C_qi q̇_i (the same factor);
* eq. 17 by the Schur complement on the constant mass matrix M (factored once):
  Y = M⁻¹C_qᵀ (m solves with the stored factor), S = C_q Y, S λ = C_q M⁻¹Q − Q_c,
  q̈ = M⁻¹Q − Y λ. Y and the LU of S are kept while C_q does not change (e.g. a pin on an
  ANCF node: C_q is constant), so such a step costs one solve with M.

Only n × m dense blocks (distributed by rows) and m × m matrices are formed. This is one
of the two algebras behind the TLISMNI core (:mod:`.tlismni_core`); the other,
:mod:`.augmented_algebra`, solves the sparse augmented systems for any m.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
from mpi4py import MPI
from petsc4py import PETSc

from .collectives import Collectives

_getrf, _getrs, _gecon = (scipy.linalg.lapack.dgetrf, scipy.linalg.lapack.dgetrs,
                          scipy.linalg.lapack.dgecon)

__all__ = ["ReplicatedAlgebra", "SingularBlock"]


class SingularBlock(RuntimeError):
    """An m × m block (C_qd or the Schur complement), or the mass matrix, is singular."""


class ReplicatedAlgebra:
    """The m × m blocks of eqs. 17–19 for ``cs`` (a ConstraintSet) and the mass solver
    ``mass`` (a :class:`~.solvers.DirectSolver` on M, built on first use by ``mass()``)."""

    name = "replicated"

    def __init__(self, cs, mass):
        self.cs, self._mass = cs, mass
        self.comm = cs.comm.tompi4py()
        self._coll = Collectives(self.comm)
        self.m, self.n = cs.m, cs.n
        self.lo, self.hi = cs.rstart, cs.rend
        self.n_owned = self.hi - self.lo
        self._schur_key = self._dep_key = None
        self._tri, self._tri_at = None, None
        self._partition_id = 0
        self.mass_solves = 0
        self.factorizations = 0
        self._z = self._b = None

    def _kept(self, key, cached_key) -> bool:
        """True on every rank if every rank has ``key`` cached: a cache hit decided by all
        ranks together, so that the collectives behind a miss stay matched even if a rank's
        C_q version drifted."""
        return self._coll.all(key == cached_key)

    # ------------------------------------------------------------------ gathers
    def gather_rows(self, a: np.ndarray) -> np.ndarray:
        """Owned constraint rows (C, C_t, Q_c) on every rank, global row order."""
        if self.comm.size == 1:
            return a
        return np.concatenate(self.comm.allgather(np.ascontiguousarray(a)))

    def _triples(self):
        """All (row, free column, value) of C_q on every rank (rank order), gathered once per
        change of C_q (``cs.cq_version``)."""
        if self._kept(self.cs.cq_version, self._tri_at):
            return self._tri
        i, j, v = self.cs.cq_triples()
        if self.comm.size > 1:
            parts = self.comm.allgather((i, j, v))
            i, j, v = (np.concatenate([p[k] for p in parts]) for k in range(3))
        self._tri, self._tri_at = (i, j, v), self.cs.cq_version
        return self._tri

    def _sum(self, a):
        return a if self.comm.size == 1 else self.comm.allreduce(a, op=MPI.SUM)

    # ------------------------------------------------------------------ dependent block
    def set_partition(self, dep_mask: np.ndarray):
        self._partition_id += 1
        self._dep_key = None
        self.dep_col = np.full(self.n, -1, dtype=np.int64)
        dep = np.flatnonzero(dep_mask)
        self.dep_col[dep] = np.arange(dep.size)
        own = dep[(dep >= self.lo) & (dep < self.hi)]
        self.own_dep_local = own - self.lo          # owned dependent entries (local index)
        self.own_dep_pos = self.dep_col[own]        # their position in q_d

    def _factor_dependent(self):
        """(LU of C_qd, 1-norm condition estimate) from the current C_q values (every rank);
        (None, inf) if C_qd is singular. Kept while C_q and the partition are unchanged."""
        key = (self._partition_id, self.cs.cq_version)
        if self._kept(key, self._dep_key):
            return self._dep_lu, self._dep_cond
        i, j, v = self._triples()
        c = self.dep_col[j]
        keep = c >= 0
        B = np.zeros((self.m, self.m))
        np.add.at(B, (i[keep], c[keep]), v[keep])
        lu, piv, info = _getrf(B)
        self.factorizations += 1
        if info != 0 or not np.all(np.isfinite(lu)):
            out = (None, np.inf)
        else:
            rcond, info = _gecon(lu, np.abs(B).sum(axis=0).max(), norm="1")
            out = ((lu, piv), np.inf if (info != 0 or rcond <= 0.0) else 1.0 / rcond)
        self._dep_key, (self._dep_lu, self._dep_cond) = key, out
        return out

    def condition(self) -> float:
        """1-norm condition estimate of C_qd at the current C_q (every rank)."""
        return float(self._factor_dependent()[1])

    def dependent_solve(self, rhs_rows: np.ndarray) -> np.ndarray | None:
        """x (n_owned,) with C_qd x_d = rhs at the owned dependent entries, 0 elsewhere; None
        if C_qd is singular. ``rhs_rows``: the owned constraint rows. Collective."""
        lu, _ = self._factor_dependent()
        rhs = self.gather_rows(rhs_rows)
        if lu is None:
            return None
        xd, _ = _getrs(lu[0], lu[1], rhs)
        out = np.zeros(self.n_owned)
        out[self.own_dep_local] = xd[self.own_dep_pos]
        return out

    # ------------------------------------------------------------------ eq. 17 (Schur on M)
    def _schur(self):
        """Y = M⁻¹C_qᵀ (rows owned here) and LU of S = C_q Y, kept while C_q is unchanged."""
        key = self.cs.cq_version
        if self._kept(key, self._schur_key):
            return self._Y_loc, self._S_lu
        i, j, v = self._triples()
        mass = self._mass()
        if self._b is None:
            nloc = self.n_owned
            self._B = PETSc.Mat().createDense(((nloc, self.n), (None, self.m)),
                                              comm=self.cs.comm)
            self._B.setUp()
            self._Y = self._B.duplicate()
            self._b = True
        Bl = self._B.getDenseArray()
        Bl[:] = 0.0
        own = (j >= self.lo) & (j < self.hi)
        np.add.at(Bl, (j[own] - self.lo, i[own]), v[own])
        self._B.assemble()
        if not mass.factored():
            raise SingularBlock(f"factorization of the mass matrix failed ({mass.failure})")
        try:
            mass.ksp.matSolve(self._B, self._Y)
        except PETSc.Error:
            raise SingularBlock("solve with the mass matrix failed") from None
        self.mass_solves += self.m
        Y_loc = self._Y.getDenseArray(readonly=True).copy()
        S = self._sum(Bl.T @ Y_loc)
        lu, piv, info = _getrf(S)
        self.factorizations += 1
        ok = info == 0 and bool(np.all(np.isfinite(lu))) and bool(np.all(np.isfinite(Y_loc)))
        if not self._coll.all(ok):
            raise SingularBlock("Schur complement C_q M^-1 C_q^T is singular or M is singular")
        self._schur_key, self._Y_loc, self._S_lu = key, Y_loc, (lu, piv)
        return Y_loc, self._S_lu

    def accelerations(self, f: PETSc.Vec, Qc_rows: np.ndarray, out: PETSc.Vec):
        """q̈ into ``out`` and λ (owned rows) from f = R = −Q and the owned rows of Q_c.
        Raises SingularBlock. Collective."""
        Y_loc, S_lu = self._schur()
        mass = self._mass()
        if not mass.solve(f, out):                     # out = M⁻¹R = −M⁻¹Q
            raise SingularBlock(f"solve with the mass matrix failed ({mass.failure})")
        self.mass_solves += 1
        z = out.getArray()
        np.negative(z, out=z)                          # z = M⁻¹Q
        r = self.gather_rows(self.cs.cq_mult(self.cs.gather(z))) - self.gather_rows(Qc_rows)
        lam_all, _ = _getrs(S_lu[0], S_lu[1], r)
        z -= Y_loc @ lam_all
        out.stateIncrease()                            # written through a view
        cs = self.cs
        return out, lam_all[cs.mstart:cs.mend].copy()

    def project(self, v0: PETSc.Vec, r_rows: np.ndarray, out: PETSc.Vec) -> PETSc.Vec:
        """out = v0 − Y S⁻¹ r (Y = M⁻¹C_qᵀ, S = C_q Y; r = C_q v0 + C_t, owned rows): the
        M-orthogonal projection of v0 onto C_q q̇ = −C_t. Raises SingularBlock. Collective."""
        Y_loc, S_lu = self._schur()
        corr, _ = _getrs(S_lu[0], S_lu[1], self.gather_rows(r_rows))
        out.setArray(v0.getArray(readonly=True) - Y_loc @ corr)
        return out

    def destroy(self):
        if self._b is not None:
            self._B.destroy()
            self._Y.destroy()
