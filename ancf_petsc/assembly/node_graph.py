"""The sparsity of the model matrices from the node graph (pure numpy/numba, no PETSc).

Every element (and node block) couples all coordinates of its nodes, so the matrix pattern
is the node graph expanded by the nodes' free coordinates: row i of node A holds, for every
node B sharing an element with A, the free coordinates of B. A node's free coordinates have
consecutive equation numbers (:mod:`.partition`), so a row is a run of column runs, one per
neighbour B, sorted by B's first equation ``eq0``.

Rows are split as PETSc's MPIAIJ splits them: the *diagonal* part (columns owned by this
rank, numbered from its first equation) and the *off-diagonal* part (global columns); rows of
ghost nodes (owned by another rank) form a third, *remote* part, whose values this rank adds
into their owner's rows. Where element matrix entry (a, b) of an element goes is then a
neighbour offset per node pair, ``pair_offsets``; :func:`.scatter.add_element_matrices` adds
element matrices through it, without a stored map per entry (a COO map costs 8–16 B per
element-matrix entry; this one 4 B per node pair).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .. import jit  # noqa: F401  (package cache key: before any @njit)


def node_pairs(conns, nfree) -> np.ndarray:
    """Unique (A, B) local node pairs (n, 2) that share an element or node block, both
    with free coordinates, sorted by A then B. Linear in the mesh size: the neighbours of
    each node are gathered from its elements (a node-to-element map) and sorted per node."""
    cs = [np.asarray(c, dtype=np.int64).reshape(len(c), -1) for c in conns if np.size(c)]
    if not cs:
        return np.zeros((0, 2), dtype=np.int64)
    el_ptr = np.concatenate([[0], np.cumsum(np.concatenate(
        [np.full(len(c), c.shape[1], dtype=np.int64) for c in cs]))])
    el_nodes = np.concatenate([c.ravel() for c in cs])
    return _node_pairs(el_ptr, el_nodes, np.ascontiguousarray(nfree, dtype=np.int64))


@njit(cache=True)
def _node_pairs(el_ptr, el_nodes, nfree):
    n_loc, n_el = nfree.size, el_ptr.size - 1
    inc_ptr = np.zeros(n_loc + 1, dtype=np.int64)        # node -> elements (CSR)
    for i in range(el_nodes.size):
        inc_ptr[el_nodes[i] + 1] += 1
    for A in range(n_loc):
        inc_ptr[A + 1] += inc_ptr[A]
    inc = np.empty(el_nodes.size, dtype=np.int64)
    fill = inc_ptr[:-1].copy()
    bound = 0
    for e in range(n_el):
        k = el_ptr[e + 1] - el_ptr[e]
        bound += k * k
        for i in range(el_ptr[e], el_ptr[e + 1]):
            inc[fill[el_nodes[i]]] = e
            fill[el_nodes[i]] += 1
    out = np.empty((bound, 2), dtype=np.int64)
    stamp = np.full(n_loc, -1, dtype=np.int64)
    nbr = np.empty(min(n_loc, bound), dtype=np.int64)
    n = 0
    for A in range(n_loc):
        if nfree[A] <= 0:
            continue
        m = 0
        for p in range(inc_ptr[A], inc_ptr[A + 1]):
            e = inc[p]
            for i in range(el_ptr[e], el_ptr[e + 1]):
                B = el_nodes[i]
                if nfree[B] > 0 and stamp[B] != A:
                    stamp[B] = A
                    nbr[m] = B
                    m += 1
        nbr[:m].sort()
        for j in range(m):
            out[n, 0] = A
            out[n, 1] = nbr[j]
            n += 1
    return out[:n].copy()


class RowPattern:
    """Rows of the local nodes as runs of neighbour columns, built from neighbour triples
    (A local, eq0 of B, nfree of B), possibly repeated, and the part of each triple.

    Attributes
    ----------
    ptr : (n_loc + 1,) neighbour list of local node A is ``[ptr[A], ptr[A+1])``.
    eq0, nfree : first equation and number of free coordinates of each neighbour, sorted by eq0.
    offset : position of the neighbour's run in A's row: neighbours of the first part (``diag``
        True) count from 0, those of the second part are stored as −(offset + 1).
    row_len_d, row_len_o : (n_loc,) lengths of A's rows in each part.
    """

    def __init__(self, n_loc, a, eq0_b, nfree_b, diag):
        order = np.lexsort((eq0_b, a))
        a, eq0_b, nfree_b, diag = a[order], eq0_b[order], nfree_b[order], diag[order]
        if a.size:
            first = np.ones(a.size, dtype=bool)
            first[1:] = (a[1:] != a[:-1]) | (eq0_b[1:] != eq0_b[:-1])
            a, eq0_b, nfree_b, diag = a[first], eq0_b[first], nfree_b[first], diag[first]
        self.ptr = np.zeros(n_loc + 1, dtype=np.int64)
        np.add.at(self.ptr, a + 1, 1)
        np.cumsum(self.ptr, out=self.ptr)
        self.eq0 = np.ascontiguousarray(eq0_b, dtype=np.int64)
        self.nfree = np.ascontiguousarray(nfree_b, dtype=np.int64)
        self.offset = np.empty(a.size, dtype=np.int64)
        self.row_len_d = np.zeros(n_loc, dtype=np.int64)
        self.row_len_o = np.zeros(n_loc, dtype=np.int64)
        _run_offsets(self.ptr, self.nfree, np.ascontiguousarray(diag), self.offset,
                     self.row_len_d, self.row_len_o)


@njit(cache=True)
def _run_offsets(ptr, nfree, diag, offset, len_d, len_o):
    """Offsets of each neighbour's column run within its part of the row (off-diagonal ones
    stored as −(offset + 1)), and the row lengths of each part."""
    for a in range(ptr.size - 1):
        od, oo = 0, 0
        for p in range(ptr[a], ptr[a + 1]):
            if diag[p]:
                offset[p] = od
                od += nfree[p]
            else:
                offset[p] = -(oo + 1)
                oo += nfree[p]
        len_d[a] = od
        len_o[a] = oo


@njit(cache=True)
def fill_rows(rows_of, nfree, pat_ptr, pat_eq0, pat_nfree, pat_offset, want_diag, col_base,
              row_ptr, cols):
    """Write the CSR of one part (``want_diag``: the diagonal part, columns eq − col_base;
    else the off-diagonal or remote part, global columns) for the nodes ``rows_of`` (local
    ids, in row order; each gives nfree[A] consecutive rows). ``row_ptr`` must hold the
    part's row starts already; ``cols`` is filled."""
    r = 0
    for A in rows_of:
        for k in range(nfree[A]):
            start = row_ptr[r]
            for p in range(pat_ptr[A], pat_ptr[A + 1]):
                off = pat_offset[p]
                if (off >= 0) != want_diag:
                    continue
                o = off if off >= 0 else -off - 1
                for m in range(pat_nfree[p]):
                    cols[start + o + m] = pat_eq0[p] + m - col_base
            r += 1


@njit(cache=True)
def pair_offsets(conn, eq0, pat_ptr, pat_eq0, pat_offset, out):
    """out[e, a, b] = the offset of node conn[e, b]'s column run in the rows of node
    conn[e, a] (its pattern's encoded offset; 0 where either node has no free coordinate)."""
    ne, nn = conn.shape
    for e in range(ne):
        for a in range(nn):
            A = conn[e, a]
            lo0, hi0 = pat_ptr[A], pat_ptr[A + 1]
            for b in range(nn):
                key = eq0[conn[e, b]]
                out[e, a, b] = 0
                if key < 0 or hi0 == lo0:
                    continue
                lo, hi = lo0, hi0
                while lo < hi:                      # binary search of B among A's neighbours
                    mid = (lo + hi) // 2
                    if pat_eq0[mid] < key:
                        lo = mid + 1
                    else:
                        hi = mid
                out[e, a, b] = pat_offset[lo]
