"""Element partition and nodal ownership across MPI ranks (pure numpy, no PETSc): the rules,
and their serial reference on the whole mesh.

Each element goes to one rank (its *element rank*), and each node is owned by the lowest rank
whose elements touch it. The model's set-up applies these rules without any rank holding the
whole mesh (:mod:`.node_directory`); :func:`build_partition`, :func:`dual_graph` and
:func:`partition_quality` here compute the same from whole-mesh arrays, the specification the
distributed numbering is tested against (tests/assembly/test_mesh_partition.py). Free nodal coordinates are numbered rank by rank, owned nodes in
increasing order, so that rank r owns the contiguous equation range [start_r, end_r).
Fixed coordinates (eliminated constraints such as clamps) get equation number -1, which
PETSc's ``MatSetValuesCOO``/``VecSetValues`` ignore: elimination costs nothing at assembly.

Two element partitions (scene key ``[parallel] partition``, docs/notes.md):

* ``blocks``: every element block split into balanced contiguous ranges of element ids
  (:func:`element_ranges`), what structured generated meshes want (their ids run along the
  mesh);
* ``graph``: the element ranks of a graph partitioner (PETSc ``MatPartitioning``,
  :mod:`.graph_partition`) applied to the *dual graph* of the mesh (:func:`dual_graph`).

Either way a rank's elements are given as sorted body element ids (``Partition.elements``),
so everything a user sees (element ids, probes, fields) is numbered as in the body.
:func:`partition_quality` measures a partition: the edge cut and the ghost fraction.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def element_ranges(n_elements: int, size: int) -> np.ndarray:
    """Offsets (size+1,) of a balanced contiguous split of ``n_elements`` over ``size`` ranks."""
    counts = np.full(size, n_elements // size, dtype=np.int64)
    counts[: n_elements % size] += 1
    return np.concatenate([[0], np.cumsum(counts)])


def contiguous_ranks(blocks: list[np.ndarray], size: int) -> list[np.ndarray]:
    """Element ranks of the ``blocks`` partition: each block split by :func:`element_ranges`."""
    return [np.repeat(np.arange(size, dtype=np.int64), np.diff(element_ranges(len(c), size)))
            for c in blocks]


def node_owners(blocks: list[np.ndarray], n_nodes: int, size: int,
                el_ranks: list[np.ndarray] | None = None) -> np.ndarray:
    """Owner rank of every node: the lowest rank among the elements that touch it.

    ``blocks`` are connectivity arrays (one per element block), ``el_ranks`` the rank of every
    element of every block (default: :func:`contiguous_ranks`). Nodes touched by no element
    (e.g. reference nodes) go to rank 0.
    """
    if el_ranks is None:
        el_ranks = contiguous_ranks(blocks, size)
    owner = np.full(n_nodes, size, dtype=np.int64)
    for conn, ranks in zip(blocks, el_ranks):
        np.minimum.at(owner, conn.ravel(), np.repeat(ranks, conn.shape[1]))
    owner[owner == size] = 0
    return owner


# ------------------------------------------------------------------ the dual graph
def facet_nodes(nodes_per_element: int) -> int:
    """Nodes two elements must share to be neighbours in the dual graph: a common *facet*,
    i.e. one node for 2-node line elements (beams), an edge (2 nodes) for the 4-node plates."""
    return 1 if nodes_per_element <= 2 else 2


def dual_graph(blocks: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The element dual graph of all ``blocks`` together, as CSR (xadj, adjncy).

    Vertices: the elements of every block, block after block (vertex ``offset_k + e`` is
    element e of block k); two elements are adjacent when they share a facet
    (:func:`facet_nodes`: a node for beams, an edge for plates). Elements of different blocks
    (bodies) share no nodes, hence no edges. Neighbours are sorted; no self loops.
    """
    pairs, offset = [], 0
    for conn in blocks:
        conn = np.asarray(conn, dtype=np.int64)
        n_el, npe = conn.shape
        a, b = _sharing_pairs(conn)
        if a.size:
            key = a * n_el + b
            key, count = np.unique(key, return_counts=True)
            key = key[count >= facet_nodes(npe)]
            pairs.append(np.stack([key // n_el, key % n_el]) + offset)
        offset += n_el
    edges = np.concatenate(pairs, axis=1) if pairs else np.zeros((2, 0), np.int64)
    rows = np.concatenate([edges[0], edges[1]])
    cols = np.concatenate([edges[1], edges[0]])
    order = np.lexsort((cols, rows))
    xadj = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=offset))]).astype(np.int64)
    return xadj, cols[order].astype(np.int64)


