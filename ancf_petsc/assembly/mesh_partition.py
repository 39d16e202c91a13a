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

from .node_directory import (LocalPartition, distributed_dual_graph, distributed_edge_cut,
                             exchange, number_distributed)
from .partition import PartitionQuality, element_ranges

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


def graph_parts(comm, xadj: np.ndarray, adjncy: np.ndarray, n: int) -> np.ndarray:
    """The part (rank) of each of this rank's vertices of a distributed graph of ``n``
    vertices (CSR rows ``xadj``, ``adjncy`` of the rank's contiguous vertex range) given by
    the ``MatPartitioning`` of the options. Collective."""
    m = xadj.size - 1
    adj = PETSc.Mat().createAIJ(size=((m, n), (m, n)),
                                csr=(xadj.astype(PETSc.IntType), adjncy.astype(PETSc.IntType),
                                     np.ones(adjncy.size)), comm=comm)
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
    return mine


def graph_elements(comm, blocks: list, n_nodes: int) -> list[np.ndarray]:
    """This rank's elements of every block (sorted body element ids) by the graph partition
    of the options: the distributed dual graph (:func:`.node_directory.
    distributed_dual_graph`: each rank generates a contiguous range of elements), its
    ``MatPartitioning``, and every vertex sent to the rank of its part. Collective."""
    mpi = comm.tompi4py()
    xadj, adjncy, lo, n = distributed_dual_graph(mpi, blocks, n_nodes)
    parts = graph_parts(comm, xadj, adjncy, n)
    got, _ = exchange(mpi, parts, (lo + np.arange(parts.size, dtype=np.int64))[None, :])
    verts = np.sort(np.concatenate([g[0] for g in got])) if got else np.zeros(0, np.int64)
    starts = np.concatenate([[0], np.cumsum([b.n_elements for b in blocks])]).astype(np.int64)
    return [verts[(verts >= s) & (verts < e)] - s for s, e in zip(starts[:-1], starts[1:])]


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

    Each rank asks its blocks only for its elements, and numbers the coordinates through the
    node directory (:mod:`.node_directory`): nothing of the whole mesh is generated. ``graph``
    also generates, before, the contiguous range of elements whose dual-graph rows the rank
    gives the partitioner (:func:`graph_elements`).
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
        elements = graph_elements(comm, blocks, n_nodes)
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
