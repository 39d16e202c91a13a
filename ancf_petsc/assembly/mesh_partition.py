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

from .partition import (Partition, PartitionQuality, build_partition, dual_graph, element_ranges,
                        partition_quality)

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


def partition_mesh(comm, blocks: list[np.ndarray], n_nodes: int, dofs_per_node: int,
                   fixed: np.ndarray, method: str = "blocks"
                   ) -> tuple[Partition, PartitionQuality, str]:
    """(this rank's :class:`.partition.Partition`, its quality, the partitioner's name) of
    element ``blocks`` over ``comm`` by ``method`` (:data:`METHODS`). Collective."""
    if method not in METHODS:
        raise ValueError(f"partition method {method!r}: one of {', '.join(METHODS)}")
    size, rank = comm.getSize(), comm.getRank()
    blocks = [np.asarray(c, dtype=np.int64) for c in blocks]
    EV_PARTITION.begin()
    graph = dual_graph(blocks)                      # 0.08 s at 10^5 plates
    el_ranks, name = None, "contiguous"             # the blocks partition (and one rank)
    if method == "graph" and size > 1:
        name = partitioner_type()
        flat = graph_element_ranks(comm, graph)
        el_ranks = np.split(flat, np.cumsum([len(c) for c in blocks])[:-1])
    part = build_partition(blocks, n_nodes, dofs_per_node, fixed, rank, size, el_ranks)
    free = (~np.asarray(fixed, dtype=bool).reshape(n_nodes, dofs_per_node)).sum(axis=1)
    quality = partition_quality(blocks, list(part.el_ranks), part.owner, free, size, graph)
    EV_PARTITION.end()
    return part, quality, name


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
