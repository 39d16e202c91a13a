"""Distributed evaluation of a set of kinematic constraints on PETSc (paper §6.2, DESIGN §5).

A :class:`ConstraintSet` stacks the equations of a list of :class:`~ancf_petsc.constraints.
base.Constraint` objects into

    C(q, t)   the constraint-row layout (global size m; rank r owns a contiguous row range),
    C_q       m × n_free over the model's free coordinates (COO values ``cq_values``; the
              PETSc Mat ``Cq`` is assembled only when a caller asks for it),
    C_t, Q_c  the constraint-row layout,

where the columns of coordinates eliminated by the model (clamps, equation number −1) are
dropped: their values are the model's prescribed ones (``model.e_ref``) and their rates zero.

Distribution. Constraint k is evaluated by the rank owning its first node
(``DofMap.owner_of``, one Allreduce at set-up); global rows are numbered rank by rank, in list
order within a rank, so every rank owns a contiguous row range and all entries of a row are
computed where the row lives. Every rank knows the whole (small) constraint list, so the row
layout needs no further communication. The set-up takes the whole mesh's equation numbers
and reference coordinates (``DofMap.global_eq``, ``Model.e_ref``): joints belong to multibody
scenes, whose meshes are small; the large meshes' set-up never builds them. A rank needs the free coordinates of its constraints' nodes, which may be
owned by another rank (a joint between two partitions): one ``VecScatter`` from the free
coordinates into the *need* vector of exactly those entries (built once) gathers them
(serially: an index into the owned array), and its reverse (ADD) sends C_qᵀλ back.

Evaluation works on owned numpy arrays, once per state: :meth:`gather` → ``need`` values,
:meth:`c_values`, :meth:`update_cq`, :meth:`ct_values`, :meth:`qc_values`, :meth:`cq_mult`
(C_q v) and :meth:`cqT_mult_add` (f += C_qᵀλ, without assembling C_q). Constraints that are
affine with constant B and g (pins, spherical joints, sliders, rigid attachments: most
joints) are evaluated together as one matrix product, and their C_q entries are set once;
``cq_version`` changes only when some C_q entry may have changed, so solvers can keep a
factorization of a constant C_q. The local C_q acts on the need vector as a dense block
(small) or a CSR matrix.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse
from mpi4py import MPI
from petsc4py import PETSc

from ..constraints.base import AffineConstraint

INT = PETSc.IntType
DENSE_MAX = 20000
"""Local C_q blocks with at most this many entries (rows × need) are held dense."""

__all__ = ["ConstraintSet"]


def constant_affine(c) -> bool:
    """True if C = B qs − g with B and g constant (C_q constant, C_t = Q_c = 0)."""
    return (isinstance(c, AffineConstraint) and c.B is not None
            and type(c).B_of is AffineConstraint.B_of and type(c).g_of is AffineConstraint.g_of)


class ConstraintSet:
    """The constraints of a model, evaluated on PETSc across the ranks of ``model.comm``.

    Attributes
    ----------
    m : global number of constraint equations.
    mstart, mend : this rank's row range; ``m_ranges`` (size+1,) all row ranges.
    rows[k] : global rows of constraint k (list order, known on every rank).
    local : indices of the constraints evaluated on this rank.
    free_coord : (n_free,) global coordinate id of every free equation (every rank).
    need : free equations (sorted) whose values the local constraints read.
    cq_values : COO values of the local C_q (blocks of the local constraints, row-major).
    cq_version : changes whenever ``cq_values`` may have changed.
    """

    def __init__(self, model, constraints):
        self.model = model
        dm = model.dofmap
        part = dm.partition
        self.comm = model.comm
        self.rank, self.size = self.comm.getRank(), self.comm.getSize()
        self.dpn = dm.dofs_per_node
        self.n, self.n_owned = dm.n_global, dm.n_owned
        self.rstart, self.rend = dm.rstart, dm.rend
        self.n_ranges = np.asarray(part.ranges, dtype=np.int64)
        self.eq = dm.global_eq()                        # the whole mesh's (collective)
        self.e_ref = np.asarray(model.e_ref, dtype=np.float64)
        self.constraints = list(constraints)
        K = len(self.constraints)
        self.coords = [c.coordinates(self.dpn) for c in self.constraints]
        for c, co in zip(self.constraints, self.coords):
            if co.size and (co.min() < 0 or co.max() >= self.e_ref.size):
                raise ValueError(f"{c!r}: node outside the model")
        self.eqs = [self.eq[co] for co in self.coords]
        self.n_eq = np.array([c.n_eq for c in self.constraints], dtype=np.int64)
        self.owners = dm.owner_of(np.array([c.nodes[0] for c in self.constraints],
                                           dtype=np.int64))
        order = np.argsort(self.owners, kind="stable")
        start = np.zeros(K, dtype=np.int64)
        r = 0
        for k in order:
            start[k] = r
            r += self.n_eq[k]
        self.m = int(r)
        self.row_start = start
        self.rows = [start[k] + np.arange(self.n_eq[k]) for k in range(K)]
        per_rank = np.bincount(self.owners, weights=self.n_eq, minlength=self.size).astype(np.int64) \
            if K else np.zeros(self.size, dtype=np.int64)
        self.m_ranges = np.concatenate([[0], np.cumsum(per_rank)]).astype(np.int64)
        self.mstart, self.mend = int(self.m_ranges[self.rank]), int(self.m_ranges[self.rank + 1])
        self.m_owned = self.mend - self.mstart
        self.local = [int(k) for k in order if self.owners[k] == self.rank]
        # global coordinate id of every free equation (layout-independent "natural" order)
        free = np.flatnonzero(self.eq >= 0)
        self.free_coord = np.empty(self.n, dtype=np.int64)
        self.free_coord[self.eq[free]] = free
        self._build_need(model)
        self._build_cq()
        self.evaluations = 0

    # ------------------------------------------------------------------ set-up
    def _build_need(self, model):
        """The need vector, the scatter that fills it and the sub-vector layout."""
        need = [self.eqs[k] for k in self.local]
        need = np.unique(np.concatenate(need)) if need else np.zeros(0, dtype=np.int64)
        self.need = need = need[need >= 0]
        # all local sub-vectors concatenated: offsets, need position (−1: eliminated), base
        sizes = [self.coords[k].size for k in self.local]
        self._sub_off = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        eqs = np.concatenate([self.eqs[k] for k in self.local]) if self.local else \
            np.zeros(0, np.int64)
        self._sub_pos = np.where(eqs >= 0, np.searchsorted(need, np.maximum(eqs, 0)), -1)
        self._sub_free = np.flatnonzero(self._sub_pos >= 0)
        self._sub_pos_free = self._sub_pos[self._sub_free]
        self._sub_base = (np.concatenate([self.e_ref[self.coords[k]] for k in self.local])
                          if self.local else np.zeros(0))
        self._local_of = {k: i for i, k in enumerate(self.local)}
        self._need_owned = None
        if self.size == 1:                      # need entries are owned equations: index
            self._need_owned = need - self.rstart
            self._seq = self._scatter = None
        else:
            self._seq = PETSc.Vec().createSeq(need.size, comm=PETSc.COMM_SELF)
            is_from = PETSc.IS().createGeneral(need.astype(INT), comm=PETSc.COMM_SELF)
            self._template = PETSc.Vec().createMPI((self.n_owned, self.n), comm=self.comm)
            self._scatter = PETSc.Scatter().create(self._template, is_from, self._seq, None)
            is_from.destroy()

    def _build_cq(self):
        """COO pattern of C_q (local constraints only: all rows owned), the constant part,
        the local block acting on the need vector, and the grouped constant-affine rows."""
        ii, jj, blocks = [], [], []
        const_rows, const_B, const_g = [], [], []
        self._general = []
        o = 0
        for k in self.local:
            c = self.constraints[k]
            ne, ns = int(self.n_eq[k]), self.coords[k].size
            ii.append(np.repeat(self.rows[k], ns))
            jj.append(np.tile(self.eqs[k], ne))
            if constant_affine(c):
                B = np.asarray(c.B, dtype=float).reshape(ne, ns)
                blocks.append((o, B.ravel()))
                i0 = self._local_of[k]
                rows = self.rows[k] - self.mstart
                Bfull = np.zeros((ne, self._sub_off[-1]))
                Bfull[:, self._sub_off[i0]:self._sub_off[i0 + 1]] = B
                const_rows.append(rows)
                const_B.append(Bfull)
                g = np.zeros(ne) if c.g is None else np.asarray(c.g, float).ravel()
                const_g.append(g)
            else:
                self._general.append((k, o, ne * ns))
            o += ne * ns
        self.coo_i = np.concatenate(ii).astype(np.int64) if ii else np.zeros(0, np.int64)
        self.coo_j = np.concatenate(jj).astype(np.int64) if jj else np.zeros(0, np.int64)
        self.cq_values = np.zeros(self.coo_i.size)
        for o, b in blocks:
            self.cq_values[o:o + b.size] = b
        # C_q may change somewhere: then every rank advances cq_version at every update (the
        # same calls on every rank), so caches keyed on it stay collective
        self.cq_constant = not bool(self.comm.tompi4py().allreduce(bool(self._general),
                                                                   op=MPI.LOR))
        self.cq_version = 0
        # constant-affine rows: C = B_sub @ sub − g, one product for all of them
        if const_rows:
            self._const_rows = np.concatenate(const_rows)
            B = np.vstack(const_B)
            self._const_B = B if B.size <= DENSE_MAX else scipy.sparse.csr_matrix(B)
            self._const_g = np.concatenate(const_g)
        else:
            self._const_rows = None
        # the local C_q on the need vector: rows (owned) × need positions
        keep = self.coo_j >= 0
        self._cq_keep = np.flatnonzero(keep)
        self._cq_r = (self.coo_i[keep] - self.mstart).astype(np.int64)
        self._cq_c = np.searchsorted(self.need, self.coo_j[keep]).astype(np.int64) \
            if self.need.size else np.zeros(0, np.int64)
        self._dense = self.m_owned * self.need.size <= DENSE_MAX
        self._refresh_block()
        self._Cq_mat = None
        self._Cq_mat_version = -1
        self._C = np.zeros(self.m_owned)

    def _refresh_block(self):
        vals = self.cq_values[self._cq_keep]
        if self._dense:
            D = np.zeros((self.m_owned, self.need.size))
            np.add.at(D, (self._cq_r, self._cq_c), vals)
            self._block = D
        else:
            self._block = scipy.sparse.csr_matrix((vals, (self._cq_r, self._cq_c)),
                                                  shape=(self.m_owned, self.need.size))
        self._blockT = self._block.T

    # ------------------------------------------------------------------ augmented layout
    def augmented_eq(self, eq):
        """Global index in the augmented [q; λ] layout of free equations ``eq`` (−1 stays
        −1): rank r owns its n_r free coordinates followed by its m_r constraint rows."""
        eq = np.asarray(eq, dtype=np.int64)
        nr, mr = self.n_ranges, self.m_ranges
        r = np.clip(np.searchsorted(nr, eq, side="right") - 1, 0, len(nr) - 2)
        return np.where(eq >= 0, eq + mr[r], -1)

    def augmented_row(self, i):
        """Global index in the augmented layout of constraint rows ``i``."""
        i = np.asarray(i, dtype=np.int64)
        nr, mr = self.n_ranges, self.m_ranges
        r = np.clip(np.searchsorted(mr, i, side="right") - 1, 0, len(mr) - 2)
        return i + nr[r + 1]

    # ------------------------------------------------------------------ vectors
    def create_row_vec(self) -> PETSc.Vec:
        """A Vec in the constraint-row layout (m_owned, m)."""
        v = PETSc.Vec().createMPI((self.m_owned, self.m), comm=self.comm)
        v.set(0.0)
        return v

    # ------------------------------------------------------------------ array evaluation
    def gather(self, x) -> np.ndarray:
        """The need entries of a free-coordinate Vec or owned array (collective)."""
        if self._need_owned is not None:
            a = x.getArray(readonly=True) if isinstance(x, PETSc.Vec) else x
            return a[self._need_owned]
        if not isinstance(x, PETSc.Vec):
            self._template.setArray(x)
            x = self._template
        self._scatter.scatter(x, self._seq, PETSc.InsertMode.INSERT, PETSc.ScatterMode.FORWARD)
        return self._seq.getArray(readonly=True).copy()

    def _sub_all(self, need_vals, rates=False):
        """All local sub-vectors concatenated (eliminated entries: e_ref, or 0 for rates)."""
        out = np.zeros(self._sub_base.size) if rates else self._sub_base.copy()
        if self._sub_free.size:
            out[self._sub_free] = need_vals[self._sub_pos_free]
        return out

    def _sub(self, sub_all, k):
        i = self._local_of[k]
        return sub_all[self._sub_off[i]:self._sub_off[i + 1]]

    def c_values(self, t, qn) -> np.ndarray:
        """C(q, t) on the owned rows from the need values ``qn`` (an internal buffer)."""
        self.evaluations += 1
        C = self._C
        if not self.local:
            return C
        sub = self._sub_all(qn)
        if self._const_rows is not None:
            C[self._const_rows] = self._const_B @ sub - self._const_g
        for k, _, _ in self._general:
            a = int(self.row_start[k]) - self.mstart
            C[a:a + self.n_eq[k]] = self.constraints[k].C(self._sub(sub, k), t)
        return C

    def update_cq(self, t, qn) -> bool:
        """Recompute the C_q entries of the non-constant constraints; True (on every rank)
        if C_q may have changed on some rank. Call it on every rank."""
        if self.cq_constant:
            return False
        self.cq_version += 1
        if not self._general:
            return True
        sub = self._sub_all(qn)
        vals = self.cq_values
        for k, o, size in self._general:
            vals[o:o + size] = np.asarray(self.constraints[k].C_q(self._sub(sub, k), t),
                                          float).ravel()
        self._refresh_block()
        return True

    def ct_values(self, t, qn) -> np.ndarray:
        """C_t on the owned rows (zero for the constant-affine constraints)."""
        out = np.zeros(self.m_owned)
        if self._general:
            sub = self._sub_all(qn)
            for k, _, _ in self._general:
                a = int(self.row_start[k]) - self.mstart
                out[a:a + self.n_eq[k]] = self.constraints[k].C_t(self._sub(sub, k), t)
        return out

    def qc_values(self, t, qn, vn) -> np.ndarray:
        """Q_c on the owned rows from need positions and rates (zero for constant-affine)."""
        out = np.zeros(self.m_owned)
        if self._general:
            sub, subv = self._sub_all(qn), self._sub_all(vn, rates=True)
            for k, _, _ in self._general:
                a = int(self.row_start[k]) - self.mstart
                out[a:a + self.n_eq[k]] = self.constraints[k].Q_c(self._sub(sub, k),
                                                                  self._sub(subv, k), t)
        return out

    def cq_mult(self, vn) -> np.ndarray:
        """C_q v on the owned rows from the need values of v."""
        return self._block @ vn

    def cqT_need(self, lam_owned) -> np.ndarray:
        """C_qᵀλ on the need vector (this rank's constraints only)."""
        return self._blockT @ lam_owned

    def cqT_mult_add(self, lam_owned, f):
        """f += C_qᵀλ over the free coordinates (f a Vec or, serially, an owned array);
        collective (a reverse scatter under MPI)."""
        w = self.cqT_need(lam_owned)
        if self._need_owned is not None:
            if isinstance(f, PETSc.Vec):
                np.add.at(f.getArray(), self._need_owned, w)
                f.stateIncrease()                    # written through a view
            else:
                np.add.at(f, self._need_owned, w)
            return f
        self._seq.setArray(w)
        self._scatter.scatter(self._seq, f, PETSc.InsertMode.ADD, PETSc.ScatterMode.REVERSE)
        return f

    # ------------------------------------------------------------------ Vec interface
    @property
    def Cq(self) -> PETSc.Mat:
        """C_q as an assembled AIJ Mat (m × n_free), refreshed when the values changed."""
        if self._Cq_mat is None:
            A = PETSc.Mat().create(comm=self.comm)
            A.setSizes(((self.m_owned, self.m), (self.n_owned, self.n)))
            A.setType(PETSc.Mat.Type.AIJ)
            A.setPreallocationCOO(self.coo_i.astype(INT), self.coo_j.astype(INT))
            self._Cq_mat = A
        if self._Cq_mat_version != self.cq_version:
            self._Cq_mat.setValuesCOO(self.cq_values)   # assembles
            self._Cq_mat_version = self.cq_version
        return self._Cq_mat

    def sub_vectors(self, x: PETSc.Vec, rates: bool = False) -> dict:
        """{k: full sub-vector qs of constraint k} for the local constraints (collective)."""
        sub = self._sub_all(self.gather(x), rates=rates)
        return {k: self._sub(sub, k).copy() for k in self.local}

    def _fill(self, out: PETSc.Vec, values: np.ndarray) -> PETSc.Vec:
        out.setArray(values)
        return out

    def evaluate(self, t, x, C=None, Cq=True, qs=None):
        """C(q, t) into the row Vec ``C`` (optional) and C_q (if ``Cq``) at the free
        coordinates ``x`` (Vec). Returns the need values (reusable by :meth:`C_t`/:meth:`Q_c`).
        Collective."""
        qn = self.gather(x) if qs is None else qs
        if C is not None:
            self._fill(C, self.c_values(t, qn))
        else:
            self.evaluations += 1
        if Cq:
            self.update_cq(t, qn)
        return qn

    def C(self, t, x, out=None) -> PETSc.Vec:
        out = self.create_row_vec() if out is None else out
        self.evaluate(t, x, C=out, Cq=False)
        return out

    def C_t(self, t, x, out=None, qs=None) -> PETSc.Vec:
        out = self.create_row_vec() if out is None else out
        qn = self.gather(x) if qs is None else qs
        return self._fill(out, self.ct_values(t, qn))

    def Q_c(self, t, x, xdot, out=None, qs=None) -> PETSc.Vec:
        out = self.create_row_vec() if out is None else out
        qn = self.gather(x) if qs is None else qs
        return self._fill(out, self.qc_values(t, qn, self.gather(xdot)))

    # ------------------------------------------------------------------ gathers (small data)
    def cq_triples(self):
        """Local (rows, free columns, values) of the current C_q (entries of dropped columns
        removed)."""
        keep = self._cq_keep
        return self.coo_i[keep], self.coo_j[keep], self.cq_values[keep]

    def gather_cq_dense(self, root=0):
        """Dense m × n_free C_q on ``root`` (None elsewhere), from the current values."""
        i, j, v = self.cq_triples()
        parts = self.comm.tompi4py().gather((i, j, v), root=root)
        if self.rank != root:
            return None
        A = np.zeros((self.m, self.n))
        for i, j, v in parts:
            np.add.at(A, (i, j), v)
        return A

    def natural(self, vec, rates: bool = False) -> np.ndarray:
        """All coordinates (n_nodes·dpn,) in global coordinate order, on every rank (collective):
        the free values of ``vec`` (Vec or owned array) over e_ref (or zeros if ``rates``)."""
        a = vec.getArray(readonly=True) if isinstance(vec, PETSc.Vec) else np.asarray(vec)
        full = (np.concatenate(self.comm.tompi4py().allgather(np.ascontiguousarray(a)))
                if self.size > 1 else a)
        out = np.zeros_like(self.e_ref) if rates else self.e_ref.copy()
        out[self.free_coord] = full
        return out

    def set_natural(self, vec: PETSc.Vec, values: np.ndarray) -> PETSc.Vec:
        """Owned free entries of ``vec`` from an all-coordinate array (natural order)."""
        vec.setArray(np.asarray(values, dtype=np.float64)[self.free_coord[self.rstart:self.rend]])
        return vec

    def rows_natural(self, vec) -> list:
        """A row Vec or owned row array (e.g. the multipliers) split per constraint, list
        order, every rank."""
        a = vec.getArray(readonly=True) if isinstance(vec, PETSc.Vec) else np.asarray(vec)
        full = (np.concatenate(self.comm.tompi4py().allgather(np.ascontiguousarray(a)))
                if self.size > 1 else np.asarray(a).copy())
        return [full[r] for r in self.rows]

    def destroy(self):
        for o in (self._scatter, self._seq, self._Cq_mat, getattr(self, "_template", None)):
            if o is not None:
                o.destroy()
