"""The model matrices' sparsity pattern, built once, and element matrices added straight into
the value arrays of AIJ matrices on it.

:class:`MatrixPattern` builds the CSR of the free coordinates from the node graph
(:mod:`.node_graph`; rows of ghost nodes are sent to their owners once, at setup) and creates
AIJ matrices on it whose value arrays are numpy arrays of ours (``MatCreateSeqAIJWithArrays``
/ ``MatCreateMPIAIJWithSplitArrays``: PETSc does not copy them). An assembly is then

    values = pattern.begin(A)                 zeroed value arrays of A
    pattern.add(values, block, first, K)      element matrices, in chunks (no stored COO values)
    pattern.end(A, values)                    ghost-node rows to their owners, MatAssembly

Memory per plate (48 × 48 element matrices, ~1,300 nonzeros per plate): 12 B per nonzero per
matrix (values + column index; the row pointers and the column indices of the diagonal part
are shared by every matrix of the pattern) and 64 B of pair offsets, against PETSc's COO map
(16 B per element-matrix entry, 37 KB) and the COO values (18 KB) of the COO assembly.
"""

from __future__ import annotations

import numpy as np
from petsc4py import PETSc

from .node_graph import RowPattern, fill_rows, node_pairs, pair_offsets
from .scatter import add_element_matrices

INT = PETSc.IntType
_ATTR = "__ancf_values__"

__all__ = ["MatrixPattern", "AIJValues"]


class AIJValues:
    """The value arrays of one matrix on a :class:`MatrixPattern`: diagonal part ``ad``,
    off-diagonal part ``ao`` (empty on one rank), rows of ghost nodes ``rem``."""

    def __init__(self, nnz_d, nnz_o, n_rem):
        self.ad = np.zeros(nnz_d)
        self.ao = np.zeros(nnz_o)
        self.rem = np.zeros(n_rem)

    def zero(self):
        self.ad[:] = 0.0
        self.ao[:] = 0.0
        self.rem[:] = 0.0

    def axpy(self, alpha: float, other: "AIJValues"):
        """self += alpha · other on the owned rows (``other`` assembled: its owned rows already
        hold every rank's contributions, so its ``rem`` is not added)."""
        self.ad += alpha * other.ad
        self.ao += alpha * other.ao


