"""Node ownership and equation numbers of a distributed mesh, found without any rank holding
the whole mesh (the *distributed mesh description*, docs/notes.md).

Each rank knows only its elements' connectivity (global node ids). The rules are those of the
serial reference :func:`.partition.build_partition`, which this reproduces exactly:

* a node is owned by the lowest rank whose elements touch it; nodes touched by no element
  (e.g. reference nodes, which are node blocks) go to rank 0;
* the free coordinates are numbered rank by rank, each rank's owned nodes in increasing id
  order, so rank r owns the contiguous equation range [ranges[r], ranges[r + 1]); fixed
  (eliminated) coordinates get −1.

Node ids are dealt out to *home* ranks in contiguous blocks (:func:`home_ranks`); the home of
a node learns which ranks touch it and answers with its owner (one all-to-all each way), and
every ghost node's first equation number is asked of its owner (one more round). Memory and
messages per rank are proportional to its own nodes (and, at its homes, to the nodes of its
id block), whatever the size of the mesh.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .partition import EquationRanges, element_ranges

INT64 = np.int64


def home_ranks(nodes: np.ndarray, n_nodes: int, size: int) -> np.ndarray:
    """Home rank of each node id: contiguous blocks of ids, ⌊n·size / n_nodes⌋."""
    return (np.asarray(nodes, dtype=INT64) * size) // max(int(n_nodes), 1)


def exchange(mpi, dest: np.ndarray, rows: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
    """Send the columns of ``rows`` (k, m) to ranks ``dest`` (m,): returns the list of what
    every rank sent here (its columns in their order) and the send permutation (column order
    of the messages). Collective (one all-to-all)."""
    size = mpi.Get_size()
    order = np.argsort(dest, kind="stable")
    cut = np.searchsorted(dest[order], np.arange(size + 1))
    rows = rows[:, order]
    got = mpi.alltoall([np.ascontiguousarray(rows[:, cut[r]: cut[r + 1]]) for r in range(size)])
    return got, order


def reply(mpi, answers: list[np.ndarray]) -> list[np.ndarray]:
    """Send ``answers[r]`` back to rank r (the answers to what :func:`exchange` received)."""
    return mpi.alltoall([np.ascontiguousarray(a) for a in answers])


def node_owners_distributed(mpi, touched: np.ndarray, n_nodes: int) -> tuple[np.ndarray,
                                                                                np.ndarray]:
    """(owner of each node of ``touched`` (sorted unique ids this rank's elements touch),
    the nodes touched by no rank that this rank owns: rank 0 gets them all, the others
    none). Collective."""
    rank, size = mpi.Get_rank(), mpi.Get_size()
    touched = np.asarray(touched, dtype=INT64)
    got, order = exchange(mpi, home_ranks(touched, n_nodes, size), touched[None, :])
    lo = -(-rank * n_nodes // size)                   # this home's id block [lo, hi)
    hi = -(-(rank + 1) * n_nodes // size)
    owner = np.full(hi - lo, size, dtype=INT64)
    for src, msg in enumerate(got):                  # sources in increasing rank order
        ids = msg[0] - lo
        owner[ids] = np.minimum(owner[ids], src)
    untouched = np.flatnonzero(owner == size) + lo
    owner[owner == size] = 0
    back = reply(mpi, [owner[msg[0] - lo] for msg in got])
    mine = np.empty(touched.size, dtype=INT64)
    mine[order] = np.concatenate(back) if back else np.zeros(0, INT64)
    orphans = mpi.gather(untouched, root=0)
    extra = np.concatenate(orphans).astype(INT64) if rank == 0 else np.zeros(0, INT64)
    return mine, extra


@dataclass(frozen=True)
class LocalPartition(EquationRanges):
    """This rank's share of a distributed numbering (no array over the whole mesh).

    Attributes
    ----------
    ranges : (size+1,) equation ranges; rank r owns [ranges[r], ranges[r+1]).
    elements : this rank's elements of every block (sorted body element ids).
    local_nodes : sorted global ids of this rank's nodes: its elements' nodes and owned nodes.
    owner_loc : owner rank of every local node.
    eq_loc : (len(local_nodes) · dofs_per_node,) equation of every local coordinate (−1 fixed).
    """

    rank: int
    size: int
    dofs_per_node: int
    ranges: np.ndarray
    elements: tuple
    local_nodes: np.ndarray
    owner_loc: np.ndarray
    eq_loc: np.ndarray

    def owned_mask(self) -> np.ndarray:
        """Which local nodes this rank owns."""
        return self.owner_loc == self.rank


def number_distributed(mpi, local_conn: list[np.ndarray], elements: list[np.ndarray],
                       n_nodes: int, dofs_per_node: int, fixed_coords: np.ndarray
                       ) -> LocalPartition:
    """The numbering of the module docstring from this rank's elements only.

    ``local_conn`` are this rank's connectivity rows of every block (global node ids),
    ``elements`` their body element ids, ``fixed_coords`` the sorted global ids
    (node·dofs_per_node + k) of all eliminated coordinates (the same on every rank: clamps'
    node sets). Collective.
    """
    rank, size, dpn = mpi.Get_rank(), mpi.Get_size(), int(dofs_per_node)
    used = [np.asarray(c, dtype=INT64).ravel() for c in local_conn]
    touched = np.unique(np.concatenate(used)) if used else np.zeros(0, INT64)
    owner_t, orphans = node_owners_distributed(mpi, touched, n_nodes)
    local = np.union1d(touched, orphans)
    owner = np.zeros(local.size, dtype=INT64)        # orphans (rank 0 only) are rank 0's
    owner[np.searchsorted(local, touched)] = owner_t
    coords = (local[:, None] * dpn + np.arange(dpn)).ravel()
    fixed_coords = np.asarray(fixed_coords, dtype=INT64)
    free = ~np.isin(coords, fixed_coords).reshape(local.size, dpn)
    owned = owner == rank
    counts = mpi.allgather(int(free[owned].sum()))
    ranges = np.concatenate([[0], np.cumsum(counts)]).astype(INT64)
    eq = np.full((local.size, dpn), -1, dtype=INT64)
    numbers = ranges[rank] + np.cumsum(free[owned].ravel()) - 1
    eq[owned] = np.where(free[owned].ravel(), numbers, -1).reshape(-1, dpn)
    # the ghosts' numbers: the first equation of each ghost node, asked of its owner
    first = np.where(free.any(axis=1), np.where(free, eq, np.iinfo(INT64).max).min(axis=1), -1)
    ghost = np.flatnonzero(~owned)
    got, order = exchange(mpi, owner[ghost], local[ghost][None, :])
    answers = [first[np.searchsorted(local, msg[0])] for msg in got]
    back = reply(mpi, answers)
    g_first = np.empty(ghost.size, dtype=INT64)
    g_first[order] = np.concatenate(back) if back else np.zeros(0, INT64)
    fg = free[ghost]
    eq[ghost] = np.where(fg, g_first[:, None] + np.cumsum(fg, axis=1) - 1, -1)
    return LocalPartition(rank=rank, size=size, dofs_per_node=dpn, ranges=ranges,
                          elements=tuple(np.asarray(e, dtype=INT64) for e in elements),
                          local_nodes=local, owner_loc=owner, eq_loc=eq.ravel())


def facet_keys(conn: np.ndarray, n_nodes: int) -> np.ndarray:
    """The facets of elements ``conn`` (global node ids) as integer keys, one row per element:
    a node for 2-node line elements, an edge (the sorted node pair) for 4-node plates (the
    :func:`.partition.dual_graph` neighbourhood)."""
    conn = np.asarray(conn, dtype=INT64)
    if conn.shape[1] <= 2:
        return conn
    a, b = conn, np.roll(conn, -1, axis=1)
    return np.minimum(a, b) * n_nodes + np.maximum(a, b)


def distributed_edge_cut(mpi, local_conn: list[np.ndarray], n_nodes: int) -> tuple[int, int]:
    """(edge cut, dual-graph edges) of the partition whose rank-local elements are
    ``local_conn`` (global node ids; blocks share no nodes): every facet goes to a home rank
    that counts the element pairs sharing it, and those on different ranks. Collective."""
    size = mpi.Get_size()
    keys = [facet_keys(c, n_nodes).ravel() for c in local_conn if len(c)]
    keys = np.concatenate(keys) if keys else np.zeros(0, INT64)
    got, _ = exchange(mpi, keys % size, keys[None, :])
    k = np.concatenate([m[0] for m in got]) if got else np.zeros(0, INT64)
    src = np.concatenate([np.full(m.shape[1], r, INT64) for r, m in enumerate(got)]) \
        if got else np.zeros(0, INT64)
    _, per_key = np.unique(k, return_counts=True)
    _, per_rank = np.unique(np.stack([k, src]), axis=1, return_counts=True)
    pairs = int((per_key * (per_key - 1) // 2).sum())
    same = int((per_rank * (per_rank - 1) // 2).sum())
    total = mpi.allreduce(np.array([pairs - same, pairs], dtype=INT64))
    return int(total[0]), int(total[1])


def distributed_dual_graph(mpi, blocks, n_nodes: int) -> tuple[np.ndarray, np.ndarray, int, int]:
    """This rank's rows of the element dual graph of all ``blocks`` (element block objects,
    global node ids), the vertices numbered block after block: (xadj, adjncy, first vertex,
    vertex count). Rank r holds the contiguous vertex range of :func:`.partition.
    element_ranges` and generates only those elements; two elements are adjacent when they
    share a facet (:func:`facet_keys`), found at the facet's home rank. Collective."""
    rank, size = mpi.Get_rank(), mpi.Get_size()
    counts = [b.n_elements for b in blocks]
    starts = np.concatenate([[0], np.cumsum(counts)]).astype(INT64)
    n = int(starts[-1])
    off = element_ranges(n, size)
    lo, hi = int(off[rank]), int(off[rank + 1])
    keys, verts = [], []
    for b, s in zip(blocks, starts):
        a, z = max(lo, s), min(hi, s + b.n_elements)
        if a < z:
            k = facet_keys(b.element_nodes(np.arange(a - s, z - s)), n_nodes)
            keys.append(k.ravel())
            verts.append(np.repeat(np.arange(a, z, dtype=INT64), k.shape[1]))
    keys = np.concatenate(keys) if keys else np.zeros(0, INT64)
    verts = np.concatenate(verts) if verts else np.zeros(0, INT64)
    got, _ = exchange(mpi, keys % size, np.stack([keys, verts]))
    kv = np.concatenate(got, axis=1) if got else np.zeros((2, 0), INT64)
    order = np.lexsort((kv[1], kv[0]))
    k, v = kv[0, order], kv[1, order]
    first = np.flatnonzero(np.r_[True, k[1:] != k[:-1]])
    mult = np.diff(np.r_[first, k.size])
    src, dst = [], []
    for m in np.unique(mult[mult > 1]):
        group = v[first[mult == m][:, None] + np.arange(m)]       # (g, m)
        i, j = np.triu_indices(m, 1)
        src += [group[:, i].ravel(), group[:, j].ravel()]
        dst += [group[:, j].ravel(), group[:, i].ravel()]
    src = np.concatenate(src) if src else np.zeros(0, INT64)
    dst = np.concatenate(dst) if dst else np.zeros(0, INT64)
    owner = np.searchsorted(off, src, side="right") - 1
    got, _ = exchange(mpi, owner, np.stack([src, dst]))
    e = np.concatenate(got, axis=1) if got else np.zeros((2, 0), INT64)
    e = np.unique(e[0] * n + e[1])                                   # sorted, no duplicates
    rows, cols = e // n - lo, e % n
    xadj = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=hi - lo))]).astype(INT64)
    return xadj, cols.astype(INT64), lo, n
