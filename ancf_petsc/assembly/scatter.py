"""Numba gather/scatter between rank-local coordinate arrays and PETSc local forms."""

from numba import njit

from .. import jit  # noqa: F401  (package cache key: before any @njit)


@njit(cache=True)
def gather_free(x_lf, e_fixed, free_ldofs, free_lf, out):
    """out = e_fixed; out[free_ldofs] = x_lf[free_lf]."""
    out[:] = e_fixed
    for k in range(free_ldofs.size):
        out[free_ldofs[k]] = x_lf[free_lf[k]]


@njit(cache=True)
def scatter_add(f_lf, lf_of_ldof, ldofs, values, scale=1.0):
    """f_lf[lf_of_ldof[ldofs[k]]] += scale · values[k], skipping fixed (negative) entries."""
    for k in range(ldofs.size):
        i = lf_of_ldof[ldofs[k]]
        if i >= 0:
            f_lf[i] += scale * values[k]


@njit(cache=True)
def add_element_matrices(K, conn, pair_off, free_rank, owned, start_d, len_d, start_o, len_o,
                         ad, ao, rem):
    """Add element matrices K (ne, nn·dpn, nn·dpn) (entry (a·dpn + i, b·dpn + j): coordinate
    i of element node a, j of node b) into the value arrays of an AIJ matrix on the node-graph
    pattern (:mod:`.node_graph`): rows of owned nodes into the diagonal (``ad``) or
    off-diagonal (``ao``) part, rows of ghost nodes into ``rem`` (added into their owners'
    rows at assembly). Node A's k-th free row starts at ``start + k · len`` of its part;
    ``pair_off[e, a, b]`` places node b's columns in it; fixed coordinates (free_rank < 0)
    are skipped."""
    ne, nn = conn.shape
    dpn = free_rank.shape[1]
    for e in range(ne):
        for a in range(nn):
            A = conn[e, a]
            for b in range(nn):
                B = conn[e, b]
                off = pair_off[e, a, b]
                for d1 in range(dpn):
                    k = free_rank[A, d1]
                    if k < 0:
                        continue
                    i = a * dpn + d1
                    if owned[A] and off < 0:
                        tgt = ao
                        base = start_o[A] + k * len_o[A] - off - 1
                    else:
                        tgt = ad if owned[A] else rem
                        base = start_d[A] + k * len_d[A] + off
                    for d2 in range(dpn):
                        m = free_rank[B, d2]
                        if m >= 0:
                            tgt[base + m] += K[e, i, b * dpn + d2]
