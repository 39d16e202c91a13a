"""The partition of a mesh over the ranks (assembly.mesh_partition): the MatPartitioning of the
element dual graph through a MATMPIADJ, every element on exactly one rank, the reported
ghosts equal to the ghosted Vecs' ones. Collective-safe: serial and under ``mpirun -n 2``."""

import numpy as np
import pytest
from petsc4py import PETSc

from ancf_petsc.assembly.dofmap import DofMap
from ancf_petsc.assembly.mesh_partition import (PREFIX, as_block, graph_elements, graph_parts,
                                                partition_mesh, partition_report)
from ancf_petsc.assembly.node_directory import distributed_dual_graph
from ancf_petsc.assembly.partition import (build_partition, dual_graph, element_ranges,
                                           partition_quality)
from ancf_petsc.elements import plate_meshes
from conftest import NO_PTSCOTCH, has_ptscotch

needs_ptscotch = pytest.mark.skipif(not has_ptscotch(), reason=NO_PTSCOTCH)


def tire_and_beam():
    """A generated tire (24 x 4 plates) and a 10-element chain of another body."""
    _, tire, _, _ = plate_meshes.tire(0.279, 1.054, 0.5715, 24, 4, 0.01, 0.02)
    n_tire = int(tire.max()) + 1
    beam = n_tire + np.stack([np.arange(10), np.arange(1, 11)], axis=1)
    return [tire, beam], n_tire + 11


def all_elements(part):
    """Every rank's element ids of every block, concatenated over the ranks (on every rank)."""
    mpi = PETSc.COMM_WORLD.tompi4py()
    return [np.concatenate(mpi.allgather(e)) for e in part.elements]


class Option:
    """A PETSc option set for the duration of a ``with`` block."""

    def __init__(self, name, value):
        self.name, self.value = name, value

    def __enter__(self):
        PETSc.Options()[self.name] = self.value

    def __exit__(self, *exc):
        PETSc.Options().delValue(self.name)


def test_distributed_dual_graph_is_the_whole_meshs():
    """Each rank's rows of the distributed dual graph (its contiguous vertex range, found
    through the facets' home ranks) are those rows of the serial dual_graph."""
    comm = PETSc.COMM_WORLD
    blocks, n_nodes = tire_and_beam()
    xadj, adjncy = dual_graph(blocks)
    xl, al, lo, n = distributed_dual_graph(comm.tompi4py(), [as_block(b) for b in blocks],
                                           n_nodes)
    hi = lo + xl.size - 1
    assert n == xadj.size - 1 and lo == element_ranges(n, comm.getSize())[comm.getRank()]
    assert np.array_equal(xl, xadj[lo: hi + 1] - xadj[lo])
    assert np.array_equal(al, adjncy[xadj[lo]: xadj[hi]])


def test_matmpiadj_plumbing_with_the_average_partitioner():
    """The distributed dual graph through MATMPIADJ and MatPartitioning ('average': in every
    PETSc): one part per vertex, all ranks used, and every element sent to its part's rank."""
    comm = PETSc.COMM_WORLD
    blocks, n_nodes = tire_and_beam()
    xl, al, lo, n = distributed_dual_graph(comm.tompi4py(), [as_block(b) for b in blocks],
                                           n_nodes)
    with Option(PREFIX + "mat_partitioning_type", "average"):
        parts = graph_parts(comm, xl, al, n)
        elements = graph_elements(comm, [as_block(b) for b in blocks], n_nodes)
    assert parts.shape == (xl.size - 1,)
    ranks = np.concatenate(comm.tompi4py().allgather(parts))
    assert set(ranks) == set(range(comm.getSize()))
    flat = np.concatenate([e + s for e, s in zip(elements, [0, len(blocks[0])])])
    assert np.array_equal(flat, np.flatnonzero(ranks == comm.getRank()))


@needs_ptscotch
def test_graph_partition_assigns_every_element_once():
    comm = PETSc.COMM_WORLD
    size = comm.getSize()
    blocks, n_nodes = tire_and_beam()
    fixed = np.zeros(n_nodes * 12, bool)
    part, _, quality, name = partition_mesh(comm, blocks, n_nodes, 12, fixed, "graph")
    for conn, got in zip(blocks, all_elements(part)):
        assert sorted(got) == list(range(len(conn)))
    counts = np.array(comm.tompi4py().allgather(sum(len(e) for e in part.elements)))
    assert counts.max() <= 1.1 * counts.sum() / size            # balanced (PT-Scotch: 1%)
    assert name == ("ptscotch" if size > 1 else "contiguous")
    if size == 1:
        assert quality.edge_cut == 0 and quality.ghost_fraction_max == 0.0