class MatrixPattern:
    """Sparsity of the free coordinates of ``dofmap`` and matrices assembled on it directly.

    Collective (one exchange of ghost-node rows at construction)."""

    def __init__(self, dofmap):
        dm = dofmap
        self.comm = dm.comm
        rank, size = self.comm.getRank(), self.comm.getSize()
        self.rstart, self.rend = dm.rstart, dm.rend
        self.n_owned, self.n_global = dm.n_owned, dm.n_global
        self.block_size = dm.block_size
        n_loc, dpn = dm.local_nodes.size, dm.dofs_per_node
        eq = dm.eq_loc.reshape(n_loc, dpn)
        free = eq >= 0
        nfree = free.sum(axis=1).astype(np.int64)
        big = np.iinfo(np.int64).max
        eq0 = np.where(nfree > 0, np.where(free, eq, big).min(axis=1), -1).astype(np.int64)
        self.free_rank = np.where(free, np.cumsum(free, axis=1) - 1, -1).astype(np.int32)
        owned = dm.partition.owned_mask()
        self.owned = owned

        pairs = node_pairs([b.conn for b in dm.blocks.values()], nfree)
        a, b = pairs[:, 0], pairs[:, 1]
        tri_a, tri_eq0, tri_nf = [a], [eq0[b]], [nfree[b]]
        if size > 1:                      # rows of ghost nodes: their owners need the columns
            g = ~owned[a]
            ga = dm.local_nodes[a[g]]
            dest = dm.partition.owner_loc[a[g]]
            order = np.argsort(dest, kind="stable")
            cut = np.searchsorted(dest[order], np.arange(size + 1))
            send = np.stack([ga, eq0[b[g]], nfree[b[g]]])[:, order]
            recv = self.comm.tompi4py().alltoall([send[:, cut[r]: cut[r + 1]] for r in range(size)])
            got = np.concatenate(recv, axis=1) if recv else np.zeros((3, 0), np.int64)
            la = np.searchsorted(dm.local_nodes, got[0])
            if got.shape[1] and not np.all(owned[np.minimum(la, n_loc - 1)] &
                                           (dm.local_nodes[np.minimum(la, n_loc - 1)] == got[0])):
                raise RuntimeError("node graph: a ghost row was sent to a rank not owning it")
            tri_a.append(la)
            tri_eq0.append(got[1])
            tri_nf.append(got[2])
        ta, te, tn = (np.concatenate(x).astype(np.int64) for x in (tri_a, tri_eq0, tri_nf))
        diag = ~owned[ta] | ((te >= self.rstart) & (te < self.rend))
        pat = RowPattern(n_loc, ta, te, tn, diag)

        # owned rows: owned nodes with free coordinates, in equation order (= local order)
        own_nodes = np.flatnonzero(owned & (nfree > 0))
        row0 = eq0[own_nodes] - self.rstart
        if not np.array_equal(row0, np.concatenate([[0], np.cumsum(nfree[own_nodes])[:-1]])
                              if own_nodes.size else row0):
            raise RuntimeError("node graph: owned equations are not numbered node by node")
        self.di = self._row_ptr(own_nodes, nfree, pat.row_len_d)
        self.oi = self._row_ptr(own_nodes, nfree, pat.row_len_o)
        self.dj = np.empty(int(self.di[-1]), dtype=INT)
        self.oj = np.empty(int(self.oi[-1]), dtype=INT)
        fill_rows(own_nodes, nfree, pat.ptr, pat.eq0, pat.nfree, pat.offset, True, self.rstart,
                  self.di, self.dj)
        fill_rows(own_nodes, nfree, pat.ptr, pat.eq0, pat.nfree, pat.offset, False, 0,
                  self.oi, self.oj)
        # rows of ghost nodes that local elements touch (added into their owners' rows)
        ghost_nodes = np.flatnonzero(~owned & (nfree > 0) & (np.diff(pat.ptr) > 0))
        self.ri = self._row_ptr(ghost_nodes, nfree, pat.row_len_d)
        self.rj = np.empty(int(self.ri[-1]), dtype=INT)
        fill_rows(ghost_nodes, nfree, pat.ptr, pat.eq0, pat.nfree, pat.offset, True, 0,
                  self.ri, self.rj)
        self.rrows = (np.repeat(eq0[ghost_nodes], nfree[ghost_nodes]) +
                      _ranks(nfree[ghost_nodes])).astype(INT)
        # where node A's first row starts in its part, and its row lengths
        self.start_d = np.zeros(n_loc, dtype=np.int64)
        self.start_o = np.zeros(n_loc, dtype=np.int64)
        first_row = np.concatenate([[0], np.cumsum(nfree[own_nodes])[:-1]]).astype(np.int64)
        self.start_d[own_nodes] = self.di[first_row] if own_nodes.size else 0
        self.start_o[own_nodes] = self.oi[first_row] if own_nodes.size else 0
        first_rem = np.concatenate([[0], np.cumsum(nfree[ghost_nodes])[:-1]]).astype(np.int64)
        self.start_d[ghost_nodes] = self.ri[first_rem] if ghost_nodes.size else 0
        self.len_d, self.len_o = pat.row_len_d, pat.row_len_o
        self.pair_off = {}
        for name, blk in dm.blocks.items():
            out = np.zeros((len(blk), blk.conn.shape[1], blk.conn.shape[1]), dtype=np.int32)
            if len(blk):
                pair_offsets(blk.conn, eq0, pat.ptr, pat.eq0, pat.offset, out)
            self.pair_off[name] = out
        self._blocks = dm.blocks

    @staticmethod
    def _row_ptr(nodes, nfree, row_len):
        ptr = np.zeros(int(nfree[nodes].sum()) + 1, dtype=INT)
        np.cumsum(np.repeat(row_len[nodes], nfree[nodes]), out=ptr[1:])
        return ptr

    @property
    def nnz(self) -> int:
        """Nonzeros of this rank's rows."""
        return int(self.dj.size + self.oj.size)

    # ------------------------------------------------------------------ matrices
    def create_mat(self) -> PETSc.Mat:
        """A new AIJ matrix on the pattern (values zero), its value arrays ours."""
        v = AIJValues(self.dj.size, self.oj.size, self.rj.size)
        bs = self.block_size if self.block_size > 1 else None
        n, N = self.n_owned, self.n_global
        if self.comm.getSize() == 1:
            A = PETSc.Mat().createAIJWithArrays((N, N), (self.di, self.dj, v.ad), bsize=bs,
                                                comm=self.comm)
        else:
            A = PETSc.Mat().createAIJWithArrays(((n, N), (n, N)), ((self.di, self.dj, v.ad),
                                                (self.oi, self.oj.copy(), v.ao)),
                                                bsize=bs, comm=self.comm)
        A.setOption(PETSc.Mat.Option.NEW_NONZERO_LOCATION_ERR, True)
        A.setAttr(_ATTR, v)
        return A

    def values_of(self, A: PETSc.Mat) -> AIJValues:
        """The value arrays of a matrix made by :meth:`create_mat`."""
        v = A.getAttr(_ATTR)
        if v is None:
            raise TypeError(f"matrix {A.getName() or A.getType()!r} was not created on the "
                            f"model's pattern (Model.create_mat): its values cannot be "
                            f"assembled directly")
        return v

    def begin(self, A: PETSc.Mat) -> AIJValues:
        """A's value arrays, zeroed."""
        v = self.values_of(A)
        v.zero()
        return v

    def add(self, v: AIJValues, block: str, first: int, K: np.ndarray):
        """Add the element matrices K (n, n_dof, n_dof) of elements first … first + n − 1 of
        ``block`` (rank-local numbering)."""
        n = K.shape[0]
        blk = self._blocks[block]
        add_element_matrices(K, blk.conn[first: first + n], self.pair_off[block][first: first + n],
                             self.free_rank, self.owned, self.start_d, self.len_d,
                             self.start_o, self.len_o, v.ad, v.ao, v.rem)

    def end(self, A: PETSc.Mat, v: AIJValues):
        """Add the ghost-node rows into their owners' rows and assemble A (collective)."""
        if v.rem.size:
            A.setValuesIJV(self.ri, self.rj, v.rem, addv=PETSc.InsertMode.ADD,
                           rowmap=self.rrows)
        A.assemble()


def _ranks(counts):
    """0, 1, …, counts[0]−1, 0, 1, …: the index within each group of the given sizes."""
    total = int(counts.sum())
    starts = np.repeat(np.cumsum(counts) - counts, counts)
    return np.arange(total, dtype=np.int64) - starts
