"""The partition of a mesh over a communicator: contiguous element blocks, or a graph
partition of the elements by PETSc's ``MatPartitioning``, and what it costs.

``partition = "graph"`` (scene key ``[parallel] partition``): the element dual graph of all
blocks together (:func:`.partition.dual_graph`: elements sharing a facet, an edge for plates,
a node for beams) is distributed as a ``MATMPIADJ`` matrix, rank r giving the rows of its
contiguous range of elements, and partitioned into as many parts as ranks by a
``MatPartitioning`` with the options prefix ``ancf_partition_``: its type is PT-Scotch unless
``-ancf_partition_mat_partitioning_type parmetis|ptscotch|chaco|party|average|...`` says
otherwise (what this PETSc was built with; ``-ancf_partition_mat_partitioning_*`` options of
the type, e.g. ``-ancf_partition_mat_partitioning_ptscotch_imbalance 0.01``, apply too). Part
p's elements go to rank p. On one rank nothing is partitioned.

Either partition is reported (:func:`partition_report`) as its edge cut and ghost fraction
(:class:`.partition.PartitionQuality`).
"""

from __future__ import annotations

import numpy as np
from petsc4py import PETSc

from .node_directory import LocalPartition, distributed_edge_cut, number_distributed
from .partition import PartitionQuality, dual_graph, element_ranges

PREFIX = "ancf_partition_"
"""Options prefix of the graph partitioner: ``-ancf_partition_mat_partitioning_type``."""
DEFAULT_TYPE = PETSc.MatPartitioning.Type.PARTITIONINGPTSCOTCH
METHODS = ("blocks", "graph")

EV_PARTITION = PETSc.Log.Event("ANCF_Partition")


def partitioner_type() -> str:
    """The graph partitioner the options ask for (default PT-Scotch)."""
    return PETSc.Options(PREFIX).getString("mat_partitioning_type", DEFAULT_TYPE)


def available(kind: str) -> bool:
    """Whether this PETSc build has the ``MatPartitioning`` type ``kind`` (not collective)."""
    part = PETSc.MatPartitioning().create(PETSc.COMM_SELF)
    try:
        part.setType(kind)
        return True
    except PETSc.Error:
        return False
    finally:
        part.destroy()


def partitioner_problem() -> str | None:
    """Why the graph partitioner of the options cannot be used in this PETSc build, or None
    (not collective: every rank reads the same options)."""
    kind = partitioner_type()
    if available(kind):
        return None
    return (f"the graph partitioner {kind!r} (-{PREFIX}mat_partitioning_type) is not in this "
            "PETSc build (scripts/setup.sh builds PETSc with PT-Scotch); choose one it has "
            f"with -{PREFIX}mat_partitioning_type, or [parallel] partition = \"blocks\"")