@pytest.mark.parametrize("method", ["blocks", "graph"])
def test_reported_ghosts_are_the_dofmaps(method):
    """The quality's per-rank ghosts and owned coordinates are the ghosted Vec's; a clamped
    bead row is no ghost."""
    if method == "graph" and not has_ptscotch():
        pytest.skip(NO_PTSCOTCH)
    comm = PETSc.COMM_WORLD
    blocks, n_nodes = tire_and_beam()
    fixed = np.zeros((n_nodes, 12), bool)
    fixed[:24] = True                                         # one bead row of the tire
    dm = DofMap(comm, {"tire": blocks[0], "beam": blocks[1]}, n_nodes, 12, 4, fixed.ravel(),
                partition=method)
    q, r = dm.partition_quality, comm.getRank()
    assert q.ghost[r] == dm.ghosts.size and q.owned[r] == dm.n_owned
    assert q.edges == (2 * 24 * 4 - 24) + 9
    for conn, got in zip(blocks, all_elements(dm.partition)):
        assert sorted(got) == list(range(len(conn)))
    rep = partition_report(dm)
    assert rep["partition"] == method and rep["dual_graph_edges"] == q.edges
    if comm.getSize() == 1:
        assert rep["edge_cut"] == 0 and rep["ghost_fraction_total"] == 0.0
    else:
        assert 0 < rep["edge_cut"] < q.edges
        assert rep["ghost_fraction_max"] >= rep["ghost_fraction_total"] > 0.0


@pytest.mark.parametrize("method", ["blocks", "graph"])
def test_distributed_numbering_is_the_serial_reference(method):
    """The node directory's owners, equation numbers and local nodes (each rank knowing only
    its elements) are those of the pure-numpy reference build_partition on the whole mesh,
    and the distributed edge cut and ghosts are partition_quality's."""
    if method == "graph" and not has_ptscotch():
        pytest.skip(NO_PTSCOTCH)
    comm = PETSc.COMM_WORLD
    rank, size = comm.getRank(), comm.getSize()
    blocks, n_nodes = tire_and_beam()
    fixed = np.zeros((n_nodes, 12), bool)
    fixed[:24, :3] = True                                     # a bead row's positions
    fixed[n_nodes - 1] = True                                 # the last node: no free coordinate
    part, local_conn, quality, _ = partition_mesh(comm, blocks, n_nodes, 12, fixed.ravel(),
                                                  method)
    ranks = [np.zeros(len(c), np.int64) for c in blocks]      # every element's rank
    for k, got in enumerate(comm.tompi4py().allgather(part.elements)):
        for r, els in zip(ranks, got):
            r[els] = k
    ref = build_partition(blocks, n_nodes, 12, fixed.ravel(), rank, size, ranks)
    assert np.array_equal(part.local_nodes, ref.local_nodes)
    assert np.array_equal(part.ranges, ref.ranges)
    assert np.array_equal(part.owner_loc, ref.owner[part.local_nodes])
    gd = (part.local_nodes[:, None] * 12 + np.arange(12)).ravel()
    assert np.array_equal(part.eq_loc, ref.eq[gd])
    for conn, mine, els in zip(blocks, local_conn, part.elements):
        assert np.array_equal(mine, conn[els])
    rq = partition_quality(blocks, ranks, ref.owner, (~fixed).sum(axis=1), size,
                           dual_graph(blocks))
    assert (quality.edge_cut, quality.edges) == (rq.edge_cut, rq.edges)
    assert np.array_equal(quality.ghost, rq.ghost) and np.array_equal(quality.owned, rq.owned)


def test_nodes_touched_by_no_element_go_to_rank_0():
    """A node no element touches (a reference node) is rank 0's, numbered after its
    elements' nodes in id order, as in the serial reference."""
    comm = PETSc.COMM_WORLD
    conn = np.stack([np.arange(6), np.arange(1, 7)], axis=1)     # nodes 0..6; node 7 alone
    part, _, _, _ = partition_mesh(comm, [conn], 8, 2, np.zeros(0, np.int64))
    ref = build_partition([conn], 8, 2, np.zeros(16, bool), comm.getRank(), comm.getSize())
    assert np.array_equal(part.local_nodes, ref.local_nodes)
    assert (7 in part.local_nodes) == (comm.getRank() == 0)
    gd = (part.local_nodes[:, None] * 2 + np.arange(2)).ravel()
    assert np.array_equal(part.eq_loc, ref.eq[gd])


def test_unknown_partition_method_is_refused():
    with pytest.raises(ValueError, match="one of blocks, graph"):
        partition_mesh(PETSc.COMM_WORLD, [np.array([[0, 1]])], 2, 1, np.zeros(2, bool), "metis")
