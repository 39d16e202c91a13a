"""The rank's own elements' matrix over its local form: the "Neumann" matrix of a
non-overlapping domain decomposition.

Rank r's elements alone, assembled over the rank's local form (owned coordinates, then
ghosts, :class:`~.dofmap.DofMap`), give A_r; the assembled matrix is A = Σ_r P_r A_r P_rᵀ.
Its rows of coordinates no other rank touches are those of A; its rows on the interface
hold this rank's share only. A_r's values are the AIJ value arrays of a matrix on the
model's pattern (:mod:`.pattern`) *before* the ghost-node rows are sent to their owners:
``ad``/``ao`` (owned rows, diagonal and off-diagonal parts) and ``rem`` (ghost-node rows).
:meth:`NeumannMatrix.capture` gathers them into A_r's CSR in one pass (numba), during the
Jacobian assembly (``Model.jacobian``); entries of owned rows whose column is not in the
local form come from other ranks' elements and are not part of A_r.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from petsc4py import PETSc

from .. import jit  # noqa: F401  (package cache key: before any @njit)

INT = PETSc.IntType

__all__ = ["NeumannMatrix"]


@njit(cache=True)
def gather_parts(ad, ao, rem, take, out):
    """out[k] = the entry take[k] of the concatenation [ad, ao, rem]."""
    nd, no = ad.size, ao.size
    for k in range(take.size):
        i = take[k]
        if i < nd:
            out[k] = ad[i]
        elif i < nd + no:
            out[k] = ao[i - nd]
        else:
            out[k] = rem[i - nd - no]


@njit(cache=True)
def neumann_csr(di, dj, oi, o_lf, ri, r_lf, ghost_rows, nd, no, take, indices, indptr):
    """The CSR of A_r (columns ascending in every row) and where each entry's value is in
    [ad, ao, rem] (``take``): owned row i is its diagonal-part row (local columns
    ascending) followed by the off-diagonal entries whose column is a ghost (``o_lf`` ≥ 0,
    ascending with the global column); ghost-node row g (``ghost_rows[g]``, ascending) is
    its ``rem`` row, sorted by local-form column. Returns the number of entries."""
    k = 0
    n_own = di.size - 1
    for i in range(n_own):
        for p in range(di[i], di[i + 1]):
            take[k] = p
            indices[k] = dj[p]
            k += 1
        for p in range(oi[i], oi[i + 1]):
            if o_lf[p] >= 0:
                take[k] = nd + p
                indices[k] = o_lf[p]
                k += 1
        indptr[i + 1] = k
    row = n_own
    for g in range(ri.size - 1):
        while row < ghost_rows[g]:            # (no gaps: every ghost row is a local row)
            indptr[row + 1] = k
            row += 1
        lo, hi = ri[g], ri[g + 1]
        order = np.argsort(r_lf[lo:hi])
        for q in range(hi - lo):
            p = lo + order[q]
            if r_lf[p] >= 0:
                take[k] = nd + no + p
                indices[k] = r_lf[p]
                k += 1
        indptr[row + 1] = k
        row += 1
    while row < indptr.size - 1:
        indptr[row + 1] = k
        row += 1
    return k


class NeumannMatrix:
    """A_r of this rank as a sequential AIJ matrix (:attr:`mat`, COMM_SELF) over the local
    form of ``dofmap``, its value array filled by :meth:`capture`.

    ``target``: the only matrix whose assembly is captured (its handle), so that a Jacobian
    assembled into another matrix does not overwrite A_r."""

    def __init__(self, dofmap, target: PETSc.Mat):
        pat = dofmap.pattern
        n_own = dofmap.n_owned
        ghosts = np.asarray(dofmap.ghosts, dtype=np.int64)
        self.n_local = n_own + ghosts.size
        rstart, rend = pat.rstart, pat.rend

        def local_form(eq):
            """Local-form index of global equations ``eq`` (−1: not in the local form)."""
            eq = np.asarray(eq, dtype=np.int64)
            out = np.full(eq.shape, -1, dtype=np.int64)
            own = (eq >= rstart) & (eq < rend)
            out[own] = eq[own] - rstart
            if ghosts.size:
                g = np.minimum(np.searchsorted(ghosts, eq[~own]), ghosts.size - 1)
                hit = ghosts[g] == eq[~own]
                out[np.flatnonzero(~own)[hit]] = n_own + g[hit]
            return out

        o_lf = local_form(pat.oj)
        r_lf = local_form(pat.rj)
        ghost_rows = local_form(pat.rrows)
        if np.any(ghost_rows < 0) or np.any(np.diff(ghost_rows) <= 0):
            raise RuntimeError("Neumann matrix: the ghost-node rows are not the local form's")
        n_max = pat.dj.size + pat.oj.size + pat.rj.size
        take = np.empty(n_max, dtype=np.int32 if n_max < 2**31 else np.int64)
        indices = np.empty(n_max, dtype=INT)
        self.indptr = np.zeros(self.n_local + 1, dtype=INT)
        n = neumann_csr(pat.di, pat.dj, pat.oi, o_lf, pat.ri, r_lf, ghost_rows, pat.dj.size,
                        pat.oj.size, take, indices, self.indptr)
        if np.any(np.diff(self.indptr) == 0):
            raise RuntimeError("Neumann matrix: a local-form row has no entry")
        self.take, self.indices = take[:n], indices[:n]     # (views: no copies)
        self.values = np.zeros(n)
        self.mat = PETSc.Mat().createAIJWithArrays(
            (self.n_local, self.n_local), (self.indptr, self.indices, self.values),
            comm=PETSc.COMM_SELF)
        self.target = target.handle
        self._mass = None
        self.captures = 0

    def capture(self, v, shift_a: float = 0.0, mass=None):
        """A_r ← the rank's element contributions in the value arrays ``v``
        (:class:`~.pattern.AIJValues`, before ``pattern.end``) + shift_a · M_r, M_r the
        rank's own elements' mass matrix (``mass``: a :class:`~.mass.MassMatrix`)."""
        gather_parts(v.ad, v.ao, v.rem, self.take, self.values)
        if shift_a != 0.0:
            if self._mass is None:
                m = mass.local_values()
                self._mass = np.empty_like(self.values)
                gather_parts(m.ad, m.ao, m.rem, self.take, self._mass)
            self.values += shift_a * self._mass
        self.mat.stateIncrease()
        self.captures += 1

    def destroy(self):
        self.mat.destroy()