def _sharing_pairs(conn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All (a, b), a < b, of elements of one block sharing a node, once per shared node."""
    n_el, npe = conn.shape
    nodes = conn.ravel()
    els = np.repeat(np.arange(n_el, dtype=np.int64), npe)
    order = np.lexsort((els, nodes))
    nodes, els = nodes[order], els[order]
    starts = np.flatnonzero(np.r_[True, nodes[1:] != nodes[:-1]])
    valence = np.diff(np.r_[starts, nodes.size])
    out_a, out_b = [], []
    for k in np.unique(valence[valence > 1]):         # a few distinct valences (1..8 typically)
        first = starts[valence == k]
        group = els[first[:, None] + np.arange(k)]      # (m, k), sorted within each row
        i, j = np.triu_indices(k, 1)
        out_a.append(group[:, i].ravel())
        out_b.append(group[:, j].ravel())
    if not out_a:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    return np.concatenate(out_a), np.concatenate(out_b)


# ------------------------------------------------------------------ quality
@dataclass(frozen=True)
class PartitionQuality:
    """How much communication a partition costs.

    ``edge_cut``: dual-graph edges between elements of different ranks (each edge once);
    ``edges``: all dual-graph edges; ``ghost``, ``owned`` (size,): free coordinates each rank
    reads from other ranks (its ghosts) and owns.
    """

    edge_cut: int
    edges: int
    ghost: np.ndarray
    owned: np.ndarray

    @property
    def ghost_fraction(self) -> np.ndarray:
        """Ghost / owned coordinates per rank (0 for a rank with neither, inf for a rank with
        ghosts and nothing owned)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.ghost > 0, self.ghost / self.owned, 0.0)

    @property
    def ghost_fraction_max(self) -> float:
        return float(self.ghost_fraction.max()) if self.ghost.size else 0.0

    @property
    def ghost_fraction_total(self) -> float:
        """Σ ghost / Σ owned over the ranks."""
        total = int(self.owned.sum())
        return float(self.ghost.sum()) / total if total else 0.0


def partition_quality(blocks: list[np.ndarray], el_ranks: list[np.ndarray], owner: np.ndarray,
                      free_per_node: np.ndarray, size: int,
                      graph: tuple[np.ndarray, np.ndarray] | None) -> PartitionQuality:
    """Edge cut and ghost coordinates of the partition ``el_ranks`` (rank of every element of
    every block) with node owners ``owner``; ``free_per_node`` counts the free coordinates of
    each node; ``graph`` = :func:`dual_graph` of the blocks (None: no edges counted, as for a
    one-rank partition). Rank r's ghosts are the free coordinates of the nodes its elements
    touch and another rank owns (exactly the ghosts of its ghosted Vecs)."""
    n_nodes = owner.size
    free_per_node = np.asarray(free_per_node, dtype=np.int64)
    owned = np.bincount(owner, weights=free_per_node, minlength=size).astype(np.int64)
    touched = [np.repeat(r, c.shape[1]) * n_nodes + c.ravel() for c, r in zip(blocks, el_ranks)]
    pairs = np.unique(np.concatenate(touched)) if touched else np.zeros(0, np.int64)
    rank, node = pairs // n_nodes, pairs % n_nodes
    away = owner[node] != rank
    ghost = np.bincount(rank[away], weights=free_per_node[node[away]],
                        minlength=size).astype(np.int64)
    cut = edges = 0
    if graph is not None:
        xadj, adjncy = graph
        ranks = np.concatenate(el_ranks) if el_ranks else np.zeros(0, np.int64)
        row = np.repeat(np.arange(xadj.size - 1), np.diff(xadj))
        upper = row < adjncy                          # each undirected edge once
        edges = int(upper.sum())
        cut = int((ranks[row[upper]] != ranks[adjncy[upper]]).sum())
    return PartitionQuality(edge_cut=cut, edges=edges, ghost=ghost, owned=owned)