def graph_element_ranks(comm, graph: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """The rank of every vertex of the dual ``graph`` (CSR, on every rank) given by the
    ``MatPartitioning`` of the options, on every rank. Collective."""
    xadj, adjncy = graph
    n = xadj.size - 1
    size, rank = comm.getSize(), comm.getRank()
    off = element_ranges(n, size)
    lo, hi = int(off[rank]), int(off[rank + 1])
    ia = (xadj[lo: hi + 1] - xadj[lo]).astype(PETSc.IntType)
    ja = adjncy[xadj[lo]: xadj[hi]].astype(PETSc.IntType)
    adj = PETSc.Mat().createAIJ(size=((hi - lo, n), (hi - lo, n)),
                                csr=(ia, ja, np.ones(ja.size)), comm=comm)
    adj.convert(PETSc.Mat.Type.MPIADJ)              # in place (petsc4py: MAT_INPLACE_MATRIX)
    part = PETSc.MatPartitioning().create(comm)
    part.setOptionsPrefix(PREFIX)
    part.setType(partitioner_type())
    part.setAdjacency(adj)
    part.setFromOptions()
    parts = PETSc.IS()
    part.apply(parts)
    mine = parts.getIndices().astype(np.int64)
    for o in (parts, part, adj):
        o.destroy()
    return np.concatenate(comm.tompi4py().allgather(mine))


class ConnectivityBlock:
    """An element block given by its whole connectivity array (global node ids): small
    meshes and tests. Scene bodies give a generator instead (:class:`~ancf_petsc.scene.
    meshing.Mesh`), so that no rank holds the whole connectivity."""

    def __init__(self, conn):
        self.conn = np.asarray(conn, dtype=np.int64)

    @property
    def n_elements(self) -> int:
        return len(self.conn)

    def element_nodes(self, els) -> np.ndarray:
        return self.conn[np.asarray(els, dtype=np.int64)]


def as_block(block):
    """An element block object (``n_elements``, ``element_nodes(els)``) of ``block``, which
    is one already or a connectivity array."""
    return block if hasattr(block, "element_nodes") else ConnectivityBlock(block)


def fixed_coordinates(fixed, n_coordinates: int) -> np.ndarray:
    """Sorted global ids of the eliminated coordinates from a boolean mask over all
    ``n_coordinates`` coordinates or from the ids themselves."""
    fixed = np.asarray(fixed)
    if fixed.dtype == bool:
        if fixed.size != n_coordinates:
            raise ValueError(f"the fixed mask has {fixed.size} entries, not one per coordinate "
                             f"({n_coordinates})")
        return np.flatnonzero(fixed).astype(np.int64)
    return np.unique(fixed.astype(np.int64))


def partition_mesh(comm, blocks: list, n_nodes: int, dofs_per_node: int, fixed,
                   method: str = "blocks"
                   ) -> tuple[LocalPartition, list[np.ndarray], PartitionQuality, str]:
    """(this rank's :class:`.node_directory.LocalPartition`, its elements' connectivity rows
    of every block (global node ids), the partition's quality, the partitioner's name) of
    element ``blocks`` (objects with ``n_elements`` and ``element_nodes(els)``, or
    connectivity arrays) over ``comm`` by ``method`` (:data:`METHODS`); ``fixed``: the
    eliminated coordinates (:func:`fixed_coordinates`). Collective.

    ``blocks``: each rank asks its blocks only for its contiguous ranges of elements, and
    numbers the coordinates through the node directory (:mod:`.node_directory`): nothing of
    the whole mesh is generated. ``graph``: the partitioner needs the dual graph of the whole
    mesh, so every rank generates the whole connectivity once for it (and drops it after).
    """
    if method not in METHODS:
        raise ValueError(f"partition method {method!r}: one of {', '.join(METHODS)}")
    size, rank = comm.getSize(), comm.getRank()
    mpi = comm.tompi4py()
    blocks = [as_block(b) for b in blocks]
    fixed = fixed_coordinates(fixed, n_nodes * dofs_per_node)
    EV_PARTITION.begin()
    name = "contiguous"                             # the blocks partition (and one rank)
    if method == "graph" and size > 1:
        name = partitioner_type()
        whole = [b.element_nodes(np.arange(b.n_elements)) for b in blocks]
        flat = graph_element_ranks(comm, dual_graph(whole))
        del whole
        ranks = np.split(flat, np.cumsum([b.n_elements for b in blocks])[:-1])
        elements = [np.flatnonzero(r == rank) for r in ranks]
    else:
        offs = [element_ranges(b.n_elements, size) for b in blocks]
        elements = [np.arange(o[rank], o[rank + 1], dtype=np.int64) for o in offs]
    local_conn = [b.element_nodes(e) for b, e in zip(blocks, elements)]
    part = number_distributed(mpi, local_conn, elements, n_nodes, dofs_per_node, fixed)
    eq = part.eq_loc.reshape(-1, dofs_per_node)
    ghost = int((eq[~part.owned_mask()] >= 0).sum())
    cut, edges = distributed_edge_cut(mpi, local_conn, n_nodes)
    quality = PartitionQuality(edge_cut=cut, edges=edges,
                               ghost=np.array(mpi.allgather(ghost), dtype=np.int64),
                               owned=np.diff(part.ranges).astype(np.int64))
    EV_PARTITION.end()
    return part, local_conn, quality, name


def partition_report(dofmap) -> dict:
    """The partition's entries of a run summary (and of the result file's attributes) of the
    :class:`.dofmap.DofMap` ``dofmap``: method, partitioner, edge cut, dual-graph edges and
    the ghost fraction, max over the ranks and total."""
    quality = dofmap.partition_quality
    return {"partition": dofmap.partition_method, "partitioner": dofmap.partitioner,
            "edge_cut": quality.edge_cut,
            "dual_graph_edges": quality.edges,
            "ghost_fraction_max": quality.ghost_fraction_max,
            "ghost_fraction_total": quality.ghost_fraction_total}