# ------------------------------------------------------------------ the numbering
class EquationRanges:
    """The equation counts of a numbering whose rank ``rank`` owns [ranges[r], ranges[r+1])."""

    rank: int
    ranges: np.ndarray

    @property
    def n_owned(self) -> int:
        return int(self.ranges[self.rank + 1] - self.ranges[self.rank])

    @property
    def n_global(self) -> int:
        return int(self.ranges[-1])


@dataclass(frozen=True)
class Partition(EquationRanges):
    """Numbering of the free coordinates of a mesh for one rank of a communicator.

    Attributes
    ----------
    eq : (n_nodes * dofs_per_node,) global equation number of every coordinate, -1 if fixed.
    ranges : (size+1,) equation ranges; rank r owns [ranges[r], ranges[r+1]).
    elements : this rank's elements of every block, as sorted element ids of the block (the
        body's element numbering, whatever the partition).
    el_ranks : the rank of every element of every block (all ranks).
    local_nodes : sorted global node ids used by this rank (its elements' nodes and owned nodes).
    owner : owner rank of every node.
    """

    rank: int
    size: int
    dofs_per_node: int
    eq: np.ndarray
    ranges: np.ndarray
    elements: tuple
    el_ranks: tuple
    local_nodes: np.ndarray
    owner: np.ndarray


def build_partition(blocks: list[np.ndarray], n_nodes: int, dofs_per_node: int,
                    fixed: np.ndarray, rank: int, size: int,
                    el_ranks: list[np.ndarray] | None = None) -> Partition:
    """Partition element ``blocks`` (each (n_elements, nodes_per_element)) over ``size`` ranks.

    ``fixed`` is a boolean mask over all n_nodes*dofs_per_node coordinates; ``el_ranks`` the
    rank of every element of every block (default: the contiguous ``blocks`` partition).
    """
    blocks = [np.asarray(c, dtype=np.int64) for c in blocks]
    if el_ranks is None:
        el_ranks = contiguous_ranks(blocks, size)
    el_ranks = [np.asarray(r, dtype=np.int64) for r in el_ranks]
    for conn, r in zip(blocks, el_ranks):
        if r.shape != (len(conn),) or (r.size and (r.min() < 0 or r.max() >= size)):
            raise ValueError(f"element ranks must be one rank in [0, {size}) per element")
    fixed = np.asarray(fixed, dtype=bool).reshape(n_nodes, dofs_per_node)
    owner = node_owners(blocks, n_nodes, size, el_ranks)
    # Free coordinates, numbered rank by rank then by node: stable sort by owner.
    order = np.argsort(owner, kind="stable")
    free_sorted = ~fixed[order]
    numbers = np.cumsum(free_sorted.ravel()) - 1
    eq_sorted = np.where(free_sorted.ravel(), numbers, -1).reshape(n_nodes, dofs_per_node)
    eq = np.empty_like(eq_sorted)
    eq[order] = eq_sorted
    free_per_rank = np.bincount(owner, weights=(~fixed).sum(axis=1), minlength=size).astype(np.int64)
    ranges = np.concatenate([[0], np.cumsum(free_per_rank)])
    elements = tuple(np.flatnonzero(r == rank) for r in el_ranks)
    used = [np.flatnonzero(owner == rank)] + [c[e].ravel() for c, e in zip(blocks, elements)]
    local = np.unique(np.concatenate(used))
    return Partition(rank=rank, size=size, dofs_per_node=dofs_per_node, eq=eq.ravel(),
                     ranges=ranges, elements=elements, el_ranks=tuple(el_ranks),
                     local_nodes=local, owner=owner)
